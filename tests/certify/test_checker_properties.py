"""Property tests of the stability checker (synth.certify) against independent references.

References, none of which uses synth.certify's polynomials or grids:

* a dense frequency grid evaluating the two-port entries written out again from docs/theory.md §1
  (tests/oracle.py)
  (10⁶ log-spaced points for the continuous controller; log plus linear points, ~200 per
  ``2π/τ`` ripple period, for the delayed one);
* Rollett's stability factor K of the same two-port's scattering matrix, in exact rational
  arithmetic (``fractions``) from the impedance entries;
* η - 1 in exact rational arithmetic at low frequency, where the naive formula cancels.

Designs span real robots: masses 0.05-10 kg, dampings 0.1-50 N·s/m, k 50-1e4 N/m, w0 1-100 Hz,
feed-forward m_s_ff, m_m_ff 0-150 % of the masses, small or zero b_*_ff and b_c, and loop rates
250 Hz-2 kHz (with or without extra transport delay).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, event, given, settings, strategies as st

from synth.certify.checker import _tail_start, certify, eta, margins
from synth.model.twoport import Gains, Plant, TwoPort

from oracle import exact_eta_minus_1, port_resistances_and_product, rollett_k, z_entries


NEAR = 1e-6
"""Verdicts whose reference margin is within this of the boundary are not compared."""

W_DENSE = np.logspace(-3, 6, 1_000_000)
S_DENSE = 1j * W_DENSE
INV_S_DENSE = 1.0 / S_DENSE

SETTINGS = dict(deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])


# --------------------------------------------------------------------------------------------
# designs


def log_uniform(lo: float, hi: float) -> st.SearchStrategy[float]:
    return st.floats(math.log10(lo), math.log10(hi)).map(lambda e: float(10.0 ** e))


def fraction_of(hi: float) -> st.SearchStrategy[float]:
    """0, a uniform fraction in [0, hi], or a log-uniform one in [1e-3, hi]."""
    return st.one_of(st.just(0.0), st.floats(0.0, hi), log_uniform(1e-3, hi))


def small(rel: float, signed: bool = True) -> st.SearchStrategy[float]:
    return st.one_of(st.just(0.0), st.floats(-rel if signed else 0.0, rel))


@st.composite
def designs(draw: st.DrawFn, delay: bool | None = False, b_s_ff_zero: bool = False) -> TwoPort:
    """A teleoperator design; ``delay`` None draws with or without a sampled loop."""
    m_m, m_s = draw(log_uniform(0.05, 10.0)), draw(log_uniform(0.05, 10.0))
    b_m, b_s = draw(log_uniform(0.1, 50.0)), draw(log_uniform(0.1, 50.0))
    g = Gains(k=draw(log_uniform(50.0, 1e4)), w0=2 * math.pi * draw(log_uniform(1.0, 100.0)),
              m_m_ff=m_m * draw(fraction_of(1.5)), m_s_ff=m_s * draw(fraction_of(1.5)),
              b_m_ff=b_m * draw(small(0.2)), b_s_ff=0.0 if b_s_ff_zero else b_s * draw(small(0.2)),
              b_c=min(b_m, b_s) * draw(small(0.2, signed=False)))
    if delay is None:
        delay = draw(st.booleans())
    tau = 0.0
    if delay:
        tau = 0.5 / draw(log_uniform(250.0, 2000.0)) + draw(st.one_of(st.just(0.0), log_uniform(1e-5, 1e-3)))
    return TwoPort(Plant(m_m, b_m, m_s, b_s), g, tau)


# --------------------------------------------------------------------------------------------
# the dense-grid reference


@dataclass(frozen=True)
class Reference:
    """What a dense grid says about a design."""

    stable: bool
    margin: float          # distance of the verdict from the boundary (see reference())
    eta_min: float         # smallest interior local minimum of η on the grid (inf if none)
    w_min: float


def reference(tp: TwoPort, w: np.ndarray, s: np.ndarray, inv_s: np.ndarray, chunk: int = 1 << 15) -> Reference:
    """Llewellyn's conditions on a grid (evaluated in cache-sized chunks).

    3a/3b: ``min Re z_ii / max(b_m, b_s)``.  3c: with ``a = 2 Re z11 Re z22``, ``p = z12 z21`` and
    ``Q = a² - 2a Re p - (Im p)²``, ``η - 1 = Q / (|p| (a - Re p + |p|))`` at interior local minima
    and at the top of the grid, and the DC side ``ν = Q / (a (a - Re p + |p|))`` at the bottom
    (η - 1 vanishes as ω → 0 for every design; ν does not).  The margin is the smallest of the
    magnitudes that decide the verdict.
    """
    em1 = np.empty(w.size)
    r_lo, r_at, nu_dc = math.inf, 0, math.nan
    with np.errstate(divide="ignore", invalid="ignore"):
        for i in range(0, w.size, chunk):
            r11, r22, p = port_resistances_and_product(tp.plant, tp.gains, s[i:i + chunk], tp.tau, inv_s[i:i + chunk])
            rr = np.minimum(r11, r22)
            j = int(np.argmin(rr))
            if rr[j] < r_lo:
                r_lo, r_at = float(rr[j]), i + j
            a = 2.0 * r11 * r22
            ap = np.abs(p)
            q = a * a - 2.0 * a * p.real - p.imag ** 2
            den = a - p.real + ap
            em1[i:i + chunk] = q / (ap * den)
            if i == 0:
                nu_dc = float(q[0] / (a[0] * den[0]))
    r = r_lo / max(tp.plant.b_m, tp.plant.b_s)
    if r < 0:
        return Reference(False, -r, -math.inf, float(w[r_at]))
    inner = np.flatnonzero((em1[1:-1] <= em1[:-2]) & (em1[1:-1] <= em1[2:])) + 1
    if inner.size:
        j = inner[np.argmin(em1[inner])]
        em_min, w_min = float(em1[j]), float(w[j])
    else:
        em_min, w_min = math.inf, math.nan
    top = float(em1[-1])
    stable = nu_dc >= 0 and em_min >= 0 and top >= 0
    return Reference(stable, min(r, abs(nu_dc), abs(em_min), abs(top)), 1.0 + em_min, w_min)


def delay_grid(tp: TwoPort) -> np.ndarray:
    """Log grid from 1e-3 rad/s plus a linear grid of ~200 points per 2π/τ, up to well past
    the checker's tail bound (where 3a-3c provably hold)."""
    w_hi = min(max(4.0 * _tail_start(tp), 1e3 / tp.tau), 1e8)
    n_lin = int(200 * w_hi * tp.tau / (2 * math.pi)) + 2
    return np.union1d(np.logspace(-3, math.log10(w_hi), 100_000), np.linspace(1e-3, w_hi, n_lin))


# --------------------------------------------------------------------------------------------
# exact rational arithmetic


def _kind(v, ref: Reference) -> str:  # type: ignore[no-untyped-def]
    """A label for hypothesis' statistics: which side of the boundary, and what binds."""
    if ref.margin < NEAR:
        return "within 1e-6 of the boundary (not compared)"
    return "stable" if v.absolutely_stable else f"unstable, {v.binding} binding"


# --------------------------------------------------------------------------------------------
# the exact certificate against a 10⁶-point dense grid (continuous controller)


@settings(max_examples=260, **SETTINGS)
@given(designs(delay=False))
def test_exact_certificate_agrees_with_dense_grid(tp: TwoPort) -> None:
    v = certify(tp)
    assert v.certificate == "exact"
    ref = reference(tp, W_DENSE, S_DENSE, INV_S_DENSE)
    event(_kind(v, ref))
    if ref.margin >= NEAR:
        assert v.absolutely_stable is ref.stable, (v.message, ref)
    # the certificate never misses a minimum the grid sees (it is the global minimum); 1e-7
    # allows for flat minima located from polynomial roots (e.g. η ≈ -1 with m_ff w0 ≫ b), a
    # missed minimum is off by far more
    if math.isfinite(ref.eta_min):
        assert v.min_eta <= ref.eta_min + 1e-7 * max(1.0, abs(ref.eta_min)), (v.message, ref)
    # and what it reports is η at the frequency it reports
    if 0 < v.worst_frequency_rad_s < math.inf and math.isfinite(v.min_eta) and v.binding == "3c":
        assert eta(tp, np.array([v.worst_frequency_rad_s]))[0] == pytest.approx(v.min_eta, rel=1e-9, abs=1e-9)


# --------------------------------------------------------------------------------------------
# the grid certificate against a denser log + linear grid (sampled controller)


@settings(max_examples=250, **SETTINGS)
@given(designs(delay=True))
def test_grid_certificate_agrees_with_dense_grid(tp: TwoPort) -> None:
    assume(_tail_start(tp) < 1e9)            # else the checker rightly refuses to certify
    v = certify(tp)
    assert v.certificate == "grid"
    w = delay_grid(tp)
    s = 1j * w
    ref = reference(tp, w, s, 1.0 / s)
    event(_kind(v, ref))
    if ref.margin >= NEAR:
        assert v.absolutely_stable is ref.stable, (v.message, ref)
    if ref.stable and math.isfinite(ref.eta_min) and ref.w_min <= _tail_start(tp):   # beyond: proved, not searched
        assert v.min_eta <= ref.eta_min + 1e-6 * max(1.0, abs(ref.eta_min)), (v.message, ref)


# --------------------------------------------------------------------------------------------
# η is Rollett's K


@settings(max_examples=300, **SETTINGS)
@given(designs(delay=None), st.lists(st.floats(-2.0, 4.0), min_size=3, max_size=3))
def test_eta_is_rollett_k_of_the_scattering_matrix(tp: TwoPort, log_w: list[float]) -> None:
    w = np.array([10.0 ** e for e in log_w])
    e = eta(tp, w)
    z = z_entries(tp.plant, tp.gains, 1j * w, tp.tau, 1.0 / (1j * w))
    for i, wi in enumerate(w):
        zi = tuple(complex(c[i]) for c in z)
        scale = max(1.0, abs(e[i]))
        for z01, z02 in ((1.0, 1.0), (50.0, 50.0), (abs(zi[0]), abs(zi[3]))):
            assert rollett_k(zi, z01, z02) == pytest.approx(e[i], abs=1e-9 * scale), (wi, z01, z02)


# --------------------------------------------------------------------------------------------
# η → 1 at DC, from above, for every stable design (no round-off verdicts at low frequency)

W_LOW = np.logspace(-6, -2, 5)


@settings(max_examples=100, **SETTINGS)
@given(designs(delay=False, b_s_ff_zero=True))
def test_stable_designs_have_eta_tending_to_one_from_above(tp: TwoPort) -> None:
    v = certify(tp)
    assume(v.absolutely_stable)
    em1 = margins(tp, W_LOW)[2]
    assert np.all(eta(tp, W_LOW) >= 1.0)
    assert np.all(em1 > 0)                                   # strictly above 1, not a round-off 0
    assert np.all(np.diff(em1) > 0) and em1[0] < 1e-10       # and falling to 1 as ω → 0
    exact = np.array([exact_eta_minus_1(tp.plant, tp.gains, float(w)) for w in W_LOW[::2]])
    assert em1[::2] == pytest.approx(exact, rel=1e-9)
    assert v.dc_margin >= 0


def test_naive_eta_loses_the_low_frequency_side() -> None:
    """The naive ``(a - Re p)/|p| - 1`` returns round-off where the checker's form is exact."""
    tp = TwoPort(Plant(0.2, 0.5, 0.7, 0.5), Gains(k=5000.0, w0=2 * math.pi * 20, m_s_ff=0.01))
    assert certify(tp).absolutely_stable
    z11, z12, z21, z22 = tp.z(1j * W_LOW)
    p = z12 * z21
    a = 2 * z11.real * z22.real
    naive = (a - p.real) / np.abs(p) - 1
    exact = np.array([exact_eta_minus_1(tp.plant, tp.gains, float(w)) for w in W_LOW])
    assert np.all(exact > 0)
    assert np.any(naive <= 0)                                 # "η = 1" or below: the sign is lost
    assert np.max(np.abs(naive / exact - 1)) > 0.5            # so a 1e-9 comparison would catch it
    assert margins(tp, W_LOW)[2] == pytest.approx(exact, rel=1e-9)


# --------------------------------------------------------------------------------------------
# regressions found by the interface audit (each was a traceback or a misleading sentence)

def test_without_coupling_eta_tends_to_its_own_dc_value() -> None:
    """k = 0: no 1/s pole, so η does not tend to 1 at DC. With only b_c = 3 N·s/m, z12 = z21 = 3 and
    η = (2·8·28 − 9)/9 at every frequency; heavy damping feed-forward makes it fail near DC."""
    from synth.certify.checker import certify, dense_grid_min
    from synth.model.twoport import Gains, Plant, TwoPort

    plant = Plant(0.2, 5.0, 0.7, 25.0)
    v = certify(TwoPort(plant, Gains(k=0.0, w0=50.0, b_c=3.0)))
    assert v.absolutely_stable and v.min_eta == pytest.approx(439.0 / 9.0, rel=1e-9)
    bad = TwoPort(plant, Gains(k=0.0, w0=50.0, b_m_ff=20.0, b_s_ff=20.0))
    v = certify(bad)
    assert not v.absolutely_stable and v.binding == "3c"
    assert v.min_eta - 1.0 == pytest.approx(dense_grid_min(bad, 20_000)[2], rel=1e-6)
