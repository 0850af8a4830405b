"""The quick warm path of :func:`synth.optimize.search.optimize_joint` (``warm_first=``): one
IPOPT start from a given design, refined on the shared constraint sample and exchanged with the
checker, without a screen: a local answer near the design.  (A sweep's neighbour is
:func:`beat_with`, one more candidate after the full search.)

It is what :mod:`synth.sensitivity` re-solves with: each change (a damping ×1.5, the loop rate
×2, a relaxed bound, a neighbouring uncertainty level) moves the optimum a little, and the
contract there is the objective of a fresh solve within 0.5 %.  When the single start is not
certified, the fuller warm path runs.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from synth.certify.checker import Verdict
from synth.certify.joint import certify_design
from synth.files import jsonable
from synth.model.objective import objective
from synth.model.twoport import Gains, Plant
from synth.optimize.candidates import candidate, free_values, gains_of, in_bounds, noise_ok, vector_of
from synth.optimize.data import DesignData, padded
from synth.optimize.dense import dense_violations
from synth.optimize.rounds import BEST_RTOL, exchange, multistart
from synth.optimize.starts import lazy_starts
from synth.spec.problem import Controller, Joint

if TYPE_CHECKING:
    from synth.optimize.nlp import NlpProblem
    from synth.optimize.nlp_result import NlpResult

__all__ = ["NEIGHBOUR_WIN", "WARM_SCREEN", "beat_with", "known_sample", "warm_full", "warm_quick"]

WARM_SCREEN = 5.0e5
"""Work budget of the coarse screen that vets a warm start (see :data:`synth.optimize.screen.WORK`)."""


NEIGHBOUR_WIN = 1e-3
"""A neighbour's first solve is refined only when it lands this much (relative) below the cold
answer (on problems/sweep_damping.yaml the refined neighbours that landed closer never beat it)."""


def warm_quick(joint: Joint, data: DesignData, nlp: NlpProblem, box: list[Plant], ctrl: Controller, start: Gains,
               omega: NDArray[np.float64], size: int, info: dict[str, Any]) -> tuple[Gains, float, Verdict] | None:
    """The quick warm path: one IPOPT start from ``start`` (no coarse screen), refined on the
    shared constraint sample and exchanged with the checker as in
    :func:`~synth.optimize.search.optimize_joint`; ``start`` itself when it is certified here and
    better.  The certified design and its objective; when that start is not certified, the
    fuller warm path's answer (two starts after a coarse screen; None when that fails too, and
    the cold search runs).  A local answer near ``start``: what a re-solve of a slightly changed
    problem asks (:mod:`synth.sensitivity`), not a sweep row that must equal a cold solve.

    Parameters
    ----------
    joint : Joint
    data : DesignData
        ``design_data(joint)``.
    nlp : NlpProblem
        The compiled problem of ``data``'s structure.
    box : list of Plant
        The corners of the robot box.
    ctrl : Controller
    start : Gains
        The design of the unchanged problem.
    omega : ndarray of float
        The initial constraint sample, rad/s.
    size : int
        Constraint slots of ``nlp``.
    info : dict
        Filled with ``warm_quick`` (and, when certified, the warm-start fields of the full path).

    Returns
    -------
    tuple of (Gains, float, Verdict) or None
    """
    nf, omega0 = len(data.free), omega
    known = nlp.recall(vector_of(start))      # the start's own IPOPT point, when this process solved it
    omega = known_sample(nlp, data, known, omega, size)
    first = nlp.solve(data, free_values(data, vector_of(start)), padded(omega, size), warm=known, local=True)
    solved, iterations, shared_rounds, omega = multistart(
        data, nlp, [candidate(data, (-1,) * nf, vector_of(start), math.nan, True, "warm")], omega, size,
        first=[first], local=True)
    r = solved[0]
    quick: dict[str, Any] = {"status": r.return_status, "iterations": iterations[0], "shared_rounds": shared_rounds,
                             "duals": known is not None}
    info["warm_quick"] = quick
    fuller = (joint, data, nlp, box, ctrl, start, omega0, size, info)
    if not r.status.has_solution:
        return warm_full(*fuller)
    g, rounds, v, _ = exchange(data, nlp, box, ctrl, gains_of(r.gains), omega, size, r, local=True)
    quick["exchange_rounds"] = rounds
    if g is None or v is None:
        return warm_full(*fuller)
    j = objective(joint, g, box)
    kept = _start_if_better(joint, data, box, ctrl, start, j, omega)
    if kept is not None:
        g, j, v = kept
        quick["kept_start"] = True
    quick["objective"] = jsonable(j)
    info["warm_start"] = True
    info["starts"], info["starts_reaching_best"], info["exchange_rounds"] = 1, 1, rounds
    info["nlp"] = {"starts": 1, "starts_reaching_best": 1, "statuses": [r.return_status], "iterations": iterations,
                   "shared_rounds": shared_rounds, "objectives": [jsonable(j)]}
    return g, j, v


def warm_full(joint: Joint, data: DesignData, nlp: NlpProblem, box: list[Plant], ctrl: Controller, start: Gains,
          omega: NDArray[np.float64], size: int, info: dict[str, Any]) -> tuple[Gains, float, Verdict] | None:
    """The warm path: IPOPT from ``start`` and, when the screen predicts it better than what
    ``start`` reached, from the best feasible point of a coarse screen (:data:`WARM_SCREEN` of the
    dense screen's budget; :func:`~synth.optimize.starts.lazy_starts`' rule) — refined on the same
    shared, growing constraint sample as the full search (:func:`~synth.optimize.rounds.multistart`)
    and sent to the same exchange with the checker.  The certified design and its objective when
    it is no worse than that screen's best point, else None (the full search runs).

    The fallback of :func:`warm_quick` (the sensitivity re-solves), whose contract is a fresh
    solve's objective within 0.5 %: a local answer, not a cold solve's.  It was the sweep's warm
    path until a row of problems/sweep_damping.yaml came out 3.8 % above its cold solve (the
    neighbour's basin; the screen's best point scored above both); sweeps now run the full
    search and :func:`beat_with`.

    Parameters
    ----------
    joint : Joint
    data : DesignData
        ``design_data(joint)``.
    nlp : NlpProblem
        The compiled problem of ``data``'s structure.
    box : list of Plant
        The corners of the robot box.
    ctrl : Controller
    start : Gains
        The neighbouring design.
    omega : ndarray of float
        The initial constraint sample, rad/s.
    size : int
        Constraint slots of ``nlp``.
    info : dict
        Filled with ``warm`` and, when the answer is kept, the warm-start fields.

    Returns
    -------
    tuple of (Gains, float, Verdict) or None
    """
    from synth.optimize.screen import screen

    scr = screen(data, omega, work=WARM_SCREEN)
    predicted = float(scr.objective[scr.feasible].min()) if scr.feasible.any() else math.inf
    nf = len(data.free)
    starts = [candidate(data, (-1,) * nf, vector_of(start), math.nan, True, "warm")]
    if scr.feasible.any():
        ok = np.flatnonzero(scr.feasible)
        i = int(ok[np.lexsort((ok, scr.objective[ok]))][0])
        starts.append(candidate(data, tuple(int(k) for k in scr.index[i]), scr.gains[i], float(scr.objective[i]), True,
                                "screen"))
    # the neighbour's design: a local solve from its own IPOPT point when this process solved it;
    # the screen's point runs only when the screen predicts it better than what the start reached
    known = nlp.recall(vector_of(start))
    omega = known_sample(nlp, data, known, omega, size)
    pre = nlp.solve(data, free_values(data, vector_of(start)), padded(omega, size), warm=known, local=True) \
        if known is not None else None
    starts, first = lazy_starts(joint, data, nlp, box, starts, omega, size, first=pre)
    solved, iterations, shared_rounds, omega = multistart(data, nlp, starts, omega, size, first=first,
                                                          local=known is not None)
    info["warm"] = {"statuses": [r.return_status for r in solved], "iterations": iterations,
                    "shared_rounds": shared_rounds, "screen_objective": jsonable(predicted)}
    scored = sorted(((objective(joint, gains_of(r.gains), box), i, r) for i, r in enumerate(solved)
                     if r.status.has_solution), key=lambda x: (x[0], x[1]))
    found: tuple[Gains, float, Verdict] | None = None
    rounds_total = 0
    for _, _, r in scored[:2]:
        g, rounds, v, _ = exchange(data, nlp, box, ctrl, gains_of(r.gains), omega, size, r)
        rounds_total += rounds
        if g is not None and v is not None:
            found = (g, objective(joint, g, box), v)
            break
    info["warm"]["exchange_rounds"] = rounds_total
    if found is None:
        return None
    g, j, v = found
    kept = _start_if_better(joint, data, box, ctrl, start, j, omega)
    if kept is not None:
        g, j, v = kept
        info["warm"]["kept_start"] = True
    info["warm"]["objective"] = jsonable(j)
    if not j <= predicted * (1 + BEST_RTOL):
        return None
    best_j = scored[0][0]
    reaching = sum(1 for x in scored if x[0] <= best_j * (1 + BEST_RTOL) + 1e-12)
    info["warm_start"] = True
    info["starts"], info["starts_reaching_best"], info["exchange_rounds"] = len(starts), reaching, rounds_total
    info["nlp"] = {"starts": len(starts), "starts_reaching_best": reaching, "statuses": info["warm"]["statuses"],
                   "iterations": iterations, "shared_rounds": shared_rounds,
                   "objectives": [jsonable(x[0]) for x in scored]}
    return g, j, v


def beat_with(joint: Joint, data: DesignData, nlp: NlpProblem, box: list[Plant], ctrl: Controller, start: Gains,
              omega: NDArray[np.float64], size: int, reached: float,
              info: dict[str, Any]) -> tuple[Gains, float, Verdict] | None:
    """A sweep's neighbouring design as one more candidate after the cold search: when it is
    certified here (and within the bounds and the noise limit) and already scores below
    ``reached`` (the cold answer's objective), a local IPOPT solve from it (restarted from its
    own IPOPT point when this process solved it), refined and exchanged with the checker only
    when it lands below ``reached``, and returned only when certified and better.

    A neighbour that scores below the cold answer only because it breaks this point's
    constraints (a less damped neighbour's feed-forward) is not refined: on
    problems/sweep_damping.yaml those were the 8 refinements of 25 points, 17 % of the sweep's
    time, and none beat the cold answer.

    A sweep row is the cold search's answer unless its neighbour's design beats it, so a row is
    never worse than a cold solve of the same point.  Started from the neighbour alone (the warm
    path of :func:`warm_full`, vetted by a coarse screen), the point (2.0, 0.6) N·s/m of
    problems/sweep_damping.yaml kept m_s_ff = 0.024 kg at J = 2.1899 where the cold search reaches
    J = 2.1099 with m_s_ff = 0: a screen value bounds its basin from above, it does not predict
    it, so no cheap screen tells the two apart.

    Parameters
    ----------
    joint : Joint
    data : DesignData
        The problem the cold answer was solved on (whole box or its active corners).
    nlp : NlpProblem
        Its compiled problem.
    box : list of Plant
        The corners of the robot box.
    ctrl : Controller
    start : Gains
        The neighbouring design.
    omega : ndarray of float
        The initial constraint sample, rad/s.
    size : int
        Constraint slots of ``nlp``.
    reached : float
        The cold answer's objective (``inf`` when it found none).
    info : dict
        Filled with ``neighbour``: its first solve's status, iterations and, when refined, objective.

    Returns
    -------
    tuple of (Gains, float, Verdict) or None
    """
    j_start = objective(joint, start, box)
    info["neighbour"] = {"objective_at_start": jsonable(j_start)}
    if not j_start < reached:     # the neighbour's design does not already beat the cold answer here
        return None
    info["neighbour"]["design_here"] = _design_here(data, box, ctrl, start) is not None
    if not info["neighbour"]["design_here"]:     # it beats the cold answer only outside the constraints
        return None
    known = nlp.recall(vector_of(start))
    w = known_sample(nlp, data, known, omega, size)
    local = known is not None
    pre = nlp.solve(data, free_values(data, vector_of(start)), padded(w, size), warm=known, local=local)
    note: dict[str, Any] = info["neighbour"]
    note.update(status=pre.return_status, iterations=pre.iterations)
    # on the initial sample a solve dips a little below its refined answer: refine only a clear win
    if not pre.status.has_solution or not objective(joint, gains_of(pre.gains), box) < reached * (1 - NEIGHBOUR_WIN):
        return None
    mine = candidate(data, (-1,) * len(data.free), vector_of(start), math.nan, True, "warm")
    solved, _, shared_rounds, w = multistart(data, nlp, [mine], w, size, first=[pre], local=local)
    r = solved[0]
    if not r.status.has_solution:
        return None
    g, rounds, v, _ = exchange(data, nlp, box, ctrl, gains_of(r.gains), w, size, r, local=local)
    if g is None or v is None:
        return None
    j = objective(joint, g, box)
    note.update(objective=jsonable(j), shared_rounds=shared_rounds, exchange_rounds=rounds)
    return (g, j, v) if j < reached * (1 - BEST_RTOL) else None


def known_sample(nlp: NlpProblem, data: DesignData, known: NlpResult | None, omega: NDArray[np.float64],
                 size: int) -> NDArray[np.float64]:
    """The constraint sample a warm solve from ``known`` starts with: the frequencies ``known``
    was solved on (those its exchange and shared rounds added where the design dipped) when it
    solved this same problem, else ``omega``.

    Restarting IPOPT from a remembered point with its multipliers needs the rows they belong to:
    on the initial sample the duals of the added frequencies land on other rows (a re-solve of
    the same problem took 25 L-BFGS iterations and a shared round instead of 3 iterations).  A
    neighbouring problem (a sweep point, a sensitivity change) starts from ``omega`` as a cold
    solve does: its neighbour's added frequencies cost it more iterations than they save
    (measured on problems/sweep_damping.yaml).

    Parameters
    ----------
    nlp : NlpProblem
        The compiled problem.
    data : DesignData
        The problem being solved.
    known : NlpResult or None
        A remembered solve (:meth:`~synth.optimize.nlp.NlpProblem.recall`).
    omega : ndarray of float
        The initial constraint sample, rad/s.
    size : int
        Constraint slots of the compiled problem.

    Returns
    -------
    ndarray of float
        Constraint frequencies, rad/s.
    """
    if known is None or known.omega is None or known.parameters is None or len(known.omega) != size:
        return omega
    w = np.unique(known.omega)
    same = np.array_equal(nlp.parameters(data, padded(w, size)), known.parameters)
    return w if same else omega


def _start_if_better(joint: Joint, data: DesignData, box: list[Plant], ctrl: Controller, start: Gains, j: float,
                     omega: NDArray[np.float64]) -> tuple[Gains, float, Verdict] | None:
    """``start`` itself with its objective and verdict, when it beats ``j`` and is a design here:
    within the bounds, under the noise limit, certified and (with a margin) inside it on the dense
    grid.  The exchange's deeper interior offsets cost a warm answer a little; an unchanged
    neighbour's design keeps it."""
    j_start = objective(joint, start, box)
    v_start = _design_here(data, box, ctrl, start) if j_start < j else None
    if v_start is None:
        return None
    margin_ok = data.margin == 0 or dense_violations(data, start, omega)[1] >= -1e-9
    return (start, j_start, v_start) if margin_ok else None


def _design_here(data: DesignData, box: list[Plant], ctrl: Controller, g: Gains) -> Verdict | None:
    """``g``'s verdict when it is a design of this problem: within the bounds, under the noise
    limit and certified on every corner of ``box``; else None."""
    if not (in_bounds(data, g) and noise_ok(data, g)):
        return None
    v = certify_design(box, g, ctrl)
    return v if v.absolutely_stable else None
