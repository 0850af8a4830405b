"""The cold search's first IPOPT solves: the screen's best start first, further ones only when predicted better.

:func:`synth.optimize.search.optimize_joint` picks up to ``N_SCREEN`` mutually distant feasible
screen points.  On every shipped and bench problem they descend into the same optimum (their
screen objectives are tied or above what the first start reaches), so solving all of them
first cost two thirds of a cold solve's NLP time.  :func:`lazy_starts` solves them in order and
skips a start unless its screen objective, less the largest descent an earlier start made from
its own screen point, lies below the best objective reached by :data:`START_MARGIN` — a start
whose basin would have to drop further below the screen than any solved start did is not run.
How many were skipped goes into the solver block (``nlp.starts_skipped``).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

from numpy.typing import NDArray
import numpy as np

from synth.model.objective import objective
from synth.model.twoport import Plant
from synth.optimize.candidates import Candidate, free_values, gains_of
from synth.optimize.data import DesignData, padded
from synth.spec.problem import Joint

if TYPE_CHECKING:
    from synth.optimize.nlp import NlpProblem, NlpResult

__all__ = ["START_MARGIN", "lazy_starts"]

START_MARGIN = 1e-4
"""A further start runs only when predicted better than the best objective reached by this
relative margin."""


def lazy_starts(joint: Joint, data: DesignData, nlp: NlpProblem, box: list[Plant], starts: list[Candidate],
                omega: NDArray[np.float64], size: int, first: NlpResult | None = None
                ) -> tuple[list[Candidate], list[NlpResult]]:
    """IPOPT from ``starts`` in order, skipping those not predicted better (module docstring).

    Parameters
    ----------
    joint : Joint
        The joint (its objective scores each result).
    data : DesignData
    nlp : NlpProblem
        The compiled problem.
    box : list of Plant
        The robot corners.
    starts : list of Candidate
        Screen points, best first.  Infeasible ones (nothing feasible on the screen) all run.
    omega : ndarray of float, shape (n,)
        Constraint frequencies, rad/s.
    size : int
        Constraint-frequency slots of ``nlp``.
    first : NlpResult, optional
        The solve from ``starts[0]``, already made.

    Returns
    -------
    ran : list of Candidate
        The starts solved, in order.
    solved : list of NlpResult
        Their results.
    """
    ran: list[Candidate] = []
    solved: list[NlpResult] = []
    best, descent = math.inf, 0.0
    for c in starts:
        if c.feasible and ran and math.isfinite(best) and not c.objective - descent < best * (1 - START_MARGIN):
            continue
        r = first if first is not None and not ran else nlp.solve(data, free_values(data, c.gains), padded(omega, size))
        ran.append(c)
        solved.append(r)
        if r.status.has_solution:
            j = objective(joint, gains_of(r.gains), box)
            best = min(best, j)
            if math.isfinite(c.objective):
                descent = max(descent, c.objective - j)
    return ran, solved
