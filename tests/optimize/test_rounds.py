"""synth.optimize.rounds.compiled_nlp: one compiled problem per structure, reused by a grid a few
frequencies longer (a doubled loop rate) while it keeps half of the spare slots."""

from __future__ import annotations

from types import SimpleNamespace

import pytest

import synth.optimize.nlp as nlpmod
from synth.optimize.data import EXTRA_SLOTS, design_data
from synth.optimize.rounds import compiled_nlp
from helpers import problem_joints


@pytest.fixture
def built(monkeypatch: pytest.MonkeyPatch) -> list[int]:
    """NlpProblem replaced by a stub that records the slot counts it is built for."""
    sizes: list[int] = []

    def stub(data: object, size: int, first: int | None = None) -> SimpleNamespace:
        sizes.append(size)
        return SimpleNamespace(n_omega=size)

    monkeypatch.setattr(nlpmod, "NlpProblem", stub)
    return sizes


def test_a_slightly_longer_grid_reuses_the_compiled_problem(built: list[int]) -> None:
    data = design_data(problem_joints("davinci_psm")[0])
    cache: dict = {}
    first = compiled_nlp(cache, data, 174)
    assert compiled_nlp(cache, data, 174) is first
    assert compiled_nlp(cache, data, 174 + EXTRA_SLOTS // 2) is first      # still half the spare slots
    assert compiled_nlp(cache, data, 174 - EXTRA_SLOTS) is first          # a shorter grid fits too
    assert built == [174]
    longer = compiled_nlp(cache, data, 174 + EXTRA_SLOTS // 2 + 1)        # one slot more: a new problem
    assert longer is not first and built == [174, 174 + EXTRA_SLOTS // 2 + 1]


def test_another_structure_is_not_reused(built: list[int]) -> None:
    cache: dict = {}
    a = compiled_nlp(cache, design_data(problem_joints("davinci_psm")[0]), 174)
    b = compiled_nlp(cache, design_data(problem_joints("davinci_psm", ["robot.uncertainty.damping=0",
                                                                         "robot.uncertainty.mass=0"])[0]), 174)
    assert a is not b and built == [174, 174]


def test_the_first_solver_holds_the_grid_and_a_longer_sample_moves_to_all_the_slots() -> None:
    """NlpProblem compiles its first solver for the grid plus FIRST_SLOTS; a sample longer than
    that is solved on a second solver of all n_omega slots, to the same design as a problem
    compiled for all the slots alone (its padding only repeats the highest frequency)."""
    import numpy as np

    from synth.optimize.data import FIRST_SLOTS, constraint_grid, padded
    from synth.optimize.nlp_chunks import SLOT_CHUNK, slots

    data = design_data(problem_joints("davinci_psm")[0])
    w = constraint_grid(data)
    nlp = nlpmod.NlpProblem(data, len(w) + EXTRA_SLOTS, first=len(w) + FIRST_SLOTS)
    assert nlp.slot_counts == (slots(len(w) + FIRST_SLOTS),)
    start = np.array([1000.0, 100.0, 0.0])
    r = nlp.solve(data, start, padded(w, nlp.n_omega))
    assert nlp.slot_counts == (slots(len(w) + FIRST_SLOTS),) and len(r.omega) == nlp.n_omega
    mid = np.sqrt(w[:-1] * w[1:])                                                  # between the grid's points
    longer = np.union1d(w, mid[: nlp.slot_counts[0] - len(w) + 1])                 # one more than fits
    assert nlp.slot_counts[0] < len(longer) <= nlp.n_omega
    a = nlp.solve(data, start, padded(longer, nlp.n_omega))
    assert nlp.slot_counts == (slots(len(w) + FIRST_SLOTS), nlp.n_omega) and nlp.n_omega % SLOT_CHUNK == 0
    b = nlpmod.NlpProblem(data, len(w) + EXTRA_SLOTS).solve(data, start, padded(longer, nlp.n_omega))
    assert a.status.has_solution and np.allclose(a.gains, b.gains, rtol=1e-9, atol=0)
    assert np.array_equal(a.parameters, b.parameters)
