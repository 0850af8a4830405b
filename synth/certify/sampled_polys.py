"""Polynomial forms of the sampled criterion (docs/theory.md §2b) in ``w = (t/t0)²``, ``t = tan(θ/2)``.

On the unit circle ``z⁻¹ = (1 - jt)/(1 + jt)`` and ``(λ/T)(1 - e^{-jθ}) = τ(1 + j/t)`` with
``τ = T/2``.  Every estimator ``b(z⁻¹)/a(z⁻¹)`` becomes a ratio of complex polynomials in ``t``,

.. math::  \\tilde b(t) = \\sum_i b_i (1 - jt)^i (1 + jt)^{n-i},

and, with one common denominator ``G`` for all filters (``K = M/G``), the criterion is rational in
real ``t``.  Real parts are even in ``t``, imaginary parts odd, so every real quantity below is a
polynomial in ``w = u²``, ``u = t/t0``, ``t0 = tan(w0 T/2)`` (the filter corner sits at ``u = 1``):

.. math::

    \\operatorname{Re} Z_{11} = A_1/g,\\quad A_1 = b_m g - τ \\operatorname{Re}[(t+j) M_{11} G^*]/t,
    \\quad g = |G|^2,\\quad A_2 = A_1 + (b_s - b_m) g

    P = τ^2 W/(t^2 g^2),\\quad W = (t+j)^2 M_{12} M_{21} (G^*)^2,\\quad |W| = (1+t^2)\\,g\\,\\sqrt{m},
    \\quad m = |M_{12}|^2 |M_{21}|^2

    S = (a - \\operatorname{Re}P)\\,t^2 g^2 = 2A_1A_2t^2 - τ^2\\operatorname{Re}W, \\qquad
    η = S / (τ^2 (1+t^2) g \\sqrt m)

    Q\\,t^2 g^4 = 4A_1^2A_2^2 t^2 - 4A_1A_2τ^2 \\operatorname{Re}W - τ^4 (\\operatorname{Im}W/t)^2
    \\quad(=: Q_v)

    \\text{critical points of η:}\\quad 2m(S'h - Sh') - S h m' = 0, \\quad h = (1+t^2) g

    \\text{critical points of } \\operatorname{Re} Z_{11}:\\quad A_1' g - A_1 g' = 0

(``'`` is ``d/dw``).  The delay ``z^{-d} = (1 - jt)^{2d}/(1+t^2)^d`` is kept apart: with the
undelayed ``M``'s and ``G_0``, ``g = (1+t^2)^d g_0``, ``m = (1+t^2)^{2d} m_0`` and
``|W| = (1+t^2)^{2d+1} g_0 \\sqrt{m_0}``, which cuts ``3d`` from the degree of the η polynomial.

Each polynomial carries a coefficient-wise bound built from the same sums
on absolute values; top coefficients below ``1e-12`` of their bound are round-off and are
dropped (see :func:`_drop_top_noise`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
import numpy.polynomial.polynomial as P
from numpy.typing import NDArray

from synth.certify.roots import positive_roots
from synth.model.controller import DiscreteController, DiscreteFilter

Real = NDArray[np.float64]
Cplx = NDArray[np.complex128]

__all__ = ["SampledPolys", "ControllerPolys", "build_polys", "controller_polys", "positive_roots", "filter_poles",
           "common_denominator"]


@lru_cache(maxsize=64)
def _basis(n: int) -> Cplx:
    """Rows ``i = 0..n``: coefficients (ascending in ``t``) of ``(1 - jt)^i (1 + jt)^{n-i}``, shape (n+1, n+1)."""
    rows = np.zeros((n + 1, n + 1), dtype=complex)
    for i in range(n + 1):
        r = np.ones(1, dtype=complex)
        for _ in range(i):
            r = np.convolve(r, [1.0, -1j])
        for _ in range(n - i):
            r = np.convolve(r, [1.0, 1j])
        rows[i] = r
    rows.flags.writeable = False
    return rows


def _add(*polys: NDArray) -> NDArray:
    """Sum of ascending coefficient arrays of different lengths."""
    out = np.zeros(max(len(p) for p in polys), dtype=np.result_type(*polys))
    for p in polys:
        out[: len(p)] += p
    return out


def _divides(a: Real, g: Real) -> bool:
    """``a | g`` up to round-off (remainder below ``1e-12 max|g|``)."""
    if len(a) > len(g):
        return False
    if len(a) == 1:
        return True
    r = P.polydiv(g, a)[1]
    return bool(np.max(np.abs(r)) <= 1e-12 * np.max(np.abs(g)))


def common_denominator(filters: tuple[DiscreteFilter, ...]) -> tuple[Real, list[Real]]:
    """A common denominator ``G(z⁻¹)`` of ``filters`` and each filter's cofactor ``G/a``.

    A denominator that divides the running one (``a_V`` divides ``a_A = a_V²``) adds nothing;
    otherwise the product is taken (exact, only of higher degree).

    Parameters
    ----------
    filters : tuple of DiscreteFilter
        Their denominators ``a`` (ascending in ``z⁻¹``) are combined.
    """
    dens = [np.asarray(f.a, dtype=float) for f in filters]
    g = np.ones(1)
    for a in dens:
        if len(a) == 1 or (len(a) == len(g) and np.array_equal(a, g)):
            continue
        if len(g) == 2 * len(a) - 1 and np.array_equal(np.convolve(a, a), g):
            continue                                   # a_V against a_A = a_V² (bit-exact from Tustin)
        if len(a) == 2 * len(g) - 1 and np.array_equal(np.convolve(g, g), a):
            g = a
            continue
        if _divides(a, g):
            continue
        g = a if _divides(g, a) else np.convolve(g, a)
    quot: list[Real] = []
    for a in dens:
        if len(a) == 1:
            quot.append(g / a[0])
        elif len(a) == len(g) and np.array_equal(a, g):
            quot.append(np.ones(1))
        elif len(g) == 2 * len(a) - 1 and np.array_equal(np.convolve(a, a), g):
            quot.append(a)
        else:
            quot.append(P.polydiv(g, a)[0])
    return g, quot


def filter_poles(f: DiscreteFilter) -> Cplx:
    """Poles in ``z`` of ``b(z⁻¹)/a(z⁻¹)``: the roots of ``a`` read in descending powers of ``z``.

    Parameters
    ----------
    f : DiscreteFilter
    """
    a = np.trim_zeros(np.asarray(f.a, dtype=float), "b")
    if len(a) <= 1:
        return np.empty(0, dtype=complex)
    if len(a) == 2:
        return np.array([-a[1] / a[0]], dtype=complex)
    if len(a) == 3:
        r = np.sqrt(complex(a[1] * a[1] - 4.0 * a[0] * a[2]))
        return np.array([(-a[1] + r) / (2 * a[0]), (-a[1] - r) / (2 * a[0])])
    return np.roots(a).astype(complex)


@dataclass(frozen=True)
class SampledPolys:
    """The real polynomials (ascending in ``w = (t/t0)²``) of the sampled certificate.

    Attributes
    ----------
    t0 : float
        Scale of ``t``: ``t = t0·sqrt(w)``.
    a1, g : ndarray
        ``Re Z11 = a1/g`` (``Re Z22 = a1/g + b_s - b_m``).
    crit_re : ndarray
        Critical points of ``Re Z11``.
    crit_eta : ndarray
        Critical points of η.
    qv : ndarray
        ``Q·t²g⁴``: its sign is the sign of the 3c form ``Q``.
    dc_margin : float
        ``lim_{θ→0} Q/(a² + 2a|Re P|) = Qv(0) / (-4 A1A2 τ² Re W)(0)`` (``nan`` when ``Re W(0) = 0``, k = 0).
    """

    t0: float
    a1: Real
    g: Real
    crit_re: Real
    crit_eta: Real
    qv: Real
    dc_margin: float


def _drop_top_noise(c: Real, bound: Real) -> Real:
    """``c`` without its top coefficients that round-off alone could produce (``|c_i| <= 1e-12 bound_i``).

    Only the top end is trimmed (as :func:`synth.certify._drop_noise` does for the continuous
    checker): a noise leading coefficient adds a spurious huge root that spoils the companion
    matrix.  The low end is kept: there the bound is pessimistic by many orders (the DC sums
    ``Σ a_i`` of estimators with poles near ``z = 1`` cancel, but exactly in floating point), and a
    noise coefficient there only adds a harmless candidate near θ = 0.
    """
    n = min(len(c), len(bound))
    noise = np.abs(c[:n]) <= 1e-12 * bound[:n]
    top = n
    while top > 0 and noise[top - 1]:
        top -= 1
    return c[:top] if top < len(c) else c


def _der(c: Real) -> Real:
    """Derivative of an ascending coefficient array (``[0.]`` for a constant)."""
    return c[1:] * np.arange(1, len(c)) if len(c) > 1 else np.zeros(1)


def _even(c: NDArray) -> NDArray:
    return c[0::2]


def _odd_over_t(c: NDArray, t0: float) -> NDArray:
    return c[1::2] / t0


@lru_cache(maxsize=64)
def _abs_basis(n: int) -> Real:
    """``|_basis(n)|``: the binomial magnitudes of the basis rows, shape (n+1, n+1)."""
    rows = np.abs(_basis(n))
    rows.flags.writeable = False
    return rows


def _pconv(a: list[float], b: list[float]) -> list[float]:
    """Product of two short ascending coefficient lists (Python floats)."""
    out = [0.0] * (len(a) + len(b) - 1)
    for i, x in enumerate(a):
        for j, y in enumerate(b):
            out[i + j] += x * y
    return out


def _quotient(g: list[float], a: list[float]) -> list[float] | None:
    """``g / a`` for a quadratic ``g`` and a linear ``a`` when ``a`` divides ``g`` (as :func:`common_denominator` decides).

    ``a_A = a_V²`` bit-exact gives ``a_V``; otherwise the quotient of the division when its
    remainder is round-off (below ``1e-12 max|g|``, :func:`_divides`), else None.
    """
    if g == _pconv(a, a):
        return a
    if a[1] == 0.0 or not all(math.isfinite(x) for x in g + a):
        return None
    q1 = g[2] / a[1]
    q0 = (g[1] - q1 * a[0]) / a[1]
    if abs(g[0] - q0 * a[0]) <= 1e-12 * max(abs(x) for x in g):
        return [q0, q1]
    return None


def _numerators(ctrl: DiscreteController) -> tuple[list[list[float]], int]:
    """Rows ``N11, N12, N21, G`` (ascending in ``z⁻¹``, one length) of ``K = N/G`` without the delay, and ``n``.

    For the shipped structure (``A`` over ``a_V²``, the damper over ``a_V``, bit-exact from
    Tustin) the common denominator is ``a_A`` and the cofactors are ``1`` and ``a_V``, found with
    Python floats; any other filters go through :func:`common_denominator`.
    """
    fa_, fv_, fd_ = ctrl.acceleration, ctrl.velocity, ctrl.damper
    aa, av, ad = list(fa_.a), list(fv_.a), list(fd_.a)
    quot = _quotient(aa, av) if len(av) == 2 and ad == av and len(aa) == 3 else None
    if quot is not None:
        gz, q_a, q_v, q_d = aa, [1.0], quot, quot
    else:
        g_arr, quot = common_denominator((fa_, fv_, fd_))
        gz, (q_a, q_v, q_d) = g_arr.tolist(), [q.tolist() for q in quot]
    damp = [ctrl.b_c * x for x in _pconv(list(fd_.b), q_d)]
    acc, vel = _pconv(list(fa_.b), q_a), _pconv(list(fv_.b), q_v)
    n = max(len(gz), len(damp), len(acc), len(vel)) - 1

    def pad(c: list[float]) -> list[float]:
        return c + [0.0] * (n + 1 - len(c))

    kg, damp, acc, vel = pad([ctrl.k * x for x in gz]), pad(damp), pad(acc), pad(vel)
    n11 = [x + y for x, y in zip(kg, damp)]
    n12 = [x + ctrl.m_m_ff * a + ctrl.b_m_ff * v for x, a, v in zip(n11, acc, vel)]
    n21 = [x + ctrl.m_s_ff * a + ctrl.b_s_ff * v for x, a, v in zip(n11, acc, vel)]
    return [n11, n12, n21, pad(list(gz))], n


@dataclass(frozen=True)
class ControllerPolys:
    """The parts of :class:`SampledPolys` that depend on the controller only (not on ``b_m``, ``b_s``).

    Built once by :func:`controller_polys` and shared by every damping corner of a box.  Each
    ``e_*`` is the coefficient-wise bound of the polynomial of the same name (module docstring).

    Attributes
    ----------
    t0, tau : float
        ``tan(w0 T/2)`` and ``T/2``.
    d : int
        Whole-sample delay.
    g, e_g : ndarray
        ``g = (1+t²)^d |G0|²`` in ``w``.
    re_e, e_re_e : ndarray
        ``Re[(t+j) M11 G*]/t`` in ``w`` (``A1 = b_m g - τ re_e``).
    re_w, e_rew : ndarray
        ``Re W``.
    tau4_imw2, e_tau4_imw2 : ndarray
        ``τ⁴ (Im W / t)²``.
    p1, e_p1, p2, e_p2 : ndarray
        ``P1 = 2 (1+t²) g0 m0`` and ``P2 = (2 + 4d) t0² g0 m0 + (1+t²)(2 m0 g0' + g0 m0')`` with
        ``m0 = |M12|²|M21|²`` (undelayed): the critical-point polynomial of η is ``S' P1 - S P2``.
    crit_re : ndarray
        Critical points of ``Re Z11 = b_m - τ re_e/g``: ``-τ (re_e' g - re_e g')`` (no ``b_m``),
        round-off already trimmed.
    """

    t0: float
    tau: float
    d: int
    g: Real
    e_g: Real
    re_e: Real
    e_re_e: Real
    re_w: Real
    e_rew: Real
    tau4_imw2: Real
    e_tau4_imw2: Real
    p1: Real
    e_p1: Real
    p2: Real
    e_p2: Real
    crit_re: Real


def controller_polys(ctrl: DiscreteController) -> ControllerPolys:
    """The controller-only polynomials of the module docstring (shared by all damping corners).

    Parameters
    ----------
    ctrl : DiscreteController
    """
    tau = 0.5 / ctrl.rate_hz
    t0 = math.tan(0.5 * ctrl.w0 / ctrl.rate_hz)
    rows, n = _numerators(ctrl)
    d = ctrl.delay_samples
    tp = t0 ** np.arange(max(n + 1, 4 * d + 3))          # powers of t0: t = t0·u
    zs = np.array(rows)
    m11, m12, m21, gg = zs @ (_basis(n) * tp[: n + 1])  # undelayed M's and G0 in u, shape (n+1,)
    e11, e12, e21, eg = np.abs(zs) @ (_abs_basis(n) * tp[: n + 1])   # coefficient bounds
    # the delay z^-d = (1 - jt)^{2d} / (1 + t²)^d, with the (t + j) = j(1 - jt) of (λ/T)(1 - e^{-jθ}):
    # (t+j)(1-jt)^{2d} = j(1-jt)^{2d+1} and its square -(1-jt)^{4d+2}; their bounds are the binomials
    f1 = 1j * (_basis(2 * d + 1)[2 * d + 1] * tp[: 2 * d + 2])
    e_f1 = _abs_basis(2 * d + 1)[2 * d + 1] * tp[: 2 * d + 2]
    f2 = -(_basis(4 * d + 2)[4 * d + 2] * tp[: 4 * d + 3])
    e_f2 = _abs_basis(4 * d + 2)[4 * d + 2] * tp[: 4 * d + 3]
    cg = np.conj(gg)
    cv = np.convolve
    g0 = _even(cv(gg, cg).real)
    e_g0 = _even(cv(eg, eg))
    if d:
        lift = np.array([math.comb(d, i) * t0 ** (2 * i) for i in range(d + 1)])
        g, e_g = cv(g0, lift), cv(e_g0, lift)
    else:
        g, e_g = g0, e_g0
    e = cv(f1, cv(m11, cg))
    e_e = cv(e_f1, cv(e11, eg))
    w = cv(f2, cv(cv(m12, m21), cv(cg, cg)))
    e_w = cv(e_f2, cv(cv(e12, e21), cv(eg, eg)))
    m0 = cv(_even(cv(m12, np.conj(m12)).real), _even(cv(m21, np.conj(m21)).real))
    e_m0 = cv(_even(cv(e12, e12)), _even(cv(e21, e21)))
    re_e, e_re_e = _odd_over_t(e.real, t0), _odd_over_t(e_e, t0)
    im_w, e_imw = _odd_over_t(w.imag, t0), _odd_over_t(e_w, t0)
    t02, tau4 = t0 * t0, tau ** 4
    gm, e_gm = cv(g0, m0), cv(e_g0, e_m0)
    p1, e_p1 = _lift1(2.0 * gm, t02), _lift1(2.0 * e_gm, t02)
    # 2 m0 g0' + g0 m0' = (g0 m0)' + m0 g0' (the product rule: one product fewer, also for the bounds)
    p2 = _add2(((2 + 4 * d) * t02) * gm, _lift1(_add2(_der(gm), cv(m0, _der(g0))), t02))
    e_p2 = _add2(((2 + 4 * d) * t02) * e_gm, _lift1(_add2(_der(e_gm), cv(e_m0, _der(e_g0))), t02))
    crit_re = -tau * _add2(cv(_der(re_e), g), -cv(re_e, _der(g)))
    e_cr = tau * _add2(cv(_der(e_re_e), e_g), cv(e_re_e, _der(e_g)))
    return ControllerPolys(t0, tau, d, g, e_g, re_e, e_re_e, _even(w.real), _even(e_w),
                           tau4 * cv(im_w, im_w), tau4 * cv(e_imw, e_imw), p1, e_p1, p2, e_p2,
                           _drop_top_noise(crit_re, e_cr))


def _lift1(c: Real, s: float) -> Real:
    """``(1 + s·w)·c(w)`` (ascending coefficients)."""
    out = np.empty(len(c) + 1, dtype=c.dtype)
    out[:-1] = c
    out[-1] = 0.0
    out[1:] += s * c
    return out


def _add2(a: Real, b: Real) -> Real:
    """``a + b`` for ascending coefficient arrays of different lengths."""
    if len(a) < len(b):
        a, b = b, a
    out = a.astype(np.result_type(a, b), copy=True)
    out[: len(b)] += b
    return out


def _shift(c: Real, s: float) -> Real:
    """``s·w·c(w)`` (ascending coefficients)."""
    out = np.empty(len(c) + 1, dtype=c.dtype)
    out[0] = 0.0
    np.multiply(c, s, out=out[1:])
    return out


def build_polys(ctrl: DiscreteController, b_m: float, b_s: float,
                base: ControllerPolys | None = None) -> SampledPolys:
    """The polynomials of the module docstring for ``ctrl`` on arms of damping ``b_m``, ``b_s`` (N·s/m).

    Parameters
    ----------
    ctrl : DiscreteController
    b_m, b_s : float
        Arm viscous dampings, N·s/m.
    base : ControllerPolys, optional
        :func:`controller_polys` of ``ctrl`` when the caller already has it (a box of corners).
    """
    cp = base if base is not None else controller_polys(ctrl)
    t0, tau = cp.t0, cp.tau
    cv = np.convolve
    g, e_g = cp.g, cp.e_g
    # --- 3a / 3b: A1 = b_m g - τ re_e, A2 = A1 + (b_s - b_m) g -----------------------------------
    a1 = _add2(b_m * g, -tau * cp.re_e)
    e_a1 = _add2(abs(b_m) * e_g, tau * cp.e_re_e)
    a2 = _add2(a1, (b_s - b_m) * g)
    e_a2 = _add2(e_a1, abs(b_s - b_m) * e_g)
    # --- 3c: S = 2 A1A2 t² - τ² Re W, Q_v = A1A2 (4 A1A2 t² - 4τ² Re W) - τ⁴ (Im W/t)² ---------------
    t02, tau2 = t0 * t0, tau * tau
    aa, e_aa = cv(a1, a2), cv(e_a1, e_a2)
    s = _add2(_shift(aa, 2.0 * t02), -tau2 * cp.re_w)
    e_s = _add2(_shift(e_aa, 2.0 * t02), tau2 * cp.e_rew)
    qv = _add2(cv(aa, _add2(_shift(aa, 4.0 * t02), -4.0 * tau2 * cp.re_w)), -cp.tau4_imw2)
    e_qv = _add2(cv(e_aa, _add2(_shift(e_aa, 4.0 * t02), 4.0 * tau2 * cp.e_rew)), cp.e_tau4_imw2)
    # η = S / (τ² (1+t²)^{2d+1} g0 √m0): its log-derivative times 2 S (1+t²) g0 m0 is S' P1 - S P2
    crit = _add2(cv(_der(s), cp.p1), -cv(s, cp.p2))
    e_crit = _add2(cv(_der(e_s), cp.e_p1), cv(e_s, cp.e_p2))
    den_dc = -4.0 * tau2 * aa[0] * cp.re_w[0]
    dc = float(qv[0] / den_dc) if den_dc > 0 and cp.re_w[0] < 0 else math.nan
    return SampledPolys(t0, a1, g, cp.crit_re, _drop_top_noise(crit, e_crit), _drop_top_noise(qv, e_qv), dc)
