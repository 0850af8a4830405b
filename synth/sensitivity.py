"""What limits a design, and what its robustness costs: re-solves of a changed problem.

:func:`analyse` takes a solved joint and re-solves it (through :func:`synth.pipeline.solve_joint`,
never a linearisation) with one change at a time:

* master damping ×1.5 and slave damping ×1.5 (a range ``[lo, hi]`` is scaled at both ends);
* loop rate ×2 (sampled problems only);
* each bound of a free gain the design sits on (within :data:`ON_BOUND_REL` relative), relaxed
  by ×2 (upper ×2, lower ÷2; a lower bound of 0 cannot be relaxed that way and is skipped).

Each entry names the dotted problem path it changed (as ``--set`` would, e.g.
``robot.master.damping``), the new value, the new objective and inertia cancellation and the
change of the objective relative to the design's, in percent (negative = better, the objective
is minimised); entries are ranked best first, re-solves without a design last.

The price of robustness is the objective against ``robot.uncertainty.damping`` at
:data:`CURVE_UNCERTAINTY`, from re-solves of the same joint.  Re-solves are warm-started from
the design's gains when :func:`~synth.pipeline.solve_joint` accepts ``start=``, through the
optimizer's quick warm path (``quick=True``: one IPOPT start from the design, no coarse screen;
the fuller warm path only when that start is not certified).  The curve is chained: each level
starts from the design of its neighbouring level nearer the problem's own uncertainty (the
design's), so every step is a small one.  The re-solves are independent jobs (each change, and
each of the curve's two chains): :func:`analyse_joints` runs them on two cores through
:func:`synth.forked.run`, a forked child (a copy of this process: the same compiled problems and
remembered IPOPT points) taking part of them; the values are those of the serial run.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import time
from dataclasses import dataclass
from typing import Any, Callable, Sequence

from synth import forked
from synth.pipeline import solve_joint
from synth.result import DesignResult, JointResult
from synth.spec.problem import Joint, Problem, gain_bounds

__all__ = ["CURVE_UNCERTAINTY", "DAMPING_FACTOR", "FORK_HEAD_START", "ON_BOUND_REL", "RATE_FACTOR",
           "SIMULATION_WEIGHT", "WEIGHTS", "Analysis", "Change", "Jobs", "analyse", "analyse_joints", "analysis_jobs",
           "changed_joint", "changes", "curve_chains", "joint_path", "resolve", "timed_analyse", "with_analyses"]

DAMPING_FACTOR = 1.5
"""Factor applied to each arm's damping."""
RATE_FACTOR = 2.0
"""Factor applied to the loop rate (sampled controllers)."""
ON_BOUND_REL = 1e-6
"""Relative distance at which a gain counts as sitting on its bound."""
CURVE_UNCERTAINTY: tuple[float, ...] = (0.0, 0.08, 0.16, 0.24, 0.32, 0.40)
"""Damping uncertainties of the price-of-robustness curve."""
WEIGHTS = {"robot.master.damping": 0.5, "robot.slave.damping": 0.45, "controller.rate_hz": 2.2,
           "other": 1.0, "curve level": 0.45}
"""Expected cost of each re-solve (a curve chain: per level), in units of ~0.1 s, measured on
problems/davinci_psm.yaml: 0.05, 0.045 and 0.22 s (the doubled rate's longer grid outgrows the
first compiled solver), 0.16 and 0.10 s for the curve's two chains of 3 levels."""
SIMULATION_WEIGHT = 3.0
"""Expected cost of a joint's time-domain verification (its first run loads the compiled kernel), same units."""
FORK_HEAD_START = 0.1
"""The forked child's start-up, in units of :data:`WEIGHTS`."""


@dataclass(frozen=True)
class Change:
    """One change of a joint: a dotted path inside the joint and its new value.

    Attributes
    ----------
    path : str
        Path inside the joint, e.g. ``robot.master.damping`` or ``controller.bounds.k``.
    value : Any
        The new value (a number or ``[lo, hi]``), SI units.
    """

    path: str
    value: Any


@dataclass(frozen=True)
class Analysis:
    """:func:`analyse` with its timing.

    Attributes
    ----------
    sensitivity : list of dict
        The ranked entries.
    curve : list of dict
        The price-of-robustness points.
    seconds : float
        Wall time of all re-solves.
    solves : int
        How many re-solves were run.
    """

    sensitivity: list[dict[str, Any]]
    curve: list[dict[str, Any]]
    seconds: float
    solves: int


def joint_path(problem: Problem, joint: Joint, path: str) -> str:
    """The ``--set`` path of ``path`` inside ``joint``: as is for a single-joint problem, else
    prefixed ``joints.N.``.

    Parameters
    ----------
    problem : Problem
    joint : Joint
        One of ``problem.joints``.
    path : str
        Path inside the joint.

    Returns
    -------
    str
    """
    names = [j.name for j in problem.joints]
    if len(names) == 1:
        return path
    return f"joints.{names.index(joint.name)}.{path}"


def _scale(v: float | list[float], f: float) -> float | list[float]:
    return [float(x) * f for x in v] if isinstance(v, list) else float(v) * f


def changes(joint: Joint, gains: dict[str, float]) -> list[Change]:
    """The single changes :func:`analyse` re-solves with.

    Parameters
    ----------
    joint : Joint
    gains : dict of str to float
        The design's gains (decide which bounds it sits on).

    Returns
    -------
    list of Change
    """
    out = [Change("robot.master.damping", _scale(joint.robot.master.damping, DAMPING_FACTOR)),
           Change("robot.slave.damping", _scale(joint.robot.slave.damping, DAMPING_FACTOR))]
    if joint.controller.rate_hz is not None:
        out.append(Change("controller.rate_hz", joint.controller.rate_hz * RATE_FACTOR))
    for name, (lo, hi) in gain_bounds(joint).items():
        g = float(gains[name])
        scale = max(abs(lo), abs(hi), 1e-12)
        if abs(g - hi) <= ON_BOUND_REL * scale:
            out.append(Change(f"controller.bounds.{name}", [lo, hi * 2.0 if hi > 0 else hi / 2.0]))
        if abs(g - lo) <= ON_BOUND_REL * scale and lo != 0:
            out.append(Change(f"controller.bounds.{name}", [lo / 2.0 if lo > 0 else lo * 2.0, hi]))
    return out


def changed_joint(joint: Joint, change: Change) -> Joint:
    """``joint`` with ``change`` set (nested ``model_copy``), validated again.

    Parameters
    ----------
    joint : Joint
    change : Change
        A dotted path inside the joint and its new value.

    Returns
    -------
    Joint
    """
    keys = change.path.split(".")

    def put(model: Any, rest: list[str]) -> Any:
        if len(rest) == 1:
            return model.model_copy(update={rest[0]: change.value})
        return model.model_copy(update={rest[0]: put(getattr(model, rest[0]), rest[1:])})

    return Joint.model_validate(put(joint, keys).model_dump(exclude_unset=True))


def resolve(problem: Problem, joint: Joint, start: Any = None) -> JointResult:
    """Re-solve one joint (method ``optimize``, no simulation, no baselines or margins: only the
    design, its verdict and objective), warm-started (quick warm path) when possible.

    Parameters
    ----------
    problem : Problem
    joint : Joint
        The (changed) joint.
    start : Gains, optional
        Starting gains of the quick warm path (:func:`synth.pipeline.solve_joint` ``start=``).

    Returns
    -------
    JointResult
    """
    if start is not None:
        return solve_joint(problem, joint, "optimize", simulate=False, start=start, details=False, quick=True)
    return solve_joint(problem, joint, "optimize", simulate=False, details=False)


def _num(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


def _entry(parameter: str, value: Any, new: JointResult, base: float) -> dict[str, Any]:
    ok = new.verified and math.isfinite(new.objective)
    entry: dict[str, Any] = {
        "parameter": parameter, "value": value,
        "objective": _num(new.objective) if ok else None,
        "inertia_cancellation": _num(new.inertia_cancellation) if ok else None,
        "change_percent": (100.0 * (new.objective - base) / abs(base) if ok and base != 0 else None),
    }
    if not ok:
        entry["note"] = f"no design: {new.reason or new.status.value}"
    return entry


def _rank(entry: dict[str, Any]) -> tuple[int, float]:
    c = entry["change_percent"]
    return (1, 0.0) if c is None else (0, c)


def timed_analyse(problem: Problem, joint_result: JointResult) -> Analysis:
    """:func:`analyse` with the wall time and number of re-solves.

    The re-solves are independent jobs (each change, and each of the curve's two chains:
    :func:`analysis_jobs`), run on two cores by :func:`synth.forked.run` where the machine
    allows it (:func:`analyse_joints`); the values are those of running them one after the
    other here.

    Parameters
    ----------
    problem : Problem
    joint_result : JointResult
        A verified joint of ``problem`` (otherwise nothing is re-solved).

    Returns
    -------
    Analysis
    """
    return analyse_joints(problem, [joint_result])[0][0]


def analyse_joints(problem: Problem, joint_results: Sequence[JointResult],
                   here: Sequence[tuple[Callable[[], Any], float]] = ()) -> tuple[list[Analysis], list[Any]]:
    """Every joint's analysis, and the values of other jobs run first and in this process, in ONE
    :func:`synth.forked.run` (a forked child takes part of the re-solves, this process the rest).

    Parameters
    ----------
    problem : Problem
    joint_results : sequence of JointResult
        Joints of ``problem`` (an unverified one gets an empty analysis).
    here : sequence of (callable, float)
        Other independent jobs and their costs in units of :data:`WEIGHTS` (e.g. the CLI's
        simulation, whose compiled kernel the reports need in this process afterwards); in a
        serial run they come first.

    Returns
    -------
    analyses : list of Analysis
        One per joint; each ``seconds`` is the wall time of the whole run.
    values : list
        The values of ``here``'s jobs.
    """
    t0 = time.perf_counter()
    plans = [analysis_jobs(problem, jr) for jr in joint_results]
    jobs = [job for job, _ in here] + [job for p in plans for job in p.jobs]
    weights = [float(w) for _, w in here] + [w for p in plans for w in p.weights]
    outs = forked.run(jobs, weights, head_start=FORK_HEAD_START, here=range(len(here)))
    seconds = time.perf_counter() - t0
    at, analyses = len(here), []
    for p in plans:
        analyses.append(p.finish(outs[at: at + len(p.jobs)], seconds))
        at += len(p.jobs)
    return analyses, outs[: len(here)]


def with_analyses(problem: Problem, result: DesignResult, simulate: bool = False) -> tuple[DesignResult, int, float]:
    """``result`` with each verified joint's sensitivity and robustness curve and, with
    ``simulate``, its time-domain verification (for a ``result`` solved without it).

    With ``simulate``, the simulations and every joint's re-solves are the independent jobs of
    ONE :func:`analyse_joints` run: the simulations in this process (the reports need its compiled
    kernel afterwards), the re-solves shared with a forked child.  Without it,
    :func:`timed_analyse` for each joint.  The values are the serial ones either way.

    Parameters
    ----------
    problem : Problem
    result : DesignResult
        ``solve``'s result (with ``simulate``: solved with ``simulate=False``).
    simulate : bool
        Also run :func:`synth.sim.experiments.verification_metrics` on each verified design.

    Returns
    -------
    tuple of (DesignResult, int, float)
        The result, the number of re-solves and their wall time in seconds.
    """
    t0 = time.perf_counter()
    verified = [j for j in result.joints if j.verified]
    sims: list[Any] = [None] * len(verified)
    if simulate:
        from synth.sim.experiments import verification_metrics

        jobs = [(functools.partial(verification_metrics, problem, _joint(problem, j.name), j.gains), SIMULATION_WEIGHT)
                for j in verified]
        analyses, sims = analyse_joints(problem, verified, here=jobs)
    else:
        analyses = [timed_analyse(problem, j) for j in verified]
    done = {j.name: dataclasses.replace(j, sensitivity=a.sensitivity, robustness_curve=a.curve,
                                        **({"simulation": sim} if simulate else {}))
            for j, a, sim in zip(verified, analyses, sims)}
    joints = tuple(done.get(j.name, j) for j in result.joints)
    return (dataclasses.replace(result, joints=joints), sum(a.solves for a in analyses),
            time.perf_counter() - t0)


def _joint(problem: Problem, name: str) -> Joint:
    return next(j for j in problem.joints if j.name == name)


@dataclass(frozen=True)
class Jobs:
    """The re-solves of one joint as independent jobs, and how their values make an :class:`Analysis`.

    Attributes
    ----------
    jobs : list of callable
        One per change (its entry) and one per non-empty curve chain (its points); picklable values.
    weights : list of float
        Their expected costs (:data:`WEIGHTS`), for :func:`synth.forked.split`.
    n_changes : int
        How many of ``jobs`` are changes (they come first).
    """

    jobs: list[Callable[[], Any]]
    weights: list[float]
    n_changes: int

    def finish(self, outs: list[Any], seconds: float) -> Analysis:
        """The analysis from the jobs' values (in job order).

        Parameters
        ----------
        outs : list
            ``[job() for job in self.jobs]``.
        seconds : float
            Wall time of the re-solves.

        Returns
        -------
        Analysis
        """
        if not self.jobs:
            return Analysis([], [], 0.0, 0)
        entries = sorted(outs[: self.n_changes], key=_rank)
        points: dict[float, dict[str, Any]] = {}
        for chain in outs[self.n_changes:]:
            points.update({p["uncertainty"]: p for p in chain})
        curve = [points[u] for u in CURVE_UNCERTAINTY]
        return Analysis(entries, curve, seconds, self.n_changes + len(curve))


def analysis_jobs(problem: Problem, joint_result: JointResult) -> Jobs:
    """The re-solves of :func:`timed_analyse` as independent jobs (none for an unverified joint).

    Parameters
    ----------
    problem : Problem
    joint_result : JointResult
        A solved joint of ``problem``.

    Returns
    -------
    Jobs
    """
    if not joint_result.verified:
        return Jobs([], [], 0)
    joint = _joint(problem, joint_result.name)
    start = joint_result.gains
    base = joint_result.objective
    gains = start.as_dict()  # type: ignore[union-attr]

    def change(ch: Change) -> dict[str, Any]:
        new = resolve(problem, changed_joint(joint, ch), start)
        return _entry(joint_path(problem, joint, ch.path), ch.value, new, base)

    def chain(levels: tuple[float, ...]) -> list[dict[str, Any]]:
        prev, points = start, []
        for u in levels:
            unc = joint.robot.uncertainty.model_copy(update={"damping": u})
            new = resolve(problem, changed_joint(joint, Change("robot.uncertainty", unc)), prev)
            ok = new.verified and math.isfinite(new.objective)
            points.append({"uncertainty": u, "objective": _num(new.objective) if ok else None,
                           "inertia_cancellation": _num(new.inertia_cancellation) if ok else None})
            prev = new.gains if ok and new.gains is not None else prev
        return points

    chs = changes(joint, gains)
    chains = [c for c in curve_chains(float(joint.robot.uncertainty.damping)) if c]
    jobs: list[Callable[[], Any]] = [functools.partial(change, ch) for ch in chs]
    jobs += [functools.partial(chain, c) for c in chains]
    weights = [WEIGHTS.get(ch.path, WEIGHTS["other"]) for ch in chs] + [WEIGHTS["curve level"] * len(c) for c in chains]
    return Jobs(jobs, weights, len(chs))


def curve_chains(design_uncertainty: float) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """The order in which the curve's levels are re-solved: outward from the design's own
    uncertainty, each level warm-started from the one before it in its chain (the first of each
    chain from the design).

    Parameters
    ----------
    design_uncertainty : float
        ``robot.uncertainty.damping`` of the solved problem.

    Returns
    -------
    up : tuple of float
        The levels ``>= design_uncertainty``, ascending.
    down : tuple of float
        The levels below it, descending.
    """
    up = tuple(u for u in CURVE_UNCERTAINTY if u >= design_uncertainty)
    down = tuple(u for u in reversed(CURVE_UNCERTAINTY) if u < design_uncertainty)
    return up, down


def analyse(problem: Problem, joint_result: JointResult) -> tuple[list[dict[str, Any]], list[dict[str, Any]]]:
    """What limits a solved design, and the price of its robustness.

    Parameters
    ----------
    problem : Problem
        The problem the joint was solved in.
    joint_result : JointResult
        A verified joint of ``problem`` (an unverified one gives two empty lists).

    Returns
    -------
    sensitivity : list of dict
        ``{parameter, value, objective, inertia_cancellation, change_percent}`` per change
        (plus ``note`` when the re-solve found no design), best first.
    curve : list of dict
        ``{uncertainty, objective, inertia_cancellation}`` at each of :data:`CURVE_UNCERTAINTY`.
    """
    a = timed_analyse(problem, joint_result)
    return a.sensitivity, a.curve
