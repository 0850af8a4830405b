"""solve_joint's rule limits and delay-model comparison at the least-damped corner give the
numbers of the whole robot box (masses do not enter η; more damping only helps)."""

from __future__ import annotations


import pytest

from synth.certify.rules import delay_model_comparison, rule_bounds
from synth.model.twoport import Plant, least_damped, plants
from synth.spec.load import load_problem
from helpers import REPO


@pytest.mark.parametrize("k,w0", [(872.69, 376.9), (500.0, 60.0)])
def test_least_damped_corner_gives_the_box_numbers(k: float, w0: float) -> None:
    j = load_problem(REPO / "problems" / "davinci_psm.yaml").joints[0]
    box = plants(j)
    assert len(box) == 16
    least = least_damped(box)
    assert least == [Plant(max(p.m_m for p in box), min(p.b_m for p in box), min(p.m_s for p in box),
                           min(p.b_s for p in box))]
    full, one = rule_bounds(box, k, w0, j.controller), rule_bounds(least, k, w0, j.controller)
    assert full == one and 0 < one.exact < 4 * least[0].m_s
    a = delay_model_comparison(box, j.controller, k, w0, full.exact)
    b = delay_model_comparison(least, j.controller, k, w0, one.exact)
    assert a == b and a is not None and a["m_s_ff_delay_model_kg"] > 0


def test_a_corner_with_more_damping_does_not_give_the_box_numbers() -> None:
    """The other side: the box's limit is the least-damped corner's, not any corner's."""
    j = load_problem(REPO / "problems" / "davinci_psm.yaml").joints[0]
    box = plants(j)
    damped = max(box, key=lambda p: p.b_m * p.b_s)
    full = rule_bounds(box, 500.0, 60.0, j.controller)
    other = rule_bounds([damped], 500.0, 60.0, j.controller)
    assert other.exact > full.exact * 1.01
