"""design_details (synth.design_details): its rule limits and delay-model comparison, taken at the
least-damped corner, give the numbers of the whole robot box (masses do not enter η; more damping
only helps); its baselines share the design's k, w0 and b_c; margins only for certified gains."""

from __future__ import annotations


import pytest

from synth.certify.rules import delay_model_comparison, rule_bounds
from synth.design_details import design_details
from synth.model.twoport import Gains, Plant, least_damped, plants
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


def test_design_details_are_the_box_numbers_and_margins_only_when_verified() -> None:
    j = load_problem(REPO / "problems" / "davinci_psm.yaml").joints[0]
    box = plants(j)
    g = Gains(k=500.0, w0=60.0, m_s_ff=0.01)
    d = design_details(j, box, g, verified=False)
    assert d.rules == rule_bounds(box, g.k, g.w0, j.controller).__dict__
    assert d.delay_model_comparison == delay_model_comparison(box, j.controller, g.k, g.w0, d.rules["exact"])
    assert [b.name for b in d.baselines] == ["paper_rules", "no_feedforward"]
    assert all((b.gains.k, b.gains.w0, b.gains.b_c) == (g.k, g.w0, g.b_c) for b in d.baselines)
    assert d.baselines[1].gains.m_s_ff == 0.0 and d.baselines[0].gains.m_s_ff > 0.0
    assert d.margins is None
    assert design_details(j, box, g, verified=True).margins is not None
