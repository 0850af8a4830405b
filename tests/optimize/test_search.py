"""Synthesis (`solve`, method optimize): certified, better than the baselines, near-global,
deterministic, and honest when no design exists."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from synth.certify.checker import certify, certify_box, eta
from synth.certify.joint import certify_design
from synth.certify.rules import paper_rule
from synth.model.objective import objective
from synth.model.twoport import Gains, Plant, TwoPort, plants
from synth.optimize.brute_force import brute_force
from synth.optimize.data import design_data
from synth.optimize.search import optimize_joint
from synth.optimize.status import Status
from synth.spec.load import load_problem
from helpers import SMALL_CONTINUOUS

from helpers import REPO, problem_joints
from oracle import sampled_reference


PROBLEMS = REPO / "problems"

_OUT: dict[tuple[str, str], object] = {}


def _solve(name: str, joint_index: int = 0):
    """optimize_joint once per (problem, joint) for the whole module."""
    j = problem_joints(name)[joint_index]
    key = (name, j.name)
    if key not in _OUT:
        _OUT[key] = optimize_joint(j)
    return j, _OUT[key]


SHIPPED = [("davinci_psm", 0), ("paper_example", 0), ("davinci_psm_3dof", 0), ("davinci_psm_3dof", 1),
           ("davinci_psm_3dof", 2), ("opt_robust_box", 0), ("opt_noise_limit", 0), ("opt_all_gains", 0),
           ("opt_worst_case", 0)]


@pytest.mark.parametrize("name,index", SHIPPED)
def test_optimize_is_certified_and_beats_both_baselines(name: str, index: int) -> None:
    j, out = _solve(name, index)
    assert out.status == Status.OPTIMAL and out.gains is not None
    box = plants(j)
    verdict = certify_design(box, out.gains, j.controller)     # exact sampled-data when rate_hz is given
    assert verdict.absolutely_stable
    assert verdict.certificate_class.startswith("sampled-data" if j.controller.rate_hz else "continuous")
    assert out.objective == pytest.approx(objective(j, out.gains, box), rel=1e-12)
    g = out.gains
    worst = min(box, key=lambda p: p.b_m * p.b_s)
    paper = Gains(k=g.k, w0=g.w0, m_s_ff=paper_rule(worst, g.k, g.w0), b_c=j.controller.gains.b_c)
    none = Gains(k=g.k, w0=g.w0, b_c=j.controller.gains.b_c)
    if j.controller.rate_hz is None:
        assert out.objective < objective(j, paper, box)
        assert out.objective < objective(j, none, box)
    else:
        # the continuous paper rule is no sampled-data design: where it would beat the optimum
        # at the optimum's (k, w0), the exact sampled certificate rejects it
        assert out.objective < objective(j, paper, box) or not certify_design(box, paper, j.controller).absolutely_stable
        # the optimum may sit at m_s_ff = 0 (the sampled DC condition binds k first)
        assert out.objective <= objective(j, none, box) * (1 + 1e-12)
    json.dumps(out.info)   # JSON-serialisable
    for key in ("starts", "starts_reaching_best", "exchange_rounds", "timings_s", "nlp"):
        assert key in out.info
    assert 1 <= out.info["starts_reaching_best"] <= out.info["starts"]


def test_every_free_gain_stays_in_its_bounds() -> None:
    j, out = _solve("opt_all_gains")
    data = design_data(j)
    for name, lo, hi in zip(data.free, data.lo, data.hi):
        assert lo - 1e-12 <= getattr(out.gains, name) <= hi + 1e-12
    # gains that are not free keep their stated values
    j2, out2 = _solve("davinci_psm")
    assert out2.gains.m_m_ff == 0.0 and out2.gains.b_c == 0.0 and out2.gains.b_s_ff == 0.0


# --------------------------------------------------------------------------------------------
# near-global: brute force on small problems


SMALL_DELAYED = {
    "name": "small_delayed",
    "robot": {"master": {"mass": 0.3, "damping": 3.0}, "slave": {"mass": 0.8, "damping": 8.0}},
    "controller": {"rate_hz": 1000, "gains": {"k": 800.0, "w0": 60.0}, "free": ["k", "w0", "m_s_ff"],
                   "bounds": {"k": [200, 3000], "w0": [12.566, 314.16], "m_s_ff": [0.0, 0.8]}},
    "environments": [{"stiffness": 200.0, "damping": 1.0}],
    "objective": {"band_hz": [0.1, 5.0], "points": 20},
}


@pytest.mark.parametrize("raw,grid", [(SMALL_CONTINUOUS, (14, 40)), (SMALL_DELAYED, (9, 16))])
def test_optimizer_within_half_a_percent_of_brute_force(raw: dict, grid: tuple[int, int]) -> None:
    j = load_problem(raw).joints[0]
    out = optimize_joint(j)
    ref = brute_force(j, *grid)
    assert ref.gains is not None and certify_design(plants(j), ref.gains, j.controller).absolutely_stable
    assert out.status == Status.OPTIMAL
    assert out.objective <= ref.objective * 1.005
    # the brute force is a real competitor: its best point is not far off either
    assert ref.objective < 1.5 * out.objective


# --------------------------------------------------------------------------------------------
# determinism


def test_rerun_gives_the_same_gains_to_1e9() -> None:
    j = problem_joints("davinci_psm")[0]
    a = optimize_joint(j, cache={})
    b = optimize_joint(j, cache={})      # fresh compiled problems too
    c = optimize_joint(j)                # module cache
    for other in (b, c):
        for name, v in a.gains.as_dict().items():
            w = getattr(other.gains, name)
            assert abs(v - w) <= 1e-9 * max(abs(v), 1e-300) or v == w == 0.0


# --------------------------------------------------------------------------------------------
# robust designs: which corner binds


def test_binding_corner_is_the_least_damped_and_masses_do_not_matter() -> None:
    j, out = _solve("opt_robust_box")
    box = plants(j)
    assert len(box) == 16      # the stated 2 x 2 x 2 box, times the master mass's default ±10 %
    assert certify_box(box, out.gains, j.controller.tau).absolutely_stable
    bind = out.info["binding_corner"]
    assert bind["b_m"] == 3.0 and bind["b_s"] == 15.0
    assert 1.0 <= bind["min_eta"] < 1.0 + 1e-3 and bind["frequency_rad_s"] > 0   # it binds

    w = np.logspace(-1, 4, 5_000)
    curves = {(p.b_m, p.b_s, p.m_m, p.m_s): eta(TwoPort(p, out.gains), w) for p in box}
    for (b_m, b_s, m_m, m_s), c in curves.items():      # the masses change nothing
        assert np.max(np.abs(c - curves[(b_m, b_s, 0.225, 0.5)])) < 1e-12
    at_bind = {(p.b_m, p.b_s): float(eta(TwoPort(p, out.gains), np.array([bind["frequency_rad_s"]]))[0]) for p in box}
    assert at_bind[(3.0, 15.0)] < 1.0 + 1e-4
    assert min(v for k, v in at_bind.items() if k != (3.0, 15.0)) > 1.0 + 1e-3   # more damping, more margin
    # below the box's least damping, the same gains fail
    weak = Plant(0.25, 3.0, 0.9, 13.0)
    assert not certify(TwoPort(weak, out.gains)).absolutely_stable


def test_robust_mean_objective_is_the_mean_over_corners() -> None:
    j = problem_joints("opt_robust_box", ["objective.robust=mean", "objective.points=15",
                                   "controller.free=[k, w0, m_s_ff]"])[0]
    out = optimize_joint(j)
    box = plants(j)
    vals = [objective(j, out.gains, [p]) for p in box]
    assert out.objective == pytest.approx(float(np.mean(vals)), rel=1e-12)
    assert out.objective < max(vals)
    assert certify_box(box, out.gains, 0.0).absolutely_stable


# --------------------------------------------------------------------------------------------
# constraints: margin and force noise


def _sampled_rows(j, g: Gains, b_m: float, b_s: float, theta: np.ndarray) -> tuple[np.ndarray, ...]:
    """(Re Z11, Re Z22, Q/a²) of the exact sampled criterion (docs/theory.md §2b) of the
    controller that runs, from its own K entries (tests/oracle.py)."""
    from synth.certify.joint import controller_of

    r11, r22, q, _ = sampled_reference(controller_of(g, j.controller), b_m, b_s, theta)
    return r11, r22, q / (2 * r11 * r22) ** 2


def test_required_margin_holds_on_a_fine_grid() -> None:
    """opt_all_gains is sampled (2 kHz, one sample of delay): the margin is asked of the exact
    sampled criterion, checked here on a fine θ grid at the least-damped corner of the default
    ±20 % damping box (b_m = 4.8, b_s = 16 N·s/m), the corner that binds."""
    j, out = _solve("opt_all_gains")
    b_m, b_s = min(p.b_m for p in plants(j)), min(p.b_s for p in plants(j))
    assert b_m == pytest.approx(4.8) and b_s == pytest.approx(16.0)
    theta = np.pi * np.logspace(-7, 0, 400_000)
    r11, r22, q_over_a2 = _sampled_rows(j, out.gains, b_m, b_s, theta)
    assert q_over_a2.min() >= 0.05 - 1e-6
    assert (r11 / b_m).min() >= 0.05 and (r22 / b_s).min() >= 0.05
    # the margin binds: without it the optimizer goes closer to the boundary
    free = optimize_joint(problem_joints("opt_all_gains", ["constraints.margin=0.0"])[0])
    assert certify_design(plants(j), free.gains, j.controller).absolutely_stable
    assert _sampled_rows(j, free.gains, b_m, b_s, theta)[2].min() < 0.05
    assert free.objective < out.objective


def test_force_noise_limit_binds_and_holds() -> None:
    from synth.model.noise import force_noise

    j, out = _solve("opt_noise_limit")
    fn = force_noise(out.gains, 2e-5, 2e-5, 1000.0)
    assert fn.rms <= 0.010 * (1 + 1e-9)
    assert fn.rms >= 0.010 * (1 - 1e-3)                 # it binds
    free = optimize_joint(problem_joints("opt_noise_limit", ["constraints.force_noise_rms_max=null"])[0])
    assert force_noise(free.gains, 2e-5, 2e-5, 1000.0).rms > 0.012
    assert free.objective < out.objective


# --------------------------------------------------------------------------------------------
# infeasible problems: exit 3 with the binding condition


def test_infeasible_problem_gives_no_gains_and_exit_3(tmp_path: Path) -> None:
    over = ["robot.master.damping=0.05"]
    out = optimize_joint(problem_joints("davinci_psm", over)[0])
    assert out.gains is None and out.status == Status.INFEASIBLE and math.isnan(out.objective)
    res = subprocess.run([sys.executable, str(REPO / "cli.py"), "solve", str(PROBLEMS / "davinci_psm.yaml"),
                          "--set", over[0], "--no-simulate", "--no-report", "--json", "--out", str(tmp_path)],
                         capture_output=True, text=True, cwd=REPO, timeout=120)
    assert res.returncode == 3
    data = json.loads(res.stdout)
    joint = data["joints"][0]
    assert joint["gains"] is None
    assert "3a" in joint["reason"] and "damping" in joint["reason"]


def test_noise_infeasible_reason_names_the_limit() -> None:
    out = optimize_joint(problem_joints("opt_noise_limit", ["constraints.force_noise_rms_max=0.0005"])[0])
    assert out.gains is None and out.status == Status.INFEASIBLE
    assert "force_noise_rms_max" in out.info["reason"] and "0.0005" in out.info["reason"]


def test_optimize_alone_on_m_s_ff_lands_on_the_exact_boundary() -> None:
    """With only m_s_ff free at the paper's k, w0, the most transparent design is the largest
    certified inertia cancellation: docs/theory.md's 0.6488 kg (rule (14) allows 0.096 kg)."""
    j = problem_joints("paper_example", ["controller.free=[m_s_ff]", "controller.gains.m_s_ff=0.0"])[0]
    out = optimize_joint(j)
    assert out.status == Status.OPTIMAL
    assert out.gains.k == 1000.0 and out.gains.w0 == pytest.approx(2 * math.pi * 12)
    assert out.gains.m_s_ff == pytest.approx(0.6488, abs=5e-4)
    over = out.gains.with_(m_s_ff=out.gains.m_s_ff + 2e-3)
    assert not certify(TwoPort(plants(j)[0], over)).absolutely_stable


def test_rippled_objective_global_minimum_is_found() -> None:
    """The dVRK insertion joint's objective ripples in k (the soft tissue's light resonance
    crosses the band points): local search from a coarse grid stops at J = 2.167 (k = 548 N/m).
    The brute force of bench/bench_solve.py (16 x 16 x 40 grid, every point certified) finds
    J = 1.8914 at k = 1002 N/m; the optimizer must do at least as well."""
    # the brute-force reference was measured on the nominal plant: certify it nominally
    j = problem_joints("davinci_psm_3dof", ["joints.2.robot.uncertainty={damping: 0, mass: 0}"])[2]
    out = optimize_joint(j)
    assert out.objective <= 1.8914
    assert 900.0 < out.gains.k < 1200.0


def test_optimize_alone_on_m_s_ff_lands_on_the_sampled_boundary() -> None:
    """davinci_psm at 1 kHz with only m_s_ff free at k = 1071.53 N/m, w0 = 110.139 rad/s: the
    exact sampled-data boundary is 0.00656 kg (the continuous-with-delay model's differs)."""
    over = ["controller.free=[m_s_ff]", "controller.gains.k=1071.53", "controller.gains.w0=110.139",
            "controller.gains.m_s_ff=0.0",
            "robot.uncertainty={damping: 0, mass: 0}"]   # the boundary quoted is the nominal plant's
    j = problem_joints("davinci_psm", over)[0]
    out = optimize_joint(j)
    assert out.status == Status.OPTIMAL
    assert out.gains.k == 1071.53 and out.gains.w0 == 110.139
    assert out.gains.m_s_ff == pytest.approx(0.00656, abs=1e-4)
    box = plants(j)
    assert certify_design(box, out.gains, j.controller).absolutely_stable
    assert not certify_design(box, out.gains.with_(m_s_ff=out.gains.m_s_ff + 2e-4), j.controller).absolutely_stable


# --------------------------------------------------------------------------------------------
# warm start: NLP from given gains (and the coarse screen's best), certified, never worse than the cold search


@pytest.mark.parametrize("override,start", [
    (None, None),                                                   # from the cold design itself
    (["robot.slave.damping=1.5"], None),                            # a sweep neighbour's design
    (None, Gains(k=250.0, w0=300.0, m_s_ff=0.7)),                   # a poor start: the full search runs
])
def test_warm_started_solve_equals_the_cold_one_or_is_better_and_certified(override, start) -> None:
    _, cold_nominal = _solve("davinci_psm")
    j = problem_joints("davinci_psm", override)[0]
    cold = cold_nominal if override is None else optimize_joint(j)
    out = optimize_joint(j, start=start or cold_nominal.gains)
    assert out.status == Status.OPTIMAL
    assert certify_design(plants(j), out.gains, j.controller).absolutely_stable
    assert out.objective <= cold.objective * (1 + 1e-6)
    assert "warm" in out.info["timings_s"] and "neighbour" in out.info   # the cold search, then the start
    if out.info["warm_start"]:                                      # the start's design beat it
        assert out.objective < cold.objective
    else:
        assert out.objective == pytest.approx(cold.objective, rel=1e-6)
    if start is None and override is None:
        assert not out.info["warm_start"]                           # the optimum does not beat itself


def test_one_environment_on_a_nominal_robot_with_more_band_points_than_a_chunk() -> None:
    """A nominal robot (one corner) against one environment, 20 band points: the objective is
    chunked 10 points at a time, and the single environment's weight indexes to a 1x1 block
    (CasADi returned it as a row, and the build raised a dimension mismatch).  The search solves
    and certifies it, at an objective the brute force does not beat."""
    j = load_problem(SMALL_DELAYED, ["robot.uncertainty.damping=0", "robot.uncertainty.mass=0"]).joints[0]
    assert len(plants(j)) == 1 and len(j.environments) == 1 and j.objective.points == 20
    out = optimize_joint(j)
    assert out.status == Status.OPTIMAL
    assert certify_design(plants(j), out.gains, j.controller).absolutely_stable
    ref = brute_force(j, 9, 16)
    assert out.objective <= ref.objective * (1 + 1e-9)
