"""The quick warm path of :func:`synth.optimize.search.optimize_joint` (``warm_first=``): one
IPOPT start from a given design, refined on the shared constraint sample and exchanged with the
checker, without the coarse screen and second start that make a sweep row equal a cold solve.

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
from synth.optimize.candidates import candidate, gains_of, in_bounds, noise_ok, vector_of
from synth.optimize.data import DesignData
from synth.optimize.dense import dense_violations
from synth.optimize.search import _exchange, _multistart, _warm
from synth.spec.problem import Controller, Joint

if TYPE_CHECKING:
    from synth.optimize.nlp import NlpProblem

__all__ = ["warm_quick"]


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
    solved, iterations, shared_rounds, omega = _multistart(
        data, nlp, [candidate(data, (-1,) * nf, vector_of(start), math.nan, True, "warm")], omega, size)
    r = solved[0]
    quick: dict[str, Any] = {"status": r.return_status, "iterations": iterations[0], "shared_rounds": shared_rounds}
    info["warm_quick"] = quick
    fuller = (joint, data, nlp, box, ctrl, start, omega0, size, info)
    if not r.status.has_solution:
        return _warm(*fuller)
    g, rounds, v, _ = _exchange(data, nlp, box, ctrl, gains_of(r.gains), omega, size, r)
    quick["exchange_rounds"] = rounds
    if g is None or v is None:
        return _warm(*fuller)
    j = objective(joint, g, box)
    j_start = objective(joint, start, box)
    if j_start < j and in_bounds(data, start) and noise_ok(data, start):
        v_start = certify_design(box, start, ctrl)
        if v_start.absolutely_stable and (data.margin == 0 or dense_violations(data, start, omega)[1] >= -1e-9):
            g, j, v = start, j_start, v_start
            quick["kept_start"] = True
    quick["objective"] = jsonable(j)
    info["warm_start"] = True
    info["starts"], info["starts_reaching_best"], info["exchange_rounds"] = 1, 1, rounds
    info["nlp"] = {"starts": 1, "starts_reaching_best": 1, "statuses": [r.return_status], "iterations": iterations,
                   "shared_rounds": shared_rounds, "objectives": [jsonable(j)]}
    return g, j, v
