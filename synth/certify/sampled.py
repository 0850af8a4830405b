"""Exact absolute-stability certificate of the sampled controller (docs/theory.md §2b).

For the discrete controller ``f_cm = K12 x_s - K11 x_m``, ``f_cs = K21 x_m - K11 x_s`` on
ZOH-driven arms of viscous damping ``b_m``, ``b_s``, stable against every passive hand and
environment iff the estimator poles lie strictly inside the unit circle, ``k >= 0`` and for all
``θ ∈ (0, π]`` (``z = e^{jθ}``, ``T = 1/rate_hz``, ``λ = T²/(4 sin²(θ/2))``)

.. math::

    \\operatorname{Re} Z_{11} = b_m - \\tfrac{λ}{T}\\operatorname{Re}[K_{11}(1 - e^{-jθ})] \\ge 0,\\qquad
    \\operatorname{Re} Z_{22} = b_s - \\tfrac{λ}{T}\\operatorname{Re}[K_{11}(1 - e^{-jθ})] \\ge 0,

    P = λ^2 K_{12}K_{21}(1 - e^{-jθ})^2/T^2,\\quad a = 2\\operatorname{Re}Z_{11}\\operatorname{Re}Z_{22},\\quad
    Q = a^2 - 2a\\operatorname{Re}P - (\\operatorname{Im}P)^2 \\ge 0,

    η = (a - \\operatorname{Re}P)/|P|, \\qquad η - 1 = Q/(|P|(a - \\operatorname{Re}P + |P|)).

``(λ/T)(1 - e^{-jθ}) = (T/2)(1 + j\\cot(θ/2))``.  The certificate (:func:`certify_sampled`) finds
the extrema from the real roots of the polynomials of :mod:`synth.certify.sampled_polys` (in
``t = tan(θ/2)``, θ = π ↔ t = ∞), decides every condition by evaluating the definitions
above at those roots, at θ = π and in the DC limit, and never samples.
"""

from __future__ import annotations

import cmath
import math
from dataclasses import replace

import numpy as np
from numpy.typing import ArrayLike, NDArray

from synth.certify.checker import verdict_from
from synth.certify.verdict import SAMPLED_CLASS, TOL, Condition, Verdict
from synth.model.controller import DiscreteController
from synth.certify.sampled_polys import ControllerPolys, build_polys, controller_polys, positive_roots

Real = NDArray[np.float64]

__all__ = ["certify_sampled_corners", "CERTIFICATE_CLASS", "certify_sampled", "certify_sampled_box", "sampled_margins", "dense_theta_min"]

CERTIFICATE_CLASS = SAMPLED_CLASS
"""What the ``exact`` certificate of this module proves (the integrator adds it to Verdict)."""

_MU_GRID = np.linspace(0.0, 1.0, 120)
"""Unit grid, mapped per design to log-spaced θ for the (non-certifying) normalised margin μ."""


def sampled_margins(ctrl: DiscreteController, b_m: float, b_s: float,
                    theta: ArrayLike) -> tuple[Real, Real, Real, Real]:
    """The §2b quantities at ``theta`` (rad/sample, in ``(0, π]``), evaluated from ``ctrl.k_entries``.

    Parameters
    ----------
    ctrl : DiscreteController
    b_m, b_s : float
        Arm viscous dampings, N·s/m.
    theta : array_like, shape (n,) (any shape)

    Returns
    -------
    re_z11, re_z22 : ndarray, shape of ``theta``
        N·s/m.
    q_normalised : ndarray
        ``μ = Q/(a² + 2a|Re P|)`` (``-inf`` where ``a <= 0``).
    eta_minus_1 : ndarray
        ``η - 1 = Q/(|P|(a - Re P + |P|))`` where ``a > 0`` (no cancellation), else
        ``(a - Re P - |P|)/|P|``; ``±inf`` where ``P = 0``.
    """
    theta = np.asarray(theta, dtype=float)
    return _margins(ctrl, b_m, b_s, theta, ctrl.k_entries(theta))


def _margins(ctrl: DiscreteController, b_m: float, b_s: float, theta: Real,
             ks: tuple[NDArray[np.complex128], ...]) -> tuple[Real, Real, Real, Real]:
    """:func:`sampled_margins` from the values ``(K11, K12, K21)`` at ``theta``."""
    k11, k12, k21 = ks
    half = 0.5 * theta
    c = (0.5 / ctrl.rate_hz) * (1.0 + 1j * np.cos(half) / np.sin(half))   # (λ/T)(1 - e^{-jθ})
    ck = (c * k11).real
    r11 = b_m - ck
    r22 = b_s - ck
    p = c * c * k12 * k21
    a = 2.0 * r11 * r22
    ap = np.abs(p)
    with np.errstate(divide="ignore", invalid="ignore"):
        q = a * a - 2.0 * a * p.real - p.imag ** 2
        mu = np.where(a > 0, q / (a * a + 2.0 * a * np.abs(p.real)), -np.inf)
        m = np.where(a > 0, q / (ap * (a - p.real + ap)), (a - p.real - ap) / ap)
        m = np.where(ap == 0, np.where(a >= 0, np.inf, -np.inf), m)
    return r11, r22, mu, m


def dense_theta_min(ctrl: DiscreteController, b_m: float, b_s: float,
                    n: int = 200_000) -> tuple[float, float, float]:
    """Brute-force reference: ``(min μ, θ*, min(Re Z11, Re Z22))`` over ``n`` log-spaced θ.

    θ runs from ``1e-6·π`` to ``π``; the grid minimum of μ (the normalised 3c margin, same
    sign as ``η - 1``) is refined with bounded Brent iterations between its neighbours, and so is
    that of ``Re Z``.  Not a certificate (nothing is proved between points).

    Parameters
    ----------
    ctrl : DiscreteController
    b_m, b_s : float
        Arm viscous dampings, N·s/m.
    n : int
        Grid points.

    Returns
    -------
    mu_min : float
        ``-inf`` where ``a <= 0``.
    theta_star : float
        rad/sample, where ``mu_min`` is reached.
    re_min : float
        N·s/m.
    """
    from scipy.optimize import minimize_scalar

    th = np.pi * np.logspace(-6.0, 0.0, n)
    r11, r22, mu, _ = sampled_margins(ctrl, b_m, b_s, th)
    re = np.minimum(r11, r22)

    def refine(arr: Real, which: str) -> tuple[float, float]:
        j = int(np.argmin(arr))
        best = (float(arr[j]), float(th[j]))
        lo_j, hi_j = max(j - 1, 0), min(j + 1, n - 1)
        if j == 0 or not np.all(np.isfinite(arr[lo_j: hi_j + 1])):
            return best
        lo, hi = th[lo_j], th[hi_j]

        def f(x: float) -> float:
            r1, r2, u, _ = sampled_margins(ctrl, b_m, b_s, np.array([x]))
            return float(u[0] if which == "mu" else min(r1[0], r2[0]))

        res = minimize_scalar(f, bounds=(lo, hi), method="bounded", options={"xatol": 1e-12 * hi})
        return (float(res.fun), float(res.x)) if res.fun < best[0] else best

    mu_min, theta_star = refine(mu, "mu")
    return mu_min, theta_star, refine(re, "re")[0]


def _theta(t0: float, w: Real) -> Real:
    """θ = 2 arctan(t0 √w) (rad/sample), shape of ``w``."""
    return 2.0 * np.arctan(t0 * np.sqrt(w))


def _pole_radius(a: tuple[float, ...]) -> float:
    """Largest ``|z|`` among the poles of a filter of denominator ``a`` (ascending in ``z⁻¹``).

    The roots of ``a`` read in descending powers of ``z`` (:func:`synth.certify.sampled_polys.filter_poles`), in closed form
    for the first- and second-order Tustin denominators (Python floats: no array overhead).
    """
    a = list(a)
    while a and a[-1] == 0.0:
        a.pop()
    if len(a) <= 1:
        return 0.0
    if a[0] == 0.0:
        return math.inf                      # a pole at z = ∞ (filter_poles gives inf too)
    if len(a) == 2:
        return abs(-a[1] / a[0])
    if len(a) == 3:
        r = cmath.sqrt(complex(a[1] * a[1] - 4.0 * a[0] * a[2]))
        return max(abs((-a[1] + r) / (2 * a[0])), abs((-a[1] - r) / (2 * a[0])))
    return float(np.max(np.abs(np.roots(a))))


def _poles(ctrl: DiscreteController) -> Condition:
    """Conditions 1–2: estimator poles strictly inside |z| = 1 and ``k >= 0``."""
    worst = 0.0
    seen: list[tuple[float, ...]] = []
    for f in (ctrl.velocity, ctrl.acceleration, ctrl.damper):
        if f.a not in seen:                  # the damper is the velocity estimator (one filter)
            seen.append(f.a)
            worst = max(worst, _pole_radius(f.a))
    ok = ctrl.k >= 0 and worst < 1.0
    return Condition("poles", bool(ok), 1.0 if ok else 0.0, None)


def certify_sampled(ctrl: DiscreteController, b_m: float, b_s: float) -> Verdict:
    """Exact sampled-data certificate of one design on arms of damping ``b_m``, ``b_s`` (N·s/m).

    Candidates are the real positive roots of the critical-point polynomials of ``Re Z11`` and
    of η and of the 3c form ``Q`` (crossings ``η = 1``), plus θ = π and the DC limit (the sign of
    the low-order coefficient of ``Q``).  Every condition is decided by evaluating
    :func:`sampled_margins` there (and on a coarse θ grid whose values, being real values, can
    only reveal a failure).

    Parameters
    ----------
    ctrl : DiscreteController
    b_m, b_s : float
        Arm viscous dampings, N·s/m.

    Returns
    -------
    Verdict
        Filled as :func:`synth.certify.certify` does: ``certificate="exact"``, frequencies
        ``θ·rate_hz`` in rad/s, ``conditions = (poles, 3a, 3b, 3c)``; ``dc_margin`` is the DC limit
        of μ.  What it proves: :data:`CERTIFICATE_CLASS`.
    """
    return _certify(ctrl, b_m, b_s, _shared(ctrl))


def _shared(ctrl: DiscreteController) -> tuple[Condition, ControllerPolys, Real]:
    """What every damping corner of ``ctrl`` shares: conditions 1–2, the controller-only
    polynomials and the critical points θ of ``Re Z11`` (they do not depend on ``b_m``)."""
    cp = controller_polys(ctrl)
    return _poles(ctrl), cp, _theta(cp.t0, positive_roots(cp.crit_re))


def _certify(ctrl: DiscreteController, b_m: float, b_s: float,
             shared: tuple[Condition, ControllerPolys, Real]) -> Verdict:
    """:func:`certify_sampled` on the parts of :func:`_shared`."""
    rate = ctrl.rate_hz
    poles, cp, th_re = shared
    pl = build_polys(ctrl, b_m, b_s, base=cp)
    r_eta, r_q = positive_roots(pl.crit_eta), positive_roots(pl.qv)
    th_c = _theta(pl.t0, np.concatenate([r_eta, r_q]))
    th_eta, th_q = th_c[: r_eta.size], th_c[r_eta.size:]
    theta0 = min(ctrl.w0 / rate, 1.0)
    grid = np.exp(np.log(1e-4 * theta0) + _MU_GRID * (math.log(math.pi) - math.log(1e-4 * theta0)))
    cand = np.concatenate([th_eta, th_q])
    n_re, n_c = th_re.size, cand.size
    th_all = np.concatenate([th_re, cand, cand * (1 - 1e-4), np.minimum(cand * (1 + 1e-4), math.pi),
                             grid, [math.pi, 1e-7 * theta0]])
    r11, r22, mu, m = _margins(ctrl, b_m, b_s, th_all, ctrl.k_entries(th_all))
    # --- 3a / 3b: Re Z22 = Re Z11 + (b_s - b_m), so one minimiser serves both -------------------
    re_dc = float(pl.a1[0] / pl.g[0])
    i_grid = slice(n_re + 3 * n_c, n_re + 3 * n_c + grid.size + 1)       # grid and θ = π
    re_vals = np.concatenate([r11[:n_re], r11[i_grid], [re_dc]])
    re_th = np.concatenate([th_re, th_all[i_grid], [0.0]])
    j = int(np.argmin(re_vals))
    v11, w11 = float(re_vals[j]), float(re_th[j]) * rate
    v22 = v11 + (b_s - b_m)
    scale = max(b_m, b_s, abs(ctrl.b_c), 1e-12)
    c_a = Condition("3a", v11 >= -TOL * scale, v11, w11)
    c_b = Condition("3b", v22 >= -TOL * scale, v22, w11)
    a_pos = v11 > 0 and v22 > 0
    # --- 3c ----------------------------------------------------------------------------------
    mc = m[n_re: n_re + 3 * n_c].reshape(3, -1)
    m_grid, m_pi, m_tiny = m[i_grid][:-1], float(m[-2]), float(m[-1])
    if ctrl.k > 0 and math.isfinite(pl.dc_margin):
        dc_margin, eta_dc = pl.dc_margin, 1.0
    else:   # k = 0 (no DC pole of P) or a <= 0 at DC: the limit taken at a tiny θ
        dc_margin = float(mu[-1])
        eta_dc = 1.0 + m_tiny if ctrl.k <= 0 else 1.0
    lowest = float(mc[0].min()) if n_c else math.inf
    eta_c = mc[0][: th_eta.size]
    if th_eta.size:
        is_min = (eta_c <= mc[1][: th_eta.size] + 1e-12 * np.abs(eta_c)) & \
                 (eta_c <= mc[2][: th_eta.size] + 1e-12 * np.abs(eta_c))
    else:
        is_min = np.empty(0, dtype=bool)
    if is_min.any():
        i = int(np.flatnonzero(is_min)[np.argmin(eta_c[is_min])])
        min_eta, w_star = 1.0 + float(eta_c[i]), float(th_eta[i]) * rate
    else:
        min_eta, w_star = eta_dc, 0.0
    if lowest < -TOL and lowest < min_eta - 1.0:
        i = int(np.argmin(mc[0]))
        min_eta, w_star = 1.0 + float(mc[0][i]), float(cand[i]) * rate
    if 1.0 + m_pi < min_eta:
        min_eta, w_star = 1.0 + m_pi, math.pi * rate
    g_low = float(m_grid.min())
    if g_low < -TOL and g_low < min_eta - 1.0:       # a real value below 1 the roots missed
        i = int(np.argmin(m_grid))
        min_eta, w_star = 1.0 + g_low, float(grid[i]) * rate
    holds_c = a_pos and lowest >= -TOL and m_pi >= -TOL and dc_margin >= -TOL and g_low >= -TOL
    if a_pos and dc_margin < -TOL and min_eta >= 1.0 - TOL:
        min_eta, w_star = 1.0 + min(m_tiny, 0.0), 0.0
    c_c = Condition("3c", bool(holds_c), float(min_eta), w_star)
    mu_all = np.concatenate([mu[n_re: n_re + n_c], mu[i_grid]])
    th_mu = np.concatenate([cand, th_all[i_grid]])
    k_mu = int(np.argmin(mu_all))
    margin = (float(mu_all[k_mu]), float(th_mu[k_mu]) * rate)
    if poles.holds:     # the first failing condition is one of 3a-3c, named as verdict_from does
        return verdict_from((poles, c_a, c_b, c_c), min_eta, w_star, "exact", dc_margin, margin, CERTIFICATE_CLASS)
    verdict = verdict_from((c_a, c_b, c_c), min_eta, w_star, "exact", dc_margin, margin, CERTIFICATE_CLASS)
    return replace(verdict, absolutely_stable=False, binding="poles",
                   message="conditions 1-2 fail: k must be >= 0 and every estimator pole strictly inside |z| = 1",
                   conditions=(poles, *verdict.conditions))


def certify_sampled_corners(ctrl: DiscreteController, dampings: list[tuple[float, float]]) -> list[Verdict]:
    """The verdict of each ``(b_m, b_s)`` pair (N·s/m), in order, the controller's own terms
    computed once.

    Parameters
    ----------
    ctrl : DiscreteController
    dampings : list of (float, float)
        At least one pair.

    Returns
    -------
    list of Verdict
    """
    if not dampings:
        raise ValueError("dampings must list at least one (b_m, b_s) pair")
    shared = _shared(ctrl)
    return [_certify(ctrl, bm, bs, shared) for bm, bs in dampings]


def certify_sampled_box(ctrl: DiscreteController, dampings: list[tuple[float, float]]) -> Verdict:
    """Worst corner over ``(b_m, b_s)`` pairs (N·s/m): unstable if any corner is, else the smallest μ.

    The binding corner is named in ``corner`` as ``{"b_m": …, "b_s": …}`` when there are several
    (the arm masses do not enter the sampled criterion; the caller adds them).

    Parameters
    ----------
    ctrl : DiscreteController
    dampings : list of (float, float)
        The ``(b_m, b_s)`` corners, N·s/m; at least one.
    """
    verdicts = list(zip(certify_sampled_corners(ctrl, dampings), dampings))
    worst, (bm, bs) = min(verdicts, key=lambda vc: (vc[0].absolutely_stable, vc[0].margin))
    if len(dampings) > 1:
        worst = replace(worst, corner={"b_m": float(bm), "b_s": float(bs)})
    return worst
