"""The NLP backend (synth.optimize.nlp, CasADi + IPOPT): objective, status mapping, interrupts."""

from __future__ import annotations


import numpy as np
import pytest

from synth.model.objective import objective
from synth.model.twoport import Gains, plants
from synth.optimize import nlp, nlp as nlpmod
from synth.optimize.data import constraint_grid, design_data, padded
from synth.optimize.status import Status

from helpers import problem_joints


@pytest.mark.parametrize("metric", ["log", "magnitude_db", "relative", "worst_case"])
def test_nlp_objective_matches_the_numpy_metric(metric: str) -> None:
    j = problem_joints("paper_example", [f"objective.metric={metric}", "objective.points=15"])[0]
    data = design_data(j)
    w = constraint_grid(data)
    problem = nlpmod.NlpProblem(data, len(w) + 4)
    r = problem.solve(data, np.array([1000.0, 75.0, 0.2]), padded(w, problem.n_omega))
    assert r.status.has_solution
    g = Gains(**dict(zip(("k", "w0", "m_m_ff", "b_m_ff", "m_s_ff", "b_s_ff", "b_c"), r.gains)))
    assert r.objective == pytest.approx(objective(j, g, plants(j)), rel=1e-6)


def test_casadi_interrupt_statuses_map_to_interrupted() -> None:
    assert nlp.map_status("NonIpopt_Exception_Thrown") is Status.INTERRUPTED
    assert nlp.map_status("User_Requested_Stop") is Status.INTERRUPTED
    assert not Status.INTERRUPTED.has_solution
    assert nlp.map_status("Solve_Succeeded") is Status.OPTIMAL


def test_nlp_raises_keyboardinterrupt_when_casadi_reports_the_interrupt() -> None:
    """CasADi swallows the KeyboardInterrupt inside IPOPT and returns a status; the compiled NLP re-raises it."""
    import numpy as np
    from types import SimpleNamespace

    def fake_problem(return_status: str) -> SimpleNamespace:
        class Solver:
            def __call__(self, **kw: object) -> dict[str, object]:
                return {"x": np.zeros(2), "f": 0.0, "lam_x": np.zeros(2), "lam_g": np.zeros(1)}

            def stats(self) -> dict[str, object]:
                return {"return_status": return_status, "iter_count": 3}

        return SimpleNamespace(parameters=lambda data, omega: np.zeros(1), _eps_start=lambda d, y, p: np.zeros(0),
                               _n={"stab": 1, "noise": 0, "epi": 0}, n_free=2, n_eps=0, solver=Solver())

    data = SimpleNamespace(to_unit=lambda v: np.asarray(v, float), from_unit=lambda v: np.asarray(v, float),
                           gains_vector=lambda v: np.asarray(v, float))
    for status in ("NonIpopt_Exception_Thrown", "User_Requested_Stop"):
        with pytest.raises(KeyboardInterrupt):
            nlp._Compiled.solve(fake_problem(status), data, np.zeros(2), np.ones(3))
    done = nlp._Compiled.solve(fake_problem("Solve_Succeeded"), data, np.zeros(2), np.ones(3))
    assert done.status is Status.OPTIMAL and done.return_status == "Solve_Succeeded"
