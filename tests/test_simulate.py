"""Time-domain simulation: the linear limit against the model, the paper's experiments, inputs."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

import synth
from synth.certify.checker import certify_box
from synth.cli import main
from synth.errors import InputError
from synth.model.twoport import Gains, TwoPort, joint_gains, nominal_plant, plants, two_port
from synth.spec.load import load_problem
from synth.sim.experiments import experiment_traces, verification_metrics, witness_trace
from synth.sim.inputs import resolve_gains
from synth.sim.metrics import impedance_at
from synth.sim.motion import intended_motion
from synth.sim.run import simulate
from synth.spec.scenario import parse_scenario

ROOT = Path(__file__).resolve().parents[1]
DAVINCI = str(ROOT / "problems" / "davinci_psm.yaml")
PAPER = str(ROOT / "problems" / "paper_example.yaml")
LINEAR = {"friction": False, "quantization": False, "sampling": False}
SAMPLED = {"friction": False, "quantization": False, "sampling": True}


def paper_plant(rate_hz: float | None = 1000.0, level: float = 1.0, **gains: float) -> dict:
    """The docs/theory.md worked plant with the paper's gains (k = 10 N/cm, w0 = 12 Hz, m_s_ff = 0.75 m_s)
    and friction, encoders and a 1 kHz loop added."""
    g = {"k": 1000.0, "w0": 2 * math.pi * 12, "m_s_ff": 0.75 * 0.7, **gains}
    ctl = {"gains": g, "friction_compensation": {"level": level}}
    if rate_hz:
        ctl["rate_hz"] = rate_hz
    return {"name": "paper_friction",
            "robot": {"master": {"mass": 0.2, "damping": 5.0, "coulomb": 0.3, "encoder_resolution": 5e-6},
                      "slave": {"mass": 0.7, "damping": 25.0, "coulomb": 0.6, "encoder_resolution": 2e-6}},
            "controller": ctl, "environments": [{"stiffness": 300.0, "damping": 2.0}]}


def sine(f_hz: float, env: object, nonideal: dict, duration: float = 5.0, **extra: object) -> dict:
    return {"name": "probe", "duration_s": duration, "environment": env, "nonideal": nonideal,
            "operator": {"motion": "sine", "amplitude": 0.01, "frequency_hz": f_hz}, **extra}


def model_zt(tp: TwoPort, f_hz: float, env: dict | None) -> complex:
    s = 2j * math.pi * f_hz
    ze = 0.0 if env is None else env["stiffness"] / s + env.get("damping", 0.0) + env.get("mass", 0.0) * s
    return complex(tp.z_t(np.array([s]), np.array([ze]))[0])


# ------------------------------------------------------------------------------------------
# the linear limit


@pytest.mark.parametrize("env", [{"stiffness": 300.0, "damping": 2.0}, None,
                                 {"stiffness": 1000.0, "damping": 2.0, "mass": 0.1}])
@pytest.mark.parametrize("m_s_ff", [0.0, 0.5])
def test_continuous_linear_run_is_z_t(env: dict | None, m_s_ff: float) -> None:
    p = load_problem(PAPER)
    j = p.joints[0]
    g = joint_gains(j, m_s_ff=m_s_ff, b_c=1.0)
    tr = simulate(p, g, sine(1.0, env or "none", LINEAR))
    assert tr.info["sampled"] is False
    z, zt = impedance_at(tr, 1.0), model_zt(two_port(j, g), 1.0, env)
    assert abs(z / zt - 1) < 1e-5  # ~1e-6: the linear part is discretised exactly


def test_sampled_linear_run_is_the_delay_model() -> None:
    p = load_problem(DAVINCI)
    j = p.joints[0]
    env = {"stiffness": 300.0, "damping": 2.0}
    g = joint_gains(j, k=1000.0, m_s_ff=0.05)          # the file states 600 N/m; the figures below are at 1000
    delayed, continuous = two_port(j, g), TwoPort(nominal_plant(j), g, 0.0)
    assert delayed.tau == pytest.approx(5e-4)
    tr = simulate(p, g, sine(1.0, env, SAMPLED, duration=6.0))
    assert tr.info["sampled"] and tr.info["substeps"] == 4
    assert abs(impedance_at(tr, 1.0) / model_zt(delayed, 1.0, env) - 1) < 2e-3      # 2.7e-4
    # at 10 Hz the hold's delay is visible: the delay model still fits, the continuous one not
    tr = simulate(p, g, sine(10.0, env, SAMPLED, duration=3.0))
    z = impedance_at(tr, 10.0)
    assert abs(z / model_zt(delayed, 10.0, env) - 1) < 0.015                        # 5.0e-3
    assert abs(z / model_zt(continuous, 10.0, env) - 1) > 0.07                      # 9.3e-2


def test_trace_shapes_and_units() -> None:
    p = load_problem(DAVINCI)
    tr = simulate(p, None, "rubber-band")
    n = tr.t.size
    assert n == round(6.0 / tr.info["h_s"])
    assert all(getattr(tr, a).shape == (n,) for a in ("x_m", "x_s", "f_h", "f_e", "x_d"))
    assert np.allclose(np.diff(tr.t), 2.5e-4)
    assert np.max(np.abs(tr.x_d)) == pytest.approx(0.02, rel=1e-3)
    # linear spring environment: f_e = k_e x_s + b_e v_s
    assert np.allclose(tr.f_e, 300.0 * tr.x_s + 2.0 * tr.v_s)
    # Dahl friction never exceeds its Coulomb level
    assert np.max(np.abs(tr.f_fs)) <= 0.45 + 1e-12 and np.max(np.abs(tr.f_fs)) > 0.44


# ------------------------------------------------------------------------------------------
# the paper's experiments


def test_free_space_inertia_and_friction_cancellation() -> None:
    # the robust default box (slave mass down to 0.63 kg) does not hold the paper's 75 % feed-forward
    robust = load_problem(paper_plant()).joints[0]
    v = certify_box(plants(robust), joint_gains(robust), robust.controller.tau)
    assert not v.absolutely_stable and v.binding == "3c" and 0.9 < v.min_eta < 1.0  # 0.957
    raw = paper_plant()
    raw["robot"]["uncertainty"] = {"damping": 0.0, "mass": 0.0}  # the paper's gains on its nominal plant
    p = load_problem(raw)
    j = p.joints[0]
    g = joint_gains(j)
    assert certify_box(plants(j), g, j.controller.tau).absolutely_stable
    vm = verification_metrics(p, j, g)
    # about 75 % of the slave inertia cancelled (F2 and the coupling take a few percent)
    assert 0.70 < vm["inertia_cancelled"] < 0.75                                     # 0.724
    s = 2j * math.pi
    expected = (two_port(j, g.with_(m_s_ff=0.0)).z_t(np.array([s]), np.array([0j]))[0]
                - two_port(j, g).z_t(np.array([s]), np.array([0j]))[0]).imag / (2 * math.pi) / 0.7
    assert vm["inertia_cancelled"] == pytest.approx(expected, abs=0.015)              # 0.716
    # uncompensated, the hand feels the master's 0.3 N and most of the slave's 0.6 N (the coupling
    # spring must unwind at each reversal before the slave's friction turns round)
    assert 0.70 < vm["coulomb_felt_uncompensated_N"] < 0.80                         # 0.744
    assert 0.99 <= vm["friction_cancelled"] <= 1.0                                   # 0.998
    assert abs(vm["coulomb_felt_N"]) < 0.01 * vm["coulomb_felt_uncompensated_N"]     # 1.2e-3 N
    assert abs(vm["energy_growth_1_per_s"]) < 1e-3 and vm["diverged"] is False       # 7.5e-6
    json.dumps(vm, allow_nan=False)


def test_friction_compensation_level_scales_the_cancelled_share() -> None:
    half = load_problem(paper_plant(level=0.5))
    vm = verification_metrics(half, half.joints[0], joint_gains(half.joints[0]))
    assert vm["friction_cancelled"] == pytest.approx(0.5, abs=0.01)                  # 0.5002
    assert vm["friction_compensation_level"] == 0.5


def test_experiment_traces_pairs() -> None:
    p = load_problem(DAVINCI)
    out = experiment_traces(p, None, {"m_s_ff": 0.05})
    assert set(out) == {"rubber-band", "free-space"}
    for pair in out.values():
        assert set(pair) == {"compensated", "uncompensated"}
        assert pair["compensated"].info["gains"]["m_s_ff"] == 0.05
        assert pair["uncompensated"].info["gains"]["m_s_ff"] == 0.0
        assert pair["uncompensated"].info["friction_level"] == 0.0
    rb = out["rubber-band"]
    # compensation brings the hand's force closer to the environment's
    assert rb["compensated"].metrics["force_rms_N"] < 0.25 * rb["uncompensated"].metrics["force_rms_N"]  # 0.09 vs 0.58 N


def test_unstable_gains_show_energy_growth() -> None:
    p = load_problem(DAVINCI)
    j = p.joints[0]
    stable, unstable = joint_gains(j, k=1000.0, m_s_ff=0.05), joint_gains(j, k=1000.0, m_s_ff=0.5)   # file: 600 N/m
    assert not certify_box(plants(j), unstable, j.controller.tau).absolutely_stable
    assert abs(simulate(p, stable, "rubber-band").metrics["energy_growth_1_per_s"]) < 1e-3   # -9e-5
    grow = simulate(p, unstable, "rubber-band").metrics
    assert grow["diverged"] is False                                                 # 6 s is not enough to overflow
    assert grow["energy_growth_1_per_s"] == pytest.approx(1.01, rel=0.1)             # 1.011 1/s


def test_witness_trace_grows_at_the_predicted_rate() -> None:
    from synth.certify.witness import find_witness

    p = load_problem(DAVINCI)
    j = p.joints[0]
    g = joint_gains(j, m_s_ff=0.3)
    verdict = certify_box(plants(j), g, j.controller.tau)
    w = find_witness(nominal_plant(j), g, j.controller.tau, verdict)
    assert w is not None and w["growth_rate_1_per_s"] > 0
    tr = witness_trace(j, g, w)
    assert tr.metrics["energy_growth_1_per_s"] == pytest.approx(w["growth_rate_1_per_s"], rel=0.03)  # 0.3 % off


# ------------------------------------------------------------------------------------------
# environments and motions


def test_contact_and_rubber_band_are_unilateral() -> None:
    p = load_problem(PAPER)
    wall = simulate(p, None, sine(0.5, {"type": "contact", "position": 0.005, "stiffness": 5000.0, "damping": 5.0},
                                  LINEAR, duration=4.0))
    out = wall.x_s < 0.005
    assert np.all(wall.f_e[out] == 0) and out.any() and (~out).any()
    assert wall.x_s.max() < 0.0075  # the wall stops the slave (x_d reaches 0.01)
    band = simulate(p, None, sine(0.5, {"type": "rubber_band", "anchor": 0.0, "slack": 0.004, "stiffness": 800.0},
                                  LINEAR, duration=4.0))
    slack = np.abs(band.x_s) < 0.004
    assert np.all(band.f_e[slack] == 0)
    assert np.all(band.f_e[band.x_s > 0.0045] > 0) and np.all(band.f_e[band.x_s < -0.0045] < 0)


def test_motions(tmp_path) -> None:
    t = np.array([0.0, 0.5, 1.0, 2.0, 3.5])
    ramp = parse_scenario({"name": "r", "operator": {"motion": "ramp", "amplitude": 0.02, "ramp_s": 1.0, "start_s": 0.5}})
    assert np.allclose(intended_motion(ramp.operator, t), [0, 0, 0.01, 0.02, 0.02])
    steps = parse_scenario({"name": "s", "operator": {"motion": "steps", "levels": [0.0, 0.01], "period_s": 1.0,
                                                      "rise_s": 0.0}})
    assert np.allclose(intended_motion(steps.operator, t), [0, 0, 0.01, 0, 0.01])
    csv = tmp_path / "traj.csv"
    csv.write_text("t,x\n0,0\n1,0.01\n2,0\n")
    rec = parse_scenario({"name": "f", "operator": {"motion": "file", "path": "traj.csv"}}, base_dir=tmp_path)
    assert np.allclose(intended_motion(rec.operator, t), [0, 0.005, 0.01, 0, 0])
    hold = parse_scenario({"name": "h", "operator": {"motion": "hold", "offset": 0.003}})
    assert np.allclose(intended_motion(hold.operator, t), 0.003)


# ------------------------------------------------------------------------------------------
# inputs


@pytest.mark.parametrize("change, message", [
    ({"hand": {"damping": -1}}, "scenarios.0.hand.damping: must be >= 0, got -1"),
    ({"speed": 3}, "scenarios.0.speed: unknown key"),
    ({"operator": {"motion": "zigzag"}}, "scenarios.0.operator.motion: must be one of sine, ramp"),
    ({"operator": {"motion": "sine", "frequency_hz": 0}}, "scenarios.0.operator.frequency_hz: must be > 0, got 0"),
    ({"operator": {"motion": "sine", "levels": [1]}}, "scenarios.0.operator.levels: unknown key"),
    ({"environment": {"type": "wall"}}, "scenarios.0.environment.type: must be one of spring, contact"),
    ({"environment": {"type": "contact", "position": 0.0}}, "scenarios.0.environment.stiffness: required"),
    ({"environment": 5}, "scenarios.0.environment: must be none or a mapping"),
    ({"nonideal": {"sampling": "yes"}}, "scenarios.0.nonideal.sampling:"),
    ({"duration_s": -2.0}, "scenarios.0.duration_s: must be > 0, got -2"),
    ({"operator": {"motion": "file", "path": "nope.csv"}}, "scenarios.0.operator.path: no such trajectory file"),
])
def test_scenario_errors_name_the_field(change: dict, message: str) -> None:
    raw = load_problem(DAVINCI).model_dump(exclude_none=True)
    raw = {k: v for k, v in raw.items() if k not in ("joints", "source")}
    raw.update(robot=load_problem(DAVINCI).joints[0].robot.model_dump(),
               controller=load_problem(DAVINCI).joints[0].controller.model_dump(exclude_none=True))
    raw["scenarios"] = [{"name": "x", **change}]
    p = load_problem(raw)
    with pytest.raises(InputError) as err:
        simulate(p, None, "x")
    assert str(err.value).startswith(message)
    assert "\n" not in str(err.value)


def test_gains_sources(tmp_path) -> None:
    p = load_problem(DAVINCI)
    j = p.joints[0]
    assert resolve_gains(None, j) == joint_gains(j)
    assert resolve_gains({"m_s_ff": 0.1}, j) == joint_gains(j, m_s_ff=0.1)
    path = tmp_path / "result.json"
    path.write_text(json.dumps({"joints": [{"name": "davinci_psm", "gains": {**joint_gains(j).as_dict(), "k": 500.0}}]}))
    assert resolve_gains(str(path), j).k == 500.0
    with pytest.raises(InputError, match="gains.kk: unknown gain"):
        resolve_gains({"kk": 1.0}, j)
    path.write_text(json.dumps({"joints": [{"name": "davinci_psm", "gains": None}]}))
    with pytest.raises(InputError, match="no verified gains"):
        resolve_gains(path, j)
    with pytest.raises(InputError, match="--scenario: must be one of rubber-band, free-space"):
        simulate(p, None, "nowhere")
    assert resolve_gains(Gains(k=3.0, w0=10.0, m_s_ff=0.2), j) == Gains(k=3.0, w0=10.0, m_s_ff=0.2)


def test_package_api_is_callable_after_the_module_import() -> None:
    import synth.sim.run  # noqa: F401  (the module must not shadow the API function)

    tr = synth.simulate(DAVINCI, None, scenario="free-space")
    assert tr.scenario.name == "free-space" and tr.info["compensated"]


def test_cli_writes_traces_and_figures(tmp_path, capsys) -> None:
    from synth.cli import main

    out = tmp_path / "sim"
    code = main(["simulate", DAVINCI, "--scenario", "free-space", "--out", str(out), "--json",
                 "--set", "controller.gains.m_s_ff=0.3", "--witness"])
    assert code == 0
    data = json.loads(capsys.readouterr().out)
    assert [r["scenario"] for r in data["runs"]] == ["free-space"]
    for name in ("free-space.npz", "free-space.uncompensated.npz", "free-space.png", "free-space.comparison.png",
                 "witness.npz", "witness.png"):
        assert (out / name).is_file(), name
    with np.load(out / "free-space.npz") as z:
        assert z["f_h"].shape == z["t"].shape
    assert data["witness"][0]["absolutely_stable"] is False
    assert main(["simulate", DAVINCI, "--scenario", "nope", "--out", str(out)]) == 2
    assert "--scenario: must be one of" in capsys.readouterr().err


def test_gravity_is_compensated_exactly() -> None:
    raw = paper_plant()
    base = simulate(load_problem(raw), None, "free-space")
    raw["robot"]["slave"]["gravity"] = 4.0
    raw["robot"]["master"]["gravity"] = -1.5
    heavy = simulate(load_problem(raw), None, "free-space")
    assert np.allclose(heavy.x_s, base.x_s, atol=1e-12) and np.allclose(heavy.f_h, base.f_h, atol=1e-9)
    assert heavy.f_cs.mean() == pytest.approx(base.f_cs.mean() + 4.0, abs=1e-6)  # the controller carries it


def test_transport_delay_adds_to_the_hold() -> None:
    raw = paper_plant(m_s_ff=0.0)
    raw["controller"]["delay_s"] = 0.002
    p = load_problem(raw)
    j = p.joints[0]
    env = {"stiffness": 300.0, "damping": 2.0}
    tr = simulate(p, None, sine(5.0, env, SAMPLED, duration=3.0))
    assert tr.info["h_s"] == pytest.approx(2.5e-4)
    z = impedance_at(tr, 5.0)
    assert two_port(j, joint_gains(j)).tau == pytest.approx(0.0025)
    assert abs(z / model_zt(two_port(j, joint_gains(j)), 5.0, env) - 1) < 0.006       # 1.2e-3
    assert abs(z / model_zt(TwoPort(nominal_plant(j), joint_gains(j), 0.0005), 5.0, env) - 1) > 0.03


def test_python_loop_matches_the_compiled_one() -> None:
    from synth.sim import kernel as K
    from synth.sim.assemble import assemble
    from synth.sim.inputs import resolve_scenario

    if not K.COMPILED:
        pytest.skip("numba not installed: the loop already runs as Python")
    p = load_problem(paper_plant())
    j = p.joints[0]
    spec = resolve_scenario(p, j, "free-space").model_copy(update={"duration_s": 0.05})
    st = assemble(j, joint_gains(j), spec)
    t = np.arange(st.n_steps + 1) * st.h
    xd = intended_motion(spec.operator, t)
    args = (st.ad, st.bd, st.y, st.lo, st.hi, xd, np.diff(xd) / st.h, np.zeros(st.n),
            st.n_sub, st.sampled, st.delay, st.ctrl, st.fr, st.ctl_a, st.ctl_b, st.ctl_c, st.ctl_d, st.xi0)
    a, b = np.zeros((st.n_steps, K.N_COLUMNS)), np.zeros((st.n_steps, K.N_COLUMNS))
    K.loop(*args, a)
    K._loop(*args, b)
    assert np.allclose(a, b, rtol=1e-12, atol=1e-14)
    m = np.random.default_rng(1).normal(size=(9, 9))
    from scipy.linalg import expm

    assert np.allclose(K.expm(m), expm(m), rtol=1e-11, atol=1e-12)


def test_continuous_controller_with_friction_and_quantisation() -> None:
    raw = paper_plant(rate_hz=None)
    p = load_problem(raw)
    tr = simulate(p, None, "free-space")
    assert tr.info["sampled"] is False and tr.info["rate_hz"] is None
    assert np.max(np.abs(tr.f_fs)) == pytest.approx(0.6, abs=1e-9)
    vm = verification_metrics(p, p.joints[0], joint_gains(p.joints[0]))
    assert vm["friction_cancelled"] > 0.99 and 0.69 < vm["inertia_cancelled"] < 0.74   # 0.9994, 0.713


def test_sine_ramp_in_and_massless_arm() -> None:
    spec = parse_scenario({"name": "s", "operator": {"motion": "sine", "amplitude": 0.01, "frequency_hz": 1.0,
                                                     "ramp_in_s": 1.0}})
    x = intended_motion(spec.operator, np.array([0.0, 0.25, 1.25]))
    # smooth step 3u² - 2u³ at u = 1/4 times sin(π/2) = 1
    assert x[0] == 0 and x[1] == pytest.approx(0.01 * 0.15625, rel=1e-12) and x[2] == pytest.approx(0.01)
    raw = paper_plant(m_s_ff=0.0)
    raw["robot"]["slave"]["mass"] = 0.0      # a massless arm is refused when the problem loads
    with pytest.raises(InputError, match=r"^robot\.slave\.mass: must lie in \[1e-06, 10000\] kg"):
        load_problem(raw)


def test_joint_scenario_errors_name_the_joint() -> None:
    raw = {"name": "two", "environments": [{"stiffness": 100.0}],
           "joints": [{"name": "a", "robot": {"master": {"mass": 0.2, "damping": 5.0}, "slave": {"mass": 0.7, "damping": 25.0}},
                       "controller": {"gains": {"k": 500.0, "w0": 60.0}}},
                      {"name": "b", "robot": {"master": {"mass": 0.2, "damping": 5.0}, "slave": {"mass": 0.7, "damping": 25.0}},
                       "controller": {"gains": {"k": 500.0, "w0": 60.0}},
                       "scenarios": [{"name": "x", "hand": {"mass": -0.1}}]}]}
    p = load_problem(raw)
    with pytest.raises(InputError, match=r"^joints\.1\.scenarios\.0\.hand\.mass: must be >= 0, got -0.1"):
        simulate(p, None, "x", joint="b")
    assert simulate(p, None, "free-space", joint="a").joint == "a"
    with pytest.raises(InputError, match="joint: must be one of a, b"):
        simulate(p, None, None, joint="c")


def test_dahl_update_is_exact_and_bounded() -> None:
    from hypothesis import given, settings
    from hypothesis import strategies as st

    from synth.sim import kernel as K

    @settings(max_examples=200, deadline=None)
    @given(f0=st.floats(-1.0, 1.0), a=st.floats(1e-9, 1e-3), b=st.floats(1e-9, 1e-3), sign=st.sampled_from([-1.0, 1.0]))
    def check(f0: float, a: float, b: float, sign: float) -> None:
        fc, sigma = 0.5, 2.0e4
        f0 *= fc
        two = K._dahl(K._dahl(f0, sign * a, fc, sigma), sign * b, fc, sigma)
        one = K._dahl(f0, sign * (a + b), fc, sigma)
        assert two == pytest.approx(one, abs=1e-12)  # the exact solution composes over displacements
        assert abs(one) <= fc + 1e-15
        # presliding: a small displacement from rest is a spring of stiffness sigma
        assert K._dahl(0.0, sign * 1e-9, fc, sigma) == pytest.approx(sign * sigma * 1e-9, rel=1e-4)

    check()

# --------------------------------------------------------------------------------------------
# regressions found by the interface audit (each was a traceback or a misleading sentence)

THREE = str(ROOT / "problems/davinci_psm_3dof.yaml")


def test_witness_simulated_at_the_binding_corner(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    argv = ["simulate", str(ROOT / "problems/opt_robust_box.yaml"), "--set", "controller.gains.m_s_ff=1.1",
            "--scenario", "free-space", "--witness", "--json", "--out", str(tmp_path)]
    assert main(argv) == 0
    import json

    w = json.loads(capsys.readouterr().out)["witness"][0]
    predicted, simulated = w["witness"]["growth_rate_1_per_s"], w["metrics"]["energy_growth_1_per_s"]
    assert predicted > 1.0
    # at the corner (m_s 0.5, b_m 3, b_s 15) the run grows as predicted; at the box centre it grew at half the rate
    assert simulated == pytest.approx(predicted, rel=0.15)       # 6.28 vs 6.87 1/s (8.5 % off)


def test_simulate_gains_of_another_problem_name_the_joints(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    one = tmp_path / "one"
    assert main(["solve", PAPER, "--method", "paper-rules", "--no-simulate", "--no-report", "--json",
                 "--out", str(one)]) == 0
    capsys.readouterr()
    code = main(["simulate", THREE, "--gains", str(one / "result.json"), "--out", str(tmp_path / "sim")])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1
    assert "has no joint named 'outer_yaw' (it has ['paper_example'])" in err
