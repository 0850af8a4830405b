"""Solver outcomes (synth.optimize.status): the mapping of solver codes and which have a solution."""

from __future__ import annotations


from synth.optimize import convex as cvx, nlp as nlpmod
from synth.optimize.status import Status


# --------------------------------------------------------------------------------------------
# backends


def test_status_maps() -> None:
    assert cvx.map_status("optimal") == Status.OPTIMAL
    assert cvx.map_status("optimal_inaccurate") == Status.OPTIMAL_INACCURATE
    assert cvx.map_status("infeasible_inaccurate") == Status.INFEASIBLE
    assert cvx.map_status("user_limit") == Status.ITERATION_LIMIT
    assert cvx.map_status("something new") == Status.ERROR
    assert nlpmod.map_status("Solve_Succeeded") == Status.OPTIMAL
    assert nlpmod.map_status("Solved_To_Acceptable_Level") == Status.OPTIMAL_INACCURATE
    assert nlpmod.map_status("Infeasible_Problem_Detected") == Status.INFEASIBLE
    assert nlpmod.map_status("Maximum_Iterations_Exceeded") == Status.ITERATION_LIMIT
    assert nlpmod.map_status("Restoration_Failed") == Status.NUMERICAL_ERROR
    assert nlpmod.map_status(None) == Status.ERROR


def test_a_status_string_has_a_solution_when_optimal_or_inaccurate() -> None:
    from synth.optimize.status import has_solution

    assert has_solution("optimal") and has_solution(Status.OPTIMAL_INACCURATE) and has_solution("optimal_inaccurate")
    assert not any(has_solution(v) for v in ("not_verified", "infeasible", "input_error", None, float("nan")))
