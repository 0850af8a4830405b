"""The convex inner problem (synth.optimize.convex, cvxpy + Clarabel)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from synth.certify.checker import certify
from synth.model.objective import objective
from synth.model.twoport import Gains, TwoPort, plants
from synth.optimize import convex as cvx
from synth.optimize.data import constraint_grid, design_data
from synth.optimize.status import Status

from helpers import problem_joints


def test_convex_inner_reaches_the_exact_boundary_of_the_worked_example() -> None:
    """docs/theory.md §3: b_m = 5, b_s = 25, k = 1000, w0 = 2π·12, continuous: m_s_ff ≤ 0.6488 kg."""
    j = problem_joints("paper_example", ["controller.free=[m_s_ff]", "controller.gains.k=1000.0",
                                  "controller.gains.m_s_ff=0.0", "controller.bounds.m_s_ff=[0.0, 1.0]"])[0]
    data = design_data(j)
    w = np.union1d(constraint_grid(data), np.linspace(30.0, 90.0, 600))
    inner = cvx.ConvexInner(data, len(w))
    r = inner.solve(data, data.fixed, w, iterations=3)
    assert r.status == Status.OPTIMAL
    m = r.gains[4]
    assert m == pytest.approx(0.6488, abs=1.5e-3)
    assert certify(TwoPort(plants(j)[0], Gains(k=1000.0, w0=2 * math.pi * 12, m_s_ff=0.6488 - 1e-3))).absolutely_stable
    assert not certify(TwoPort(plants(j)[0], Gains(k=1000.0, w0=2 * math.pi * 12, m_s_ff=0.6488 + 1e-3))).absolutely_stable


@pytest.mark.parametrize("metric", ["log", "magnitude_db", "relative", "worst_case"])
def test_convex_inner_solves_every_metric_and_improves_on_no_feedforward(metric: str) -> None:
    j = problem_joints("opt_robust_box", [f"objective.metric={metric}", "objective.points=12"])[0]
    data = design_data(j)
    w = constraint_grid(data)
    inner = cvx.ConvexInner(data, len(w))
    g = data.fixed.copy()
    g[0], g[1] = 800.0, 50.0
    r = inner.solve(data, g, w, iterations=3)
    assert r.status.has_solution
    assert data.lo[2] <= r.gains[4] <= data.hi[2] and data.lo[3] <= r.gains[5] <= data.hi[3]
    chosen = Gains(**dict(zip(("k", "w0", "m_m_ff", "b_m_ff", "m_s_ff", "b_s_ff", "b_c"), r.gains)))
    box = plants(j)
    assert objective(j, chosen, box) < objective(j, Gains(k=800.0, w0=50.0), box)
