"""The paper's gain rules and their corrections (synth.certify.rules), docs/theory.md §3.

The constants of eqs. 21-22 are found again with scipy, the bounds on the model from the
two-port entries of tests/oracle.py, and rule (14) and eq. 15 against the exact boundary."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import minimize_scalar

from synth.certify.checker import certify
from synth.certify.rules import IM_PEAK, RE_PEAK, paper_rule, rule_bounds
from synth.model.twoport import Gains, Plant, TwoPort
from synth.spec.problem import Controller

from oracle import worked_example_boundary, z_entries


# the worked example of docs/theory.md §3 (masses do not enter absolute stability; these are the
# paper_example problem's)
PLANT = Plant(m_m=0.2, b_m=5.0, m_s=0.7, b_s=25.0)
K = 1000.0
W0 = 2 * math.pi * 12
GAINS = Gains(k=K, w0=W0)


# --------------------------------------------------------------------------------------------
# the constants of eq. 21 and 22


def test_re_peak_is_one_eighth_at_u_one_third() -> None:
    res = minimize_scalar(lambda u: -u * (1 - u) / (1 + u) ** 2, bounds=(0, 10), method="bounded",
                          options={"xatol": 1e-12})
    assert -res.fun == pytest.approx(RE_PEAK, rel=1e-12)
    assert RE_PEAK == 1 / 8
    assert res.x == pytest.approx(1 / 3, abs=1e-5)


def test_im_peak_is_0_6495_at_x_one_over_sqrt3() -> None:
    res = minimize_scalar(lambda x: -2 * x / (1 + x * x) ** 2, bounds=(0, 10), method="bounded",
                          options={"xatol": 1e-12})
    assert -res.fun == pytest.approx(IM_PEAK, rel=1e-12)
    assert IM_PEAK == pytest.approx(9 / (8 * math.sqrt(3)), rel=1e-15)
    assert res.x == pytest.approx(1 / math.sqrt(3), abs=1e-5)
    assert 1.3 / IM_PEAK == pytest.approx(2.0, rel=2e-3)        # the paper's 1.3 is 2× the peak...
    assert 1.3 / (IM_PEAK / 2) == pytest.approx(4.0, rel=2e-3)  # ...and 4× the corrected 0.325


def test_bounds_21_22_on_the_model_are_tight() -> None:
    """With m_m_ff = b_*_ff = 0: Re p ≤ (k²/ω²)(RE_PEAK m w0²/k − 1), |Im p| ≤ IM_PEAK k m, both reached."""
    m = 0.3
    g = GAINS.with_(m_s_ff=m)
    w = W0 * np.logspace(-3, 3, 600_001)
    _, z12, z21, _ = z_entries(PLANT, g, 1j * w)
    p = z12 * z21
    re_ratio = (p.real * w ** 2 / K ** 2 + 1) * K / (m * W0 ** 2)   # = u(1-u)/(1+u)²
    im_ratio = np.abs(p.imag) / (K * m)                              # = 2x/(1+x²)²
    assert re_ratio.max() == pytest.approx(RE_PEAK, rel=1e-9)
    assert w[np.argmax(re_ratio)] == pytest.approx(W0 / math.sqrt(3), rel=1e-4)
    assert im_ratio.max() == pytest.approx(IM_PEAK, rel=1e-9)
    assert w[np.argmax(im_ratio)] == pytest.approx(W0 / math.sqrt(3), rel=1e-4)


# --------------------------------------------------------------------------------------------
# rule (14) against the exact boundary; the combined bound (eq. 15)


def test_paper_rule_is_0_096_and_exact_is_6_7_times_more() -> None:
    boundary = worked_example_boundary()
    rule = paper_rule(PLANT, K, W0)
    assert rule == pytest.approx(0.096, abs=5e-4)
    assert rule == pytest.approx(PLANT.b_m * PLANT.b_s / (1.3 * K), rel=1e-15)   # the damping limit binds
    rb = rule_bounds([PLANT], K, W0, Controller())
    assert rb.paper == pytest.approx(rule, rel=1e-15)
    assert rb.exact == pytest.approx(boundary, rel=1e-6)
    assert rb.exact / rb.paper == pytest.approx(6.7, abs=0.05)
    # the corrected rule (0.325 for 1.3) is still sufficient, and 4× the paper's here
    assert rb.corrected == pytest.approx(PLANT.b_m * PLANT.b_s / (IM_PEAK / 2 * K), rel=1e-12)
    assert rb.paper < rb.corrected < rb.exact
    for m in (rb.paper, rb.corrected):
        assert certify(TwoPort(PLANT, GAINS.with_(m_s_ff=m))).absolutely_stable


def test_combined_bound_is_2_48_sqrt_bm_bs_over_w0() -> None:
    rb = rule_bounds([PLANT], K, W0, Controller())
    assert rb.combined_correct * W0 / math.sqrt(PLANT.b_m * PLANT.b_s) == pytest.approx(2.48, abs=5e-3)
    # it is rule (14) maximised over k (with m_s large enough not to bind)
    big = Plant(0.2, PLANT.b_m, 100.0, PLANT.b_s)
    res = minimize_scalar(lambda lk: -paper_rule(big, math.exp(lk), W0), bounds=(0, 12), method="bounded",
                          options={"xatol": 1e-12})
    assert -res.fun == pytest.approx(rb.combined_correct, rel=1e-6)
    # which the checker certifies at the optimal k, while eq. 15 as printed (7.0 √b_m b_s) does not hold
    k_best = math.exp(res.x)
    assert certify(TwoPort(PLANT, Gains(k=k_best, w0=W0, m_s_ff=rb.combined_correct))).absolutely_stable
    assert rb.combined_paper == pytest.approx(7.0 * math.sqrt(PLANT.b_m) * PLANT.b_s / W0, rel=1e-15)
    assert not certify(TwoPort(PLANT, Gains(k=k_best, w0=W0, m_s_ff=rb.combined_paper))).absolutely_stable
