"""IPOPT options of :class:`synth.optimize.nlp.NlpProblem`'s solvers beyond its defaults: the
local re-solves near a known design (L-BFGS) and the restarts from an earlier solution's primal
and dual point."""

from __future__ import annotations

__all__ = ["LBFGS_ITER", "LOCAL_OPTIONS", "WARM_OPTIONS"]

LBFGS_ITER = 100
"""Iterations of a local solve (``NlpProblem.solve(local=True)``) before the exact-Hessian solver
takes over from its last iterate.

A local solve re-solves a slightly changed problem from a known design (the sensitivity
re-solves).  There IPOPT's L-BFGS approximation, restarted from the design's primal and dual
point, needs a third of the exact Hessian's iterations, each cheaper: the problem has 1–5
variables but hundreds of constraint rows and 16 corners of objective terms, and its
non-convexity makes the exact Hessian need inertia corrections from the very optimum.  The
global search keeps the exact Hessian: from its screen starts L-BFGS lands on worse local optima
(davinci_psm_3dof, +2 %) and stalls where the objective is flat along a gain.

A hand-over restarts IPOPT's barrier from that iterate, so it is left for real stalls: on
problems/sweep_damping.yaml, whose neighbouring points differ by a factor 2 in a damping, 30
iterations handed over on points that L-BFGS would have finished (923 IPOPT iterations in all;
100: 804, the same rows within 1.4e-7, the solves ~7 % less CPU); the sensitivity re-solves of
the shipped and bench problems took the same iterations either way."""

LOCAL_OPTIONS = {"hessian_approximation": "limited-memory", "acceptable_tol": 1e-5, "acceptable_iter": 3}
"""IPOPT options of a local solve.  L-BFGS stalls with the dual infeasibility just above 1e-6 in
the objective's flat directions once the objective has settled (to ~1e-7 relative): a local
answer is accepted at 1e-5 for 3 iterations."""

WARM_OPTIONS = {"warm_start_init_point": "yes", "mu_init": 1e-6, "warm_start_bound_push": 1e-6,
                "warm_start_slack_bound_push": 1e-6, "warm_start_mult_bound_push": 1e-6}
"""IPOPT options of a solve restarted from an earlier solution's primal and dual point."""
