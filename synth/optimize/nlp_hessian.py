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

__all__ = ["hess_lag"]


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
    mapped = h_c.map("corner_hessians", "serial", nc, [0, 1], [0])    # y, par shared; the Hessians summed
    lam_r = ca.SX.sym("lam_r", n_rest)   # the stability rows' Hessian built in SX (an MX Hessian builds 4x slower)
    h_rest = ca.Function("stability_hessian", [y, par, lam_r], [ca.hessian(ca.dot(lam_r, f_rest(y, par)), y)[0]])
    h_r = h_rest(ym, pm, lam_g[:n_rest])
    h_yy = mapped(ym, pm, corners_m, alphas, betas) + h_r
    n_eps = int(xvar.numel()) - nf
    diag = ca.MX.zeros(n_eps, 1)
    if worst_metric:   # rows eps_c² - w_e² err_c: 2 Σ λ per corner
        diag[:nc] = 2 * ca.transpose(ca.sum1(ca.reshape(epi[: nw * nc], nw, nc)))
    hess = ca.diagcat(h_yy, ca.diag(diag)) if n_eps else h_yy
    hess = ca.triu(ca.densify(hess))
    return ca.Function("nlp_hess_l", [x, pm, lam_f, lam_g], [hess], ["x", "p", "lam_f", "lam_g"],
                       ["triu_hess_gamma_x_x"])
