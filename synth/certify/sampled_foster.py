"""Near-closed-form witnesses for unstable sampled designs: alias-tuned Foster terminations.

Notation of :mod:`synth.certify.sampled_witness` (docs/theory.md §2b): an arm ``Z_a = m s + b + z``
driven by held forces has ``S/λ = 1/Z_w = Σ_n p_n / Z_a(jω_n)`` with ``ω_n = (θ + 2πn)/T`` and
weights ``p_n = 4\\sin^2(θ/2)/(θ + 2πn)^2`` summing to 1.

**Realisation** (:func:`realise_foster`).  Take the ``N`` aliases of smallest ``|ω_n|`` (weight
``P_N = Σ p_n``) and a termination with a damper ``B`` whose reactance puts the arm's total
reactance at the same value ``Y`` on all of them: ``Z_a(jω_n) = b + B + jY``.  Then

.. math::

    \\frac{1}{Z_w} = \\frac{P_N}{b + B + jY} + τ, \\qquad τ = \\sum_{\\text{other } n} \\frac{p_n}{Z_a(jω_n)},

so a target ``Z_w = W`` needs ``b + B + jY = P_N/(1/W - τ)``: ``B ≥ 0`` whenever
``Re W ≥ b/P_N`` (up to the small tail ``τ``).  The reactance conditions are linear in the
element values once the resonances are fixed: ``X(ν) = Mν - K/ν + Σ_i M_i ν/(1 - ν²/ω_i²)``
(rigid mass ``M``, ground spring ``K``, branch ``i`` a mass ``M_i`` on a spring ``M_i ω_i²``
resonating between two consecutive aliases) must equal ``s_n Y - mν_n`` at ``ν_n = |ω_n|``
(``s_n`` the sign of ``ω_n``), a small non-negative least-squares problem.  The tail ``τ`` is taken
from the exact pulse transfer (:func:`synth.certify.zoh.pulse_transfer`) and the two steps
repeated until the exact ``Z_w`` equals ``W``.

**Witness** (:func:`foster_witness`).  Llewellyn's worst case at a violating ``θ*`` with the
dampings raised to ``b/P_N`` (:func:`synth.certify.sampled_witness.effective_targets`) gives
targets for both arms with ``Δ(θ*) = 0``: their realisations put an eigenvalue of the exact loop
on ``|z| = 1`` at ``θ*``.  Every element of both terminations is then scaled by ``1 ± ε`` and the
perturbation of largest spectral radius, computed for all of them in one stacked eigenvalue call
(:func:`synth.certify.zoh_batch.batch_spectral_radius`), is kept when it exceeds ``1 + 1e-9``;
failing that, the dampers are scaled down (:data:`DAMPER_SCALES`; with several tuned aliases the
eigenvalue sits in a cluster of nearly lossless modes and moves little per element), and last
a few gradient rounds (:func:`ascend`).
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from synth.certify.sampled_effective import alias_orders
from synth.certify.zoh import UNSTABLE_TOL, Branch, Termination, pulse_transfer
from synth.certify.zoh_batch import batch_eigenvalues, batch_spectral_radius

Array = NDArray[np.float64]

DAMPER_SCALES = (1.0, 0.5, 0.1, 0.0)
"""Factors on the two terminations' dampers tried (all combinations) when ``1 ± ε`` does not push out."""

__all__ = ["realise_foster", "perturbations", "ascend", "foster_witness"]


def _effective(m: float, b: float, term: Termination, period: float, theta: float) -> complex:
    """Exact ``1/Z_w = S/λ`` of an arm with ``term`` at ``θ``."""
    g = complex(pulse_transfer(m, b, term, period, theta))
    lam = period ** 2 / (4 * math.sin(theta / 2) ** 2)
    return complex(-g * period / ((1 - np.exp(-1j * theta)) * lam))


def _reactance_fit(m: float, nu: Array, sgn: Array, y: float) -> tuple[Array, Array] | None:
    """Non-negative ``[M, K, M_1, …]`` and the resonances ``ω_i`` with ``X_a(ν_n) = s_n Y`` (None if not met)."""
    from scipy.optimize import nnls

    order = np.argsort(nu)
    nu_s = nu[order]
    wr = np.sqrt(nu_s[:-1] * nu_s[1:])                         # one resonance between neighbours
    cols = [nu, -1.0 / nu] + [nu / (1.0 - (nu / w) ** 2) for w in wr]
    A = np.stack(cols, axis=1)
    rhs = sgn * y - m * nu
    scale = np.abs(A).max(axis=0)
    x, _ = nnls(A / scale, rhs, maxiter=200)
    x = x / scale
    if np.max(np.abs(A @ x - rhs)) > 1e-9 * (np.abs(rhs).max() + m * nu.max()):
        return None
    return x, wr


def realise_foster(m: float, b: float, target: complex, period: float, theta: float, n_alias: int,
                   iterations: int = 30) -> Termination | None:
    """A passive termination whose exact effective impedance ``Z_w(θ)`` is ``target`` (module docstring).

    Parameters
    ----------
    m, b : float
        Arm mass (kg) and damping (N·s/m).
    target : complex
        The wanted ``Z_w``, N·s/m (``Re ≥ b/P_N`` is needed).
    period : float
        ``T``, s.
    theta : float
        rad/sample, in ``(0, π)``.
    n_alias : int
        ``N``: the aliases whose reactance is tuned (``N - 1`` branches).
    iterations : int
        Updates of the tail ``τ`` at most.

    Returns
    -------
    Termination or None
        None when no termination of this form reaches the target to 1e-5 relative (``B < 0``
        or no fit).
    """
    ns = alias_orders(n_alias)
    w = np.array([(theta + 2 * math.pi * n) / period for n in ns])
    p = 4 * math.sin(theta / 2) ** 2 / (w * period) ** 2
    big_p = float(p.sum())
    u = 1.0 / complex(target)
    tail = 0j
    best: tuple[float, Termination | None] = (math.inf, None)
    for _ in range(iterations):
        zt = big_p / (u - tail)
        damp, y = zt.real - b, zt.imag
        if damp < -1e-12 * max(b, abs(zt)):
            break
        fit = _reactance_fit(m, np.abs(w), np.sign(w), y)
        if fit is None:
            break
        x, wr = fit
        try:
            term = Termination(float(x[0]), max(float(damp), 0.0), float(x[1]),
                               tuple(Branch(float(mi), float(mi * wi * wi)) for mi, wi in zip(x[2:], wr) if mi > 0))
        except ValueError:
            break
        got = _effective(m, b, term, period, theta)
        if not np.isfinite(got):
            break
        err = abs(got - u) / abs(u)
        if err < best[0]:
            best = (err, term)
        if err <= 1e-12:
            break
        tail = got - complex(np.sum(p / (m * 1j * w + b + term.z(1j * w))))
    # near a lightly damped resonance the exact pulse transfer itself carries ~1e-7 of round-off;
    # the caller confirms on the exact closed loop anyway
    return best[1] if best[0] <= 1e-5 else None


def _values(t: Termination) -> list[float]:
    return [t.mass, t.damping, t.stiffness] + [v for x in t.branches for v in (x.mass, x.stiffness)]


def _rebuild(t: Termination, vals: Array) -> Termination:
    br = tuple(Branch(float(vals[3 + 2 * j]), float(vals[4 + 2 * j])) for j in range(len(t.branches)))
    return Termination(float(vals[0]), float(vals[1]), float(vals[2]), br)


def _eigs(ctrl: Any, pl: tuple[float, float, float, float], pairs: list[tuple[Termination, Termination]]) -> Array:
    """Eigenvalues ``(len(pairs), n)`` of the exact loops (one branch layout); non-finite rows → NaN."""
    return batch_eigenvalues(ctrl, *pl, pairs)


def ascend(ctrl: Any, pl: tuple[float, float, float, float], hand: Termination, environment: Termination,
           theta: float, rounds: int = 8, delta: float = 1e-6, goal: float = 1 + UNSTABLE_TOL
           ) -> tuple[Termination, Termination, float] | None:
    """Push the closed-loop eigenvalue nearest ``e^{jθ}`` outwards: gradient steps in the log element values.

    Each round takes central differences of that eigenvalue's modulus (step ``delta`` in every
    log value of both terminations) and tries steps along the gradient sized to raise the modulus
    by 1e-8 … 1 (first order; log steps at most 2), all in one stacked eigenvalue call; it
    stops as soon as a candidate's spectral radius exceeds ``goal`` and otherwise moves to the
    candidate where that eigenvalue is largest.

    Parameters
    ----------
    ctrl : DiscreteController
    pl : (m_m, b_m, m_s, b_s)
        Arm masses (kg) and dampings (N·s/m).
    hand, environment : Termination
        Passive terminations with an eigenvalue near ``e^{jθ}`` (e.g. on the circle).
    theta : float
        rad/sample.
    rounds : int
        Gradient rounds at most.
    delta : float
        Finite-difference step in the log values.
    goal : float
        Spectral radius at which to stop (``inf``: spend all rounds, to raise the growth rate).

    Returns
    -------
    (hand, environment, radius) or None
        The candidate of largest spectral radius seen, if it exceeds ``1 + 1e-9``.
    """
    vh, ve = np.array(_values(hand)), np.array(_values(environment))
    v = np.concatenate([vh, ve])
    act = np.flatnonzero(v > 0)
    nh = vh.size

    def pair(vals: Array) -> tuple[Termination, Termination]:
        return _rebuild(hand, vals[:nh]), _rebuild(environment, vals[nh:])

    ev0 = _eigs(ctrl, pl, [pair(v)])[0]
    if not np.all(np.isfinite(ev0)):
        return None
    lam = ev0[int(np.argmin(np.abs(ev0 - np.exp(1j * theta))))]
    x = np.log(v[act])
    gains = 10.0 ** np.arange(-8, 1)
    best: tuple[Termination, Termination, float] | None = None
    for _ in range(rounds):
        xs = [x] + [x + d * e for e in np.eye(act.size) for d in (delta, -delta)]
        ev = _eigs(ctrl, pl, [pair(_put(v, act, y)) for y in xs])
        if not np.all(np.isfinite(ev)):
            break
        tr = np.abs(ev[np.arange(len(xs)), np.argmin(np.abs(ev - lam), axis=1)])
        g = (tr[1::2] - tr[2::2]) / (2 * delta)
        gn = float(np.linalg.norm(g))
        if not gn > 0:
            break
        steps = [x + min(gg / gn, 2.0) * g / gn for gg in gains]
        cand = [pair(_put(v, act, y)) for y in steps]
        ev = _eigs(ctrl, pl, cand)
        fin = np.all(np.isfinite(ev), axis=1)
        rad = np.where(fin, np.max(np.abs(np.nan_to_num(ev)), axis=1), 0.0)
        i = int(np.argmax(rad))
        if rad[i] > 1 + UNSTABLE_TOL and (best is None or rad[i] > best[2]):
            best = (cand[i][0], cand[i][1], float(rad[i]))
        if best is not None and best[2] > goal:
            break
        near = np.where(fin, np.abs(ev[np.arange(len(steps)), np.argmin(np.abs(np.nan_to_num(ev) - lam), axis=1)]), 0.0)
        j = int(np.argmax(near))
        if not near[j] > tr[0]:
            break
        x, lam = steps[j], ev[j][int(np.argmin(np.abs(ev[j] - lam)))]
    return best


def _put(v: Array, act: Array, logs: Array) -> Array:
    out = v.copy()
    out[act] = np.exp(logs)
    return out


def perturbations(term: Termination, eps: float) -> list[Termination]:
    """``term`` with each non-zero element value scaled by ``1 + ε`` and by ``1 - ε`` in turn.

    Parameters
    ----------
    term : Termination
    eps : float
        Relative step, e.g. 1e-3.
    """
    vals = [term.mass, term.damping, term.stiffness] + [v for x in term.branches for v in (x.mass, x.stiffness)]
    out = []
    for i, v in enumerate(vals):
        if v <= 0:
            continue
        for f in (1 + eps, 1 - eps):
            nv = list(vals)
            nv[i] = v * f
            br = tuple(Branch(nv[3 + 2 * j], nv[4 + 2 * j]) for j in range(len(term.branches)))
            out.append(Termination(nv[0], nv[1], nv[2], br))
    return out


def foster_witness(ctrl: Any, m_m: float, b_m: float, m_s: float, b_s: float, theta: float, n_alias: int,
                   targets: list[tuple[complex, complex]], eps: tuple[float, ...] = (1e-3, 1e-2)
                   ) -> tuple[Termination, Termination, float] | None:
    """Hand and environment with exact closed-loop radius ``> 1 + 1e-9`` built at ``θ`` (module docstring).

    Parameters
    ----------
    ctrl : DiscreteController
    m_m, b_m, m_s, b_s : float
        Arm masses (kg) and dampings (N·s/m).
    theta : float
        A violating angle, rad/sample, in ``(0, π)``.
    n_alias : int
        Aliases tuned per arm.
    targets : list of (complex, complex)
        Target ``(Z_w,m, Z_w,s)`` pairs with ``Δ(θ) = 0``, e.g.
        ``effective_targets(ctrl, b_m/P_N, b_s/P_N, θ, floor=False)``.
    eps : tuple of float
        Relative perturbation sizes tried in turn.

    Returns
    -------
    (hand, environment, radius) or None
    """
    for wm, ws in targets:
        h = realise_foster(m_m, b_m, wm, ctrl.period, theta, n_alias)
        if h is None:
            continue
        e = realise_foster(m_s, b_s, ws, ctrl.period, theta, n_alias)
        if e is None:
            continue
        for ep in eps:
            pairs = [(h, e)] + [(x, e) for x in perturbations(h, ep)] + [(h, x) for x in perturbations(e, ep)]
            r = batch_spectral_radius(ctrl, m_m, b_m, m_s, b_s, pairs)
            r = np.where(np.isfinite(r), r, 0.0)
            i = int(np.argmax(r))
            if r[i] > 1 + UNSTABLE_TOL:
                return pairs[i][0], pairs[i][1], float(r[i])
        # alias clusters of nearly lossless modes move little per element: take the dampers out
        pairs = [(replace(h, damping=h.damping * fh), replace(e, damping=e.damping * fe))
                 for fh in DAMPER_SCALES for fe in DAMPER_SCALES]
        r = batch_spectral_radius(ctrl, m_m, b_m, m_s, b_s, pairs)
        r = np.where(np.isfinite(r), r, 0.0)
        i = int(np.argmax(r))
        if r[i] > 1 + UNSTABLE_TOL:
            return pairs[i][0], pairs[i][1], float(r[i])
        w = ascend(ctrl, (m_m, b_m, m_s, b_s), h, e, theta, rounds=4)
        if w is not None:
            return w
    return None
