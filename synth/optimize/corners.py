"""An active set over the robot box's corners for the NLP of a worst-corner objective.

A robust objective ``J(g) = max_c J_c(g)`` over the 16 corners of a mass-and-damping box is
solved by IPOPT as an epigraph: ``t ≥ J_c(y)`` for every corner, ``min t``.  At the optimum only
1–3 corners carry multipliers, yet every iteration evaluates and differentiates all 16 (the band
of every environment at every corner: the bulk of a sweep point's IPOPT time).  The NLP is
therefore first solved on the :data:`NLP_CORNERS` corners that are worst at its starting designs
(:func:`active_corners`), and its answer is kept only when no other corner is worse there
(:func:`covers`): then ``(y*, t*)`` is feasible for the whole box's epigraph, whose feasible set
lies inside the subset's, so a local minimum of the subset problem is one of the whole problem
with zero multipliers on the other corners.  Otherwise :func:`synth.optimize.search.optimize_joint`
solves the whole box, as before.  Stability is unaffected: the constraints are on the box's
least-damped corner (:attr:`DesignData.stab`), kept whole, and the checker certifies the
design on every corner.

Measured on problems/sweep_damping.yaml (bench/bench_sweep.py): the 24 warm points' IPOPT time
falls by about a third, with the same rows.
"""

from __future__ import annotations

import dataclasses
from typing import Sequence

import numpy as np
from numpy.typing import NDArray

from synth.model.objective import corner_objectives
from synth.model.twoport import Gains, Plant
from synth.optimize.data import DesignData
from synth.spec.problem import Joint

__all__ = ["NLP_CORNERS", "active_corners", "covers", "with_corners"]

NLP_CORNERS = 4
"""Corners of the active set (a fixed count: one compiled problem serves every sweep point)."""


def active_corners(joint: Joint, data: DesignData, box: list[Plant], designs: Sequence[Gains],
                   size: int = NLP_CORNERS) -> NDArray[np.intp] | None:
    """The corners an NLP is first solved on: the ``size`` that rank worst at ``designs``.

    Each corner scores its best rank over the designs (0: the worst corner at some design), ties
    broken by its index; the ``size`` best-scored corners are returned in index order.

    Parameters
    ----------
    joint : Joint
    data : DesignData
        ``design_data(joint)`` (every corner).
    box : list of Plant
        The corners of the robot box, in ``data.corners`` order.
    designs : sequence of Gains
        The NLP's starting designs, best first.
    size : int
        Corners in the set.

    Returns
    -------
    ndarray of int, shape (size,), or None
        None when the objective is not a worst corner over more than ``size`` corners, or no
        design is given: the NLP takes the whole box.
    """
    if data.robust != "worst" or len(box) <= size or not designs:
        return None
    rank = np.full(len(box), len(box), dtype=int)
    for g in designs:
        values = corner_objectives(joint, g, box)
        order = np.lexsort((np.arange(len(box)), -values))          # worst first
        rank = np.minimum(rank, np.argsort(order))
    chosen = np.lexsort((np.arange(len(box)), rank))[:size]
    return np.sort(chosen).astype(np.intp)


def with_corners(data: DesignData, idx: NDArray[np.intp]) -> DesignData:
    """``data`` with the objective over the corners ``idx`` only (stability and grids unchanged).

    Parameters
    ----------
    data : DesignData
    idx : ndarray of int

    Returns
    -------
    DesignData
    """
    return dataclasses.replace(data, corners=data.corners[idx])


def covers(joint: Joint, box: list[Plant], idx: NDArray[np.intp], gains: Gains, rtol: float = 1e-12) -> bool:
    """True when no corner outside ``idx`` is worse at ``gains`` than the worst inside.

    Parameters
    ----------
    joint : Joint
    box : list of Plant
    idx : ndarray of int
    gains : Gains
    rtol : float
        Relative tolerance of the comparison.

    Returns
    -------
    bool
    """
    values = corner_objectives(joint, gains, box)
    return float(values.max()) <= float(values[idx].max()) * (1.0 + rtol) + 1e-15
