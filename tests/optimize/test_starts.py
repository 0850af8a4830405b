"""The cold search's lazy starts: a further IPOPT start runs only when the screen predicts it better."""

from __future__ import annotations

import math

import numpy as np
import pytest

from synth.model.objective import objective
from synth.model.twoport import plants
from synth.optimize import starts as starts_mod
from synth.optimize.candidates import candidate, gains_of
from synth.optimize.data import design_data
from synth.optimize.nlp import NlpResult
from synth.optimize.search import optimize_joint
from synth.optimize.starts import lazy_starts
from synth.optimize.status import Status

from helpers import problem_joints


class _Identity:
    """A stand-in for the compiled NLP: 'solves' to the start itself, and counts the calls."""

    def __init__(self) -> None:
        self.calls = 0

    def solve(self, data, start, omega, offset=0.0, warm=None) -> NlpResult:
        self.calls += 1
        return NlpResult(Status.OPTIMAL, "Solve_Succeeded", data.gains_vector(start), math.nan, 1, 0.0)


def _setup():
    j = problem_joints("paper_example")[0]
    data = design_data(j)
    box = plants(j)
    g1 = data.gains_vector(np.array([data.lo[i] * 1.5 for i in range(len(data.free))]))
    g2 = data.gains_vector(np.array([data.lo[i] * 1.2 for i in range(len(data.free))]))
    return j, data, box, g1, g2, objective(j, gains_of(g1), box)


@pytest.mark.parametrize("gap,runs", [(0.0, 1), (0.5e-4, 1), (2e-4, 2), (0.3, 2)])
def test_a_second_start_runs_only_when_predicted_better_by_the_margin(gap: float, runs: int) -> None:
    """The first start descends by 0.1 from its screen value to J1; the second's screen value
    less that descent must lie below J1 by START_MARGIN (1e-4, relative) for it to run."""
    j, data, box, g1, g2, j1 = _setup()
    first = candidate(data, (0,) * len(data.free), g1, j1 + 0.1, True, "screen")
    second = candidate(data, (5,) * len(data.free), g2, j1 + 0.1 - gap * j1, True, "screen")
    nlp = _Identity()
    ran, solved = lazy_starts(j, data, nlp, box, [first, second], np.array([1.0, 2.0]), 2)
    assert nlp.calls == runs == len(ran) == len(solved)
    assert ran[0] is first


def test_infeasible_starts_all_run() -> None:
    """Nothing feasible on the screen: there is no prediction to trust, every start runs."""
    j, data, box, g1, g2, j1 = _setup()
    a = candidate(data, (0,) * len(data.free), g1, j1 + 0.1, False, "screen")
    b = candidate(data, (5,) * len(data.free), g2, j1 + 5.0, False, "screen")
    nlp = _Identity()
    ran, _ = lazy_starts(j, data, nlp, box, [a, b], np.array([1.0, 2.0]), 2)
    assert nlp.calls == 2 and ran == [a, b]


def test_skipped_starts_change_nothing_on_davinci(monkeypatch: pytest.MonkeyPatch) -> None:
    """davinci_psm's three screen starts are tied (J = 2.01697): the lazy search solves one and
    lands on the optimum that solving all three reaches."""
    j = problem_joints("davinci_psm")[0]
    lazy = optimize_joint(j, cache={})
    assert lazy.info["nlp"]["starts"] == 1 and lazy.info["nlp"]["starts_skipped"] == 2
    monkeypatch.setattr(starts_mod, "START_MARGIN", -1.0)     # every start predicted better: all run
    full = optimize_joint(j, cache={})
    assert full.info["nlp"]["starts"] == 3 and full.info["nlp"]["starts_skipped"] == 0
    assert lazy.status == full.status == Status.OPTIMAL
    assert lazy.objective <= full.objective * (1 + 1e-9)
