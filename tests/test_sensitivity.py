"""synth.sensitivity: re-solves of what limits a design, the price of robustness, and their report."""

from __future__ import annotations

import math
from dataclasses import replace

import pytest

from synth.pipeline import solve, solve_joint
from synth.report.robustness import robustness_blocks
from synth.sensitivity import CURVE_UNCERTAINTY, Change, changed_joint, changes, joint_path, timed_analyse
from synth.spec.load import load_problem

from helpers import REPO


PAPER = REPO / "problems" / "paper_example.yaml"
CHEAP = ["objective.points=20"]      # fewer frequency points: the same comparison, faster


@pytest.fixture(scope="module")
def analysed():
    """paper_example solved (no simulation) and analysed (~30 s CPU), shared by the tests below."""
    problem = load_problem(PAPER, CHEAP)
    jr = solve(problem, simulate=False).joints[0]
    assert jr.verified
    return problem, jr, timed_analyse(problem, jr)


def test_entry_equals_a_fresh_solve_with_the_same_set(analysed) -> None:
    """Each damping entry is what `solve --set robot.<arm>.damping=<value>` gives (0.5 %)."""
    problem, jr, a = analysed
    by = {e["parameter"]: e for e in a.sensitivity}
    assert set(by) == {"robot.master.damping", "robot.slave.damping"}  # continuous, no gain on a bound
    e = by["robot.slave.damping"]
    assert e["value"] == pytest.approx(25.0 * 1.5)
    fresh = load_problem(PAPER, [*CHEAP, f"robot.slave.damping={e['value']}"])
    new = solve_joint(fresh, fresh.joints[0], "optimize", simulate=False)
    assert new.verified
    assert e["objective"] == pytest.approx(new.objective, rel=5e-3)
    assert e["change_percent"] == pytest.approx(100 * (e["objective"] - jr.objective) / jr.objective)


def test_entries_ranked_best_first(analysed) -> None:
    _, _, a = analysed
    c = [e["change_percent"] for e in a.sensitivity]
    assert all(x is not None for x in c)
    assert c == sorted(c)
    assert len(c) == 2 and c[0] < c[1]


def test_curve_costs_transparency(analysed) -> None:
    """On paper_example the objective rises with the damping uncertainty (asserted non-decreasing
    within 0.1 % solver tolerance, and strictly from 0 to 0.40)."""
    _, jr, a = analysed
    assert [p["uncertainty"] for p in a.curve] == list(CURVE_UNCERTAINTY)
    obj = [p["objective"] for p in a.curve]
    assert all(j is not None and math.isfinite(j) for j in obj)
    assert all(b >= a_ * (1 - 1e-3) for a_, b in zip(obj, obj[1:]))
    assert obj[0] < obj[-1]
    # paper_example states uncertainty 0 (it reproduces the paper's nominal numbers), so the
    # design is the curve's first point
    assert jr.objective == pytest.approx(obj[0], rel=1e-3)
    assert a.solves == 2 + len(CURVE_UNCERTAINTY) and a.seconds > 0


def test_result_json_and_report_section(analysed) -> None:
    problem, jr, a = analysed
    out = replace(jr, sensitivity=a.sensitivity, robustness_curve=a.curve).to_json()
    assert out["sensitivity"][0]["parameter"] == a.sensitivity[0]["parameter"]
    assert len(out["robustness_curve"]) == 6
    assert jr.to_json()["sensitivity"] is None and jr.to_json()["robustness_curve"] is None
    d = {"verified": True, "objective": jr.objective, "metric": jr.metric,
         "robustness": {"sensitivity": out["sensitivity"], "curve": out["robustness_curve"], "damping_uncertainty": 0.2}}
    blocks = robustness_blocks(d)
    assert blocks[0][:3] == ("h", 3, "What limits this design")
    table = next(b for b in blocks if b[0] == "table")
    assert [r[0] for r in table[2]] == [e["parameter"] for e in a.sensitivity]
    fig = next(b for b in blocks if b[0] == "figure")[1]
    assert fig.key == "robustness-curve" and fig.png[:4] == b"\x89PNG"
    assert robustness_blocks({**d, "verified": False}) == []
    assert robustness_blocks({"verified": True, "robustness": {"sensitivity": None, "curve": None}}) == []


# ---------------------------------------------------------------------------------------------
# cheap: which changes are made, and that they are the --set changes


def _joint(sets: list[str]):
    return load_problem(PAPER, sets).joints[0]


def test_changes_scale_damping_and_rate() -> None:
    j = _joint([])
    g = {"k": 1000.0, "w0": 75.0, "m_s_ff": 0.5}
    ch = changes(j, g)
    assert [c.path for c in ch] == ["robot.master.damping", "robot.slave.damping"]   # continuous: no rate
    assert [c.value for c in ch] == [7.5, 37.5]
    js = _joint(["controller.rate_hz=1000", "robot.master.damping=[4.0, 6.0]"])
    ch = {c.path: c.value for c in changes(js, g)}
    assert ch["controller.rate_hz"] == 2000.0
    assert ch["robot.master.damping"] == [6.0, 9.0]                                    # both ends of a range


def test_changes_relax_bounds_the_design_sits_on() -> None:
    j = _joint([])                               # bounds k [200, 3000], w0 [12.566, 314.16], m_s_ff [0, 1]
    on = {"k": 3000.0 * (1 - 5e-7), "w0": 12.566, "m_s_ff": 0.0}
    ch = {c.path: c.value for c in changes(j, on)}
    assert ch["controller.bounds.k"] == [200.0, 6000.0]
    assert ch["controller.bounds.w0"] == [12.566 / 2, 314.16]
    assert "controller.bounds.m_s_ff" not in ch                                        # lower bound 0: skipped
    off = {"k": 3000.0 * (1 - 1e-5), "w0": 12.566 * 1.0001, "m_s_ff": 1.0}
    ch = {c.path: c.value for c in changes(j, off)}
    assert "controller.bounds.k" not in ch and "controller.bounds.w0" not in ch
    assert ch["controller.bounds.m_s_ff"] == [0.0, 2.0]


@pytest.mark.parametrize("path,value,text", [
    ("robot.master.damping", 7.5, "7.5"),
    ("robot.slave.damping", [22.0, 34.0], "[22.0, 34.0]"),
    ("controller.bounds.k", [200.0, 6000.0], "[200.0, 6000.0]"),
    ("controller.rate_hz", 2000.0, "2000.0"),
])
def test_changed_joint_is_the_set_joint(path: str, value, text: str) -> None:
    j = _joint([])
    mine = changed_joint(j, Change(path, value))
    theirs = _joint([f"{path}={text}"])
    assert mine.robot.corners() == theirs.robot.corners()
    assert mine.controller == theirs.controller
    assert mine.robot.corners() != j.robot.corners() or mine.controller != j.controller


def test_changed_uncertainty_is_the_set_uncertainty() -> None:
    j = _joint([])
    mine = changed_joint(j, Change("robot.uncertainty", j.robot.uncertainty.model_copy(update={"damping": 0.32})))
    assert mine.robot.corners() == _joint(["robot.uncertainty.damping=0.32"]).robot.corners()


def test_joint_path_prefixes_multi_joint_problems() -> None:
    p = load_problem(PAPER)
    assert joint_path(p, p.joints[0], "robot.master.damping") == "robot.master.damping"
    multi = p.model_copy(update={"joints": [p.joints[0], p.joints[0].model_copy(update={"name": "b"})]})
    assert joint_path(multi, multi.joints[1], "robot.master.damping") == "joints.1.robot.master.damping"


@pytest.mark.parametrize("flag", [False, True])
def test_cli_solve_stores_the_analysis_unless_no_sensitivity(analysed, monkeypatch, tmp_path, capsys, flag) -> None:
    """`solve` wiring, with the (already measured) solve and analysis substituted."""
    import json

    import synth.pipeline
    import synth.sensitivity
    from synth.cli import main
    from synth.result import DesignResult

    problem, jr, a = analysed
    calls = []
    monkeypatch.setattr(synth.pipeline, "solve", lambda *args, **kw: DesignResult(problem.name, "optimize", (jr,)))
    monkeypatch.setattr(synth.sensitivity, "timed_analyse", lambda p, j: calls.append(j.name) or a)
    argv = ["solve", str(PAPER), "--no-simulate", "--no-report", "--json", "--out", str(tmp_path)]
    assert main(argv + (["--no-sensitivity"] if flag else [])) == 0
    capsys.readouterr()
    j = json.loads((tmp_path / "result.json").read_text())["joints"][0]
    if flag:
        assert calls == [] and j["sensitivity"] is None and j["robustness_curve"] is None
    else:
        assert calls == [jr.name]
        assert [e["parameter"] for e in j["sensitivity"]] == [e["parameter"] for e in a.sensitivity]
        assert [p["uncertainty"] for p in j["robustness_curve"]] == list(CURVE_UNCERTAINTY)
