"""The reference grid search (synth.optimize.brute_force)."""

from __future__ import annotations


from synth.optimize.brute_force import brute_force
from synth.spec.load import load_problem
from helpers import SMALL_CONTINUOUS


# --------------------------------------------------------------------------------------------
# near-global: brute force on small problems


def test_brute_force_ordered_equals_exhaustive() -> None:
    j = load_problem(SMALL_CONTINUOUS).joints[0]
    a, b = brute_force(j, 5, 8, ordered=True), brute_force(j, 5, 8, ordered=False)
    assert a.gains == b.gains and a.objective == b.objective
    assert a.certified_calls < b.certified_calls == b.candidates == 5 * 5 * 8
