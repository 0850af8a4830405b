"""The optimizer's own constraint terms (synth.optimize.constraints) against the model and the
independent checker."""

from __future__ import annotations

import math

import numpy as np
import pytest

from synth.model.twoport import Gains, Plant, TwoPort


def test_constraint_terms_are_the_model_at_continuous_points() -> None:
    """The optimizer's one numpy implementation of the two-port terms (EvalPoints form) is the
    model of docs/theory.md §1, and its affine pieces in the slave feed-forward recombine."""
    from synth.optimize.constraints import EvalPoints, terms

    g = np.array([800.0, 130.0, 0.05, -0.4, 0.3, 0.7, 1.5])
    corner = np.array([0.2, 2.0, 0.5, 5.0])
    w = np.logspace(-1, 4, 60)
    ref = TwoPort(Plant(*corner), Gains(*g), 1e-3).z(1j * w)
    t = terms(EvalPoints.continuous(w, 1e-3), g, corner, ("m_s_ff", "b_s_ff"))
    z21 = t.z21_at(np.array([[0.3, 0.7]]))[0]
    for mine, theirs in zip((t.z11, t.z12, z21, t.z22), ref):
        assert np.max(np.abs(mine - theirs) / np.abs(theirs)) < 1e-13
    p0, p1 = t.product()
    assert np.max(np.abs(p0 + np.array([0.3, 0.7]) @ p1 - ref[1] * ref[2]) / np.abs(ref[1] * ref[2])) < 1e-12


# --------------------------------------------------------------------------------------------
# sampled problems: the optimizer designs against the exact sampled-data criterion


SAMPLED_DESIGNS = [((800.0, 130.0, 0.05, -0.4, 0.3, 0.7, 1.5), 0, 1000.0, 2.0, 5.0),
                   ((1071.53, 110.139, 0.0, 0.0, 0.0065, 0.0, 0.0), 0, 1000.0, 1.0, 1.2),
                   ((2000.0, 250.0, 0.1, 1.0, 0.4, -2.0, 3.0), 1, 2000.0, 6.0, 20.0),
                   ((500.0, 60.0, 0.0, 0.0, 0.2, 0.5, 0.0), 3, 1000.0, 3.0, 8.0)]


@pytest.mark.parametrize("g,d,rate,b_m,b_s", SAMPLED_DESIGNS)
def test_sampled_eval_points_agree_with_the_checker(g: tuple, d: int, rate: float, b_m: float, b_s: float) -> None:
    """Two independent implementations of docs/theory.md §2b: the optimizer's EvalPoints.sampled
    terms and the checker's sampled_margins (from DiscreteController.k_entries)."""
    from synth.certify.sampled import sampled_margins
    from synth.model.controller import DiscreteController
    from synth.optimize.constraints import EvalPoints, terms

    ctrl = DiscreteController.build(Gains(*g), rate, d)
    theta = np.concatenate([np.logspace(-6, math.log10(math.pi), 300), [math.pi]])
    r11, r22, mu, _ = sampled_margins(ctrl, b_m, b_s, theta)
    t = terms(EvalPoints.sampled(theta, rate, d), np.array(g), np.array([0.2, b_m, 0.5, b_s]))
    assert np.max(np.abs(t.z11.real - r11)) < 1e-10 * max(b_m, 1.0)
    assert np.max(np.abs(t.z22.real - r22)) < 1e-10 * max(b_s, 1.0)
    a = 2 * t.z11.real * t.z22.real
    p = t.z12 * t.z21
    mine = np.where(a > 0, (a * a - 2 * a * p.real - p.imag ** 2) / (a * a + 2 * a * np.abs(p.real)), -np.inf)
    assert np.all(np.isfinite(mu) == np.isfinite(mine))
    assert np.max(np.abs(mine - mu)[np.isfinite(mu)]) < 1e-10
    # the continuous points at the same frequencies are a different criterion
    tc = terms(EvalPoints.continuous(theta * rate, 0.5 / rate + d / rate), np.array(g), np.array([0.2, b_m, 0.5, b_s]))
    assert np.max(np.abs(tc.z11.real - r11)) > 1e-3
