"""Absolute-stability checker: Llewellyn's criteria with a certificate (docs/theory.md §2).

A two-port is absolutely stable — stable against every passive hand and every passive
environment — iff its open-circuit impedances have no right-half-plane poles, any poles on the
imaginary axis are simple with positive residues (conditions 1–2), and for all ω > 0

.. math::

    \\text{(3a)}\\; \\operatorname{Re} z_{11} \\ge 0, \\qquad
    \\text{(3b)}\\; \\operatorname{Re} z_{22} \\ge 0, \\qquad
    \\text{(3c)}\\; 2\\operatorname{Re} z_{11}\\operatorname{Re} z_{22}
        \\ge \\operatorname{Re}(z_{12}z_{21}) + |z_{12}z_{21}|.

With :math:`a = 2\\operatorname{Re} z_{11}\\operatorname{Re} z_{22} > 0` and
:math:`p = z_{12}z_{21}`, 3c is the non-cancelling quadratic form

.. math::

    Q(\\omega) = a^2 - 2a\\operatorname{Re}p - (\\operatorname{Im}p)^2 \\ge 0,
    \\qquad
    \\eta - 1 = \\frac{Q}{|p|\\,(a - \\operatorname{Re}p + |p|)},

where :math:`\\eta = (a - \\operatorname{Re}p)/|p|` is Rollett's stability factor.  ``η → 1``
as ω → 0 for every design (``p ≈ -k²/ω²``), so ``η - 1`` is never formed by subtraction here.

Two certificates:

``exact`` (no delay)
    With ``u = (ω/w0)²`` every quantity is rational in ``u``: ``Re z11 = b_m + b_c`` is constant,
    ``Q·ω²(1+u)⁴ = N(u)`` is a polynomial, and the critical points of η are the real roots of a
    polynomial.  The global minimum over ω ∈ (0, ∞) is found from those roots, the DC side by
    the sign of ``N(0)`` and the high-frequency limit analytically — no sampling.
``grid`` (with delay ``D = exp(-sτ)``)
    A log grid, merged with a linear grid fine enough for the ``2π/τ`` ripple, up to a frequency
    beyond which a tail bound proves the conditions; every grid minimum is then bracketed by its
    neighbours and refined with Brent's method.

This module builds its own polynomials from the definitions of :mod:`synth.model`; it shares
no expression with any optimizer.  Llewellyn's criterion as the stability test of the
position-exchange teleoperator follows Mahvash & Okamura [1]_.

References
----------
.. [1] M. Mahvash and A. M. Okamura, "Enhancing Transparency of a Position-Exchange
   Teleoperator," Second Joint EuroHaptics Conference and Symposium on Haptic Interfaces for
   Virtual Environment and Teleoperator Systems (World Haptics), 2007.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import numpy.polynomial.polynomial as P
from numpy.typing import NDArray

from synth.certify.roots import bounded_minimum, drop_noise, positive_real_roots
from synth.certify.verdict import TOL, Condition, Verdict, verdict_from
from synth.model.twoport import Gains, Plant, TwoPort

__all__ = ["TOL", "Condition", "Verdict", "certify", "certify_box", "eta", "margins", "dense_grid_min",
           "normalised_margin", "verdict_from"]

# --------------------------------------------------------------------------------------------
# public entry points


def certify(tp: TwoPort) -> Verdict:
    """Check one plant and gain set.

    Parameters
    ----------
    tp : TwoPort

    Returns
    -------
    Verdict
        ``certificate="exact"`` when ``tp.tau == 0``, else ``"grid"``.
    """
    poles = _poles(tp)
    if tp.tau == 0:
        verdict = _exact(tp)
    else:
        verdict = _grid(tp)
    if not poles.holds:
        return replace(verdict, absolutely_stable=False, binding="poles",
                        message="conditions 1-2 fail: k, the masses and w0 must be >= 0 (> 0 for w0)",
                        conditions=(poles, *verdict.conditions))
    return replace(verdict, conditions=(poles, *verdict.conditions))


def certify_box(plants: list[Plant], gains: Gains, tau: float) -> Verdict:
    """Check every corner of a box of plants; return the worst corner's verdict.

    Parameters
    ----------
    plants : list of Plant
        The vertices of the robot box (one entry for a nominal robot).
    gains : Gains
    tau : float
        Loop delay, s.

    Returns
    -------
    Verdict
        Unstable if any corner is; else the corner with the smallest margin, named in
        ``corner`` when there are several.
    """
    verdicts = [(certify(TwoPort(p, gains, tau)), p) for p in plants]
    worst, plant = min(verdicts, key=lambda vp: (vp[0].absolutely_stable, _score(vp[0])))
    if len(plants) > 1:
        worst = replace(worst, corner={"m_m": plant.m_m, "b_m": plant.b_m, "m_s": plant.m_s, "b_s": plant.b_s})
    return worst


def eta(tp: TwoPort, omega: NDArray[np.float64]) -> NDArray[np.float64]:
    """Rollett's factor ``η(ω)`` evaluated without cancellation, shape of ``omega``.

    .. math:: \\eta = 1 + \\frac{Q}{|p|(a - \\operatorname{Re} p + |p|)}

    Parameters
    ----------
    tp : TwoPort
    omega : ndarray of float, any shape
        Frequencies, rad/s.

    Returns
    -------
    ndarray of float, shape of ``omega``
    """
    return 1.0 + _margins(tp, np.asarray(omega, dtype=float))[2]


def margins(tp: TwoPort, omega: NDArray[np.float64]) -> tuple[NDArray[np.float64], ...]:
    """``(Re z11, Re z22, η - 1)`` at ``omega`` (rad/s); each of shape ``omega.shape``.

    Parameters
    ----------
    tp : TwoPort
    omega : ndarray of float, any shape
        Frequencies, rad/s.

    Returns
    -------
    tuple of ndarray of float
        ``Re z11`` and ``Re z22`` (N·s/m) and ``η - 1``.
    """
    return _margins(tp, np.asarray(omega, dtype=float))


def dense_grid_min(tp: TwoPort, n: int = 100_000, lo: float = 1e-3, hi: float = 1e6) -> tuple[float, float, float]:
    """Brute-force reference: ``(min Re z11, min Re z22, min (η-1))`` on an ``n``-point log grid.

    Not a certificate (nothing is proved between points); used by tests and benchmarks as the
    baseline the exact certificate is compared with.

    Parameters
    ----------
    tp : TwoPort
    n : int
        Grid points.
    lo, hi : float
        Grid ends, rad/s.

    Returns
    -------
    tuple of float
    """
    w = np.logspace(math.log10(lo), math.log10(hi), n)
    r11, r22, m = _margins(tp, w)
    return float(r11.min()), float(r22.min()), float(m.min())


# --------------------------------------------------------------------------------------------
# evaluation shared by both certificates (direct complex arithmetic on the model)


def _margins(tp: TwoPort, w: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    z11, z12, z21, z22 = tp.z(1j * w)
    r11, r22 = z11.real, z22.real
    p = z12 * z21
    a = 2.0 * r11 * r22
    ap = np.abs(p)
    with np.errstate(divide="ignore", invalid="ignore"):
        q = a * a - 2.0 * a * p.real - p.imag ** 2
        stable_form = q / (ap * (a - p.real + ap))
        direct = (a - p.real - ap) / ap
        m = np.where(a > 0, stable_form, direct)
        m = np.where(ap == 0, np.where(a >= 0, np.inf, -np.inf), m)
    return r11, r22, m


def normalised_margin(tp: TwoPort, w: NDArray[np.float64]) -> NDArray[np.float64]:
    """The normalised 3c margin ``μ(ω) = Q / (a² + 2a|Re p|)``, shape of ``w``.

    .. math:: \\mu = \\frac{a^2 - 2a\\operatorname{Re}p - (\\operatorname{Im}p)^2}{a^2 + 2a|\\operatorname{Re}p|}

    ``-inf`` where ``a <= 0`` (3a or 3b fails or the ports are lossless).

    Parameters
    ----------
    tp : TwoPort
    w : ndarray of float, any shape
        Frequencies, rad/s.

    Returns
    -------
    ndarray of float, shape of ``w``
    """
    z11, z12, z21, z22 = tp.z(1j * np.asarray(w, dtype=float))
    a = 2.0 * z11.real * z22.real
    p = z12 * z21
    with np.errstate(divide="ignore", invalid="ignore"):
        mu = (a * a - 2.0 * a * p.real - p.imag ** 2) / (a * a + 2.0 * a * np.abs(p.real))
    return np.where(a > 0, mu, -np.inf)


def _margin_min(tp: TwoPort, w: NDArray[np.float64]) -> tuple[float, float]:
    mu = normalised_margin(tp, w)
    j = int(np.argmin(mu))
    return float(mu[j]), float(w[j])


# --------------------------------------------------------------------------------------------
# exact certificate (continuous controller)


def _link_polys(m_ff: float, b_ff: float, g: Gains) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Numerators over ``(1+u)²`` of ``Re z12`` and ``ω·Im z12`` as polynomials in ``u``.

    .. math::
        (1+u)^2 \\operatorname{Re} z &= 2 m w_0 u + b (1+u) + b_c (1+u)^2 \\\\
        (1+u)^2\\, \\omega \\operatorname{Im} z &= m w_0^2 u (1-u) - b w_0 u (1+u) - k (1+u)^2
    """
    w0 = g.w0
    one_u = np.array([1.0, 1.0])
    one_u2 = np.array([1.0, 2.0, 1.0])
    re = P.polyadd(P.polyadd([0.0, 2 * m_ff * w0], b_ff * one_u), g.b_c * one_u2)
    im = P.polyadd(P.polyadd(m_ff * w0 ** 2 * np.array([0.0, 1.0, -1.0]), -b_ff * w0 * np.array([0.0, 1.0, 1.0])),
                   -g.k * one_u2)
    return re, im


def _exact(tp: TwoPort) -> Verdict:
    g, pl = tp.gains, tp.plant
    w0 = g.w0
    r11 = pl.b_m + g.b_c
    r22 = pl.b_s + g.b_c
    a = 2.0 * r11 * r22
    rn1, in1 = _link_polys(g.m_m_ff, g.b_m_ff, g)
    rn2, in2 = _link_polys(g.m_s_ff, g.b_s_ff, g)
    wu = np.array([0.0, w0 * w0])                       # ω² = w0² u
    big_a = P.polysub(P.polymul(wu, P.polymul(rn1, rn2)), P.polymul(in1, in2))   # Re p ω²(1+u)⁴
    big_b = P.polyadd(P.polymul(rn1, in2), P.polymul(rn2, in1))                   # Im p ω (1+u)⁴
    one_u4 = np.array([1.0, 4.0, 6.0, 4.0, 1.0])
    a_term = a * P.polymul(wu, one_u4)                                           # a ω²(1+u)⁴
    n_poly = P.polysub(P.polysub(a * a_term, 2 * a * big_a), P.polymul(big_b, big_b))  # Q ω²(1+u)⁴
    pn = P.polysub(a_term, big_a)                                               # (a - Re p) ω²(1+u)⁴
    dd = P.polyadd(P.polymul(big_a, big_a), P.polymul(wu, P.polymul(big_b, big_b)))  # |p|² ω⁴(1+u)⁸
    crit = P.polysub(2 * P.polymul(P.polyder(pn), dd), P.polymul(pn, P.polyder(dd)))
    # The same sums on absolute values bound each coefficient's round-off; a coefficient below
    # that bound (e.g. the top one of crit when b_c != 0, exactly 0 in exact arithmetic) is
    # zeroed, else it adds a spurious huge root that ruins the companion matrix's small roots.
    ab = np.abs
    e_a = P.polyadd(P.polymul(wu, P.polymul(ab(rn1), ab(rn2))), P.polymul(ab(in1), ab(in2)))
    e_b = P.polyadd(P.polymul(ab(rn1), ab(in2)), P.polymul(ab(rn2), ab(in1)))
    e_pn = P.polyadd(ab(a_term), e_a)
    e_dd = P.polyadd(P.polymul(e_a, e_a), P.polymul(wu, P.polymul(e_b, e_b)))
    e_crit = P.polyadd(2 * P.polymul(ab(P.polyder(e_pn)), e_dd), P.polymul(e_pn, ab(P.polyder(e_dd))))
    e_n = P.polyadd(P.polyadd(a * ab(a_term), 2 * a * e_a), P.polymul(e_b, e_b))
    crit, n_poly = drop_noise(crit, e_crit), drop_noise(n_poly, e_n)
    cand = np.concatenate([positive_real_roots(crit), positive_real_roots(n_poly)])
    cand = cand[np.isfinite(cand) & (cand < 1e12)]
    omega = w0 * np.sqrt(cand)

    # DC side: the sign of N(0) = k² (2a - (R1(0) + R2(0))²) decides η ≷ 1 just above DC.
    # With k = 0 there is no 1/s pole: η tends to a constant of its own at DC, taken at a tiny ω.
    m_dc = float(_margins(tp, np.array([w0 * 1e-7]))[2][0])
    if g.k > 0:
        scale_dc = max(g.k * g.k * max(a, 1e-300), 1e-300)
        dc_margin, eta_dc = float(P.polyval(0.0, n_poly) / scale_dc), 1.0
    else:
        dc_margin, eta_dc = m_dc, 1.0 + m_dc
    # high-frequency limit: z12, z21 -> b_c, so η -> (a - b_c²)/b_c² (∞ when b_c = 0)
    eta_inf = math.inf if g.b_c ** 2 == 0 else (a - g.b_c ** 2) / g.b_c ** 2 if a > 0 else -math.inf

    # η at every candidate (critical points of η and crossings η = 1) decides 3c; the reported
    # minimum is the lowest *local minimum* among them (a stationary inflection is not one)
    if omega.size:
        m3 = _margins(tp, np.concatenate([omega, omega * (1 - 1e-4), omega * (1 + 1e-4)]))[2].reshape(3, -1)
        m = m3[0]
        lowest = float(m.min())
        is_min = (m <= m3[1] + 1e-12 * np.abs(m)) & (m <= m3[2] + 1e-12 * np.abs(m))
    else:
        m, lowest, is_min = np.empty(0), math.inf, np.empty(0, dtype=bool)
    if is_min.any():
        i = int(np.flatnonzero(is_min)[np.argmin(m[is_min])])
        min_eta, w_star = 1.0 + float(m[i]), float(omega[i])
    else:
        min_eta, w_star = eta_dc, 0.0  # no interior minimum: the infimum is the DC limit (1 if k > 0)
    if lowest < -TOL and lowest < min_eta - 1.0:   # a failing candidate is always the one reported
        i = int(np.argmin(m))
        min_eta, w_star = 1.0 + float(m[i]), float(omega[i])
    if eta_inf < min_eta:
        min_eta, w_star = eta_inf, math.inf
    holds_c = a > 0 and lowest >= -TOL and eta_inf >= 1.0 - TOL and dc_margin >= -TOL
    if a > 0 and dc_margin < -TOL and min_eta >= 1.0 - TOL:
        # η < 1 right above DC yet no interior minimum was resolved: report the low end
        min_eta, w_star = 1.0 + min(m_dc, 0.0), 0.0
    if a <= 0:
        holds_c = False
    scale = max(pl.b_m, pl.b_s, abs(g.b_c), 1e-12)
    c_a = Condition("3a", r11 >= -TOL * scale, r11, None)
    c_b = Condition("3b", r22 >= -TOL * scale, r22, None)
    c_c = Condition("3c", bool(holds_c), min_eta, w_star if math.isfinite(w_star) else None)
    w_mu = np.concatenate([g.w0 * np.logspace(-4.0, 4.0, 240), omega])
    return verdict_from((c_a, c_b, c_c), min_eta, w_star, "exact", dc_margin, _margin_min(tp, w_mu))


# --------------------------------------------------------------------------------------------
# grid certificate (delayed controller)


def _tail_start(tp: TwoPort, cap: float = 1e9) -> float:
    """Smallest ω on a doubling ladder beyond which 3a–3c provably hold, or ``cap``.

    For ω ≥ W: ``Re z11 ≥ b_m - |b_c| - k/ω``, ``|z12 - D b_c| ≤ (|m_m_ff| w0² + |b_m_ff| w0 + k)/ω``
    (``|F1| ≤ w0/ω``, ``|ω F2| ≤ w0²/ω``), and 3c holds if ``a ≥ 2|p|``; each bound improves with ω.
    """
    g, pl = tp.gains, tp.plant
    w = max(10.0 * g.w0, 10.0 / max(tp.tau, 1e-12), 1.0)
    while w < cap:
        r11 = pl.b_m - abs(g.b_c) - g.k / w
        r22 = pl.b_s - abs(g.b_c) - g.k / w
        e1 = (abs(g.m_m_ff) * g.w0 ** 2 + abs(g.b_m_ff) * g.w0 + g.k) / w
        e2 = (abs(g.m_s_ff) * g.w0 ** 2 + abs(g.b_s_ff) * g.w0 + g.k) / w
        if r11 > 0 and r22 > 0 and r11 * r22 >= (abs(g.b_c) + e1) * (abs(g.b_c) + e2):
            return w
        w *= 2.0
    return cap


def _grid(tp: TwoPort) -> Verdict:
    g = tp.gains
    w_hi = _tail_start(tp)
    tail_ok = w_hi < 1e9
    w_lo = 1e-4 * min(g.w0, 1.0 / tp.tau)
    log_grid = np.logspace(math.log10(w_lo), math.log10(w_hi), 3000)
    step = (2 * math.pi / tp.tau) / 48.0
    n_lin = int(min(w_hi / step, 200_000))
    grid = np.union1d(log_grid, np.linspace(w_lo, w_hi, max(n_lin, 2)))
    margin_arrays = _margins(tp, grid)

    def refine(which: int, arr: NDArray[np.float64]) -> tuple[float, float]:
        """Bracket every interior grid minimum and polish it; return the smallest."""
        inner = np.flatnonzero((arr[1:-1] <= arr[:-2]) & (arr[1:-1] <= arr[2:])) + 1
        if inner.size > 64:
            inner = inner[np.argsort(arr[inner])[:64]]
        best_v, best_w = (float(arr[-1]), float(grid[-1]))
        if not inner.size:
            if which == 2 and arr[0] <= best_v:
                return 0.0, 0.0        # η rises from its DC limit 1: report that limit
            j = int(np.argmin(arr))
            return float(arr[j]), (0.0 if j == 0 else float(grid[j]))
        for j in inner:
            lo_w, hi_w = grid[j - 1], grid[j + 1]
            f = lambda x: float(_margins(tp, np.array([x]))[which][0])  # noqa: E731
            x, fx = bounded_minimum(f, lo_w, hi_w, 1e-10 * hi_w)
            v, w = (float(fx), float(x)) if fx < arr[j] else (float(arr[j]), float(grid[j]))
            if v < best_v:
                best_v, best_w = v, w
        if which != 2 and arr[0] <= best_v + 1e-12 * max(1.0, abs(best_v)):
            return float(arr[0]), 0.0      # Re z is lowest as ω → 0 (b - k·tau)
        return best_v, best_w

    (v11, w11), (v22, w22) = refine(0, margin_arrays[0]), refine(1, margin_arrays[1])
    m = margin_arrays[2]
    vc, wc = refine(2, m)
    low_end = float(m[0])
    if low_end < vc and low_end < -TOL:
        vc, wc = low_end, float(grid[0])
    scale = max(tp.plant.b_m, tp.plant.b_s, abs(g.b_c), 1e-12)
    c_a = Condition("3a", v11 >= -TOL * scale, v11, w11)
    c_b = Condition("3b", v22 >= -TOL * scale, v22, w22)
    c_c = Condition("3c", vc >= -TOL and tail_ok, 1.0 + vc, wc)
    verdict = verdict_from((c_a, c_b, c_c), 1.0 + vc, wc, "grid", low_end, _margin_min(tp, grid))
    if not tail_ok and verdict.absolutely_stable:
        return replace(verdict, absolutely_stable=False, binding="3c",
                        message="not certified: no tail bound holds below 1e9 rad/s (b_c too large against the dampings)")
    return verdict


# --------------------------------------------------------------------------------------------
# assembling verdicts


def _poles(tp: TwoPort) -> Condition:
    """Conditions 1–2: z11, z22 have one pole at s = 0 with residue k (≥ 0) and a pole at
    infinity with residue m (≥ 0); the filter poles at -w0 lie in the left half plane."""
    g, pl = tp.gains, tp.plant
    ok = g.k >= 0 and pl.m_m >= 0 and pl.m_s >= 0 and g.w0 > 0
    return Condition("poles", bool(ok), 1.0 if ok else 0.0, None)


def _score(v: Verdict) -> float:
    """How far a stable corner is from the boundary: the normalised margin (η → 1 at DC for
    every design, so min η would rank corners by where their curves happen to bend)."""
    return v.margin
