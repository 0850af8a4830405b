"""Why no design can exist: the binding condition, its numbers and what would relax it.

:func:`diagnose` is what ``solve`` reports (``reason``) when a joint gets no certified design:
the least demanding design the bounds allow is certified through the one dispatch
(:func:`synth.certify.joint.certify_design`); if even it fails the failure is structural, and
the sentence names the condition, the damping it needs and the ways out (lower ``k``, a higher
``rate_hz``, less delay).
"""

from __future__ import annotations

import math
from typing import Any

from synth.certify.joint import certify_design
from synth.model.twoport import Gains, Plant, joint_gains, plants
from synth.spec.problem import Joint, gain_bounds

__all__ = ["diagnose"]


def diagnose(joint: Joint) -> str | None:
    """Why no design can exist, naming the binding condition, the numbers and what would relax it.

    The least demanding design the bounds allow — lowest ``k``, no feed-forward, the most
    helpful coupling damper — is certified (:func:`certify_design`); if even it fails, the
    failure is structural.  For a sampled loop 3a reads ``b_m >= kT/2 + (damper and delay
    loss)`` (docs/theory.md §2b); the advice gives the largest certified ``k``, the lowest
    certified ``rate_hz`` and, when the whole-sample delay is the cause, says to reduce
    ``delay_s``.  Returns None when that design is certified (the search itself fell short).

    Parameters
    ----------
    joint : Joint

    Returns
    -------
    str or None
    """
    c = joint.controller
    bounds = gain_bounds(joint)
    g = joint_gains(joint, start=True)
    k_min = bounds["k"][0] if "k" in bounds else g.k
    b_c = g.b_c
    if "b_c" in bounds:
        lo, hi = bounds["b_c"]
        b_c = min(max(0.0, lo), hi) if c.rate_hz else hi   # sampled: b_c loses b_c·w0·T/2 at Nyquist
    least = Gains(k=k_min, w0=g.w0, b_c=b_c)
    box = plants(joint)
    try:
        v = certify_design(box, least, c)
    except ValueError as exc:      # w0 at or above Nyquist
        return f"controller.gains.w0: {exc}"
    if v.absolutely_stable:
        return None
    if c.rate_hz is None:
        return f"even the least demanding design (k = {k_min:g} N/m, no feed-forward) fails: {v.message}"
    corner = Plant(**v.corner) if v.corner else box[0]
    ok_k = _bisect_up(lambda k: certify_design(box, least.with_(k=k), c).absolutely_stable, 0.0, k_min)
    ways = [f"lower controller.bounds.k below {ok_k:.0f} N/m" if ok_k > 0 else None,
            _rate_advice(box, least, c)]
    if c.delay_samples > 0 and certify_design(box, least, c.model_copy(update={"delay_s": 0.0})).absolutely_stable:
        ways.insert(0, f"reduce delay_s (its {c.delay_samples} whole sample{'s' if c.delay_samples > 1 else ''} of "
                       f"delay, {c.delay_s:g} s, cause the failure: without delay this design is certified)")
    at = f" at {c.rate_hz:g} Hz" + (f" with {c.delay_samples} sample{'s' if c.delay_samples > 1 else ''} of delay"
                                    if c.delay_samples else "")
    cond = next((x for x in v.conditions if x.name == v.binding), None)
    if v.binding in ("3a", "3b") and cond is not None:
        arm, b = ("master", corner.b_m) if v.binding == "3a" else ("slave", corner.b_s)
        half = k_min / (2.0 * c.rate_hz)
        loss = b - cond.value                       # min Re Z = b - (T/2) max Re[K11 (1 + j/t)]
        extra = loss - half if abs(loss - half) > 1e-9 * max(loss, half) else 0.0
        need = (f"kT/2 + (damper and delay loss) = {half:.3g} + {extra:.3g} = {loss:.3g}" if extra
                else f"kT/2 = {half:.3g}")
        return (f"{v.binding} fails{at}: the sampled loop needs {arm} damping b >= {need} N·s/m at k = {k_min:g} N/m "
                f"(it is {b:g}); " + _either([f"raise the {arm} damping", *ways]))
    return (f"even the least demanding design (k = {k_min:g} N/m, no feed-forward) fails{at}: {v.message}; "
            + _either(["raise the arm damping", *ways]))


def _either(ways: list[str | None]) -> str:
    """``a, b, or c`` of the given remedies (None skipped)."""
    w = [x for x in ways if x]
    return w[0] if len(w) == 1 else ", ".join(w[:-1]) + ", or " + w[-1]


def _bisect_up(ok: Any, lo: float, hi: float, rel: float = 1e-4) -> float:
    """Largest ``x`` in ``[lo, hi]`` with ``ok(x)`` (``lo`` when none; ``ok`` true below, false above)."""
    if not ok(lo):
        return lo
    while hi - lo > rel * max(hi, 1e-12):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if ok(mid) else (lo, mid)
    return lo


def _rate_advice(box: list[Plant], least: Gains, c: Any) -> str | None:
    """``raise rate_hz to at least … Hz`` (the lowest certified rate up to 64× the stated one)."""
    def ok(rate: float) -> bool:
        return certify_design(box, least, c.model_copy(update={"rate_hz": rate})).absolutely_stable

    r0 = float(c.rate_hz)
    hi = r0
    while not ok(hi):
        hi *= 2.0
        if hi > 64 * r0:
            return "raise rate_hz"
    lo = hi / 2.0 if hi > r0 else r0
    while hi - lo > 1e-3 * hi:
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if ok(mid) else (mid, hi)
    return f"raise rate_hz to at least {math.ceil(hi):.0f} Hz"
