"""The one entry point for a verdict: the certificate of the loop as it runs.

A joint with ``controller.rate_hz`` runs the discrete controller of
:class:`synth.model.controller.DiscreteController` — Tustin estimators, the coupling damper
through the filtered velocity, ``z^-d`` for whole-sample delays, forces held by a zero-order
hold — and is certified by the exact sampled-data criterion (docs/theory.md §2b), over every
damping corner of the robot box (the arm masses do not enter it).  A joint without ``rate_hz``
is the continuous controller of the paper, certified by the exact continuous certificate
(docs/theory.md §2).

Every caller that needs a verdict — ``check``, ``solve``'s final check, the optimizer's exchange
loop, the paper-rules baselines, the exact boundary, margins, reports — goes through
:func:`certify_design`, so the object certified is the object exported and simulated.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Callable, Hashable

from synth.certify.checker import certify, certify_box
from synth.certify.sampled import certify_sampled_box, certify_sampled_corners
from synth.certify.verdict import Verdict
from synth.model.controller import DiscreteController
from synth.model.twoport import Gains, Plant, TwoPort
from synth.spec.problem import Controller

__all__ = ["controller_of", "certify_corners", "certify_design", "damping_corners"]


def controller_of(gains: Gains, controller: Controller, extra_delay_samples: int = 0) -> DiscreteController | None:
    """The discrete controller that runs for ``gains`` (None for a continuous controller).

    Parameters
    ----------
    gains : Gains
        The seven gains, SI units.
    controller : Controller
        The problem's ``controller`` block (``rate_hz``, ``delay_s``).
    extra_delay_samples : int
        Whole samples of delay added to the stated ones (margins and robustness checks).

    Returns
    -------
    DiscreteController or None
    """
    if controller.rate_hz is None:
        return None
    return DiscreteController.build(gains, controller.rate_hz, controller.delay_samples + int(extra_delay_samples))


def damping_corners(plants: list[Plant]) -> list[tuple[float, float]]:
    """The distinct ``(b_m, b_s)`` pairs of a box of plants, in order.

    Parameters
    ----------
    plants : list of Plant
        The vertices of the robot box.

    Returns
    -------
    list of tuple of float
    """
    return [(float(p.b_m), float(p.b_s)) for p in _first_of_each(plants, _dampings)]


def certify_design(plants: list[Plant], gains: Gains, controller: Controller, extra_delay_samples: int = 0) -> Verdict:
    """The verdict for ``gains`` on every corner of a robot box, for the loop as it runs.

    Parameters
    ----------
    plants : list of Plant
        The vertices of the robot box (one plant for a nominal robot).
    gains : Gains
        The seven gains.
    controller : Controller
        The problem's ``controller`` block: sampled when ``rate_hz`` is given.
    extra_delay_samples : int
        Extra whole samples of output delay to certify against (sampled loops only).

    Returns
    -------
    Verdict
        Unstable if any corner is, else the corner with the smallest normalised margin; for a
        box, ``corner`` names the binding plant ``{m_m, b_m, m_s, b_s}``.  ``certificate_class``
        says what is covered.

    Raises
    ------
    ValueError
        ``w0`` outside ``(0, π·rate_hz)`` for a sampled loop.
    """
    ctrl = controller_of(gains, controller, extra_delay_samples)
    if ctrl is None:   # one corner per damping pair (and sign of the masses, which conditions 1-2 read)
        firsts = _first_of_each(plants, lambda p: (p.b_m, p.b_s, p.m_m >= 0, p.m_s >= 0))
        verdict = certify_box(firsts, gains, 0.0)
        if len(plants) > 1 and len(firsts) == 1:
            p = firsts[0]
            verdict = replace(verdict, corner={"m_m": p.m_m, "b_m": p.b_m, "m_s": p.m_s, "b_s": p.b_s})
        return verdict
    pairs = damping_corners(plants)
    verdict = certify_sampled_box(ctrl, pairs)
    if verdict.corner is not None or len(plants) > 1:
        b_m, b_s = (verdict.corner["b_m"], verdict.corner["b_s"]) if verdict.corner else pairs[0]
        plant = next(p for p in plants if (p.b_m, p.b_s) == (b_m, b_s))
        verdict = replace(verdict, corner={"m_m": plant.m_m, "b_m": plant.b_m, "m_s": plant.m_s, "b_s": plant.b_s})
    return verdict


def certify_corners(plants: list[Plant], gains: Gains, controller: Controller) -> list[tuple[Plant, Verdict]]:
    """The verdict of each distinct damping pair of a robot box, with the first plant that has it
    (the arm masses do not enter η): what :func:`certify_design` gives each such plant alone,
    with the controller built once.

    Parameters
    ----------
    plants : list of Plant
        The vertices of the robot box.
    gains : Gains
    controller : Controller

    Returns
    -------
    list of (Plant, Verdict)
        In the order the pairs first appear in ``plants``.
    """
    firsts = _first_of_each(plants, _dampings)
    ctrl = controller_of(gains, controller)
    if ctrl is None:
        return [(p, certify(TwoPort(p, gains, 0.0))) for p in firsts]
    return list(zip(firsts, certify_sampled_corners(ctrl, [(p.b_m, p.b_s) for p in firsts])))


def _first_of_each(plants: list[Plant], key: Callable[[Plant], Hashable]) -> list[Plant]:
    """The first plant of each distinct ``key``, in order."""
    first: dict[Hashable, Plant] = {}
    for p in plants:
        first.setdefault(key(p), p)
    return list(first.values())


def _dampings(p: Plant) -> tuple[float, float]:
    return p.b_m, p.b_s

