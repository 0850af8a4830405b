"""The exact sampled-data certificate (docs/theory.md §2b) against independent formulas and a dense grid.

The reference quantities here are written again from the §2b definitions with ``λ`` and
``1 - e^{-jθ}`` (not the certificate's ``tan(θ/2)`` polynomials), from ``ctrl.k_entries``.
"""

from __future__ import annotations

import dataclasses
import math
from types import SimpleNamespace

import numpy as np
import pytest
from hypothesis import HealthCheck, event, given, settings, strategies as st

from synth.certify.sampled import CERTIFICATE_CLASS, certify_sampled, certify_sampled_box, dense_theta_min, sampled_margins
from synth.model.controller import DiscreteController, DiscreteFilter

from oracle import sampled_reference


B_M, B_S, RATE = 1.0, 1.2, 1000.0          # dVRK-like dampings, N·s/m, at 1 kHz
K_NO_FF = (2 * RATE) * B_M * B_S / (B_M + B_S)   # 1090.9 N/m


def ctl(rate: float = RATE, delay: int = 0, **gains: float) -> DiscreteController:
    g = dict(k=0.0, w0=110.139, m_m_ff=0.0, b_m_ff=0.0, m_s_ff=0.0, b_s_ff=0.0, b_c=0.0)
    g.update(gains)
    return DiscreteController.build(SimpleNamespace(**g), rate, delay)


def cond(v, name: str):
    return next(c for c in v.conditions if c.name == name)


# --------------------------------------------------------------------------------------------
# sanity facts (DESIGN §2b, §3)


def test_margins_match_the_definition():
    c = ctl(k=900.0, m_s_ff=0.004, b_s_ff=0.3, m_m_ff=0.002, b_c=0.1, delay=2)
    th = np.pi * np.logspace(-5, 0, 400)
    r11, r22, mu, m = sampled_margins(c, B_M, B_S, th)
    e11, e22, q, em = sampled_reference(c, B_M, B_S, th)
    np.testing.assert_allclose(r11, e11, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(r22, e22, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(m, em, rtol=1e-7, atol=1e-14)
    assert np.all(np.sign(mu) == np.sign(q))


@pytest.mark.parametrize("side", [-1, 1])
def test_backward_difference_damper_3a_is_colgate_schenkel(side):
    """D = (1 - z⁻¹)/T: Re Z11 = b_m - kT/2 + b_c cos θ, so 3a is b_m >= kT/2 + b_c (binding at θ = π)."""
    k, b_c = 1000.0, 0.3
    base = ctl(k=k, b_c=b_c)
    c = dataclasses.replace(base, damper=DiscreteFilter((RATE, -RATE), (1.0,), RATE))
    th = np.linspace(0.01, np.pi, 50)
    e11 = sampled_reference(c, 1.0, 1.0, th)[0]
    np.testing.assert_allclose(e11, 1.0 - k / (2 * RATE) + b_c * np.cos(th), rtol=1e-12)
    b_m = (k / (2 * RATE) + b_c) * (1 + side * 1e-6)
    v = certify_sampled(c, b_m, 50.0)
    a = cond(v, "3a")
    assert a.holds == (side > 0)
    assert a.value == pytest.approx(b_m - k / (2 * RATE) - b_c, abs=1e-12)
    assert a.frequency_rad_s == pytest.approx(math.pi * RATE)
    if side < 0:
        assert not v.absolutely_stable and v.binding == "3a"


def test_shipped_damper_is_the_filtered_velocity():
    """D = V subtracts only b_c·w0T/2-ish at Nyquist: 3a's value matches the dense reference."""
    c = ctl(k=1000.0, b_c=0.4, w0=2 * math.pi * 20)
    v = certify_sampled(c, 0.7, 5.0)
    ref = dense_theta_min(c, 0.7, 5.0, n=50_000)[2]
    assert cond(v, "3a").value == pytest.approx(ref, abs=1e-9)
    assert cond(v, "3a").holds and ref > 0


@pytest.mark.parametrize("side", [-1, 1])
def test_no_feedforward_bound(side):
    """Without feed-forward and b_c = 0, 3c ⇔ k <= (2/T) b_m b_s/(b_m + b_s) = 1091 N/m."""
    assert K_NO_FF == pytest.approx(1090.909, abs=1e-3)
    k = K_NO_FF * (1 + side * 1e-6)
    v = certify_sampled(ctl(k=k), B_M, B_S)
    assert v.absolutely_stable == (side < 0)
    assert v.certificate == "exact"
    if side > 0:
        assert v.binding == "3c" and v.dc_margin < 0
    else:
        assert v.min_eta == 1.0 and v.worst_frequency_rad_s == 0.0
    mu = dense_theta_min(ctl(k=k), B_M, B_S, n=20_000)[0]
    assert (mu >= 0) == (side < 0)


def _dvrk(m_s_ff: float) -> DiscreteController:
    return ctl(k=1071.53, w0=110.139, m_s_ff=m_s_ff)


def test_dvrk_boundary_by_bisection():
    lo, hi = 0.0, 0.0398
    assert certify_sampled(_dvrk(lo), B_M, B_S).absolutely_stable
    v_hi = certify_sampled(_dvrk(hi), B_M, B_S)
    assert not v_hi.absolutely_stable and v_hi.binding == "3c"
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if certify_sampled(_dvrk(mid), B_M, B_S).absolutely_stable else (lo, mid)
    assert lo == pytest.approx(0.00656, abs=1e-4)
    for side in (-1, 1):
        m = lo * (1 + side * 1e-6)
        v = certify_sampled(_dvrk(m), B_M, B_S)
        mu = dense_theta_min(_dvrk(m), B_M, B_S, n=20_000)[0]
        assert v.absolutely_stable == (side < 0) == (mu >= 0)


def test_eta_tends_to_one_from_above_at_dc():
    c = ctl(k=300.0, m_s_ff=0.002, b_s_ff=0.2, delay=1)
    v = certify_sampled(c, B_M, B_S)
    assert v.absolutely_stable and v.dc_margin > 0
    th = c.w0 / RATE * np.logspace(-6, -2, 30)
    _, _, q, em = sampled_reference(c, B_M, B_S, th)
    assert np.all(q > 0) and np.all(em > 0)
    assert np.all(np.diff(em) > 0)                  # increasing away from DC: η → 1⁺ as θ → 0
    assert em[0] < 1e-9
    np.testing.assert_allclose(sampled_margins(c, B_M, B_S, th)[3], em, rtol=1e-6)
    # the small-θ value is no cancellation artefact: η - 1 ∝ θ² there
    np.testing.assert_allclose(em[1:] / em[:-1], (th[1:] / th[:-1]) ** 2, rtol=1e-3)


def test_poles_bind_for_an_unstable_estimator():
    c = dataclasses.replace(ctl(k=500.0, b_c=0.1), damper=DiscreteFilter((1.0, -1.0), (1.0, -1.01), RATE))
    v = certify_sampled(c, 5.0, 5.0)
    assert not v.absolutely_stable and v.binding == "poles"
    assert [x.name for x in v.conditions] == ["poles", "3a", "3b", "3c"]


def test_box_names_the_binding_corner():
    c = _dvrk(0.004)
    v = certify_sampled_box(c, [(2.0, 2.0), (B_M, B_S), (1.5, 1.2)])
    assert v.corner == {"b_m": B_M, "b_s": B_S}
    assert v.margin == certify_sampled(c, B_M, B_S).margin
    assert "sampled-data" in CERTIFICATE_CLASS


# --------------------------------------------------------------------------------------------
# property: the certificate agrees with the dense reference


def _log(lo: float, hi: float) -> st.SearchStrategy[float]:
    return st.floats(math.log(lo), math.log(hi)).map(math.exp)


@st.composite
def designs(draw):
    rate = draw(_log(250.0, 1e4))
    b_m, b_s = draw(_log(0.1, 50.0)), draw(_log(0.1, 50.0))
    m_m, m_s = draw(_log(0.05, 2.0)), draw(_log(0.05, 2.0))
    k_raw = draw(_log(50.0, 1e4))
    # half the draws put k near the no-feed-forward bound, so both verdicts are common
    k_near = min(max(draw(_log(0.05, 2.0)) * 2 * rate * b_m * b_s / (b_m + b_s), 50.0), 1e4)
    k = k_raw if draw(st.booleans()) else k_near
    f0 = draw(_log(1.0, 100.0))
    frac = st.floats(0.0, 1.5)
    g = dict(k=k, w0=2 * math.pi * f0, m_m_ff=draw(frac) * m_m * draw(_log(1e-3, 1.0)),
             m_s_ff=draw(frac) * m_s * draw(_log(1e-3, 1.0)), b_m_ff=draw(frac) * b_m,
             b_s_ff=draw(frac) * b_s, b_c=draw(st.floats(0.0, 5.0)))
    return ctl(rate=rate, delay=draw(st.integers(0, 3)), **g), b_m, b_s


@settings(max_examples=520, derandomize=True, deadline=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
@given(designs())
def test_exact_agrees_with_dense_reference(design):
    c, b_m, b_s = design
    v = certify_sampled(c, b_m, b_s)
    mu, _, re = dense_theta_min(c, b_m, b_s, n=20_000)
    if abs(mu) < 1e-6 or abs(re) < 1e-6 * max(b_m, b_s):
        event("inside the ±1e-6 band")
        return                                       # either answer is fine there
    ref_stable = mu >= 0 and re >= 0
    event(f"stable={ref_stable}, binding={v.binding}, delay={c.delay_samples}")
    assert v.absolutely_stable == ref_stable, (v.message, mu, re)
    if ref_stable:
        # reference min η: interior grid local minima and θ = π (the DC limit 1 is excluded)
        th = np.pi * np.logspace(-6, 0, 20_000)
        em = sampled_reference(c, b_m, b_s, th)[3]
        inner = np.flatnonzero((em[1:-1] <= em[:-2]) & (em[1:-1] <= em[2:])) + 1
        lowest_inner = float(em[inner].min()) if inner.size else 0.0   # none: the DC limit η = 1
        ref_eta = 1.0 + min(lowest_inner, float(em[-1]))
        assert v.min_eta == pytest.approx(ref_eta, rel=1e-5, abs=1e-7), v.message
