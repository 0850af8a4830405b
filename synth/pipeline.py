"""``check`` and ``solve``: one way from a validated problem to verified gains.

For each joint, ``solve`` asks a method for gains (the paper's rules, or the optimizer of
:mod:`synth.optimize`), then hands them to the independent certificate
(:func:`synth.certify.joint.certify_design`: the exact sampled-data criterion for a controller
with ``rate_hz``, the exact continuous one otherwise) on every corner of the robot box; only
gains it certifies are reported as a design.  Every verdict here — check, solve's final check,
baselines, the exact boundary, diagnosis — goes through that one dispatch.
It then scores the design against two baselines at the same ``k`` and ``w0`` — the paper's rule
and no feed-forward — with the rule limits and margins (:mod:`synth.design_details`), says why
when there is no design (:mod:`synth.diagnosis`) and, unless told not to, runs the time-domain
verification of :mod:`synth.sim.run`.  ``baseline_designs``, ``paper_rules_design`` and
``diagnose`` stay importable from here.
"""

from __future__ import annotations

import math
import time
from dataclasses import replace
from pathlib import Path
from typing import Any

from synth.certify.delays import certify_joint, delayed
from synth.certify.joint import controller_of
from synth.certify.verdict import Verdict
from synth.design_details import baseline_designs, design_details, discrete_json, paper_rules_design
from synth.diagnosis import diagnose
from synth.errors import InputError
from synth.optimize.status import Status
from synth.model.twoport import Gains, Plant, joint_gains, nominal_plant, plants
from synth.model.objective import objective
from synth.spec.fields import format_value
from synth.spec.load import require_free_for_solve, require_gains_for_check
from synth.spec.problem import Joint, Problem
from synth.result import JointResult, DesignResult

__all__ = ["METHODS", "baseline_designs", "check_joint", "joint_witness", "at_corner", "simulate_witness", "verdict_summary",
           "check", "solve", "solve_joint", "paper_rules_design", "diagnose"]

METHODS = ("optimize", "paper-rules")


def check_joint(joint: Joint, gains: Gains | None = None, witness: bool = True) -> Verdict:
    """The checker's verdict for the joint's stated gains (or ``gains``), over its robot box.

    An unstable verdict carries a ``witness`` (passive terminations that destabilise it) when
    ``witness`` is true.

    Parameters
    ----------
    joint : Joint
    gains : Gains, optional
        Default the joint's stated gains.
    witness : bool
        Search for a witness when unstable.

    Returns
    -------
    Verdict
    """
    g = gains or joint_gains(joint)
    verdict, at = certify_joint(joint, g)      # and each extra sample of robot.uncertainty.delay_samples
    if witness and not verdict.absolutely_stable:
        w = joint_witness(at, g, verdict)
        if w is not None:
            verdict = replace(verdict, witness=w)
    return verdict


def joint_witness(joint: Joint, gains: Gains, verdict: Verdict) -> dict[str, Any] | None:
    """Passive terminations that destabilise an unstable design, at its binding corner.

    Parameters
    ----------
    joint : Joint
    gains : Gains
    verdict : Verdict
        The checker's (unstable) verdict over the joint's robot box; its ``corner`` names the
        plant the witness is searched for (the nominal plant without one).

    Returns
    -------
    dict or None
        For a sampled controller the witness of
        :func:`synth.certify.sampled_witness.find_sampled_witness` (confirmed by the eigenvalues
        of the exact ZOH closed loop; the terminations may carry ``branches``), else that of
        :func:`synth.certify.witness.find_witness`; None when none is found.
    """
    plant = Plant(**verdict.corner) if verdict.corner else nominal_plant(joint)
    ctrl = controller_of(gains, joint.controller)
    if ctrl is None:
        from synth.certify.witness import find_witness

        return find_witness(plant, gains, 0.0, verdict)
    from synth.certify.sampled_witness import find_sampled_witness

    failing = [c for c in verdict.conditions if not c.holds and c.frequency_rad_s]
    theta = failing[0].frequency_rad_s / ctrl.rate_hz if failing else verdict.worst_frequency_rad_s / ctrl.rate_hz
    hint = theta if 0.0 < theta <= math.pi else None
    w = find_sampled_witness(ctrl, plant.m_m, plant.b_m, plant.m_s, plant.b_s, hint)
    return None if w is None else w | {"loop": "sampled-data (exact ZOH closed loop)"}


def at_corner(joint: Joint, corner: dict[str, float] | None) -> Joint:
    """``joint`` with its robot set to one corner plant (``{m_m, b_m, m_s, b_s}``); unchanged
    for None.

    Parameters
    ----------
    joint : Joint
    corner : dict or None

    Returns
    -------
    Joint
    """
    if not corner:
        return joint
    r = joint.robot
    return joint.model_copy(update={"robot": r.model_copy(update={
        "master": r.master.model_copy(update={"mass": corner["m_m"], "damping": corner["b_m"]}),
        "slave": r.slave.model_copy(update={"mass": corner["m_s"], "damping": corner["b_s"]})})})


def simulate_witness(joint: Joint, gains: Gains, out_dir: Path, stem: str = "witness") -> dict[str, Any]:
    """Simulate the destabilising terminations of an unstable design (``simulate --witness``).

    The checker runs over the joint's robot box; for an unstable design the witness is
    searched at the binding corner and simulated on that corner's plant (not the box centre),
    and ``<stem>.npz`` / ``<stem>.png`` are written to ``out_dir``.

    Parameters
    ----------
    joint : Joint
    gains : Gains
    out_dir : Path
        Folder of the trace and figure.
    stem : str
        File stem of the trace and figure.

    Returns
    -------
    dict
        ``joint``, ``absolutely_stable`` and a ``status`` sentence; with a simulated witness also
        ``witness``, ``metrics``, ``trace`` and ``figure`` (paths).  A sampled witness's
        ``branches`` are simulated too; its simulated growth is the fitted growth of the dominant
        mode (``metrics["dominant_growth_1_per_s"]``), to set against the exact ZOH prediction.
    """
    verdict, joint = certify_joint(joint, gains)      # joint: at the delay that fails
    entry: dict[str, Any] = {"joint": joint.name, "absolutely_stable": verdict.absolutely_stable}
    if verdict.absolutely_stable:
        return entry | {"status": "absolutely stable, no witness to simulate"}
    try:
        w = joint_witness(joint, gains, verdict)
    except ImportError:
        return entry | {"status": "skipped (synth.certify.witness is not available)"}
    if w is None:
        return entry | {"status": "no witness found"}
    from synth.sim.figures import trace_figure
    from synth.sim.experiments import witness_trace

    corner_joint = at_corner(joint, verdict.corner)
    tr = witness_trace(corner_joint, gains, w)
    simulated = tr.metrics.get("dominant_growth_1_per_s", tr.metrics["energy_growth_1_per_s"])
    return entry | {"status": f"growth {simulated:.3g} 1/s simulated, "
                              f"{float(w.get('growth_rate_1_per_s') or 0.0):.3g} 1/s predicted",
                    "witness": w, "metrics": tr.metrics,
                    "trace": str(tr.save_npz(out_dir / f"{stem}.npz")),
                    "figure": str(trace_figure(tr, out_dir / f"{stem}.png", title=f"witness ({joint.name})"))}


def verdict_summary(v: Verdict) -> dict[str, Any]:
    """The headline fields of a verdict's JSON (``check --json``): stability, min η, worst
    frequency, certificate, binding condition, message and the witness when there is one.

    Parameters
    ----------
    v : Verdict

    Returns
    -------
    dict
    """
    d = v.to_json()
    return {k: d[k] for k in ("absolutely_stable", "min_eta", "worst_frequency_rad_s", "certificate", "certificate_class",
                              "binding", "message")
            if k in d} | ({"witness": d["witness"]} if "witness" in d else {})


def check(problem: Problem, witness: bool = True) -> dict[str, Verdict]:
    """Verdicts of every joint of ``problem`` for the gains it states, keyed by joint name.

    Parameters
    ----------
    problem : Problem
    witness : bool

    Returns
    -------
    dict of str to Verdict

    Raises
    ------
    InputError
        A free ``k`` or ``w0`` without a value (``check`` certifies stated gains).
    """
    require_gains_for_check(problem)
    return {j.name: check_joint(j, witness=witness) for j in problem.joints or []}


def solve(problem: Problem, method: str = "optimize", simulate: bool = True) -> DesignResult:
    """Choose, verify and score gains for every joint.

    Parameters
    ----------
    problem : Problem
    method : {"optimize", "paper-rules"}
    simulate : bool
        Run the time-domain verification on each verified design.

    Returns
    -------
    DesignResult
        ``verified`` is true only when the checker certified every joint's gains.
    """
    if method not in METHODS:
        raise InputError(f"method: must be one of {', '.join(METHODS)}, got {format_value(method)}")
    require_free_for_solve(problem, method)
    joints = tuple(solve_joint(problem, j, method, simulate) for j in problem.joints or [])
    return DesignResult(problem.name, method, joints)


def solve_joint(problem: Problem, joint: Joint, method: str, simulate: bool = True,
                cache: dict[str, Any] | None = None, start: Gains | None = None, details: bool = True,
                quick: bool = False) -> JointResult:
    """One joint of :func:`solve`; ``cache`` lets a sweep keep compiled problems between calls
    and ``start`` (method optimize) warm-starts the optimizer from a neighbouring design.

    Parameters
    ----------
    problem : Problem
    joint : Joint
    method : {"optimize", "paper-rules"}
    simulate : bool
    cache : dict, optional
    start : Gains, optional
        Warm start of :func:`synth.optimize.search.optimize_joint` (ignored by paper-rules).
    details : bool
        False: only the design, its verdict and objective (the re-solves of
        :mod:`synth.sensitivity`): no baselines, rule limits, delay-model comparison or margins.
    quick : bool
        With ``start``: the optimizer's quick warm path (:func:`synth.optimize.warm.warm_quick`:
        one start from ``start``), for the re-solves of :mod:`synth.sensitivity`.

    Returns
    -------
    JointResult
    """
    t0 = time.perf_counter()
    corner_plants = plants(joint)
    solver: dict[str, Any]
    if method == "paper-rules":
        gains = paper_rules_design(corner_plants, joint_gains(joint, start=True))
        status, solver = Status.OPTIMAL, {"backend": "rule (14)", "status": "optimal"}
    else:
        from synth.optimize.search import optimize_joint
        from synth.optimize.warm import warm_quick

        out = optimize_joint(delayed(joint), cache=cache, start=start,      # designed against the extra delay
                             warm_first=warm_quick if quick else None)
        gains, status, solver = out.gains, out.status, out.info
    t_solve = time.perf_counter() - t0
    verdict = certify_joint(joint, gains, corner_plants)[0] if gains is not None else None
    t_check = time.perf_counter() - t0 - t_solve
    reason = None
    if verdict is None or not verdict.absolutely_stable:
        reason = (diagnose(joint) or solver.get("reason")
                  or (verdict.message if verdict else f"the {method} backend found no design ({status.value})"))
        if status.has_solution:
            status = Status.NOT_VERIFIED
    ref = gains if gains is not None else joint_gains(joint, start=True)    # baselines share its k, w0, b_c
    verified = verdict is not None and verdict.absolutely_stable and gains is not None
    sim = None
    if verified and simulate:
        from synth.sim.experiments import verification_metrics

        sim = verification_metrics(problem, joint, gains)  # type: ignore[arg-type]
    score = objective(joint, gains, corner_plants) if verified else math.nan    # type: ignore[arg-type]
    known = (score, verdict) if verified and verdict is not None else None      # a baseline equal to the design
    extra = design_details(joint, corner_plants, ref, verified, known) if details else None
    m_s = nominal_plant(joint).m_s
    return JointResult(
        name=joint.name, status=status,
        gains=gains if verified else None,
        objective=score,
        metric=joint.objective.metric,  # type: ignore[union-attr]
        inertia_cancellation=(gains.m_s_ff / m_s if m_s > 0 else math.nan) if verified else math.nan,  # type: ignore[union-attr]
        verdict=verdict, plant=joint.robot.model_dump(include={"master", "slave"}),
        baselines=extra.baselines if extra else (), rules=extra.rules if extra else {}, solver=solver,
        timings_s={"solve": t_solve, "certify": t_check, "total": time.perf_counter() - t0},
        simulation=sim, reason=reason,
        discrete=discrete_json(gains if gains is not None else ref, joint),
        delay_model_comparison=extra.delay_model_comparison if extra else None,
        margins=extra.margins if extra else None)
