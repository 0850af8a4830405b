"""Synthesis: the most transparent gains that the checker certifies absolutely stable.

For one joint, :func:`optimize_joint` chooses the free gains (any subset of ``k, w0, m_m_ff,
b_m_ff, m_s_ff, b_s_ff, b_c`` within their bounds) that minimise the objective of
:mod:`synth.model.objective` subject to Llewellyn's 3a–3c (with the required margin), the bounds and
an optional force-noise limit (:mod:`synth.model.noise`), over every corner of the robot box:

.. math::

    \\min_{g \\in [lo, hi]} \\; \\operatorname*{agg}_{c \\in \\text{corners}} J_c(g)
    \\quad \\text{s.t.} \\quad \\operatorname{Re} z_{11} \\ge \\mu b_m,\\;
    \\operatorname{Re} z_{22} \\ge \\mu b_s,\\; Q \\ge \\mu a^2 \\;\\; \\forall \\omega > 0,
    \\; \\forall c, \\qquad F_{noise}(g) \\le F_{max}.

The problem is non-convex in ``(k, w0)`` — and its objective ripples in ``k`` as a lightly
damped environment's resonance crosses the discrete band points — so the search is global:

1. **dense screen** (:mod:`synth.optimize.screen`): objective and sampled constraints of every
   point of a grid over all free gains, vectorised numpy.  (The convex inner problem of
   :mod:`synth.optimize.convex` seeded no better start on any shipped, bench or test problem.)
2. **multi-start NLP**: IPOPT (:mod:`synth.optimize.nlp`) over all free gains from the best
   non-adjacent screen points (sorted by objective, then grid index: deterministic), each after
   the first only when predicted better than the optimum reached (:mod:`synth.optimize.starts`).
   The starts share a constraint sample that grows by exchange wherever a solution dips below
   its constraints between samples (refined dense evaluation), and are re-solved.  A
   worst-corner objective over a robot box is first solved on the :data:`~synth.optimize.corners.NLP_CORNERS`
   corners worst at the starts (:mod:`synth.optimize.corners`), and that answer kept only when
   no other corner is worse there; else steps 2–3 run again on the whole box;
3. **exchange with the checker**: the best solution goes to the independent checker
   (:func:`synth.certify.joint.certify_design`: the exact sampled-data certificate of the
   discrete controller when ``controller.rate_hz`` is given, else the continuous one); where a
   condition fails, those frequencies (``θ·rate_hz`` for a sampled loop) join the sample and
   IPOPT re-solves from the current design, until the certificate passes (and the noise limit
   and margin hold).  If no NLP solution is certified, the best certified screen point is
   returned as ``OPTIMAL_INACCURATE``.

With a ``start`` (a sweep's neighbouring design) the full search runs as above, and the start
is one more candidate after it (:func:`~synth.optimize.warm.beat_with`): refined and exchanged
only when its design already scores below the cold answer, and kept only when certified and
better.  A sweep row is therefore never worse than a cold solve of its point; started from the
neighbour alone (the earlier warm path, vetted by a coarse screen) one row of
problems/sweep_damping.yaml was 3.8 % worse.  (The quick warm path of the sensitivity re-solves,
``warm_first=``, is a local answer near ``start`` by design.)

The required margin ``μ`` (``constraints.margin``) is enforced on the sample and checked on a
refined dense grid; the checker certifies ``μ = 0``.  Compiled problems are kept in ``cache``
keyed by the problem's structure (sweeps and reruns build once).  Nothing here prints.
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Callable

import numpy as np
from numpy.typing import NDArray

from synth.certify.checker import Verdict
from synth.certify.joint import certify_design
from synth.model.objective import objective
from synth.files import jsonable
from synth.model.twoport import Gains, Plant, plants
from synth.optimize.candidates import Candidate, binding_corner, candidate, free_values, gains_of, noise_ok, vector_of
from synth.optimize.corners import active_corners, covers, with_corners
from synth.optimize.data import EXTRA_SLOTS, FIRST_SLOTS, DesignData, constraint_grid, design_data
from synth.optimize.dense import dense_violations, explain_infeasible
from synth.optimize.rounds import BEST_RTOL, compiled_nlp, exchange, multistart
from synth.optimize.starts import lazy_starts
from synth.optimize.warm import beat_with
from synth.optimize.status import Status
from synth.spec.problem import GAIN_NAMES, Controller, Joint

if TYPE_CHECKING:
    from synth.optimize.nlp import NlpProblem, NlpResult
    from synth.optimize.screen import Screen

__all__ = ["N_STARTS", "N_SCREEN", "W0_USERS", "Outcome", "Solved", "compile_joint", "optimize_joint"]

W0_USERS = ("m_m_ff", "b_m_ff", "m_s_ff", "b_s_ff", "b_c")
"""The gains that act through the estimators ``w0`` shapes: with all of them zero ``w0`` is inert."""

N_STARTS = 2
"""Screen points certified as a fallback when no NLP solution is (and the starts when no
screen point is feasible)."""

N_SCREEN = 3
"""IPOPT starts from the dense numpy screen (best mutually distant feasible points)."""

_CACHE: dict[Any, Any] = {}


@dataclass(frozen=True)
class Outcome:
    """The optimizer's answer for one joint.

    Attributes
    ----------
    gains : Gains or None
        Certified by the checker when ``status`` has a solution; None otherwise.
    status : Status
    objective : float
        The joint's objective at ``gains`` (``nan`` without gains).
    info : dict
        JSON-ready: backend statuses, starts, starts reaching the best, iterations, exchange
        rounds, timings.
    """

    gains: Gains | None
    status: Status
    objective: float
    info: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class Solved:
    """One multi-start NLP result scored by the true objective.

    Attributes
    ----------
    result : NlpResult
    gains : Gains
    objective : float
        The joint's objective at ``gains``; ``inf`` without a solution.
    """

    result: NlpResult
    gains: Gains
    objective: float


def optimize_joint(joint: Joint, cache: dict[Any, Any] | None = None, start: Gains | None = None,
                   timings: dict[str, float] | None = None, warm_first: Callable[..., Any] | None = None) -> Outcome:
    """Most transparent certified gains of one joint.

    Parameters
    ----------
    joint : Joint
        A validated joint (``load_problem(...).joints[i]``).
    cache : dict, optional
        Compiled CasADi problems, keyed by structure; a module-level cache by default.
    start : Gains, optional
        A neighbouring sweep point's design: after the full search, one more candidate, kept
        when certified and better (``info["warm_start"] = True``; ``info["neighbour"]`` says
        what it did).
    timings : dict, optional
        Filled with the seconds of each phase (``build``, ``screen``, ``nlp``, ``exchange``,
        ``report``, ``total``; ``warm`` for a warm start), the same numbers as
        ``info["timings_s"]``.
    warm_first : callable, optional
        With ``start``, replaces the warm path above (:func:`synth.optimize.warm.warm_quick`).

    Returns
    -------
    Outcome
        ``OPTIMAL`` with certified gains; ``INFEASIBLE`` when no candidate satisfies the
        constraints; ``NOT_VERIFIED`` when candidates exist but none passes the checker.
    """
    t0 = time.perf_counter()
    cache = _CACHE if cache is None else cache
    timings = {} if timings is None else timings
    data = design_data(joint)
    box = plants(joint)
    ctrl = joint.controller
    omega = constraint_grid(data)
    info: dict[str, Any] = {"backend": "numpy (screen) / casadi+ipopt (full)", "free": list(data.free),
                            "corners": len(box), "warm_start": False}
    from synth.optimize.screen import screen

    timings["build"] = 0.0

    if start is not None and warm_first is None:   # a sweep's neighbour: the cold search, then its design
        return _cold_then_neighbour(joint, cache, data, box, omega, start, timings, t0)
    if start is not None:   # the quick warm path (sensitivity re-solves): one local solve + exchange
        t = time.perf_counter()
        sub = active_corners(joint, data, box, [start])
        for d in _nlp_data(data, sub):
            nlp = _compiled(joint, cache, d, timings)
            warm = warm_first(joint, d, nlp, box, ctrl, start, omega, nlp.n_omega, info)
            if warm is not None and (d is data or covers(joint, box, sub, warm[0])):   # type: ignore[arg-type]
                timings["warm"] = time.perf_counter() - t
                _corners_info(info, d, data, sub)
                g, j, v = warm
                return _finish(joint, d, box, ctrl, g, j, v, "nlp", omega, info, timings, t0, nlp)
        timings["warm"] = time.perf_counter() - t

    # 1. dense numpy screen: the starts, where the objective's ripple in k hides minima
    t = time.perf_counter()
    scr = screen(data, omega)
    timings["screen"] = time.perf_counter() - t
    info["screen"] = {"points": int(scr.objective.size), "feasible": int(scr.feasible.sum()),
                      "best_objective": jsonable(float(scr.objective[scr.feasible].min())) if scr.feasible.any() else None}
    info["grid"] = {"outer": list(data.free), "points": int(scr.objective.size), "feasible": int(scr.feasible.sum())}
    starts = _pick_starts(data, scr)

    # 2.-3. on the corners worst at the starts, then (when another corner is worse at the answer
    # or nothing is certified) on the whole box
    sub = active_corners(joint, data, box, [c.design for c in starts])
    timings["nlp"] = timings["exchange"] = 0.0
    for d in _nlp_data(data, sub):
        nlp = _compiled(joint, cache, d, timings)
        found, good = _nlp_stage(joint, d, nlp, box, ctrl, starts, omega, info, timings)
        if found is not None and (d is data or covers(joint, box, sub, found[0])):   # type: ignore[arg-type]
            break
    _corners_info(info, d, data, sub)
    if found is None:
        timings["total"] = time.perf_counter() - t0
        info["timings_s"] = timings
        status = Status.NOT_VERIFIED if good or bool(scr.feasible.any()) else Status.INFEASIBLE
        info["status"] = status.value
        info["reason"] = explain_infeasible(data, status)
        return Outcome(None, status, math.nan, info)
    g, j, v, source = found
    return _finish(joint, d, box, ctrl, g, j, v, source, omega, info, timings, t0, nlp)


def _cold_then_neighbour(joint: Joint, cache: dict[Any, Any], data: DesignData, box: list[Plant],
                         omega: NDArray[np.float64], start: Gains, timings: dict[str, float], t0: float) -> Outcome:
    """The cold search's answer, or the neighbour's design refined (:func:`~synth.optimize.warm.beat_with`)
    when that is certified and better (``info["warm_start"] = True``)."""
    cold = optimize_joint(joint, cache, timings=timings)
    t = time.perf_counter()
    idx = cold.info.get("active_corners")
    sub = None if idx is None else np.array(idx, dtype=np.intp)
    d = data if sub is None else with_corners(data, sub)
    nlp = compile_joint(joint, cache, d)
    info = dict(cold.info)
    reached = cold.objective if cold.gains is not None else math.inf
    better = beat_with(joint, d, nlp, box, joint.controller, start, omega, nlp.n_omega, reached, info)
    timings["warm"] = time.perf_counter() - t
    if better is None or not (sub is None or covers(joint, box, sub, better[0])):
        return dataclasses.replace(cold, info={**info, "timings_s": {**timings, "total": time.perf_counter() - t0}})
    g, j, v = better
    info["warm_start"] = True
    return _finish(joint, d, box, joint.controller, g, j, v, "nlp", omega, info, timings, t0, nlp)


def _nlp_data(data: DesignData, sub: NDArray[np.intp] | None) -> list[DesignData]:
    """The problems the NLP stages try in turn: on the active corners ``sub``, then the whole box."""
    return [data] if sub is None else [with_corners(data, sub), data]


def _corners_info(info: dict[str, Any], used: DesignData, data: DesignData, sub: NDArray[np.intp] | None) -> None:
    """``info["nlp_corners"]``: how many corners the kept NLP answer was solved on;
    ``info["active_corners"]``: their indices in the box (None: the whole box)."""
    info["nlp_corners"] = len(used.corners)
    info["active_corners"] = None if used is data or sub is None else [int(i) for i in sub]


def _compiled(joint: Joint, cache: dict[Any, Any], data: DesignData, timings: dict[str, float]) -> NlpProblem:
    t = time.perf_counter()
    nlp = compile_joint(joint, cache, data)
    timings["build"] += time.perf_counter() - t
    return nlp


def _nlp_stage(joint: Joint, data: DesignData, nlp: NlpProblem, box: list[Plant], ctrl: Controller,
               starts: list[Candidate], omega: NDArray[np.float64], info: dict[str, Any],
               timings: dict[str, float]) -> tuple[tuple[Gains, float, Verdict, str] | None, list[Solved]]:
    """Steps 2 and 3 of :func:`optimize_joint` on ``data``'s corners: the multi-start NLP on a
    shared, growing constraint sample, then the exchange with the checker on the best candidates
    (the certified screen points as a fallback).  The certified design with its objective over
    ``box``, verdict and source (or None), and the scored NLP results."""
    size = nlp.n_omega
    t = time.perf_counter()
    ran, first = lazy_starts(joint, data, nlp, box, starts, omega, size)   # best first; more only if predicted better
    skipped = len(starts) - len(ran)
    solved, iterations, shared_rounds, omega = multistart(data, nlp, ran, omega, size, first=first)
    results = []
    for r in solved:
        g = gains_of(r.gains)
        results.append(Solved(r, g, objective(joint, g, box) if r.status.has_solution else math.inf))
    timings["nlp"] += time.perf_counter() - t
    good = sorted((x for x in results if math.isfinite(x.objective)), key=lambda x: x.objective)
    best_j = good[0].objective if good else math.inf
    info["nlp"] = {"starts": len(ran), "starts_skipped": skipped,
                   "starts_reaching_best": sum(1 for x in good if x.objective <= best_j * (1 + BEST_RTOL) + 1e-12),
                   "statuses": [x.result.return_status for x in results],
                   "iterations": iterations, "shared_rounds": shared_rounds,
                   "objectives": [jsonable(x.objective) for x in results]}
    info["starts"] = info["nlp"]["starts"]
    info["starts_reaching_best"] = info["nlp"]["starts_reaching_best"]

    t = time.perf_counter()
    rounds_total = 0
    found: tuple[Gains, float, Verdict, str] | None = None
    for cand in good[:2]:
        g, rounds, v, w_used = exchange(data, nlp, box, ctrl, cand.gains, omega, size, cand.result)
        rounds_total += rounds
        if g is not None:
            found = (g, objective(joint, g, box), v, "nlp")
            info["constraint_frequencies"] = int(len(w_used))
            break
    if found is None:
        for c in ran[:N_STARTS]:
            if c.feasible:
                g = c.design
                v = certify_design(box, g, ctrl)
                if v.absolutely_stable and noise_ok(data, g):
                    found = (g, objective(joint, g, box), v, "screen")
                    break
    timings["exchange"] += time.perf_counter() - t
    info["exchange_rounds"] = rounds_total
    return found, good


def _finish(joint: Joint, data: DesignData, box: list[Plant], ctrl: Controller, g: Gains, j: float, v: Verdict,
            source: str, omega: NDArray[np.float64], info: dict[str, Any], timings: dict[str, float],
            t0: float, nlp: NlpProblem) -> Outcome:
    """The :class:`Outcome` of a certified design: status, certificate, binding corner, noise, margin."""
    t = time.perf_counter()
    g, j, v = _inert_w0_stated(joint, data, box, ctrl, g, j, v, info, nlp)
    status = Status.OPTIMAL if source == "nlp" else Status.OPTIMAL_INACCURATE
    info["source"] = source
    info["status"] = status.value
    info["certificate"] = v.certificate
    info["binding"] = v.binding
    if len(box) > 1:
        info["binding_corner"] = binding_corner(box, g, ctrl)
    if data.noise is not None:
        from synth.model.noise import force_noise

        fn = force_noise(g, data.noise[0], data.noise[1], data.noise[2], delay_samples=data.delay_samples)
        info["force_noise_rms_N"] = {"master": fn.master, "slave": fn.slave, "limit": data.noise[3]}
    if data.margin > 0:   # the checker certifies mu = 0; the margin is checked on a refined dense grid
        info["margin"] = {"required": data.margin, "dense_min_normalised": dense_violations(data, g, omega)[1]}
    timings["report"] = time.perf_counter() - t
    timings["total"] = time.perf_counter() - t0
    info["timings_s"] = timings
    return Outcome(g, status, float(j), info)


def compile_joint(joint: Joint, cache: dict[Any, Any], data: DesignData | None = None) -> NlpProblem:
    """The compiled NLP :func:`optimize_joint` solves ``joint`` with, built into ``cache`` if it is
    not there (a sweep's forkserver compiles it once before forking its workers).

    Parameters
    ----------
    joint : Joint
    cache : dict
        Compiled problems, keyed by structure (:func:`~synth.optimize.rounds.compiled_nlp`).
    data : DesignData, optional
        ``design_data(joint)``, when the caller has it.

    Returns
    -------
    NlpProblem
        Its ``n_omega`` is the slot count the solves pad to.
    """
    data = design_data(joint) if data is None else data
    n = len(constraint_grid(data))
    return compiled_nlp(cache, data, n + EXTRA_SLOTS, first=n + FIRST_SLOTS)


def _inert_w0_stated(joint: Joint, data: DesignData, box: list[Plant], ctrl: Controller, g: Gains, j: float,
                     v: Verdict, info: dict[str, Any], nlp: NlpProblem) -> tuple[Gains, float, Verdict]:
    """``g`` with a free ``w0`` at its stated value when nothing uses it.

    ``w0`` only shapes the estimates that the feed-forward gains and ``b_c`` multiply; with all
    of them zero the force laws, the certificate and the objective do not depend on it, and the
    search leaves it wherever IPOPT's regularisation drifted (near a bound on
    problems/davinci_psm.yaml).  The design keeps the problem's stated ``w0`` instead, once the
    checker certifies it and the objective is unchanged (``info["inert"] = ["w0"]``).
    """
    if "w0" not in data.free or any(getattr(g, n) != 0.0 for n in W0_USERS):
        return g, j, v
    stated = float(data.fixed[GAIN_NAMES.index("w0")])
    if stated == g.w0:
        return g, j, v
    g2 = g.with_(w0=stated)
    j2 = objective(joint, g2, box)
    v2 = certify_design(box, g2, ctrl)
    if not (v2.absolutely_stable and noise_ok(data, g2) and j2 <= j * (1 + 1e-12) + 1e-15):
        return g, j, v
    known = nlp.recall(vector_of(g))
    if known is not None and known.primal is not None:
        # the warm re-solves from this design start from its IPOPT point moved to the stated w0 (at
        # the drifted w0, a neighbour's local solve stays in the flat valley of a zero feed-forward:
        # sweep_damping's 4.8 N·s/m point from the 1.2 one, J 1.5059 against the cold 1.4785)
        i = data.free.index("w0")
        primal, lam_x = known.primal.copy(), None if known.lam_x is None else known.lam_x.copy()
        primal[i] = data.to_unit(free_values(data, vector_of(g2)))[i]
        if lam_x is not None:
            lam_x[i] = 0.0                           # off its bound: no bound multiplier
        nlp.remember(dataclasses.replace(known, gains=vector_of(g2), primal=primal, lam_x=lam_x))
    info["inert"] = ["w0"]
    return g2, j2, v2


# --------------------------------------------------------------------------------------------
# stages


def _pick_starts(data: DesignData, scr: Screen) -> list[Candidate]:
    """IPOPT starts: the best :data:`N_SCREEN` feasible dense-screen points, mutually free of
    grid neighbours (Chebyshev distance ≥ 2 in grid index) and apart in the unit box (distance
    ≥ 0.08).  When nothing is feasible, the :data:`N_STARTS` points of least objective.
    Deterministic: ties are broken by grid index."""
    ok = np.flatnonzero(scr.feasible)
    pool_idx = ok if ok.size else np.arange(scr.objective.size)
    best = pool_idx[np.lexsort((np.arange(pool_idx.size), scr.objective[pool_idx]))][:400]
    n = N_SCREEN if ok.size else N_STARTS
    chosen: list[Candidate] = []
    for i in best:
        if len(chosen) == n:
            break
        c = candidate(data, tuple(int(k) for k in scr.index[i]), scr.gains[i], float(scr.objective[i]),
                      bool(scr.feasible[i]), "screen")
        near_grid = any(max((abs(a - b) for a, b in zip(c.index, d.index)), default=2) < 2 for d in chosen)
        near_unit = any(float(np.max(np.abs(c.unit - d.unit), initial=1.0)) < 0.08 for d in chosen)
        if not near_grid and not near_unit:
            chosen.append(c)
    return chosen


# --------------------------------------------------------------------------------------------
# helpers


