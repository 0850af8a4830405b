"""The pipeline certifies sampled problems by the exact sampled-data criterion (docs/theory.md §2b, §3).

``check``, ``solve``'s final check, the baselines and the exact boundary go through
:func:`synth.certify.joint.certify_design`; a continuous problem keeps the exact continuous
verdict.  Witnesses of sampled verdicts are confirmed here on the eigenvalues of the exact ZOH
closed loop (:func:`synth.certify.zoh.spectral_radius`).  ``diagnose`` is tested in test_diagnosis.py.
"""

from __future__ import annotations

import json
import math
import subprocess
from pathlib import Path

import pytest

from synth.certify.checker import certify_box
from synth.certify.joint import certify_design, controller_of
from synth.certify.rules import delay_model_boundary, exact_boundary, rule_bounds
from synth.certify.verdict import CONTINUOUS_CLASS, SAMPLED_CLASS
from synth.certify.zoh import Termination, spectral_radius
from synth.model.twoport import Gains, Plant, joint_gains, plants
from synth.pipeline import check_joint, solve_joint
from synth.spec.load import load_problem

from helpers import REPO, cli


DVRK = REPO / "problems" / "davinci_psm.yaml"
EXAMPLE = REPO / "problems" / "paper_example.yaml"
PLANT = Plant(m_m=0.2, b_m=1.0, m_s=0.71, b_s=1.2)            # docs/theory.md §3, dVRK-like, 1 kHz
K, W0, M_FF = 1071.53, 110.139, 0.0398
# docs/theory.md §3's dVRK numbers are about the nominal plant: certify it without the default uncertainty box
NOMINAL = "robot.uncertainty={damping: 0, mass: 0}"
SETS = [NOMINAL, f"controller.gains.k={K}", f"controller.gains.w0={W0}", f"controller.gains.m_s_ff={M_FF}"]


@pytest.fixture(scope="module")
def dvrk_check() -> subprocess.CompletedProcess[str]:
    cmd = ["check", str(DVRK), "--json"]
    for s in SETS:
        cmd += ["--set", s]
    return cli(*cmd)


def test_dvrk_design_is_rejected_with_a_confirmed_witness(dvrk_check: subprocess.CompletedProcess[str]) -> None:
    assert dvrk_check.returncode == 1, dvrk_check.stderr
    d = json.loads(dvrk_check.stdout)
    assert d["absolutely_stable"] is False and d["certificate_class"] == SAMPLED_CLASS
    (j,) = d["joints"]
    assert j["certificate_class"] == SAMPLED_CLASS
    assert j["verification"]["binding"] == "3c"
    assert j["verification"]["worst_frequency_rad_s"] == pytest.approx(math.pi * 1000, rel=1e-9)   # Nyquist
    w = j["verification"]["witness"]
    assert set(w) >= {"hand", "environment", "growth_rate_1_per_s"}
    assert w["growth_rate_1_per_s"] > 0
    for side in ("hand", "environment"):
        assert {"mass", "damping", "stiffness"} <= set(w[side])
    # confirmed independently of the witness search: the exact ZOH loop's spectral radius
    ctrl = controller_of(Gains(k=K, w0=W0, m_s_ff=M_FF), load_problem(DVRK).joints[0].controller)
    r = spectral_radius(ctrl, PLANT.m_m, PLANT.b_m, PLANT.m_s, PLANT.b_s,
                        Termination.from_json(w["hand"]), Termination.from_json(w["environment"]))
    assert r > 1 + 1e-9
    assert math.log(r) * 1000 == pytest.approx(w["growth_rate_1_per_s"], rel=1e-3)
    # without the terminations the loop is not unstable (the free common mode sits exactly at
    # z = 1, which spectral_radius deflates exactly): it is the passive terminations that destabilise
    assert spectral_radius(ctrl, PLANT.m_m, PLANT.b_m, PLANT.m_s, PLANT.b_s) <= 1 + 1e-9


def test_check_json_has_the_discrete_block(dvrk_check: subprocess.CompletedProcess[str]) -> None:
    disc = json.loads(dvrk_check.stdout)["joints"][0]["discrete"]
    assert disc["rate_hz"] == 1000.0 and disc["delay_samples"] == 0
    ctrl = controller_of(Gains(k=K, w0=W0, m_s_ff=M_FF), load_problem(DVRK).joints[0].controller)
    assert disc["coupling_damper_filter"] == {"b": list(ctrl.damper.b), "a": list(ctrl.damper.a)}
    assert disc["velocity_filter"]["a"][1] == pytest.approx(ctrl.velocity.a[1], rel=1e-15)


def test_dvrk_boundary_is_0_00656_and_the_delay_model_over_states_it() -> None:
    c = load_problem(DVRK).joints[0].controller
    b = exact_boundary([PLANT], Gains(k=K, w0=W0), c, "m_s_ff", hi=4 * PLANT.m_s)
    assert b == pytest.approx(0.00656, abs=1e-4)
    for side, stable in ((-1, True), (+1, False)):
        v = certify_design([PLANT], Gains(k=K, w0=W0, m_s_ff=b * (1 + side * 1e-3)), c)
        assert v.absolutely_stable is stable
    model = delay_model_boundary([PLANT], Gains(k=K, w0=W0), c.tau, "m_s_ff", hi=4 * PLANT.m_s)
    assert model == pytest.approx(0.0398, abs=2e-4)
    assert rule_bounds([PLANT], K, W0, c).exact == pytest.approx(b, rel=1e-6)


def test_solve_reports_the_delay_model_comparison() -> None:
    p = load_problem(DVRK, [NOMINAL, f"controller.gains.k={K}", f"controller.gains.w0={W0}"])   # §3: nominal plant
    r = solve_joint(p, p.joints[0], "paper-rules", simulate=False)
    cmp_ = r.delay_model_comparison
    assert cmp_["m_s_ff_sampled_kg"] == pytest.approx(0.00656, abs=1e-4)
    assert cmp_["m_s_ff_delay_model_kg"] == pytest.approx(0.0398, abs=2e-4)
    assert cmp_["ratio"] == pytest.approx(6.07, abs=0.15)
    assert "6.1× more" in cmp_["message"] and "not a stability proof" in cmp_["message"]
    js = r.to_json()
    assert js["verification"]["certificate_class"] == SAMPLED_CLASS
    assert js["verification"]["delay_model_comparison"]["ratio"] == cmp_["ratio"]
    assert js["discrete"]["delay_samples"] == 0 and "coupling_damper_filter" in js["discrete"]
    assert js["baselines"]["no_feedforward"]["certificate_class"] == SAMPLED_CLASS
    assert r.rules["exact"] == pytest.approx(cmp_["m_s_ff_sampled_kg"], rel=1e-12)
    # the paper-rule design is certified by the sampled criterion (it is far below the boundary)
    assert r.verified and r.gains.m_s_ff < cmp_["m_s_ff_sampled_kg"]


def test_continuous_problem_keeps_its_exact_continuous_verdict() -> None:
    p = load_problem(EXAMPLE)
    assert p.joints[0].controller.rate_hz is None
    for m in (0.64, 0.66):
        j = load_problem(EXAMPLE, [f"controller.gains.m_s_ff={m}"]).joints[0]
        v = check_joint(j, witness=False)
        ref = certify_box(plants(j), joint_gains(j), 0.0)
        assert v == ref and v.certificate_class == CONTINUOUS_CLASS and v.certificate == "exact"
        assert v.absolutely_stable is (m == 0.64)
    proc = cli("check", str(EXAMPLE), "--json", "--no-witness")
    d = json.loads(proc.stdout)
    assert proc.returncode == 0
    assert d["joints"][0]["discrete"] is None and d["joints"][0]["certificate_class"] == CONTINUOUS_CLASS


def test_fractional_delay_exits_2_with_one_sentence() -> None:
    proc = cli("check", str(DVRK), "--set", "controller.delay_s=0.0015")
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("controller.delay_s:") and "0.0015" in lines[0]
    assert "Traceback" not in proc.stderr


def test_simulate_witness_runs_branch_witnesses_and_agrees_with_the_zoh_loop(
        tmp_path: Path, dvrk_check: subprocess.CompletedProcess[str], monkeypatch: pytest.MonkeyPatch) -> None:
    """`simulate --witness` on the dVRK design: the branch terminations are simulated (sampling on,
    friction and quantisation off) and the fitted growth agrees with the exact ZOH eigenvalue."""
    import synth.pipeline as pipeline
    from synth.certify.joint import controller_of
    from synth.certify.zoh import dominant

    found = json.loads(dvrk_check.stdout)["joints"][0]["verification"]["witness"]
    monkeypatch.setattr(pipeline, "joint_witness", lambda *a: found)      # the search ran in `check` already
    j = load_problem(DVRK, SETS).joints[0]
    out = pipeline.simulate_witness(j, joint_gains(j), tmp_path)
    assert out["absolutely_stable"] is False
    w = out["witness"]
    assert any(w[s].get("branches") for s in ("hand", "environment"))     # two-resonance terminations
    dom = dominant(controller_of(joint_gains(j), j.controller), 0.2, 1.0, 0.71, 1.2, w["hand"], w["environment"])
    assert dom["radius"] > 1 and dom["growth_rate_1_per_s"] == pytest.approx(w["growth_rate_1_per_s"], rel=1e-6)
    simulated = out["metrics"]["dominant_growth_1_per_s"]
    assert simulated == pytest.approx(w["growth_rate_1_per_s"], rel=0.05)
    assert Path(out["trace"]).is_file() and Path(out["figure"]).is_file()
