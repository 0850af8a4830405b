"""The fast paths of the exact sampled certificate agree with the full computations they replace.

Each shortcut of :mod:`synth.certify.sampled` / :mod:`synth.certify.sampled_polys` — Descartes'
exit before the eigenvalue problem, the direct LAPACK companion roots, the Horner evaluation of
the force laws, the closed-form pole radii, the controller-only polynomials shared by the damping
corners — is checked here against the general computation, on random designs and on both sides
of a boundary at ±1e-6.
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

import synth.certify.sampled as sampled
from synth.certify.sampled import certify_sampled, certify_sampled_box
from synth.certify.sampled_polys import (build_polys, common_denominator, controller_polys, filter_poles,
                                         positive_roots)
from synth.model.controller import DiscreteController, DiscreteFilter

RATE, B_M, B_S = 1000.0, 1.0, 1.2
K_NO_FF = 2 * RATE * B_M * B_S / (B_M + B_S)      # 3c without feed-forward: k <= (2/T) b_m b_s/(b_m + b_s)


def ctl(rate: float = RATE, delay: int = 0, **gains: float) -> DiscreteController:
    g = dict(k=0.0, w0=110.139, m_m_ff=0.0, b_m_ff=0.0, m_s_ff=0.0, b_s_ff=0.0, b_c=0.0)
    g.update(gains)
    return DiscreteController.build(SimpleNamespace(**g), rate, delay)


def random_designs(n: int, seed: int) -> list[tuple[DiscreteController, float, float]]:
    """Designs drawn like the property test of tests/test_sampled_certificate.py."""
    rng = np.random.default_rng(seed)

    def lu(lo: float, hi: float) -> float:
        return float(np.exp(rng.uniform(math.log(lo), math.log(hi))))

    out = []
    for _ in range(n):
        rate, b_m, b_s, m_m, m_s = lu(250, 1e4), lu(0.1, 50), lu(0.1, 50), lu(0.05, 2), lu(0.05, 2)
        k = lu(50, 1e4) if rng.uniform() < 0.5 else min(max(lu(0.05, 2) * 2 * rate * b_m * b_s / (b_m + b_s), 50), 1e4)
        out.append((ctl(rate, int(rng.integers(0, 4)), k=k, w0=2 * math.pi * lu(1, 100),
                        m_m_ff=m_m * rng.uniform(0, 1.5) * lu(1e-3, 1), m_s_ff=m_s * rng.uniform(0, 1.5) * lu(1e-3, 1),
                        b_m_ff=b_m * rng.uniform(0, 1.5), b_s_ff=b_s * rng.uniform(0, 1.5), b_c=rng.uniform(0, 5)),
                    b_m, b_s))
    return out


def full_positive_roots(c: np.ndarray, tol: float = 1e-5) -> np.ndarray:
    """Reference: every root by numpy's eigenvalue solver (no sign-change exit), then the same filter."""
    c = np.asarray(c, dtype=float)
    nz = np.flatnonzero(c)
    if nz.size < 2:
        return np.empty(0)
    c = c[nz[0]: nz[-1] + 1] / np.max(np.abs(c))
    r = np.roots(c[::-1])
    keep = (np.abs(r.imag) <= tol * np.abs(r)) & (r.real > 0)
    return np.sort(r.real[keep])


def sign_changes(c: np.ndarray) -> int:
    s = np.sign(c[c != 0])
    return int(np.count_nonzero(s[1:] != s[:-1]))


# --------------------------------------------------------------------------------------------
# roots


@pytest.mark.parametrize("seed", range(40))
def test_positive_roots_match_numpy_roots(seed):
    """Random polynomials with known positive roots, and their sign-flipped relatives."""
    rng = np.random.default_rng(seed)
    pos = np.exp(rng.uniform(-6, 6, rng.integers(0, 4)))
    other = -np.exp(rng.uniform(-3, 3, rng.integers(1, 6)))           # negative real roots
    pair = np.exp(rng.uniform(-2, 2)) * np.exp(1j * rng.uniform(0.3, 3.0) * np.array([1, -1]))
    c = np.real(np.polynomial.polynomial.polyfromroots(np.concatenate([pos, other, pair])))
    got = np.sort(positive_roots(c))
    np.testing.assert_allclose(got, np.sort(pos), rtol=1e-8)
    np.testing.assert_allclose(got, full_positive_roots(c), rtol=1e-8)


def test_one_signed_coefficients_have_no_positive_root_even_for_numpy():
    """The Descartes exit: one sign (zeros allowed) means no root within |arg w| < π/n."""
    rng = np.random.default_rng(3)
    for _ in range(300):
        c = np.exp(rng.uniform(-40, 5, rng.integers(2, 22))) * rng.choice([0.0, 1.0, 1.0, 1.0], 1)[0]
        c[0], c[-1] = abs(c[0]) + 1e-30, abs(c[-1]) + 1e-30
        c *= rng.choice([-1.0, 1.0])
        assert sign_changes(c) == 0
        assert positive_roots(c).size == 0
        r = np.roots(c[::-1] / np.max(np.abs(c)))
        assert not np.any((np.abs(np.angle(r)) < math.pi / (len(c) - 1) - 1e-9) & (np.abs(r) > 0))


@pytest.mark.parametrize("side", [-1, 1])
def test_descartes_exit_on_both_sides_of_the_no_feedforward_bound(side):
    """Without feed-forward Q has one sign on the whole band: > 0 just inside the bound, < 0 just
    outside.  Its polynomial has no sign change on either side (no eigenvalue problem), and the
    verdict follows from the DC and Nyquist values alone."""
    c = ctl(k=K_NO_FF * (1 + side * 1e-6))
    v = certify_sampled(c, B_M, B_S)
    qv = build_polys(c, B_M, B_S).qv
    assert v.absolutely_stable == (side < 0)
    assert sign_changes(qv) == 0
    assert np.all(qv[qv != 0] > 0) == (side < 0)
    assert positive_roots(qv).size == 0 and full_positive_roots(qv).size == 0
    assert v.dc_margin < 0 if side > 0 else v.dc_margin > 0


def test_certificate_with_the_full_root_path_gives_the_same_verdicts(monkeypatch):
    designs = random_designs(120, seed=11)
    fast = [certify_sampled(c, bm, bs) for c, bm, bs in designs]
    monkeypatch.setattr(sampled, "positive_roots", full_positive_roots)
    for (c, bm, bs), v in zip(designs, fast):
        ref = certify_sampled(c, bm, bs)
        assert (v.absolutely_stable, v.binding) == (ref.absolutely_stable, ref.binding), ref.message
        assert v.min_eta == pytest.approx(ref.min_eta, rel=1e-7, abs=1e-9)
        for a, b in zip(v.conditions, ref.conditions):
            assert (a.name, a.holds) == (b.name, b.holds)
            assert a.value == pytest.approx(b.value, rel=1e-7, abs=1e-9)


# --------------------------------------------------------------------------------------------
# force laws and poles


def _polyval_force_laws(c: DiscreteController, th: np.ndarray) -> tuple[np.ndarray, ...]:
    """The force laws written out with numpy's polyval on the filters' coefficients (the reference)."""
    zinv = np.exp(-1j * th)
    pv = np.polynomial.polynomial.polyval
    v, a, d = (pv(zinv, f.b) / pv(zinv, f.a) for f in (c.velocity, c.acceleration, c.damper))
    dl = zinv ** c.delay_samples
    return (dl * (c.k + c.b_c * d), dl * (c.k + c.m_m_ff * a + c.b_m_ff * v + c.b_c * d),
            dl * (c.k + c.m_s_ff * a + c.b_s_ff * v + c.b_c * d))


def test_horner_force_laws_equal_k_entries():
    # the certificate evaluates the controller's own k_entries (Horner's rule, D = V shared)
    th = np.pi * np.logspace(-7, 0, 500)
    backward = DiscreteFilter((RATE, -RATE), (1.0,), RATE)
    designs = [c for c, _, _ in random_designs(30, seed=5)]
    designs.append(DiscreteController(**{**ctl(k=900.0, b_c=0.3, delay=2).__dict__, "damper": backward}))
    for c in designs:
        for got, ref in zip(c.k_entries(th), _polyval_force_laws(c, th)):
            np.testing.assert_allclose(got, ref, rtol=1e-12, atol=1e-12 * np.max(np.abs(ref)))


@pytest.mark.parametrize("a", [(1.0,), (1.0, -0.97), (1.0, -1.9, 0.93), (1.0, -1.9, 1.3), (1.0, 0.2, 0.5, -0.1),
                               (1.0, -0.5, 0.0)])
def test_pole_radius_equals_filter_poles(a):
    f = DiscreteFilter((1.0,), a, RATE)
    p = filter_poles(f)
    ref = float(np.max(np.abs(p))) if p.size else 0.0
    assert sampled._pole_radius(a) == pytest.approx(ref, rel=1e-12)


@pytest.mark.parametrize("side", [-1, 1])
def test_poles_condition_on_both_sides_of_the_unit_circle(side):
    r = 1.0 + side * 1e-6
    c = DiscreteController(**{**ctl(k=500.0, b_c=0.1).__dict__,
                              "damper": DiscreteFilter((1.0, -1.0), (1.0, -r), RATE)})
    v = certify_sampled(c, B_M, B_S)
    assert v.conditions[0].name == "poles"
    assert v.conditions[0].holds == (side < 0)
    if side > 0:
        assert (v.absolutely_stable, v.binding) == (False, "poles")


# --------------------------------------------------------------------------------------------
# polynomials shared by the corners


def generic_rows(c: DiscreteController) -> np.ndarray:
    """``N11, N12, N21, G`` from :func:`common_denominator` and numpy convolutions (the general path)."""
    gz, (q_a, q_v, q_d) = common_denominator((c.acceleration, c.velocity, c.damper))
    damp = c.b_c * np.convolve(c.damper.b, q_d)
    acc, vel = np.convolve(c.acceleration.b, q_a), np.convolve(c.velocity.b, q_v)
    n = max(len(gz), len(damp), len(acc), len(vel))
    pad = [np.pad(np.asarray(x, float), (0, n - len(x))) for x in (c.k * gz, damp, acc, vel, gz)]
    kg, damp, acc, vel, g = pad
    return np.array([kg + damp, kg + damp + c.m_m_ff * acc + c.b_m_ff * vel,
                     kg + damp + c.m_s_ff * acc + c.b_s_ff * vel, g])


def test_python_numerators_equal_the_common_denominator_path():
    """The Python fast path for the shipped filters (and its fallback) against the general path."""
    from synth.certify.sampled_polys import _numerators

    backward = DiscreteFilter((RATE, -RATE), (1.0,), RATE)
    designs = [c for c, _, _ in random_designs(20, seed=2)]
    designs.append(DiscreteController(**{**ctl(k=900.0, b_c=0.3, m_s_ff=0.01).__dict__, "damper": backward}))
    for c in designs:
        rows, n = _numerators(c)
        ref = generic_rows(c)
        assert (len(rows), n + 1) == ref.shape
        np.testing.assert_allclose(np.array(rows), ref, rtol=1e-13, atol=1e-13 * np.max(np.abs(ref)))


def test_crit_re_does_not_depend_on_the_dampings():
    c = ctl(k=800.0, m_s_ff=0.004, b_s_ff=0.3, m_m_ff=0.002, b_c=0.4, delay=1)
    a, b = build_polys(c, 0.3, 1.2), build_polys(c, 7.0, 0.4)
    np.testing.assert_array_equal(a.crit_re, b.crit_re)
    # its roots are the critical points of Re Z11 (checked on the definition, from k_entries)
    th = 2 * np.arctan(a.t0 * np.sqrt(positive_roots(a.crit_re)))
    assert th.size
    h = 1e-6 * th
    d = (sampled.sampled_margins(c, 0.3, 1.2, th + h)[0] - sampled.sampled_margins(c, 0.3, 1.2, th - h)[0]) / (2 * h)
    scale = np.abs(sampled.sampled_margins(c, 0.3, 1.2, th)[0] - 0.3) / th
    assert np.all(np.abs(d) <= 1e-4 * scale)


def test_shared_controller_polynomials_equal_fresh_ones():
    for c, bm, bs in random_designs(20, seed=4):
        fresh, shared = build_polys(c, bm, bs), build_polys(c, bm, bs, base=controller_polys(c))
        for name in ("a1", "g", "crit_re", "crit_eta", "qv"):
            np.testing.assert_array_equal(getattr(fresh, name), getattr(shared, name))


def test_box_equals_the_worst_single_corner():
    corners = [(0.5, 1.2), (1.0, 0.6), (2.0, 2.0), (0.5, 0.6)]
    for c, _, _ in random_designs(25, seed=9):
        box = certify_sampled_box(c, corners)
        singles = [certify_sampled(c, bm, bs) for bm, bs in corners]
        worst = min(range(len(corners)), key=lambda i: (singles[i].absolutely_stable, singles[i].margin))
        ref = singles[worst]
        assert box.corner == {"b_m": corners[worst][0], "b_s": corners[worst][1]}
        assert (box.absolutely_stable, box.binding, box.min_eta, box.margin, box.message) == \
               (ref.absolutely_stable, ref.binding, ref.min_eta, ref.margin, ref.message)
