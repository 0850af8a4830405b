"""How far certified gains are from losing their certificate, in physical units.

For a joint and gains that :func:`synth.certify.joint.certify_design` certifies over the robot
box, :func:`design_margins` finds with that same certificate

* the lowest damping of each arm (N·s/m) at which the gains stay certified, the other arm at its
  least-damped value in the box (also as percent below the stated nominal damping);
* how many more whole samples of loop delay they tolerate (sampled controllers), capped at
  :data:`DELAY_CAP`;
* for each nonzero gain among ``k, m_m_ff, b_m_ff, m_s_ff, b_s_ff, b_c``, the largest factor
  ``>= 1`` it may be multiplied by, capped at :data:`FACTOR_CAP`.

Extra arm damping is a passive element in series with the hand or the environment (it acts on
the same velocity), so a design certified at the least-damped corner is certified at every more
damped one: the bisections need only that corner, and the certified set of a damping is an
interval.  Bisection stops at relative width :data:`REL_TOL`, which keeps each margin within
``1e-2`` relative of its true boundary on the certified side.

For a sampled controller the §2b quantities give the boundaries almost in closed form: 3c reads
``2 Re Z11 Re Z22 >= Re P + |P|`` with ``Re Z11 = b_m - ck(θ)``, ``Re Z22 = b_s - ck(θ)``, so
the lowest master damping is ``sup_θ [ck + (Re P + |P|)/(2 Re Z22)]`` (and symmetrically for
the slave), and the entries ``K11, K12, K21`` are affine in each gain.  Each boundary is located
that way on a dense θ grid and then proved by the certificate just inside (certified) and just
outside (not certified), two calls instead of a bisection; bisection remains the fallback
whenever that proof does not come out.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from synth.certify.joint import certify_design, controller_of
from synth.model.controller import DiscreteController
from synth.model.twoport import Gains, Plant, joint_gains, plants
from synth.spec.problem import Joint

__all__ = ["DELAY_CAP", "FACTOR_CAP", "MARGIN_GAINS", "REL_TOL", "Margins", "design_margins"]

REL_TOL = 2e-3
"""Relative width at which a bisection stops."""
FACTOR_CAP = 10.0
"""Largest gain factor searched; a factor at the cap means "at least this"."""
DELAY_CAP = 50
"""Most extra whole samples of delay searched."""
MARGIN_GAINS: tuple[str, ...] = ("k", "m_m_ff", "b_m_ff", "m_s_ff", "b_s_ff", "b_c")
"""The gains a factor is searched for (when nonzero)."""


@dataclass(frozen=True)
class Margins:
    """What certified gains tolerate, SI units.

    Attributes
    ----------
    certified : bool
        The gains are certified over the robot box (otherwise every margin is NaN / empty).
    master_damping_nominal, slave_damping_nominal : float
        The stated (centre) damping of each arm, N·s/m.
    master_damping_min, slave_damping_min : float
        Lowest damping of that arm at which the gains stay certified, the other arm at its
        least-damped value in the box, N·s/m.
    master_damping_percent, slave_damping_percent : float
        ``100·(min/nominal − 1)``: negative when the design survives less damping than stated.
    extra_delay_samples : int or None
        Extra whole samples of delay beyond the stated ones (sampled controllers; None when
        continuous), at most :data:`DELAY_CAP`.
    extra_delay_s : float or None
        The same in seconds.
    gain_factors : dict of str to float
        Largest factor ``>= 1`` per nonzero gain, at most :data:`FACTOR_CAP`.
    calls : int
        Certificate evaluations spent.
    """

    certified: bool
    master_damping_nominal: float = math.nan
    master_damping_min: float = math.nan
    master_damping_percent: float = math.nan
    slave_damping_nominal: float = math.nan
    slave_damping_min: float = math.nan
    slave_damping_percent: float = math.nan
    extra_delay_samples: int | None = None
    extra_delay_s: float | None = None
    gain_factors: dict[str, float] = field(default_factory=dict)
    calls: int = 0

    def to_json(self) -> dict[str, Any]:
        """JSON-ready mapping (the ``margins`` block of a joint in result.json; NaN → None)."""
        return {k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in asdict(self).items()}

    def sentence(self) -> str:
        """The margins as one line, e.g. ``these gains stay absolutely stable while master
        damping ≥ 0.61 N·s/m (−39 %), …, k × 1.3``."""
        if not self.certified:
            return "these gains are not certified: no margins"
        parts = [f"{arm} damping ≥ {lo:.3g} N·s/m ({_signed(pct)} %)" for arm, lo, pct in
                 (("master", self.master_damping_min, self.master_damping_percent),
                  ("slave", self.slave_damping_min, self.slave_damping_percent))]
        if self.extra_delay_samples is not None:
            n = self.extra_delay_samples
            cap = "≥ " if n >= DELAY_CAP else ""
            parts.append(f"{cap}+{n} sample{'s' if n != 1 else ''} of delay ({1e3 * (self.extra_delay_s or 0.0):.3g} ms)")
        parts += [f"{name} × {f:.3g}{' or more' if f >= FACTOR_CAP else ''}" for name, f in self.gain_factors.items()]
        return "these gains stay absolutely stable while " + ", ".join(parts)


def _signed(pct: float) -> str:
    return f"−{abs(pct):.0f}" if pct < 0 else f"+{pct:.0f}"


class _Counter:
    """The certificate at the least-damped plant as ``(certified, score)``, counting calls.

    ``score`` is a signed distance to the boundary that only steers the search (the bracket is
    always decided by ``certified``): the smallest of ``Re z11``, ``Re z22`` (over the larger arm
    damping) and the normalised 3c margin μ, −1 when the poles fail.
    """

    def __init__(self, joint: Joint, m_m: float, m_s: float, base_delay: int) -> None:
        self.joint, self.m_m, self.m_s, self.base = joint, m_m, m_s, base_delay
        self.calls = 0

    def at(self, b_m: float, b_s: float, gains: Gains, extra: int = 0) -> tuple[bool, float]:
        self.calls += 1
        try:
            v = certify_design([Plant(self.m_m, b_m, self.m_s, b_s)], gains, self.joint.controller, self.base + extra)
        except (ArithmeticError, ValueError, np.linalg.LinAlgError):
            return False, math.nan          # a certificate that cannot be evaluated certifies nothing
        by = {c.name: c for c in v.conditions}
        if "poles" in by and not by["poles"].holds:
            return False, -1.0
        scale = max(b_m, b_s, 1e-9)
        score = min(by["3a"].value / scale if "3a" in by else math.inf,
                    by["3b"].value / scale if "3b" in by else math.inf, float(v.margin))
        if "3c" in by and by["3a"].holds and by["3b"].holds:
            score = float(v.margin)
        return bool(v.absolutely_stable), score if math.isfinite(score) else math.nan


def _boundary(f: Any, good: tuple[float, float], bad: tuple[float, float]) -> float:
    """The point of ``[good, bad]`` nearest ``bad`` known certified, to relative width
    :data:`REL_TOL`.

    The score is nearly linear on the certified side of the boundary (and kinked at it), so the
    step extrapolates the last two certified scores to zero and lands just inside, then probes
    just across; bisection whenever that is not possible or does not halve the bracket.  The
    bracket itself is decided by ``certified`` only.
    """
    (g, sg), (b, sb) = good, bad
    prev: tuple[float, float] | None = None
    for _ in range(200):
        width = abs(g - b)
        tol = REL_TOL * max(abs(g), 1e-12)
        if width <= tol:
            break
        steps = [0.5 * (g + b)]
        if prev is not None and math.isfinite(sg) and math.isfinite(prev[1]) and sg > 0 and prev[1] != sg:
            root = g - sg * (g - prev[0]) / (sg - prev[1])
            d = math.copysign(1.0, g - b)
            x = root + 0.3 * tol * d
            if min(g, b) < x < max(g, b):
                steps = [x, x - 0.8 * tol * d]
        for x in steps:
            if not min(g, b) < x < max(g, b):
                continue
            ok, s = f(x)
            if ok:
                prev, (g, sg) = (g, sg), (x, s)
            else:
                b, sb = x, s
                break
        if abs(g - b) > 0.5 * width and abs(g - b) > REL_TOL * abs(g):
            x = 0.5 * (g + b)
            ok, s = f(x)
            if ok:
                prev, (g, sg) = (g, sg), (x, s)
            else:
                b, sb = x, s
    return g


def design_margins(joint: Joint, gains: Gains | None = None, *, locate: bool = True) -> Margins:
    """Margins of ``gains`` on ``joint`` (see the module docstring), each decided by
    :func:`~synth.certify.joint.certify_design` (located boundaries proved, otherwise bisection).

    Parameters
    ----------
    joint : Joint
        Its robot box (ranges and ``robot.uncertainty``) and controller; the certificate includes
        ``robot.uncertainty.delay_samples`` extra samples throughout.
    gains : Gains, optional
        Default the joint's stated gains.
    locate : bool
        For a sampled controller, first locate each damping and gain-factor boundary from the
        §2b quantities on a dense θ grid (docs/theory.md §2b; refined around the extremum) and
        prove it with two certificates, one just inside and one just outside; a boundary that
        is not confirmed so falls back to bisection.  False: bisection on the certificate only
        (the reference the benchmark compares with).

    Returns
    -------
    Margins
        ``certified=False`` (and no margins) when the gains are not certified over the box.
    """
    g = gains or joint_gains(joint)
    box = plants(joint)
    base = joint.robot.uncertainty.delay_samples if joint.controller.rate_hz else 0
    b_m_low, b_s_low = min(p.b_m for p in box), min(p.b_s for p in box)
    c = _Counter(joint, min(p.m_m for p in box), min(p.m_s for p in box), base)
    ok0, s0 = c.at(b_m_low, b_s_low, g)
    if not ok0 or not _box_ok(box, g, joint, base, c):
        return Margins(False, calls=c.calls)
    _, b_m0, _, b_s0 = joint.robot.nominal()
    ctrl = _controller(g, joint, base) if locate else None
    arms = {}
    for arm, hi, other, at in (("m", b_m_low, b_s_low, lambda b: c.at(b, b_s_low, g)),
                               ("s", b_s_low, b_m_low, lambda b: c.at(b_m_low, b, g))):
        found = None if ctrl is None else _confirmed(_least_damping(ctrl, other), at, rising=False, known=hi)
        if found is not None and found <= hi:
            arms[arm] = found
            continue
        zero = at(0.0)
        arms[arm] = 0.0 if zero[0] else _boundary(at, (hi, s0), (0.0, zero[1]))
    bm_min, bs_min = arms["m"], arms["s"]
    delay: int | None = None
    if joint.controller.rate_hz is not None:
        delay = 0
        while delay < DELAY_CAP and c.at(b_m_low, b_s_low, g, delay + 1)[0]:
            delay += 1
    factors: dict[str, float] = {}
    for name in (n for n in MARGIN_GAINS if getattr(g, n) != 0):
        def scaled(f: float, n: str = name) -> tuple[bool, float]:
            return c.at(b_m_low, b_s_low, g.with_(**{n: getattr(g, n) * f}))
        twice = _controller(g.with_(**{name: 2.0 * getattr(g, name)}), joint, base) if ctrl is not None else None
        located = math.nan if ctrl is None or twice is None else _largest_factor(ctrl, twice, b_m_low, b_s_low)
        if located == FACTOR_CAP and scaled(FACTOR_CAP)[0]:
            factors[name] = FACTOR_CAP
            continue
        found = _confirmed(located, scaled, rising=True, known=1.0) if located < FACTOR_CAP else None
        if found is not None and found >= 1.0:
            factors[name] = found
            continue
        top = scaled(FACTOR_CAP)
        factors[name] = FACTOR_CAP if top[0] else _boundary(scaled, (1.0, s0), (FACTOR_CAP, top[1]))
    return Margins(True, b_m0, bm_min, _pct(bm_min, b_m0), b_s0, bs_min, _pct(bs_min, b_s0), delay,
                   None if delay is None else delay / float(joint.controller.rate_hz), factors, c.calls)


def _box_ok(box: list[Plant], g: Gains, joint: Joint, base: int, c: _Counter) -> bool:
    """The whole box certified (one more call; only needed when the box is not one plant)."""
    if len(box) == 1 or joint.controller.rate_hz is not None:   # sampled: dampings only, monotone
        return True
    c.calls += 1
    return bool(certify_design(box, g, joint.controller, base).absolutely_stable)


def _pct(value: float, nominal: float) -> float:
    return 100.0 * (value / nominal - 1.0) if nominal > 0 else math.nan


def _controller(g: Gains, joint: Joint, base: int) -> DiscreteController | None:
    """The sampled controller the certificate sees (None when continuous or not buildable)."""
    try:
        return controller_of(g, joint.controller, base)
    except ValueError:
        return None


# -- sampled controllers: the boundary read off the §2b quantities, then proved ------------

_THETA = np.pi * np.logspace(-6.0, 0.0, 1500)
"""Log-spaced θ (rad/sample) on which a sampled boundary is first located (then refined)."""
_IN, _OUT = 5e-4, 4e-3
"""Relative steps inside and outside a located boundary at which the certificate confirms it."""


def _terms(ctrl: DiscreteController, theta: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.complex128]]:
    """``(Re[(λ/T)(1-e^{-jθ}) K11], P)`` of docs/theory.md §2b at ``theta``: then
    ``Re Z11 = b_m − ck``, ``Re Z22 = b_s − ck`` and 3c reads ``2 Re Z11 Re Z22 ≥ Re P + |P|``."""
    k11, k12, k21 = ctrl.k_entries(theta)
    half = 0.5 * theta
    c = (0.5 / ctrl.rate_hz) * (1.0 + 1j * np.cos(half) / np.sin(half))
    return (c * k11).real, c * c * k12 * k21


def _least_damping(ctrl: DiscreteController, other: float) -> float:
    """The exact lowest damping of one arm (the other at ``other``) for which 3a–3c hold:
    ``sup_θ [ck + (Re P + |P|)/(2 (other − ck))]``, from :data:`_THETA` refined twice around
    its maximum; NaN when the other arm's condition fails somewhere."""
    def h(theta: NDArray[np.float64]) -> NDArray[np.float64]:
        ck, p = _terms(ctrl, theta)
        rest = other - ck
        with np.errstate(divide="ignore", invalid="ignore"):
            out = ck + (p.real + np.abs(p)) / (2.0 * rest)
        return np.where(rest > 0, out, np.nan)

    theta = _THETA
    for _ in range(3):
        v = h(theta)
        if not np.all(np.isfinite(v)):
            return math.nan
        i = int(np.argmax(v))
        best = float(v[i])
        lo, hi = theta[max(i - 1, 0)], theta[min(i + 1, theta.size - 1)]
        theta = np.linspace(lo, hi, 201)
    return best


def _largest_factor(ctrl: DiscreteController, twice: DiscreteController, b_m: float, b_s: float) -> float:
    """The largest factor ``f`` in ``[1, FACTOR_CAP]`` on one gain for which 3a–3c hold on
    :data:`_THETA` (``twice`` is the controller with that gain doubled: the entries are affine in
    each gain, so ``ck`` is affine and ``P`` quadratic in ``f − 1``), by bisection to ``2e-5``
    relative; NaN when they fail at ``f = 1``."""
    k1, k2 = ctrl.k_entries(_THETA), twice.k_entries(_THETA)
    half = 0.5 * _THETA
    c = (0.5 / ctrl.rate_hz) * (1.0 + 1j * np.cos(half) / np.sin(half))
    e11, e12, e21 = (b - a for a, b in zip(k1, k2))
    ck0, ck1 = (c * k1[0]).real, (c * e11).real
    c2 = c * c
    p0, p1, p2 = c2 * k1[1] * k1[2], c2 * (k1[1] * e21 + e12 * k1[2]), c2 * e12 * e21

    def ok(f: float) -> bool:
        d = f - 1.0
        ck = ck0 + d * ck1
        r11, r22 = b_m - ck, b_s - ck
        if min(r11.min(), r22.min()) < 0:
            return False
        p = p0 + d * (p1 + d * p2)
        return bool(np.all(2.0 * r11 * r22 >= p.real + np.abs(p)))

    if not ok(1.0):
        return math.nan
    if ok(FACTOR_CAP):
        return FACTOR_CAP
    lo, hi = 1.0, FACTOR_CAP
    while hi - lo > 2e-5 * lo:
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if ok(mid) else (lo, mid)
    return lo


def _confirmed(located: float, at: Any, rising: bool, known: float) -> float | None:
    """``located·(1 ∓ _IN)`` when the certificate holds there and fails at ``located·(1 ± _OUT)``
    (``rising``: certified below, as a gain factor; else certified above, as a damping), else
    None (the caller then brackets it with the certificate alone).  ``known`` is a point already
    certified (the box corner, factor 1): a design on its boundary returns it without a call."""
    if not (math.isfinite(located) and located > 0):
        return None
    s = -1.0 if rising else 1.0
    inside = located * (1.0 + s * _IN)
    if (inside <= known) if rising else (inside >= known):
        inside = known
    elif not at(inside)[0]:
        return None
    if at(located * (1.0 - s * _OUT))[0]:
        return None
    return inside
