"""The NLP of a robust box (one corner's objective mapped over the corners, with its own Hessian)
solves the same problem as the expanded form, and its objective is the numpy objective."""

from __future__ import annotations


import numpy as np
import pytest

import synth.optimize.nlp as nlpmod
from synth.model.objective import objective
from synth.model.twoport import Gains, plants
from synth.optimize.data import constraint_grid, design_data, padded
from synth.spec.load import load_problem
from helpers import REPO


GAINS = ("k", "w0", "m_m_ff", "b_m_ff", "m_s_ff", "b_s_ff", "b_c")


@pytest.mark.parametrize("metric,robust", [("log", "worst"), ("log", "mean"), ("worst_case", "worst"),
                                           ("relative", "mean")])
def test_mapped_nlp_equals_the_expanded_one_on_a_16_corner_box(metric: str, robust: str, monkeypatch) -> None:
    j = load_problem(REPO / "problems" / "davinci_psm.yaml",
                     [f"objective.metric={metric}", f"objective.robust={robust}", "objective.points=12"]).joints[0]
    data = design_data(j)
    assert len(data.corners) == 16 > nlpmod.EXPAND_CORNERS
    w = constraint_grid(data)
    size = len(w) + 4
    start = np.array([900.0, 300.0, 0.0])
    nlp = nlpmod.NlpProblem(data, size)
    mapped = nlp.solve(data, start, padded(w, nlp.n_omega))
    monkeypatch.setattr(nlpmod, "EXPAND_CORNERS", 100)          # the same problem as one expanded SX graph
    nlp = nlpmod.NlpProblem(data, size)
    expanded = nlp.solve(data, start, padded(w, nlp.n_omega))
    assert mapped.status.has_solution and expanded.status.has_solution
    assert mapped.objective == pytest.approx(expanded.objective, rel=1e-7)
    assert np.allclose(mapped.gains, expanded.gains, rtol=1e-5)
    g = Gains(**dict(zip(GAINS, mapped.gains)))
    assert mapped.objective == pytest.approx(objective(j, g, plants(j)), rel=1e-6)
    # and the optimum moved from the start (the objective's derivatives are not zero)
    assert abs(mapped.gains[0] - 900.0) > 1.0
