"""What one IPOPT solve of :class:`synth.optimize.nlp.NlpProblem` returns: :class:`NlpResult`,
and IPOPT's own ``return_status`` codes mapped onto the shared :class:`~synth.optimize.status.Status`
set (:func:`map_status`), as every solver backend of synth does.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from synth.optimize.status import Status

__all__ = ["map_status", "NlpResult"]

_STATUS = {
    # a solution
    "Solve_Succeeded": Status.OPTIMAL,
    "Solved_To_Acceptable_Level": Status.OPTIMAL_INACCURATE,
    "Feasible_Point_Found": Status.OPTIMAL_INACCURATE,
    "Search_Direction_Becomes_Too_Small": Status.OPTIMAL_INACCURATE,
    # no solution exists
    "Infeasible_Problem_Detected": Status.INFEASIBLE,
    "Diverging_Iterates": Status.UNBOUNDED,
    # the solver stopped short
    "Maximum_Iterations_Exceeded": Status.ITERATION_LIMIT,
    "Maximum_CpuTime_Exceeded": Status.ITERATION_LIMIT,
    "Maximum_WallTime_Exceeded": Status.ITERATION_LIMIT,
    "Restoration_Failed": Status.NUMERICAL_ERROR,
    "Error_In_Step_Computation": Status.NUMERICAL_ERROR,
    "Invalid_Number_Detected": Status.NUMERICAL_ERROR,
    # the problem or the call is wrong
    "Not_Enough_Degrees_Of_Freedom": Status.ERROR,
    "Invalid_Problem_Definition": Status.ERROR,
    "Invalid_Option": Status.ERROR,
    "Internal_Error": Status.ERROR,
    # CasADi catches the KeyboardInterrupt that Python's SIGINT (or synth's SIGTERM) handler raises
    # inside IPOPT's iteration and returns one of these; the NLP here is purely symbolic, so no other
    # non-IPOPT exception reaches IPOPT.
    "User_Requested_Stop": Status.INTERRUPTED,
    "NonIpopt_Exception_Thrown": Status.INTERRUPTED,
}
"""IPOPT's ``return_status`` codes -> :class:`~synth.optimize.status.Status`, by category."""


def map_status(ipopt_status: str | None) -> Status:
    """IPOPT's ``return_status`` -> :class:`~synth.optimize.status.Status` (unknown -> ERROR).

    Parameters
    ----------
    ipopt_status : str or None

    Returns
    -------
    Status
    """
    return _STATUS.get(str(ipopt_status), Status.ERROR)


@dataclass(frozen=True)
class NlpResult:
    """One IPOPT solve.

    Attributes
    ----------
    status : Status
    return_status : str
        IPOPT's own code.
    gains : ndarray, shape (7,)
    objective : float
        IPOPT's objective value (the metric, aggregated over corners).
    iterations : int
    seconds : float
    primal, lam_x, lam_g : ndarray, optional
        IPOPT's primal point (free gains in the unit box, then epigraph variables) and its
        multipliers, for a warm restart.
    omega : ndarray, optional
        The constraint slots (rad/s, padded) the solve ran with: the rows ``lam_g`` belongs to.
    parameters : ndarray, optional
        The solver's parameter vector (plant, environments, band, slots, …): which problem it solved.
    """

    status: Status
    return_status: str
    gains: NDArray[np.float64]
    objective: float
    iterations: int
    seconds: float
    primal: NDArray[np.float64] | None = None
    lam_x: NDArray[np.float64] | None = None
    lam_g: NDArray[np.float64] | None = None
    omega: NDArray[np.float64] | None = None
    parameters: NDArray[np.float64] | None = None
