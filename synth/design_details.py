"""What ``solve`` reports about a design besides its verdict: baselines, rule limits, margins.

A design is scored against two baselines at its own ``k``, ``w0`` and ``b_c`` — the paper's
rule (14) and no feed-forward — each with its objective and its own verdict
(:func:`baseline_designs`); the paper's rule limits and the exact boundary at its ``k`` and
``w0`` (:func:`synth.certify.rules.rule_bounds`), the delay-model comparison of a sampled loop,
and the margins of certified gains (:func:`synth.certify.margins.design_margins`) complete
``result.json``'s entry (:func:`design_details`).  None of it changes the design: the re-solves of
:mod:`synth.sensitivity` and the rows of a sweep skip it.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from synth.certify.delays import certify_joint
from synth.certify.joint import controller_of
from synth.certify.margins import design_margins
from synth.certify.rules import delay_model_comparison, paper_rule, rule_bounds
from synth.certify.verdict import Verdict
from synth.model.objective import objective
from synth.model.twoport import Gains, Plant, least_damped
from synth.result import Baseline
from synth.spec.problem import Joint

__all__ = ["DesignDetails", "baseline_designs", "design_details", "discrete_json", "paper_rules_design"]


@dataclass(frozen=True)
class DesignDetails:
    """The parts of a joint's result that describe a design without changing it.

    Parameters
    ----------
    baselines : tuple of Baseline
        :func:`baseline_designs` at the design's ``k``, ``w0`` and ``b_c``.
    rules : dict
        :func:`synth.certify.rules.rule_bounds` as a dict.
    delay_model_comparison : dict or None
        :func:`synth.certify.rules.delay_model_comparison`.
    margins : dict or None
        :func:`synth.certify.margins.design_margins` of certified gains (None otherwise).
    """

    baselines: tuple[Baseline, ...]
    rules: dict[str, Any]
    delay_model_comparison: dict[str, Any] | None
    margins: dict[str, Any] | None


def design_details(joint: Joint, corner_plants: list[Plant], ref: Gains, verified: bool,
                   known: tuple[float, Verdict] | None = None) -> DesignDetails:
    """Baselines, rule limits, delay-model comparison and (when ``verified``) margins of ``ref``.

    Parameters
    ----------
    joint : Joint
    corner_plants : list of Plant
        The corners of the robot box.
    ref : Gains
        The design (or the joint's starting gains when there is none): the baselines share its
        ``k``, ``w0`` and ``b_c``.
    verified : bool
        The checker certified ``ref``: only then are its margins computed.
    known : (float, Verdict), optional
        ``ref``'s objective over the box and its verdict (:func:`synth.certify.delays.certify_joint`)
        when the caller has them: a baseline equal to ``ref`` (no feed-forward, when the design has
        none) reuses them instead of computing the same numbers again.

    Returns
    -------
    DesignDetails
    """
    ctl = joint.controller
    baselines = baseline_designs(joint, corner_plants, ref, known)
    least = least_damped(corner_plants)    # the same numbers as the whole box, at 1/16 of the bisection cost
    rules = rule_bounds(least, ref.k, ref.w0, ctl).__dict__
    comparison = delay_model_comparison(least, ctl, ref.k, ref.w0, rules["exact"])
    return DesignDetails(baselines, rules, comparison, design_margins(joint, ref) if verified else None)


def paper_rules_design(corner_plants: list[Plant], ref: Gains) -> Gains:
    """The paper's design at ``ref``'s k, w0 and b_c: ``m_s_ff`` from rule (14) for the least
    damped corner of the box, the other feed-forward 0.

    Parameters
    ----------
    corner_plants : list of Plant
    ref : Gains

    Returns
    -------
    Gains
    """
    worst = min(corner_plants, key=lambda p: p.b_m * p.b_s)
    return Gains(k=ref.k, w0=ref.w0, m_s_ff=paper_rule(worst, ref.k, ref.w0), b_c=ref.b_c)


def baseline_designs(joint: Joint, corner_plants: list[Plant], ref: Gains,
                     known: tuple[float, Verdict] | None = None) -> tuple[Baseline, ...]:
    """The two baselines a design is compared with, at its ``k``, ``w0`` and ``b_c``.

    ``paper_rules`` (rule (14) at the least-damped corner) and ``no_feedforward``, each with its
    objective over the box and its own verdict.

    Parameters
    ----------
    joint : Joint
    corner_plants : list of Plant
        The corners of the robot box.
    ref : Gains
        The design whose ``k``, ``w0`` and ``b_c`` the baselines share.
    known : (float, Verdict), optional
        ``ref``'s objective and verdict, reused by a baseline whose gains equal ``ref``.

    Returns
    -------
    tuple of Baseline
    """
    designs = {"paper_rules": paper_rules_design(corner_plants, ref),
               "no_feedforward": Gains(k=ref.k, w0=ref.w0, b_c=ref.b_c)}

    def scored(g: Gains) -> tuple[float, Verdict]:
        if known is not None and g == ref:
            return known
        return objective(joint, g, corner_plants), certify_joint(joint, g, corner_plants)[0]

    return tuple(Baseline(name, g, *scored(g)) for name, g in designs.items())


def discrete_json(gains: Gains, joint: Joint) -> dict[str, Any] | None:
    """The ``discrete`` block of the controller a verdict is for.

    Parameters
    ----------
    gains : Gains
    joint : Joint

    Returns
    -------
    dict or None
        :meth:`synth.model.controller.DiscreteController.to_json`; None for a continuous
        controller or a ``w0`` at or above Nyquist (the verdict's message says so).
    """
    try:
        ctrl = controller_of(gains, joint.controller)
    except ValueError:     # w0 at or above Nyquist: the verdict's message says so
        return None
    return None if ctrl is None else ctrl.to_json()
