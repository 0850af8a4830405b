"""Gains on a bound (synth.spec.bounds), both sides of the tolerance."""

from __future__ import annotations

import math


from synth.report import verdicts as V
from synth.spec.bounds import ON_BOUND_REL, gains_on_bound


# 5. gains on a bound --------------------------------------------------------------------------------------------

def test_gains_on_bound_both_sides_of_the_tolerance() -> None:
    bounds = {"k": (200.0, 1800.0), "m_s_ff": (0.0, 1.0)}
    assert gains_on_bound({"k": 1800.0 * (1 - 0.5 * ON_BOUND_REL), "m_s_ff": 0.5}, bounds) == {"k": "upper"}
    assert gains_on_bound({"k": 1800.0 * (1 - 2 * ON_BOUND_REL), "m_s_ff": 0.5}, bounds) == {}
    assert gains_on_bound({"k": 900.0, "m_s_ff": 0.0}, bounds) == {"m_s_ff": "lower"}  # a bound at 0 counts
    assert gains_on_bound({"k": math.nan}, bounds) == {}
    assert V.bound_findings({"k": 1800.0}, bounds) == [
        "k = 1800 N/m sits on its upper bound (controller.bounds.k = [200, 1800]); relaxing it may help"]
