"""IPOPT's Hessian of the Lagrangian for a robust box, from one corner's SX Hessian.

:class:`synth.optimize.nlp.NlpProblem` maps one corner's objective over the corners of the robot
box in an MX graph; left to itself CasADi would differentiate that graph by forward-over-reverse
sweeps at every iteration.  :func:`hess_lag` instead builds the Hessian of one corner's
objective terms symbolically (SX) once, maps it over the corners with the multipliers as
weights and sums it, and adds the stability rows' Hessian and the epigraph squares.
"""

from __future__ import annotations

from typing import Any

from synth.optimize.data import DesignData

__all__ = ["SKIP_BELOW", "epigraph", "hess_lag", "jac_g"]

SKIP_BELOW = 1e-3
"""A corner's objective Hessian is left out of IPOPT's Hessian of the Lagrangian when its
multipliers are below this fraction of the largest corner's (:func:`hess_lag`).

The Hessian only shapes IPOPT's steps; its convergence test uses the exact gradients, so the
answer is the same to the solver's tolerance.  Measured on the bench problems (davinci_psm,
davinci_psm_3dof, paper_example, the opt_* problems and the 4-gain problem): equal objectives to
1e-9 relative at thresholds 0 to 1e-2, iteration counts within ±4, and the Hessian evaluations of
davinci_psm's 16 corners 4× cheaper (most corners of a worst-corner box are inactive, their
multipliers ~μ/slack)."""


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


def jac_g(ca: Any, data: DesignData, symbols: tuple[Any, Any, Any], terms: tuple[Any, Any], f_rest: Any,
          xvar: Any, pm: Any, corners_m: Any) -> Any:
    """IPOPT's constraint Jacobian, with each corner's objective gradient built in SX (reverse mode).

    Left to itself CasADi differentiates the mapped corner objectives of the epigraph rows in
    forward mode, one sweep per decision variable through every corner (the stability rows
    make the whole Jacobian tall).  Here the corners' terms ``o = (J_c, w_e² err_c)`` get their
    Jacobian ``∂o/∂y`` from one SX function mapped over the corners, and the epigraph rows
    ``E(o, eps)`` (:func:`epigraph`, linear in ``o``) are chained through it:
    ``∂E/∂y = (∂E/∂o)(∂o/∂y)``; the stability rows keep CasADi's own Jacobian.

    Parameters
    ----------
    ca : module
        ``casadi``.
    data : DesignData
        The structure (metric, robust aggregation).
    symbols : tuple
        The SX symbols ``(y, par, corner)`` of the single-corner objective.
    terms : tuple
        Its SX outputs ``(total, werr)``.
    f_rest : casadi.Function
        ``(y, par) -> stability rows (and noise rows)``.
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
    y, par, cc = symbols
    total, werr = terms
    nf, nc = int(y.numel()), int(corners_m.size2())
    worst_metric = data.metric == "worst_case"
    nw = int(werr.numel())
    outs = [total, ca.jacobian(total, y)] + ([werr, ca.jacobian(werr, y)] if worst_metric else [])
    grad_c = ca.Function("corner_gradient", [y, par, cc], outs)
    x = ca.MX.sym("x", xvar.numel())
    ym, eps = x[:nf], x[nf:]
    mapped = grad_c.map(nc)(ym, pm, corners_m)
    totals, d_tot = mapped[0], ca.transpose(ca.reshape(mapped[1], nf, nc))          # (1, nc), (nc, nf)
    if worst_metric:
        werrs, d_werr = mapped[2], ca.vertcat(*ca.horzsplit(mapped[3], nf))         # (nw, nc), (nw·nc, nf)
    else:
        werrs, d_werr = ca.MX.zeros(nw, nc), ca.MX.zeros(nw * nc, nf)
    o_t, o_w = ca.MX.sym("o_t", 1, nc), ca.MX.sym("o_w", nw, nc)
    e_sym = ca.vertcat(*epigraph(ca, data, o_t, o_w, eps)[0])
    rest = f_rest(ym, pm)
    jac_rest = ca.jacobian(rest, x)
    if int(e_sym.numel()):
        e_dy = ca.mtimes(ca.jacobian(e_sym, ca.vec(o_t)), d_tot) + ca.mtimes(ca.jacobian(e_sym, ca.vec(o_w)), d_werr)
        e_dx = ca.jacobian(e_sym, x) + ca.horzcat(e_dy, ca.MX(int(e_sym.numel()), int(eps.numel())))
        e_val, e_jac = ca.substitute([e_sym, e_dx], [o_t, o_w], [totals, werrs])
        g_all, jac = ca.vertcat(rest, e_val), ca.vertcat(jac_rest, e_jac)
    else:
        g_all, jac = rest, jac_rest
    return ca.Function("nlp_jac_g", [x, pm], [g_all, jac], ["x", "p"], ["g", "jac_g_x"])


def hess_lag(ca: Any, data: DesignData, symbols: tuple[Any, Any, Any], terms: tuple[Any, Any], f_rest: Any,
             xvar: Any, pm: Any, corners_m: Any, n_rest: int, n_g: int) -> Any:
    """IPOPT's Hessian of the Lagrangian, assembled from single-corner SX Hessians.

    ``σ f + λᵀ g`` has second derivatives only through each corner's objective terms (the
    mean ``total_c``, or the ``w_e² err`` rows of ``worst_case``), the stability rows and the
    epigraph squares ``eps_c²``; the per-corner Hessian ``∇²_y (α_c total_c + β_cᵀ werr_c)``
    is built symbolically once and mapped (summed) over the corners, which evaluates as fast
    as the inlined SX form and builds in a fraction of its time.

    Parameters
    ----------
    ca : module
        ``casadi``.
    data : DesignData
        The structure (metric, robust aggregation).
    symbols : tuple
        The SX symbols ``(y, par, corner)`` of the single-corner objective.
    terms : tuple
        Its SX outputs ``(total, werr)``.
    f_rest : casadi.Function
        ``(y, par) -> stability rows (and noise rows)``.
    xvar, pm : casadi.MX
        The NLP's decision variables (free gains, then epigraph variables) and parameters.
    corners_m : casadi.MX
        The corners, shape (4, n_corners), taken from ``pm``.
    n_rest, n_g : int
        Stability and noise rows; all constraint rows.

    Returns
    -------
    casadi.Function
        ``(x, p, lam_f, lam_g) -> triu(∇²ₓₓ (lam_f f + lam_gᵀ g))``, IPOPT's ``hess_lag``.
    """
    y, par, cc = symbols
    total, werr = terms
    nf, nc = int(y.numel()), int(corners_m.size2())
    worst_metric = data.metric == "worst_case"
    robust_worst = nc > 1 and data.robust == "worst"
    nw = int(werr.numel()) if worst_metric else 0
    alpha, beta = ca.SX.sym("alpha"), ca.SX.sym("beta", nw)
    lag_c = alpha * total + (ca.dot(beta, werr) if worst_metric else 0)
    h_c = ca.Function("corner_hessian", [y, par, cc, alpha, beta], [ca.hessian(lag_c, y)[0]])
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
    h_if = ca.Function.conditional("corner_hessian_if", h_c)
    mapped = h_if.map("corner_hessians", "serial", nc, [1, 2], [0])    # y, par shared; the Hessians summed
    lam_r = ca.SX.sym("lam_r", n_rest)   # the stability rows' Hessian built in SX (an MX Hessian builds 4x slower)
    h_rest = ca.Function("stability_hessian", [y, par, lam_r], [ca.hessian(ca.dot(lam_r, f_rest(y, par)), y)[0]])
    h_r = h_rest(ym, pm, lam_g[:n_rest])
    h_yy = mapped(active, ym, pm, corners_m, alphas, betas) + h_r
    n_eps = int(xvar.numel()) - nf
    diag = ca.MX.zeros(n_eps, 1)
    if worst_metric:   # rows eps_c² - w_e² err_c: 2 Σ λ per corner
        diag[:nc] = 2 * ca.transpose(ca.sum1(ca.reshape(epi[: nw * nc], nw, nc)))
    hess = ca.diagcat(h_yy, ca.diag(diag)) if n_eps else h_yy
    hess = ca.triu(ca.densify(hess))
    return ca.Function("nlp_hess_l", [x, pm, lam_f, lam_g], [hess], ["x", "p", "lam_f", "lam_g"],
                       ["triu_hess_gamma_x_x"])
