"""synth.sensitivity on two cores (synth.forked): the re-solves shared with a forked child give
exactly the serial analysis, on davinci_psm (sampled, 16 corners); so does a child that dies, and
the CLI's simulation run beside the re-solves equals the one ``solve`` runs."""

from __future__ import annotations

import functools
import os

import pytest

import synth.sensitivity as sens
from synth import forked
from synth.pipeline import solve
from synth.sensitivity import CURVE_UNCERTAINTY, analysis_jobs, curve_chains, timed_analyse, with_analyses
from synth.spec.load import load_problem

from helpers import REPO

DAVINCI = REPO / "problems" / "davinci_psm.yaml"
PARENT = os.getpid()


@pytest.fixture(scope="module")
def solved():
    """davinci_psm solved without simulation, and its serial analysis (forking switched off)."""
    problem = load_problem(DAVINCI)
    jr = solve(problem, simulate=False).joints[0]
    assert jr.verified
    saved = forked.PARALLEL
    forked.PARALLEL = False
    try:
        serial = timed_analyse(problem, jr)
    finally:
        forked.PARALLEL = saved
    return problem, jr, serial


def _spy(monkeypatch: pytest.MonkeyPatch, die_in_child: bool = False) -> list[int]:
    """Count the re-solves run in this process (a child's are not seen here)."""
    seen: list[int] = []
    real = sens.resolve

    @functools.wraps(real)
    def spy(*args, **kw):
        if os.getpid() != PARENT:
            if die_in_child:
                os._exit(3)
        else:
            seen.append(1)
        return real(*args, **kw)

    monkeypatch.setattr(sens, "resolve", spy)
    return seen


def test_the_jobs_are_each_change_and_each_curve_chain(solved) -> None:
    problem, jr, serial = solved
    jobs = analysis_jobs(problem, jr)
    chains = curve_chains(float(problem.joints[0].robot.uncertainty.damping))
    assert jobs.n_changes == len(serial.sensitivity) == 3        # two dampings, the loop rate
    assert len(jobs.jobs) == len(jobs.weights) == 3 + 2
    assert jobs.weights[3:] == [len(chains[0]) * sens.WEIGHTS["curve level"], len(chains[1]) * sens.WEIGHTS["curve level"]]
    assert serial.solves == 3 + len(CURVE_UNCERTAINTY)


def test_parallel_equals_serial_exactly(solved, forking, monkeypatch: pytest.MonkeyPatch) -> None:
    problem, jr, serial = solved
    here = _spy(monkeypatch)
    par = timed_analyse(problem, jr)
    assert par.sensitivity == serial.sensitivity                   # every float bit for bit
    assert par.curve == serial.curve and par.solves == serial.solves
    assert 0 < len(here) < serial.solves                           # the child did part of them


def test_a_child_that_dies_leaves_its_re_solves_to_this_process(solved, forking, monkeypatch: pytest.MonkeyPatch) -> None:
    problem, jr, serial = solved
    here = _spy(monkeypatch, die_in_child=True)
    par = timed_analyse(problem, jr)
    assert par.sensitivity == serial.sensitivity and par.curve == serial.curve
    assert len(here) == serial.solves                              # all of them ran here in the end


def test_the_simulation_beside_the_re_solves_is_the_solve_s(solved, forking, monkeypatch: pytest.MonkeyPatch) -> None:
    """`solve` with sensitivity simulates beside the re-solves (this process) instead of inside solve."""
    problem, jr, serial = solved
    reference = solve(problem, simulate=True).joints[0].simulation
    seen = []
    import synth.sim.experiments as ex

    real = ex.verification_metrics
    monkeypatch.setattr(ex, "verification_metrics", lambda *a: seen.append(os.getpid()) or real(*a))
    result = solve(problem, simulate=False)
    out, solves, seconds = with_analyses(problem, result, simulate=True)
    j = out.joints[0]
    assert seen == [PARENT]                                        # pinned to this process
    drop = {"runtime_s"}
    assert {k: v for k, v in j.simulation.items() if k not in drop} == {k: v for k, v in reference.items() if k not in drop}
    assert j.sensitivity == serial.sensitivity and j.robustness_curve == serial.curve
    assert solves == serial.solves and seconds > 0
    assert (j.gains, j.objective, j.verdict) == (jr.gains, jr.objective, jr.verdict)


def test_without_simulation_nothing_is_simulated(solved, monkeypatch: pytest.MonkeyPatch) -> None:
    problem, jr, serial = solved
    monkeypatch.setattr(forked, "PARALLEL", False)
    result = solve(problem, simulate=False)
    out, solves, _ = with_analyses(problem, result, simulate=False)
    assert out.joints[0].simulation is None and out.joints[0].sensitivity == serial.sensitivity
    assert solves == serial.solves
