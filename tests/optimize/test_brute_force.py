"""The reference grid search (synth.optimize.brute_force)."""

from __future__ import annotations


from synth.optimize.brute_force import brute_force
from synth.spec.load import load_problem


# --------------------------------------------------------------------------------------------
# near-global: brute force on small problems


SMALL_CONTINUOUS = {
    "name": "small_continuous",
    "robot": {"master": {"mass": 0.2, "damping": 5.0}, "slave": {"mass": 0.7, "damping": 25.0}},
    "controller": {"gains": {"k": 1000.0, "w0": 75.0}, "free": ["k", "w0", "m_s_ff"],
                   "bounds": {"k": [200, 3000], "w0": [12.566, 314.16], "m_s_ff": [0.0, 1.0]}},
    "environments": [{"stiffness": 300.0, "damping": 2.0}, {"stiffness": 1000.0, "damping": 2.0}],
    "objective": {"band_hz": [0.1, 5.0], "points": 20},
}


def test_brute_force_ordered_equals_exhaustive() -> None:
    j = load_problem(SMALL_CONTINUOUS).joints[0]
    a, b = brute_force(j, 5, 8, ordered=True), brute_force(j, 5, 8, ordered=False)
    assert a.gains == b.gains and a.objective == b.objective
    assert a.certified_calls < b.certified_calls == b.candidates == 5 * 5 * 8
