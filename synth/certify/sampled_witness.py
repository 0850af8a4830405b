"""Witnesses for unstable sampled designs: passive terminations under which the exact ZOH loop grows.

The effective discrete two-port, its violations and Llewellyn's worst-case targets ``Z_w`` are in
:mod:`synth.certify.sampled_effective` (docs/theory.md §2b); they are re-exported here.

Construction (:func:`find_sampled_witness`).  First the near-closed form of
:mod:`synth.certify.sampled_foster`: for ``N = 1, 2, 3, 4, 6, 10`` tuned aliases, the worst angles
``θ*`` of the violations at the floor ``b/P_N``, the targets there, terminations (damper, ground
spring, rigid mass, ``N - 1`` branches) that realise them exactly, an eigenvalue on ``|z| = 1``
at ``θ*`` and a push outwards; a few milliseconds per design.  Only if that finds nothing, the
general search: (a) targets at ``θ*``; (b) lossless terminations (ground spring, rigid mass, one
or two branches — resonances near the aliases) whose exact ``S`` matches each target, by least
squares in log-parameters from many starts; (c) a joint least-squares solve of ``Δ(θ*) = 0``
over both terminations; (d) scaling one parameter by ``1 ± ε`` pushes the eigenvalue outside;
fallback: a Nelder–Mead maximisation of the spectral radius from ground springs tuned to the
first aliases.  Every witness is confirmed by the eigenvalues of the exact closed loop
(:func:`synth.certify.zoh.closed_loop_matrix`).  A random search over passive terminations, the
tests' oracle: :mod:`synth.certify.sampled_random`.
"""

from __future__ import annotations

import math
from typing import Any, Sequence

import numpy as np
from numpy.typing import NDArray

from synth.certify.sampled_effective import (alias_weight, effective_targets, effective_two_port, two_alias_weight,
                                             violations)
from synth.certify.sampled_foster import ascend, foster_witness
from synth.certify.zoh import UNSTABLE_TOL, Branch, Termination, dominant, pulse_transfer, spectral_radius

Array = NDArray[np.float64]

__all__ = ["effective_two_port", "two_alias_weight", "violations", "effective_targets", "realise", "characteristic",
           "construct_on_circle", "fast_witness", "find_sampled_witness"]

ALIAS_COUNTS = (1, 2, 3, 4, 6, 10)
"""Tuned aliases per arm tried by :func:`fast_witness`, in order (``N - 1`` branches)."""

WEAK = 1e-5
"""With ``improve``, a near-closed-form witness of radius below ``1 + WEAK`` also runs the general search."""

_LOG_BOX = {"mass": (1e-7, 1e3), "stiffness": (1e-3, 1e10), "damping": (1e-8, 1e4)}


# --------------------------------------------------------------------------------------------
# terminations from log-parameters

# a parameter vector is log([stiffness, mass, M1, K1, M2, K2]) for each arm; a value at the
# bottom of its box is treated as absent

_KEYS = ("stiffness", "mass", "mass", "stiffness", "mass", "stiffness")


def _term(lp: Sequence[float]) -> Termination:
    v = np.exp(np.asarray(lp, dtype=float))
    lo = [_LOG_BOX[k][0] * 1.0001 for k in _KEYS]
    v = [x if x > l else 0.0 for x, l in zip(v, lo)]
    br = tuple(Branch(v[i], v[i + 1]) for i in (2, 4) if v[i] > 0 and v[i + 1] > 0)
    return Termination(mass=v[1], stiffness=v[0], branches=br)


def _box() -> tuple[Array, Array]:
    lo = np.log([_LOG_BOX[k][0] for k in _KEYS])
    hi = np.log([_LOG_BOX[k][1] for k in _KEYS])
    return lo, hi


def _effective(m: float, b: float, term: Termination, period: float, theta: float) -> complex:
    """``Z_w = λ/S`` with ``S = -G T/(1 - e^{-jθ})`` from the exact pulse transfer."""
    g = complex(pulse_transfer(m, b, term, period, theta))
    lam = period ** 2 / (4 * math.sin(theta / 2) ** 2)
    return lam * (-(1 - np.exp(-1j * theta)) / period) / g


def _starts(m: float, period: float, theta: float) -> list[Array]:
    """Starting log-parameters: ground spring / branch resonances near the first aliases."""
    w0, w1, w2 = theta / period, (2 * math.pi - theta) / period, (2 * math.pi + theta) / period
    lo, _ = _box()
    out = []
    for kg_w in (0.5 * w0, w0, 1.5 * w0, 0.5 * (w0 + w1)):
        for mb, wr in ((m, 0.5 * (w0 + w1)), (0.3 * m, 0.5 * (w1 + w2)), (m, 1.2 * w0), (3 * m, 0.9 * w1)):
            v = np.array(lo, dtype=float)
            v[0] = math.log(m * kg_w ** 2)
            v[2], v[3] = math.log(mb), math.log(mb * wr ** 2)
            out.append(v)
            v2 = v.copy()
            v2[4], v2[5] = math.log(0.3 * mb), math.log(0.3 * mb * (1.7 * wr) ** 2)
            out.append(v2)
    return out


def realise(m: float, b: float, target: complex, period: float, theta: float,
            n_starts: int = 12) -> tuple[Array, float]:
    """Lossless log-parameters whose exact ``Z_w(θ)`` matches ``target``; ``(lp, relative residual)``.

    Parameters
    ----------
    m, b : float
        Arm mass (kg) and damping (N·s/m).
    target : complex
        The wanted ``Z_w``, N·s/m.
    period : float
        ``T``, s.
    theta : float
        ``z = e^{jθ}``, rad/sample, in ``(0, π)``.
    n_starts : int
        Starts of :func:`scipy.optimize.least_squares` tried, at most.
    """
    from scipy.optimize import least_squares

    lo, hi = _box()

    def res(lp: Array) -> Array:
        zw = _effective(m, b, _term(lp), period, theta)
        d = (zw - target) / abs(target)
        return np.array([d.real, d.imag])

    best, best_r = None, math.inf
    for x0 in _starts(m, period, theta)[:n_starts]:
        x0 = np.clip(x0, lo + 1e-6, hi - 1e-6)
        try:
            r = least_squares(res, x0, bounds=(lo, hi), xtol=1e-14, ftol=1e-14, gtol=1e-14, max_nfev=100)
        except (ValueError, np.linalg.LinAlgError):
            continue
        nr = float(np.linalg.norm(r.fun))
        if nr < best_r:
            best, best_r = r.x, nr
        if best_r < 1e-6:
            break
    return (best if best is not None else _starts(m, period, theta)[0]), best_r


# --------------------------------------------------------------------------------------------
# the loop at z = e^{jθ}


def characteristic(ctrl: Any, m_m: float, b_m: float, m_s: float, b_s: float, hand: Any, environment: Any,
                   theta: float) -> complex:
    """Normalised ``Δ(θ) = (Z_w,m - cK11)(Z_w,s - cK11) - P`` divided by the size of its terms.

    Parameters
    ----------
    ctrl : DiscreteController
    m_m, b_m, m_s, b_s : float
        Arm masses (kg) and viscous dampings (N·s/m).
    hand, environment : Termination or dict
    theta : float
        ``z = e^{jθ}``, rad/sample, in ``(0, π)``.
    """
    h, e = Termination.from_json(hand), Termination.from_json(environment)
    z11, z22, p, _ = effective_two_port(ctrl, b_m, b_s, np.array([theta]))
    wm = _effective(m_m, b_m, h, ctrl.period, theta)
    ws = _effective(m_s, b_s, e, ctrl.period, theta)
    a = (wm - b_m + z11[0]) * (ws - b_s + z22[0])
    return complex((a - p[0]) / (abs(a) + abs(p[0])))


def _radius(ctrl: Any, pl: tuple[float, float, float, float], x: Array) -> float:
    try:
        r = spectral_radius(ctrl, *pl, _term(x[:6]), _term(x[6:]))
    except (ValueError, np.linalg.LinAlgError, OverflowError):
        return 0.0
    return r if math.isfinite(r) else 0.0


def _maximise(ctrl: Any, pl: tuple[float, float, float, float], x0: Array, evals: int) -> tuple[Array, float]:
    """Nelder–Mead on ``-radius`` in the log box from ``x0``."""
    from scipy.optimize import minimize

    lo, hi = _box()
    lo2, hi2 = np.concatenate([lo, lo]), np.concatenate([hi, hi])
    active = x0 > lo2 + 1e-3                               # absent elements stay absent
    base = x0.copy()

    def f(y: Array) -> float:
        x = base.copy()
        x[active] = np.clip(y, lo2[active], hi2[active])
        return -_radius(ctrl, pl, x)

    r = minimize(f, x0[active], method="Nelder-Mead",
                 options={"maxfev": evals, "xatol": 1e-10, "fatol": 1e-14, "initial_simplex": None})
    x = base.copy()
    x[active] = np.clip(r.x, lo2[active], hi2[active])
    return x, _radius(ctrl, pl, x)


def _on_circle(ctrl: Any, pl: tuple[float, float, float, float], theta: float, x0: Array) -> tuple[Array, float]:
    """Step (c): least squares on ``Δ(θ) = 0`` over both terminations' active log-parameters."""
    from scipy.optimize import least_squares

    lo, hi = _box()
    lo2, hi2 = np.concatenate([lo, lo]), np.concatenate([hi, hi])
    active = x0 > lo2 + 1e-3
    base = x0.copy()

    def res(y: Array) -> Array:
        x = base.copy()
        x[active] = y
        d = characteristic(ctrl, *pl, _term(x[:6]), _term(x[6:]), theta)
        return np.array([d.real, d.imag])

    try:
        r = least_squares(res, np.clip(x0[active], lo2[active] + 1e-9, hi2[active] - 1e-9),
                          bounds=(lo2[active], hi2[active]), xtol=1e-15, ftol=1e-15, gtol=1e-15, max_nfev=300)
    except (ValueError, np.linalg.LinAlgError):
        return x0, math.inf
    x = base.copy()
    x[active] = r.x
    return x, float(np.linalg.norm(r.fun))


def _push(ctrl: Any, pl: tuple[float, float, float, float], x: Array, eps: float = 1e-3) -> tuple[Array, float]:
    """Step (d): scale each active parameter by ``(1 ± ε)``; the perturbation of largest radius."""
    lo, _ = _box()
    lo2 = np.concatenate([lo, lo])
    best, best_r = x, _radius(ctrl, pl, x)
    for i in np.flatnonzero(x > lo2 + 1e-3):
        for sgn in (1.0, -1.0):
            y = x.copy()
            y[i] += math.log1p(sgn * eps)
            r = _radius(ctrl, pl, y)
            if r > best_r:
                best, best_r = y, r
    return best, best_r


def construct_on_circle(ctrl: Any, m_m: float, b_m: float, m_s: float, b_s: float,
                        theta: float) -> list[tuple[Array, float]]:
    """Steps (a)–(c) at ``θ``: log-parameter vectors (hand ‖ environment) and their ``|Δ(θ)|``, best first.

    Parameters
    ----------
    ctrl : DiscreteController
    m_m, b_m, m_s, b_s : float
        Arm masses (kg) and viscous dampings (N·s/m).
    theta : float
        ``z = e^{jθ}``, rad/sample, in ``(0, π)``.
    """
    pl = (m_m, b_m, m_s, b_s)
    out = []
    for wm, ws in effective_targets(ctrl, b_m, b_s, theta):
        xm, _ = realise(m_m, b_m, wm, ctrl.period, theta)
        xs, _ = realise(m_s, b_s, ws, ctrl.period, theta)
        x, r = _on_circle(ctrl, pl, theta, np.concatenate([xm, xs]))
        out.append((x, r))
        if r < 1e-10:
            break
    out.sort(key=lambda c: c[1])
    return out


def _spread(thetas: Any, first: list[float], n: int) -> list[float]:
    """Up to ``n`` angles: ``first``, then ``thetas`` in order, at least 5 % apart."""
    out = list(first)
    for t in thetas:
        if len(out) >= n:
            break
        if all(abs(t - c) > 0.05 * max(c, 0.05) for c in out):
            out.append(float(t))
    return out


def fast_witness(ctrl: Any, m_m: float, b_m: float, m_s: float, b_s: float, theta_hint: float | None = None,
                 per_count: int = 3) -> tuple[Termination, Termination, float, float] | None:
    """The near-closed-form witness of :mod:`synth.certify.sampled_foster`: ``(hand, environment, radius, θ*)``.

    Parameters
    ----------
    ctrl : DiscreteController
    m_m, b_m, m_s, b_s : float
        Arm masses (kg) and dampings (N·s/m).
    theta_hint : float, optional
        A violating angle (rad/sample) tried first when the floor ``b/P_N`` violates there too.
    per_count : int
        Angles tried per alias count ``N`` (:data:`ALIAS_COUNTS`).

    Returns
    -------
    tuple or None
        The terminations, the exact closed-loop spectral radius (``> 1 + 1e-9``) and the angle
        the construction used; None when none of the constructions destabilises the loop.
    """
    for n_alias in ALIAS_COUNTS:
        ths, _ = violations(ctrl, b_m, b_s, n=2000, floor=True, n_alias=n_alias)
        if not ths.size:
            continue
        hint = []
        if theta_hint is not None and 0 < theta_hint < math.pi and \
                np.min(np.abs(ths - theta_hint)) < 0.01 * max(theta_hint, 0.05):
            hint = [float(theta_hint)]
        for th in _spread(ths, hint, per_count):
            f = 1.0 / float(alias_weight(th, n_alias))
            targets = effective_targets(ctrl, b_m * f, b_s * f, th, floor=False)
            w = foster_witness(ctrl, m_m, b_m, m_s, b_s, th, n_alias, targets)
            if w is not None:
                return w[0], w[1], w[2], th
    return None


def _slow_witness(ctrl: Any, pl: tuple[float, float, float, float], theta_hint: float | None,
                  ths: Array) -> tuple[Array, float, float] | None:
    """The general search (module docstring, (a)–(d) and the fallback) in log-parameters."""
    cand = [] if theta_hint is None else [float(theta_hint)]
    # worst points of the two-alias criterion, then of the exact one, spread out
    thf, _ = violations(ctrl, pl[1], pl[3], floor=True)
    cand = _spread(np.concatenate([thf[:1], ths, thf]), cand, 4)
    best: tuple[Array, float, float] | None = None
    for th in cand:
        for x, res in construct_on_circle(ctrl, *pl, th)[:2]:
            y, r = _push(ctrl, pl, x)     # confirmed below whatever the residual of (c) was
            if r > 1 + UNSTABLE_TOL and (best is None or r > best[1]):
                best = (y, r, th)
        if best is not None:
            return best
    for th in cand[:3]:   # fallback: maximise the radius from ground springs tuned to the aliases
        for x0 in _starts(pl[0], ctrl.period, th)[:4]:
            xs0 = _starts(pl[2], ctrl.period, th)[0]
            y, r = _maximise(ctrl, pl, np.concatenate([x0, xs0]), 600)
            if r > 1 + UNSTABLE_TOL and (best is None or r > best[1]):
                best = (y, r, th)
        if best is not None:
            return best
    return None


def find_sampled_witness(ctrl: Any, m_m: float, b_m: float, m_s: float, b_s: float,
                         theta_hint: float | None = None, improve: int = 400,
                         method: str = "auto") -> dict[str, Any] | None:
    """Passive hand and environment under which the exact ZOH loop has an eigenvalue outside ``|z| = 1``.

    Parameters
    ----------
    ctrl : DiscreteController
    m_m, b_m, m_s, b_s : float
        Arm masses (kg) and dampings (N·s/m).
    theta_hint : float, optional
        A violating angle ``θ*`` (rad/sample) from the criterion; otherwise the worst points of a
        θ grid of :func:`violations` are tried.
    improve : int
        Closed-loop evaluations spent increasing the growth rate after confirmation (0 = none):
        gradient rounds of :func:`synth.certify.sampled_foster.ascend` for the near-closed-form
        witness, Nelder–Mead for the general search (which also runs, and the stronger witness
        is kept, when the near-closed-form one has a radius below ``1 +`` :data:`WEAK`).
    method : {"auto", "general"}
        ``"general"``: the general search only (no near-closed form; the benchmark's baseline).

    Returns
    -------
    dict or None
        ``{"hand": {...}, "environment": {...}, "growth_rate_1_per_s", "frequency_rad_s", "radius",
        "theta_star"}``, confirmed by ``radius > 1 + 1e-9`` of the exact closed loop; None when no
        witness is confirmed (in particular when the criterion finds no violation).
    """
    pl = (m_m, b_m, m_s, b_s)
    ths, _ = violations(ctrl, b_m, b_s)
    if theta_hint is None and not ths.size:
        return None
    if method not in ("auto", "general"):
        raise ValueError(f"method must be 'auto' or 'general', got {method!r}")
    fast = fast_witness(ctrl, *pl, theta_hint) if method == "auto" else None
    h = e = None
    r, th = 0.0, math.nan
    if fast is not None:
        h, e, r, th = fast
        if improve > 0:
            up = ascend(ctrl, pl, h, e, th, rounds=max(1, improve // 25), goal=math.inf)
            if up is not None and up[2] > r:
                h, e, r = up
    # a weak near-closed-form witness (growth below 1e-5 per sample) is hard to see in a
    # simulation: when asked to improve, the general search may find a stronger one
    if fast is None or (improve > 0 and r < 1 + WEAK):
        slow = _slow_witness(ctrl, pl, theta_hint, ths)
        if slow is not None:
            y, r2, th2 = slow
            if improve > 0:
                y2, r3 = _maximise(ctrl, pl, y, improve)
                if r3 > r2:
                    y, r2 = y2, r3
            if r2 > r:
                h, e, r, th = _term(y[:6]), _term(y[6:]), r2, th2
    if h is None or e is None:
        return None
    d = dominant(ctrl, *pl, h, e)
    if not d["radius"] > 1 + UNSTABLE_TOL:     # confirm on the exact closed loop
        return None
    return {"hand": h.to_json(), "environment": e.to_json(), "growth_rate_1_per_s": d["growth_rate_1_per_s"],
            "frequency_rad_s": d["frequency_rad_s"], "radius": d["radius"], "theta_star": th}
