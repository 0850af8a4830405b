"""The paper's hand-derived gain rules, their corrected form, and the exact boundary.

The paper (§6, eq. 14) keeps ``b'_m = b'_s = m'_m = 0`` and allows

.. math::

    m'_s \\le \\min\\left(m_s,\\; \\frac{k}{0.125\\,\\omega_0^2},\\; \\frac{b_m b_s}{1.3\\,k}\\right).

Its eq. 22 over-bounds ``|Im z12 z21|``: the maximum of ``2x/(1+x²)²`` is ``0.6495`` (at
``x = 1/√3``), so the corrected sufficient rule replaces 1.3 by 0.325 (docs/theory.md §3), and the
combined bound (eq. 15, printed wrongly as ``7.0√b_m·b_s``) is ``w0·m'_s ≤ 2.48 √(b_m b_s)``.
The exact boundary is what the certificate of the loop as it runs
(:func:`synth.certify.joint.certify_design`: the exact sampled-data criterion for a controller
with ``rate_hz``, the exact continuous one otherwise) finds by bisection on ``m_s_ff``;
:func:`delay_model_boundary` is the same bisection under the old half-period-delay model of a
sampled loop, kept only to show how much it over-states (it is not a stability proof for the
sampled controller, docs/theory.md §3).  "The paper" is Mahvash & Okamura [1]_.

References
----------
.. [1] M. Mahvash and A. M. Okamura, "Enhancing Transparency of a Position-Exchange
   Teleoperator," Second Joint EuroHaptics Conference and Symposium on Haptic Interfaces for
   Virtual Environment and Teleoperator Systems (World Haptics), 2007.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Callable

import numpy as np
from numpy.typing import NDArray

from synth.certify.checker import certify_box, margins
from synth.certify.joint import certify_design, controller_of
from synth.certify.roots import bounded_minimum
from synth.certify.sampled import sampled_margins
from synth.certify.sampled_effective import effective_two_port
from synth.certify.verdict import TOL
from synth.model.controller import DiscreteController
from synth.model.twoport import Gains, Plant, TwoPort
from synth.spec.problem import Controller

__all__ = ["IM_PEAK", "RE_PEAK", "RuleBounds", "paper_rule", "rule_bounds", "exact_boundary", "delay_model_boundary",
           "delay_model_comparison", "delay_model_hint", "sampled_hint"]

IM_PEAK = 0.6495190528383290
"""max over x >= 0 of 2x/(1+x²)², reached at x = 1/√3 (the paper's 1.3 is 2× this, doubled again)."""
RE_PEAK = 0.125
"""max over u >= 0 of u(1-u)/(1+u)², reached at u = 1/3 (eq. 21)."""


@dataclass(frozen=True)
class RuleBounds:
    """Upper limits on ``m_s_ff`` (kg) at a given k and w0.

    Attributes
    ----------
    paper : float
        Eq. 14 as printed: ``min(m_s, k/(0.125 w0²), b_m b_s/(1.3 k))``.
    corrected : float
        Eq. 14 with the corrected constant: ``min(m_s, k/(0.125 w0²), b_m b_s/(0.325 k))``.
    combined_paper : float
        The paper's eq. 15 read literally, ``7.0 √b_m b_s / w0``.
    combined_correct : float
        The true combination of eq. 14 over k, ``2.48 √(b_m b_s) / w0``.
    exact : float
        Largest ``m_s_ff`` the certificate of the loop as it runs certifies (others at zero),
        capped at ``4 m_s``.
    """

    paper: float
    corrected: float
    combined_paper: float
    combined_correct: float
    exact: float


def paper_rule(plant: Plant, k: float, w0: float) -> float:
    """``m_s_ff`` of the paper's rule (14), kg.

    Parameters
    ----------
    plant : Plant
    k : float
        Coupling stiffness, N/m.
    w0 : float
        Derivative-filter cut-off, rad/s.

    Returns
    -------
    float
        The slave inertia feed-forward, kg.
    """
    return min(plant.m_s, k / (RE_PEAK * w0 ** 2), plant.b_m * plant.b_s / (1.3 * k))


def rule_bounds(plants: list[Plant], k: float, w0: float, controller: Controller) -> RuleBounds:
    """All limits on ``m_s_ff`` for the worst plant of the box (lowest dampings).

    Parameters
    ----------
    plants : list of Plant
        Corners of the robot box.
    k : float
        N/m.
    w0 : float
        rad/s.
    controller : Controller
        The problem's ``controller`` block (sampled when it has ``rate_hz``).

    Returns
    -------
    RuleBounds
    """
    b_m = min(p.b_m for p in plants)
    b_s = min(p.b_s for p in plants)
    m_s = min(p.m_s for p in plants)
    worst = Plant(max(p.m_m for p in plants), b_m, m_s, b_s)
    paper = paper_rule(worst, k, w0)
    corrected = min(m_s, k / (RE_PEAK * w0 ** 2), b_m * b_s / (IM_PEAK / 2 * k))
    combined_paper = 7.0 * math.sqrt(b_m) * b_s / w0
    combined_correct = math.sqrt(b_m * b_s / (RE_PEAK * 1.3)) / w0     # eq. 14 as printed, maximised over k
    return RuleBounds(paper, corrected, combined_paper, combined_correct,
                      exact_boundary(plants, Gains(k=k, w0=w0), controller, "m_s_ff", hi=4 * max(m_s, 1e-6)))


def exact_boundary(plants: list[Plant], gains: Gains, controller: Controller, name: str, hi: float, lo: float = 0.0,
                   xtol: float = 1e-7) -> float:
    """Largest value of gain ``name`` in ``[lo, hi]`` that :func:`certify_design` certifies, by bisection.

    Returns ``lo`` when even ``lo`` is not certified (the caller checks), ``hi`` when all is.  For
    ``m_s_ff`` the bisection is told where 3c is expected to fail first (:func:`sampled_hint`,
    :func:`delay_model_hint` without ``rate_hz``): the plain bisection's answer in a few calls.

    Parameters
    ----------
    plants : list of Plant
    gains : Gains
    controller : Controller
        The problem's ``controller`` block: the exact sampled-data criterion with ``rate_hz``,
        the exact continuous certificate without.
    name : str
        The gain searched for.
    hi, lo : float
        Bracket of the search.
    xtol : float
        Absolute tolerance of the bisection (relative above 1).

    Returns
    -------
    float
    """
    hint = None
    if name == "m_s_ff":
        hint = ((lambda: sampled_hint(plants, gains, controller, hi)) if controller.rate_hz is not None
                else (lambda: delay_model_hint(plants, gains, 0.0, hi)))
    return _bisect(lambda x: certify_design(plants, gains.with_(**{name: x}), controller).absolutely_stable,
                   lo, hi, xtol, hint)


def delay_model_boundary(plants: list[Plant], gains: Gains, tau: float, name: str, hi: float, lo: float = 0.0,
                         xtol: float = 1e-7) -> float:
    """The same bisection under the continuous half-period-delay model ``e^{-sτ}`` of a sampled loop.

    Not a stability proof for the sampled controller (docs/theory.md §3); only the comparison
    ``solve`` prints uses it.  For ``m_s_ff`` the bisection is told where 3c is expected to fail
    first (:func:`delay_model_hint`), so it reaches the plain bisection's answer in a few calls
    of the certificate.

    Parameters
    ----------
    plants : list of Plant
    gains : Gains
    tau : float
        Delay of the model, s (``1/(2 rate_hz) + delay_s``).
    name : str
        The gain searched for.
    hi, lo : float
        Bracket of the search.
    xtol : float
        Absolute tolerance of the bisection (relative above 1).

    Returns
    -------
    float
    """
    hint = (lambda: delay_model_hint(plants, gains, tau, hi)) if name == "m_s_ff" else None
    return _bisect(lambda x: certify_box(plants, gains.with_(**{name: x}), tau).absolutely_stable, lo, hi, xtol,
                   hint)


def delay_model_hint(plants: list[Plant], gains: Gains, tau: float, hi: float) -> float | None:
    """Where the delay model's 3c is expected to fail first as ``m_s_ff`` grows from ``gains``'
    (:func:`_first_limit` on ``Z(jω)`` of :class:`~synth.model.twoport.TwoPort`): a point to ask
    the certificate about, not a verdict.

    Parameters
    ----------
    plants : list of Plant
    gains : Gains
        ``m_s_ff`` is the starting value.
    tau : float
        Delay of the model, s (0: the continuous controller).
    hi : float
        Upper end of the search.

    Returns
    -------
    float or None
        The expected boundary of ``m_s_ff``; None when no limit lies below ``hi``.
    """
    scale = max(gains.w0, 1.0 / tau) if tau > 0 else gains.w0
    w_lo, w_hi = 1e-4 * (min(gains.w0, 1.0 / tau) if tau > 0 else gains.w0), 64.0 * scale
    grid = np.union1d(np.logspace(math.log10(w_lo), math.log10(w_hi), 2000), np.arange(1, 8193) * (w_hi / 8192))

    def parts(plant: Plant, x: float, w: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.complex128]]:
        z11, z12, z21, z22 = TwoPort(plant, gains.with_(m_s_ff=x), tau).z(1j * w)
        return 2.0 * z11.real * z22.real, z12 * z21

    def excess(plant: Plant, x: float, w: float) -> float:
        return float(margins(TwoPort(plant, gains.with_(m_s_ff=x), tau), np.array([w]))[2][0]) + TOL

    return _first_limit(plants, parts, excess, grid, gains.m_s_ff, hi)


def sampled_hint(plants: list[Plant], gains: Gains, controller: Controller, hi: float) -> float | None:
    """:func:`delay_model_hint` for the exact sampled-data criterion: the same quadratic on the
    effective discrete two-port (:func:`~synth.certify.sampled_effective.effective_two_port`, where
    ``m_s_ff`` enters ``K21`` alone and linearly), over ``θ ∈ (0, π]``.

    Parameters
    ----------
    plants : list of Plant
        Only their ``(b_m, b_s)`` pairs matter.
    gains : Gains
    controller : Controller
        With ``rate_hz``.
    hi : float
        Upper end of the search.

    Returns
    -------
    float or None
    """
    theta0 = min(gains.w0 / float(controller.rate_hz), 1.0)
    grid = np.union1d(np.logspace(math.log10(1e-4 * theta0), math.log10(math.pi), 2000),
                      np.arange(1, 4097) * (math.pi / 4096))
    ctrls: dict[float, DiscreteController] = {}

    def ctrl(x: float) -> DiscreteController:
        if x not in ctrls:
            ctrls[x] = controller_of(gains.with_(m_s_ff=x), controller)  # type: ignore[assignment]
        return ctrls[x]

    def parts(plant: Plant, x: float, th: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.complex128]]:
        z11, z22, p, _ = effective_two_port(ctrl(x), plant.b_m, plant.b_s, th)
        return 2.0 * z11.real * z22.real, p

    def excess(plant: Plant, x: float, th: float) -> float:
        return float(sampled_margins(ctrl(x), plant.b_m, plant.b_s, np.array([th]))[3][0]) + TOL

    corners = list({(p.b_m, p.b_s): p for p in plants}.values())
    return _first_limit(corners, parts, excess, grid, gains.m_s_ff, hi)


def _first_limit(plants: list[Plant], parts: Callable[..., Any], excess: Callable[[Plant, float, float], float],
                 grid: NDArray[np.float64], base: float, hi: float) -> float | None:
    """The smallest ``m_s_ff >= base`` where 3c fails at some frequency, expected.

    ``m_s_ff`` enters ``z21`` alone and linearly, so ``p = z12 z21 = p0 + x p1`` with ``a`` fixed
    (``parts(plant, x, w) -> (a, p)``), and at each frequency 3c's form ``a² - 2a Re p - (Im p)²``
    is a concave quadratic in ``x`` whose positive root is that frequency's limit.  The smallest
    limit on ``grid``, polished between its neighbours, then one secant step onto the
    certificate's threshold ``η - 1 = -TOL`` there (``excess(plant, x, w)``: ``η - 1 + TOL``).
    None when 3c already fails at ``base`` somewhere (the certificate will say so at once) or no
    limit lies below ``hi``.
    """
    def limit(plant: Plant, w: NDArray[np.float64]) -> NDArray[np.float64]:
        a, p0 = parts(plant, base, w)
        p1 = parts(plant, base + 1.0, w)[1] - p0
        c = a * a - 2.0 * a * p0.real - p0.imag ** 2             # the form is c - b·x - q·x²
        b = 2.0 * (a * p1.real + p0.imag * p1.imag)
        q = p1.imag ** 2
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            d = np.sqrt(b * b + 4.0 * q * c)
            x = np.where(b >= 0, 2.0 * c / (b + d), (d - b) / (2.0 * q))
        fails = (a <= 0) | (c < -1e-6 * (a * a + 2.0 * a * np.abs(p0.real)))     # at base already
        return np.where(fails, 0.0, np.where((c >= 0) & np.isfinite(x) & (x >= 0), x, np.inf))

    best, at = math.inf, None
    for plant in plants:
        xs = limit(plant, grid)
        j = int(np.argmin(xs))
        if not math.isfinite(xs[j]):
            continue
        w, x = float(grid[j]), float(xs[j])
        if 0 < j < len(grid) - 1:
            w, x = bounded_minimum(lambda v: float(limit(plant, np.array([v]))[0]), grid[j - 1], grid[j + 1],
                                   1e-8 * grid[j + 1])
        if x < best:
            best, at = x, (plant, w)
    if at is None or best <= 0.0 or base + best >= hi:
        return None
    plant, w = at
    x0 = base + best
    dx = 1e-6 * max(abs(x0), 1e-12)
    e0, e1 = excess(plant, x0, w), excess(plant, x0 + dx, w)
    return x0 - e0 * dx / (e1 - e0) if e1 != e0 and math.isfinite(e0 + e1) else x0


def _bisect(ok: Callable[[float], bool], lo: float, hi: float, xtol: float,
            hint: Callable[[], float | None] | None = None) -> float:
    """Largest ``x`` in ``[lo, hi]`` with ``ok(x)`` (``ok`` monotone: true below, false above).

    The answer of the plain bisection to ``xtol`` (``hi`` when ``ok(hi)``, ``lo`` unless ``ok(lo)``,
    else every midpoint asked: what it does without a hint).  A ``hint`` (where the boundary is expected, or None) has ``ok``
    asked just below and just above it first, and no point is asked whose answer follows, ``ok``
    being monotone, from one already known: the same answer from a few calls instead of ~27 when
    the hint is good, at most two more when it is not.
    """
    yes, no = -math.inf, math.inf         # the largest point known true, the smallest known false

    def ask(x: float) -> bool:
        nonlocal yes, no
        if x <= yes or x >= no:
            return x <= yes
        if ok(x):
            yes = x
            return True
        no = x
        return False

    guess = hint() if hint is not None else None
    if guess is not None and math.isfinite(guess):
        eps = 0.25 * xtol * max(1.0, abs(guess))
        for x in (guess - eps, guess + eps):
            if lo < x < hi:
                ask(x)
    if ask(hi):
        return hi
    if not ask(lo):
        return lo
    while hi - lo > xtol * max(1.0, abs(hi)):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if ask(mid) else (lo, mid)
    return lo


def delay_model_comparison(plants: list[Plant], controller: Controller, k: float, w0: float,
                           exact: float | None = None) -> dict[str, Any] | None:
    """How much ``m_s_ff`` the old half-period-delay model would allow beside the exact sampled criterion.

    At ``k`` and ``w0`` (other feed-forward and ``b_c`` zero, as for the rule limits), the
    largest certified ``m_s_ff`` by bisection under :func:`certify_design` and under the
    continuous model with delay ``τ = 1/(2 rate_hz) + delay_s`` (docs/theory.md §3).

    Parameters
    ----------
    plants : list of Plant
        Corners of the robot box.
    controller : Controller
        The problem's ``controller`` block.
    k, w0 : float
        N/m, rad/s.
    exact : float, optional
        The sampled boundary when already known (:attr:`RuleBounds.exact`).

    Returns
    -------
    dict or None
        ``k``, ``w0``, ``tau_s``, ``m_s_ff_sampled_kg``, ``m_s_ff_delay_model_kg``, ``ratio``
        (delay model over sampled; null when the sampled loop allows none) and a ``message``
        sentence; None for a continuous controller (or ``w0`` outside ``(0, π·rate_hz)``).
    """
    c = controller
    if c.rate_hz is None or not 0.0 < w0 < math.pi * c.rate_hz:
        return None
    hi = 4 * max(min(p.m_s for p in plants), 1e-6)
    ref = Gains(k=k, w0=w0)
    sampled = exact if exact is not None else exact_boundary(plants, ref, c, "m_s_ff", hi=hi)
    model = delay_model_boundary(plants, ref, c.tau, "m_s_ff", hi=hi)
    ratio = model / sampled if sampled > 0 else math.inf
    head = f"the sampled loop limits m_s_ff to {sampled:.3g} kg at k = {k:.0f} N/m, w0 = {w0:.0f} rad/s; "
    if model > sampled * (1 + 1e-3):
        times = f"{ratio:.1f}× more" if math.isfinite(ratio) else "some, where the sampled loop allows none"
        msg = head + (f"the half-period-delay model would allow {model:.3g} kg ({times}) — it is not a stability "
                      f"proof for the sampled controller")
    else:
        msg = head + f"the half-period-delay model allows {model:.3g} kg (it is not a stability proof for the sampled controller)"
    return {"k": k, "w0": w0, "tau_s": c.tau, "m_s_ff_sampled_kg": sampled, "m_s_ff_delay_model_kg": model,
            "ratio": ratio if math.isfinite(ratio) else None, "message": msg}
