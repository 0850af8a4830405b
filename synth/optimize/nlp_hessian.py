"""IPOPT's derivative functions (constraint Jacobian, objective gradient, Hessian of the Lagrangian).

:class:`synth.optimize.nlp.NlpProblem` maps one corner's objective over the corners of the robot
box in an MX graph; left to itself CasADi would differentiate that graph by forward sweeps (and
forward-over-reverse sweeps for the Hessian) through every corner at every iteration, and build
symbolic derivatives of the whole band and of every constraint slot.  The functions here
assemble IPOPT's ``jac_g``, ``grad_f`` and ``hess_lag`` from the chunked pieces of
:mod:`synth.optimize.nlp_chunks` (each corner's Jacobian and Hessian, the stability rows'),
chained through the epigraph rows of :func:`epigraph`.
"""

from __future__ import annotations

from typing import Any

from synth.optimize.data import DesignData
from synth.optimize.nlp_chunks import Pieces

__all__ = ["SKIP_BELOW", "epigraph", "grad_f", "hess_lag", "jac_g"]

SKIP_BELOW = 1e-3
"""A corner's objective Hessian is left out of IPOPT's Hessian of the Lagrangian when its
multipliers are below this fraction of the largest corner's (:func:`hess_lag`).

The Hessian only shapes IPOPT's steps; its convergence test uses the exact gradients, so a
solve ends at a KKT point to the solver's tolerance either way.  Measured on the bench problems
(davinci_psm, davinci_psm_3dof, paper_example, the opt_* problems and the 4-gain problem):
equal objectives to 1e-9 relative at thresholds 0 to 3e-2, iteration counts within ±4.  Most
corners of a worst-corner box are inactive (at the optimum 1–3 carry the multipliers; on the
way theirs are ~μ/slack): at 1e-3 davinci_psm's Hessian evaluations cost 1/4 of the full sum.
1e-2 saves a little more but changed a path: davinci_psm warm-started from a poor design then
landed 0.14 % above the cold optimum (tests/optimize/test_search.py)."""


def epigraph(ca: Any, data: DesignData, totals: Any, werrs: Any, eps: Any) -> tuple[list[Any], Any]:
    """The epigraph rows and the goal of the NLP from the corners' objective terms.

    With ``worst_case`` the rows ``eps_c² − w_e² err_{c,i}`` (corner-major, ``ne·nb`` per corner)
    bound each corner's worst weighted ``|ln r|`` by ``eps_c``; with a worst-corner box the rows
    ``t − J_c`` bound the corners by ``t`` (the last epigraph variable), which is the goal; else
    the goal is the corners' mean.

    Parameters
    ----------
    ca : module
        ``casadi``.
    data : DesignData
        The structure (metric, robust aggregation).
    totals, werrs : casadi.MX
        The corners' mean metrics, shape (1, n_corners), and ``w_e² err`` rows, shape (ne·nb, n_corners).
    eps : casadi.MX
        The epigraph variables: ``eps_c`` per corner with ``worst_case``, then ``t`` with a worst-corner box.

    Returns
    -------
    tuple of (list of casadi.MX, casadi.MX)
        The row blocks and the goal.
    """
    nc, nw = int(totals.size2()), int(werrs.size1())
    rows: list[Any] = []
    if data.metric == "worst_case":
        rows.append(ca.vec(ca.repmat(ca.transpose(eps[:nc]) ** 2, nw, 1) - werrs))
        per_corner = eps[:nc]
    else:
        per_corner = ca.transpose(totals)
    if nc > 1 and data.robust == "worst":
        t_all = eps[int(eps.numel()) - 1]
        rows.append(t_all - per_corner)
        return rows, t_all
    return rows, ca.sum1(per_corner) / nc


def jac_g(ca: Any, data: DesignData, pieces: Pieces, f_corner: Any, xvar: Any, pm: Any, corners_m: Any) -> Any:
    """IPOPT's constraint Jacobian, from the chunked derivative pieces.

    The corners' terms ``o = (J_c, w_e² err_c)`` get their Jacobian ``∂o/∂y`` from one corner's
    function mapped over the corners (:mod:`synth.optimize.nlp_chunks`: itself built for a
    chunk of band points), and the epigraph rows ``E(o, eps)`` (:func:`epigraph`, linear in
    ``o``) are chained through it: ``∂E/∂y = (∂E/∂o)(∂o/∂y)``; the stability rows come with
    their own chunked Jacobian.  (CasADi's own Jacobian of the mapped corners ran forward sweeps
    through every corner, one per decision variable.)

    Parameters
    ----------
    ca : module
        ``casadi``.
    data : DesignData
        The structure (metric, robust aggregation).
    pieces : Pieces
        The chunked derivative pieces.
    f_corner : casadi.Function
        ``(y, par, corner) -> (J_c, w_e² err_c)``, the values.
    xvar, pm : casadi.MX
        The NLP's decision variables (free gains, then epigraph variables) and parameters.
    corners_m : casadi.MX
        The corners, shape (4, n_corners), taken from ``pm``.

    Returns
    -------
    casadi.Function
        ``(x, p) -> (g, ∂g/∂x)``, IPOPT's ``jac_g``: the rows of the NLP (stability and noise
        rows, then the epigraph rows), evaluated with their Jacobian.
    """
    nf, nc = int(pieces.corner_jac.size1_in(0)), int(corners_m.size2())
    x = ca.MX.sym("x", xvar.numel())
    ym, eps = x[:nf], x[nf:]
    n_eps = int(eps.numel())
    totals, werrs = f_corner.map(nc)(ym, pm, corners_m)
    d = pieces.corner_jac.map(nc)(ym, pm, corners_m)
    d_tot, d_werr = ca.transpose(ca.reshape(d[0], nf, nc)), ca.vertcat(*ca.horzsplit(d[1], nf))   # (nc, nf), (nw·nc, nf)
    nw = int(werrs.size1())
    rest = pieces.rest(ym, pm)
    jac_rest = ca.horzcat(pieces.rest_jac(ym, pm), ca.MX(pieces.n_rest, n_eps))
    o_t, o_w = ca.MX.sym("o_t", 1, nc), ca.MX.sym("o_w", nw, nc)
    e_sym = ca.vertcat(*epigraph(ca, data, o_t, o_w, eps)[0])
    if not int(e_sym.numel()):
        return ca.Function("nlp_jac_g", [x, pm], [rest, jac_rest], ["x", "p"], ["g", "jac_g_x"])
    e_dy = ca.mtimes(ca.jacobian(e_sym, ca.vec(o_t)), d_tot)
    if int(d_werr.size1()):
        e_dy = e_dy + ca.mtimes(ca.jacobian(e_sym, ca.vec(o_w)), d_werr)
    e_dx = ca.jacobian(e_sym, x) + ca.horzcat(e_dy, ca.MX(int(e_sym.numel()), n_eps))
    e_val, e_jac = ca.substitute([e_sym, e_dx], [o_t, o_w], [totals, werrs])
    return ca.Function("nlp_jac_g", [x, pm], [ca.vertcat(rest, e_val), ca.vertcat(jac_rest, e_jac)], ["x", "p"],
                       ["g", "jac_g_x"])


def grad_f(ca: Any, data: DesignData, pieces: Pieces, f_corner: Any, xvar: Any, pm: Any, corners_m: Any) -> Any:
    """IPOPT's objective gradient: the goal of :func:`epigraph` chained through the corners'
    chunked Jacobians (the goal is an epigraph variable, or the corners' mean).

    Parameters
    ----------
    ca : module
        ``casadi``.
    data : DesignData
    pieces : Pieces
    f_corner : casadi.Function
        ``(y, par, corner) -> (J_c, w_e² err_c)``.
    xvar, pm : casadi.MX
        The NLP's decision variables and parameters.
    corners_m : casadi.MX
        The corners, shape (4, n_corners).

    Returns
    -------
    casadi.Function
        ``(x, p) -> (f, ∂f/∂x)``, IPOPT's ``grad_f``.
    """
    nf, nc = int(pieces.corner_jac.size1_in(0)), int(corners_m.size2())
    x = ca.MX.sym("x", xvar.numel())
    ym, eps = x[:nf], x[nf:]
    totals, werrs = f_corner.map(nc)(ym, pm, corners_m)
    o_t = ca.MX.sym("o_t", 1, nc)
    goal = epigraph(ca, data, o_t, ca.MX(int(werrs.size1()), nc), eps)[1]
    d_tot = ca.transpose(ca.reshape(pieces.corner_jac.map(nc)(ym, pm, corners_m)[0], nf, nc))
    g_dy = ca.mtimes(ca.jacobian(goal, ca.vec(o_t)), d_tot)
    g_dx = ca.jacobian(goal, x) + ca.horzcat(g_dy, ca.MX(1, int(eps.numel())))
    f_val, f_grad = ca.substitute([goal, g_dx], [o_t], [totals])
    return ca.Function("nlp_grad_f", [x, pm], [f_val, ca.densify(ca.transpose(f_grad))], ["x", "p"], ["f", "grad_f_x"])


def hess_lag(ca: Any, data: DesignData, pieces: Pieces, xvar: Any, pm: Any, corners_m: Any, n_g: int) -> Any:
    """IPOPT's Hessian of the Lagrangian, assembled from the chunked derivative pieces.

    ``σ f + λᵀ g`` has second derivatives only through each corner's objective terms (the
    mean ``total_c``, or the ``w_e² err`` rows of ``worst_case``), the stability rows and the
    epigraph squares ``eps_c²``: the corners' Hessians ``∇²_y (α_c total_c + β_cᵀ werr_c)``
    (:class:`~synth.optimize.nlp_chunks.Pieces` ``corner_hess``) mapped and summed over the corners
    (a corner with negligible multipliers is skipped, :data:`SKIP_BELOW`), plus the stability
    rows' and the epigraph squares'.

    Parameters
    ----------
    ca : module
        ``casadi``.
    data : DesignData
        The structure (metric, robust aggregation).
    pieces : Pieces
        The chunked derivative pieces.
    xvar, pm : casadi.MX
        The NLP's decision variables (free gains, then epigraph variables) and parameters.
    corners_m : casadi.MX
        The corners, shape (4, n_corners), taken from ``pm``.
    n_g : int
        All constraint rows.

    Returns
    -------
    casadi.Function
        ``(x, p, lam_f, lam_g) -> triu(∇²ₓₓ (lam_f f + lam_gᵀ g))``, IPOPT's ``hess_lag``.
    """
    nf, nc, n_rest = int(pieces.corner_jac.size1_in(0)), int(corners_m.size2()), pieces.n_rest
    worst_metric = data.metric == "worst_case"
    robust_worst = nc > 1 and data.robust == "worst"
    nw = int(pieces.corner_hess.size1_in(4))
    x, lam_f, lam_g = ca.MX.sym("x", xvar.numel()), ca.MX.sym("lam_f"), ca.MX.sym("lam_g", n_g)
    ym = x[:nf]
    epi = lam_g[n_rest:]
    if worst_metric:
        alphas = ca.MX.zeros(1, nc)
        betas = -ca.reshape(epi[: nw * nc], nw, nc)
    elif robust_worst:
        alphas, betas = -ca.transpose(epi[:nc]), ca.MX.zeros(0, nc)
    else:
        alphas, betas = ca.repmat(lam_f / nc, 1, nc), ca.MX.zeros(0, nc)
    # a corner whose multipliers are all below SKIP_BELOW of the largest corner's adds nothing
    # to the Newton step: its Hessian is not evaluated (a worst-corner box has 1–3 active corners)
    weight = ca.fabs(alphas) + (ca.sum1(ca.fabs(betas)) if worst_metric else 0)
    active = weight > SKIP_BELOW * ca.mmax(weight)
    h_if = ca.Function.conditional("corner_hessian_if", pieces.corner_hess)
    mapped = h_if.map("corner_hessians", "serial", nc, [1, 2], [0])    # y, par shared; the Hessians summed
    h_yy = mapped(active, ym, pm, corners_m, alphas, betas) + pieces.rest_hess(ym, pm, lam_g[:n_rest])
    n_eps = int(xvar.numel()) - nf
    diag = ca.MX.zeros(n_eps, 1)
    if worst_metric:   # rows eps_c² - w_e² err_c: 2 Σ λ per corner
        diag[:nc] = 2 * ca.transpose(ca.sum1(ca.reshape(epi[: nw * nc], nw, nc)))
    hess = ca.diagcat(h_yy, ca.diag(diag)) if n_eps else h_yy
    hess = ca.triu(ca.densify(hess))
    return ca.Function("nlp_hess_l", [x, pm, lam_f, lam_g], [hess], ["x", "p", "lam_f", "lam_g"],
                       ["triu_hess_gamma_x_x"])
