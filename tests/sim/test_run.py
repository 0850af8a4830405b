"""Time-domain simulation (synth.sim.run): the linear limit against the model, non-idealities,
sources of gains, and the witness run."""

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
from synth.model.twoport import TwoPort, joint_gains, nominal_plant, plants, two_port
from synth.sim.experiments import verification_metrics
from synth.sim.metrics import impedance_at
from synth.sim.motion import intended_motion
from synth.sim.run import simulate
from synth.spec.load import load_problem
from synth.spec.scenario import parse_scenario

from helpers import REPO, paper_plant


DAVINCI = str(REPO / "problems" / "davinci_psm.yaml")
PAPER = str(REPO / "problems" / "paper_example.yaml")
LINEAR = {"friction": False, "quantization": False, "sampling": False}
SAMPLED = {"friction": False, "quantization": False, "sampling": True}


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


def test_unstable_gains_show_energy_growth() -> None:
    p = load_problem(DAVINCI)
    j = p.joints[0]
    stable, unstable = joint_gains(j, k=1000.0, m_s_ff=0.05), joint_gains(j, k=1000.0, m_s_ff=0.5)   # file: 600 N/m
    assert not certify_box(plants(j), unstable, j.controller.tau).absolutely_stable
    assert abs(simulate(p, stable, "rubber-band").metrics["energy_growth_1_per_s"]) < 1e-3   # -9e-5
    grow = simulate(p, unstable, "rubber-band").metrics
    assert grow["diverged"] is False                                                 # 6 s is not enough to overflow
    assert grow["energy_growth_1_per_s"] == pytest.approx(1.01, rel=0.1)             # 1.011 1/s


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


def test_package_api_is_callable_after_the_module_import() -> None:
    import synth.sim.run  # noqa: F401  (the module must not shadow the API function)

    tr = synth.simulate(DAVINCI, None, scenario="free-space")
    assert tr.scenario.name == "free-space" and tr.info["compensated"]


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


# --------------------------------------------------------------------------------------------
# regressions found by the interface audit (each was a traceback or a misleading sentence)

THREE = str(REPO / "problems/davinci_psm_3dof.yaml")


def test_witness_simulated_at_the_binding_corner(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    argv = ["simulate", str(REPO / "problems/opt_robust_box.yaml"), "--set", "controller.gains.m_s_ff=1.1",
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
