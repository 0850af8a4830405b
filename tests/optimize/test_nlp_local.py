"""The local solver of :class:`synth.optimize.nlp.NlpProblem` (``solve(local=True)``): L-BFGS,
restarted from a remembered design's primal and dual point, handing over to the exact Hessian
when it stalls; and the memory of certified designs' IPOPT points."""

from __future__ import annotations

import numpy as np
import pytest

import synth.optimize.nlp as nlpmod
from synth.optimize.candidates import free_values, vector_of
from synth.optimize.data import EXTRA_SLOTS, constraint_grid, design_data, padded
import synth.optimize.search as search
from synth.optimize.search import optimize_joint
from synth.sensitivity import Change, changed_joint
from helpers import problem_joints


def _design() -> tuple[object, object, nlpmod.NlpProblem, np.ndarray, int]:
    """davinci_psm solved (default box) on the whole box (no active set of corners: the changed
    problems below are built whole), the compiled problem it ran on, its grid and slots."""
    joint = problem_joints("davinci_psm")[0]
    cache: dict = {}
    with pytest.MonkeyPatch.context() as m:
        m.setattr(search, "active_corners", lambda *a, **k: None)
        out = optimize_joint(joint, cache=cache)
    (nlp,) = [v for v in cache.values() if isinstance(v, nlpmod.NlpProblem)]
    return joint, out, nlp, constraint_grid(design_data(joint)), nlp.n_omega


def test_local_resolve_of_a_changed_problem_equals_the_exact_one() -> None:
    """Slave damping x1.5: the local solve from the design's point (with its duals) reaches the
    exact-Hessian optimum within 1e-6 and needs fewer iterations than the exact solver from there."""
    joint, out, nlp, _, size = _design()
    known = nlp.recall(vector_of(out.gains))
    assert known is not None and known.lam_g is not None          # the design's IPOPT point was remembered
    changed = changed_joint(joint, Change("robot.slave.damping", 1.8))
    data = design_data(changed)
    w = padded(constraint_grid(data), size)
    x0 = free_values(data, vector_of(out.gains))
    local = nlp.solve(data, x0, w, warm=known, local=True)
    exact = nlp.solve(data, x0, w, warm=known)
    assert local.status.has_solution and exact.status.has_solution
    assert local.objective == pytest.approx(exact.objective, rel=1e-6)
    # k and the feed-forward agree; w0 is free where the feed-forward it filters is zero
    assert local.gains[4] == exact.gains[4] == 0.0 or np.isclose(local.gains[1], exact.gains[1], rtol=1e-3)
    assert np.allclose(local.gains[[0, 4]], exact.gains[[0, 4]], rtol=1e-5, atol=1e-9)
    assert local.iterations < exact.iterations
    assert local.objective < 1.86 < exact.objective * 1.02           # it moved: the design's J was 1.99


def test_a_stalled_local_solve_hands_over_to_the_exact_hessian(monkeypatch: pytest.MonkeyPatch) -> None:
    """With one L-BFGS iteration allowed, the exact solver continues and reaches its own optimum."""
    monkeypatch.setattr(nlpmod, "LBFGS_ITER", 1)
    joint = problem_joints("davinci_psm", ["robot.uncertainty.damping=0", "robot.uncertainty.mass=0"])[0]
    data = design_data(joint)
    w = constraint_grid(data)
    size = len(w) + EXTRA_SLOTS
    nlp = nlpmod.NlpProblem(data, size)
    size = nlp.n_omega                       # the slots it compiled: whole chunks
    start = np.array([600.0, 75.0, 0.1])
    local = nlp.solve(data, start, padded(w, size), local=True)
    exact = nlp.solve(data, start, padded(w, size))
    assert local.status.has_solution and local.iterations > 1
    assert local.objective == pytest.approx(exact.objective, rel=1e-7)


def test_remembered_points_are_found_by_their_exact_gains_and_bounded() -> None:
    """recall() returns the point of exactly those gains; only the last REMEMBERED are kept."""
    joint = problem_joints("paper_example")[0]
    data = design_data(joint)
    w = constraint_grid(data)
    nlp = nlpmod.NlpProblem(data, len(w) + 4)
    r = nlp.solve(data, np.array([300.0, 100.0]) if len(data.free) == 2 else data.lo, padded(w, nlp.n_omega))
    nlp.remember(r)
    assert nlp.recall(r.gains) is r
    nudged = r.gains.copy()
    nudged[0] *= 1 + 1e-12
    assert nlp.recall(nudged) is None
    for i in range(nlpmod.REMEMBERED):
        g = r.gains.copy()
        g[0] = 1000.0 + i
        nlp.remember(nlpmod.NlpResult(r.status, r.return_status, g, r.objective, 0, 0.0, r.primal, r.lam_x, r.lam_g))
    assert nlp.recall(r.gains) is None                             # the oldest went first
    assert nlp.recall(np.r_[1000.0 + nlpmod.REMEMBERED - 1, r.gains[1:]]) is not None
