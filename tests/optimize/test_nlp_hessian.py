"""The NLP's own derivative functions (synth.optimize.nlp_hessian) against CasADi's automatic
ones on the same graph: the constraint Jacobian chained through one corner's SX gradient, and
the Hessian of the Lagrangian that leaves out corners with negligible multipliers."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

import synth.optimize.nlp as nlpmod
from synth.optimize.data import constraint_grid, design_data, padded
from synth.optimize.nlp_hessian import SKIP_BELOW
from synth.spec.load import load_problem
from helpers import FOUR_GAIN, REPO


def _compiled(metric: str, robust: str, source: object = None, extra: tuple[str, ...] = ("objective.points=8",)
              ) -> tuple[nlpmod.NlpProblem, np.ndarray, np.ndarray]:
    j = load_problem(source or REPO / "problems" / "davinci_psm.yaml",
                     [f"objective.metric={metric}", f"objective.robust={robust}", *extra]).joints[0]
    data = design_data(j)
    w = constraint_grid(data)
    size = len(w) + 4
    nlp = nlpmod.NlpProblem(data, size)
    par = nlp.parameters(data, padded(w, nlp.n_omega))
    rng = np.random.default_rng(3)
    x = np.concatenate([rng.uniform(0.2, 0.8, nlp.n_free), rng.uniform(0.5, 2.0, nlp.n_eps)])
    return nlp, x, par


@pytest.mark.parametrize("metric,robust", [("log", "worst"), ("worst_case", "worst"), ("log", "mean"),
                                           ("relative", "mean")])
def test_jacobian_equals_casadis_own(metric: str, robust: str) -> None:
    nlp, x, par = _compiled(metric, robust)
    pr = nlp.problem
    ref = ca.Function("ref", [pr["x"], pr["p"]], [pr["g"], ca.jacobian(pr["g"], pr["x"])])
    g_ref, j_ref = (np.asarray(v) for v in ref(x, par))
    out = nlp.solver.get_function("nlp_jac_g").call({"x": x, "p": par})
    assert np.allclose(np.asarray(out["g"]), g_ref, rtol=1e-12, atol=1e-12)
    j = np.asarray(ca.densify(out["jac_g_x"]))
    assert j.shape == j_ref.shape
    assert np.allclose(j, j_ref, rtol=1e-9, atol=1e-9 * np.abs(j_ref).max())
    assert np.abs(j_ref[-len(x):]).max() > 0          # the epigraph rows carry the objective's gradient


@pytest.mark.parametrize("source,extra", [
    (FOUR_GAIN, ("objective.points=51",)),                          # continuous, no delay: 3a/3b rows before the slots; a padded chunk
    (REPO / "problems" / "opt_noise_limit.yaml", ()),               # the force-noise rows after the slots
    (REPO / "problems" / "paper_example.yaml", ("objective.points=23",)),   # one corner
])
def test_derivatives_equal_casadis_own_on_other_structures(source: object, extra: tuple[str, ...]) -> None:
    nlp, x, par = _compiled("log", "worst", source, extra)
    pr = nlp.problem
    ref = ca.Function("ref", [pr["x"], pr["p"]], [ca.jacobian(pr["g"], pr["x"]), ca.gradient(pr["f"], pr["x"])])
    j_ref, g_ref = (np.asarray(ca.densify(v)) for v in ref(x, par))
    out = nlp.solver.get_function("nlp_jac_g").call({"x": x, "p": par})
    assert np.allclose(np.asarray(ca.densify(out["jac_g_x"])), j_ref, rtol=1e-9, atol=1e-9 * np.abs(j_ref).max())
    grad = nlp.solver.get_function("nlp_grad_f").call({"x": x, "p": par})["grad_f_x"]
    assert np.asarray(ca.densify(grad)).shape == g_ref.shape           # a column, as IPOPT reads it
    assert np.allclose(np.asarray(ca.densify(grad)), g_ref, rtol=1e-9, atol=1e-12)
    lam = -np.random.default_rng(2).uniform(0.1, 1.0, int(pr["g"].numel()))
    h, h_ref = _hessians(nlp, x, par, lam)
    assert np.allclose(h, h_ref, rtol=1e-9, atol=1e-9 * np.abs(h_ref).max())


def _hessians(nlp: nlpmod.NlpProblem, x: np.ndarray, par: np.ndarray, lam_g: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    pr = nlp.problem
    lf, lg = ca.MX.sym("lf"), ca.MX.sym("lg", pr["g"].numel())
    lag = lf * pr["f"] + ca.dot(lg, pr["g"])
    ref = ca.Function("ref", [pr["x"], pr["p"], lf, lg], [ca.triu(ca.hessian(lag, pr["x"])[0])])
    h_ref = np.asarray(ca.densify(ref(x, par, 1.0, lam_g)))
    h = nlp.solver.get_function("nlp_hess_l").call({"x": x, "p": par, "lam_f": 1.0, "lam_g": lam_g})
    return np.asarray(ca.densify(h["triu_hess_gamma_x_x"])), h_ref


def test_hessian_equals_casadis_own_and_leaves_out_inactive_corners_only() -> None:
    nlp, x, par = _compiled("log", "worst")
    n_g = int(nlp.problem["g"].numel())
    n_rest = nlp._n["stab"] + nlp._n["noise"]
    nc = n_g - n_rest                                  # one epigraph row t - J_c per corner
    assert nc == 16
    rng = np.random.default_rng(5)
    lam = np.concatenate([rng.uniform(-1.0, 0.0, n_rest), -rng.uniform(0.5, 1.0, nc)])   # IPOPT's signs: lower bounds
    h, h_ref = _hessians(nlp, x, par, lam)
    assert np.allclose(h, h_ref, rtol=1e-9, atol=1e-12)
    # corner 3 just above the threshold still counts; corner 7 just below it is left out
    big = 2.0
    lam[n_rest] = -big                                 # corner 0 carries the largest multiplier
    lam[n_rest + 3] = -big * SKIP_BELOW * (1 + 1e-6)
    lam[n_rest + 7] = -big * SKIP_BELOW * (1 - 1e-6)
    h, h_ref = _hessians(nlp, x, par, lam)
    without = lam.copy()
    without[n_rest + 7] = 0.0
    h_without = _hessians(nlp, x, par, without)[1]
    assert np.allclose(h, h_without, rtol=1e-9, atol=1e-12)
    assert not np.allclose(h, h_ref, rtol=1e-12, atol=0.0)          # the left-out corner did contribute
