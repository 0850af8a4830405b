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

    def stub(data: object, size: int) -> SimpleNamespace:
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
