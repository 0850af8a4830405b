"""Full non-convex design problem in CasADi, solved by IPOPT.

Decision variables are the free gains mapped to the unit box (log scale for ``k`` and ``w0``),
plus epigraph variables for a worst-case metric or a worst-corner objective.  Every complex
quantity is carried as an explicit (real, imaginary) pair of ``SX`` vectors over frequency: at
``s = jω``, with ``u = ω/w0``,

.. math::

    F_1 = \\frac{1 - j u}{1 + u^2}, \\quad F_2 = F_1^2, \\quad D = \\cos\\omega\\tau - j\\sin\\omega\\tau,
    \\quad C = b_c - j k/\\omega,

and ``z11 … z22``, ``z_t`` and ``r = z_t/z_e`` follow docs/theory.md §1.  For a sampled
controller the stability constraints are instead those of the exact sampled-data criterion
(docs/theory.md §2b) at ``θ = ω/rate_hz``: ``ι = −(T/2)(1 + j/t)``, ``t = tan(θ/2)``,
``σ = j c0 t`` with ``c0 = w0/tan(w0 T/2)`` symbolic in ``w0``, the filtered velocity
``V = σ w0/(σ + w0)`` (also the coupling damper's estimator), ``A = V²`` and ``z^{-d}``; the
objective keeps the continuous model with its delay.  The metric of ``r`` is
``(ln|r|)² + (arg r)²`` (``log``), ``(20 log10|r|)²`` (``magnitude_db``), ``|r − 1|²``
(``relative``) or the largest weighted ``|ln r|`` (``worst_case``, by epigraph).

Constraints at each sample frequency and corner (``μ`` = required margin, ``N(ω)`` the fixed
normaliser of :func:`synth.optimize.data.normaliser`):

.. math::

    \\frac{\\operatorname{Re} z_{11}}{b_m} \\ge \\mu, \\quad
    \\frac{\\operatorname{Re} z_{22}}{b_s} \\ge \\mu, \\quad
    \\frac{a^2 - 2a\\operatorname{Re}p - (\\operatorname{Im}p)^2 - \\mu a^2}{N(\\omega)} \\ge \\epsilon,

with ``a = 2 Re z11 Re z22``, ``p = z12 z21`` — the non-cancelling form of 3c — and, with a
force-noise limit, ``σ²/limit² ≤ 1`` for both actuator commands (:mod:`synth.model.noise`'s formula,
built here symbolically).  All numbers (plant corners, environments, band, delay, bounds,
constraint frequencies) are parameters, so one compiled problem serves every start, every
exchange round and every sweep point of the same structure.
"""

from __future__ import annotations

import dataclasses
import math
import time
from typing import Any

import numpy as np
from numpy.typing import NDArray

from synth.optimize.nlp_result import NlpResult, map_status
from synth.optimize.pairs import add, mul, scale
from synth.optimize.status import Status
from synth.spec.problem import GAIN_NAMES
from synth.optimize.data import SAFETY, DesignData, normaliser, padded, unpadded
from synth.optimize.nlp_chunks import Pieces, band_layout, objective_pieces, slots, stability_pieces
from synth.optimize.nlp_duals import carried, slot_rows
from synth.optimize.nlp_options import LBFGS_ITER, LOCAL_OPTIONS, WARM_OPTIONS
from synth.optimize.nlp_hessian import epigraph, grad_f, hess_lag, jac_g
from synth.optimize.nlp_terms import corner_terms, env_terms, noise_rows

__all__ = ["LBFGS_ITER", "LOCAL_OPTIONS", "REMEMBERED", "WARM_OPTIONS", "EXPAND_CORNERS", "map_status", "NlpResult", "NlpProblem"]

REMEMBERED = 64
"""IPOPT points of certified designs an :class:`NlpProblem` keeps for warm re-solves."""

EXPAND_CORNERS = 0
"""Up to this many robot corners the NLP is expanded to one SX graph with CasADi's own
derivatives; above, each corner's objective is one SX function mapped over the corners in an MX
graph with the chunked derivatives of :mod:`synth.optimize.nlp_chunks`, which build ~5x faster
and evaluate as fast.  0: always the latter (tests raise it to compare against the expanded form)."""

class _Compiled:
    """The IPOPT problem of one structure compiled for ``n_omega`` constraint slots (a whole
    number of :data:`~synth.optimize.nlp_chunks.SLOT_CHUNK` chunks); see :class:`NlpProblem`."""

    def __init__(self, data: DesignData, n_omega: int, ipopt: dict[str, Any] | None = None) -> None:
        import casadi as ca

        self.n_omega = n_omega = slots(n_omega)      # whole chunks of constraint slots
        self.sampled = data.sampled
        # without delay (continuous) Re z11, Re z22 are constant: one row each
        self.delayed = data.tau > 0 or self.sampled
        nf, nc, ne, nb = len(data.free), len(data.corners), len(data.env), len(data.band)
        self.log_flags = tuple(data.log_scaled(n) for n in data.free)
        y = ca.SX.sym("y", nf)
        ns = len(data.stab)
        sizes = {"lo": nf, "hi": nf, "fixed": 7, "corners": 4 * nc, "stab": 4 * ns, "env": 3 * ne, "weight": ne, "band": nb,
                 "tau": 1, "margin": 1, "omega": n_omega, "norm": n_omega, "noise": 4, "rate": 1, "dsamp": 1}
        syms = {k: ca.SX.sym(k, v) for k, v in sizes.items()}
        self._order = list(sizes)
        par = ca.vertcat(*[syms[k] for k in self._order])
        g = {n: syms["fixed"][i] for i, n in enumerate(GAIN_NAMES)}
        for i, n in enumerate(data.free):
            lo, hi = syms["lo"][i], syms["hi"][i]
            g[n] = lo * ca.exp(y[i] * ca.log(hi / lo)) if self.log_flags[i] else lo + (hi - lo) * y[i]
        tau, mu = syms["tau"], syms["margin"]

        def zs(w: Any, plant: tuple[Any, Any, Any, Any]) -> tuple[tuple[Any, Any], ...]:
            m_m, b_m, m_s, b_s = plant
            u = w / g["w0"]
            den = 1 + u * u
            f1 = (1 / den, -u / den)
            f2 = mul(f1, f1)
            d = (ca.cos(w * tau), -ca.sin(w * tau))
            c = (g["b_c"] + 0 * w, -g["k"] / w)
            s = (0 * w, w)
            dc = mul(d, c)
            z11 = add((b_m + 0 * w, m_m * w), dc)
            z22 = add((b_s + 0 * w, m_s * w), dc)
            sf2 = mul(s, f2)
            z12 = mul(d, add(scale(g["m_m_ff"], sf2), scale(g["b_m_ff"], f1), c))
            z21 = mul(d, add(scale(g["m_s_ff"], sf2), scale(g["b_s_ff"], f1), c))
            return z11, z12, z21, z22

        def zs_sampled(w: Any, corner: int) -> tuple[tuple[Any, Any], ...]:
            """The entries of the exact sampled-data criterion (docs/theory.md §2b) at
            ``θ = w/rate``: ``ι = −(T/2)(1 + j/t)``, ``σ = j c0 t`` with ``c0 = w0/tan(w0 T/2)``
            (symbolic in ``w0``), ``V = σ w0/(σ + w0)``, ``A = V²``, damper through ``V``,
            ``D = z^{-d}``, no mass term."""
            b_m, b_s = syms["stab"][4 * corner + 1], syms["stab"][4 * corner + 3]
            rate, dsamp = syms["rate"], syms["dsamp"]
            period = 1 / rate
            theta = w / rate
            t = ca.tan(theta / 2)
            w0 = g["w0"]
            om = w0 / ca.tan(w0 * period / 2) * t            # σ = j·om
            den = om * om + w0 * w0
            v = (om * om * w0 / den, om * w0 * w0 / den)
            acc = mul(v, v)
            iota = (-period / 2 + 0 * w, -period / (2 * t))
            d = (ca.cos(dsamp * theta), -ca.sin(dsamp * theta))
            di = mul(d, iota)
            k_diag = add((g["k"] + 0 * w, 0 * w), scale(g["b_c"], v))
            zc = mul(di, k_diag)
            z11 = add((b_m + 0 * w, 0 * w), zc)
            z22 = add((b_s + 0 * w, 0 * w), zc)
            z12 = mul(di, add(k_diag, scale(g["m_m_ff"], acc), scale(g["b_m_ff"], v)))
            z21 = mul(di, add(k_diag, scale(g["m_s_ff"], acc), scale(g["b_s_ff"], v)))
            return z11, z12, z21, z22

        # The objective of ONE corner is an SX function of (y, par, corner) mapped over the corners
        # in an MX graph; its derivatives (and the stability rows') are built for a chunk of points
        # and mapped over the chunks (synth.optimize.nlp_chunks): the build costs a chunk, not a band.
        worst_metric = data.metric == "worst_case"
        cc = ca.SX.sym("corner", 4)
        plant = (cc[0], cc[1], cc[2], cc[3])
        total, werr, worst_start = corner_terms(ca, data, zs(syms["band"], plant), syms)
        f_corner = ca.Function("corner_objective", [y, par, cc], [total, werr if worst_metric else ca.SX(0, 1)])
        f_start = ca.Function("corner_start", [y, par, cc], [worst_start, total])
        at, o = {}, 0
        for k in self._order:
            at[k] = (o, sizes[k])
            o += sizes[k]

        def chunk_err(band: Any, env: Any) -> Any:
            return env_terms(ca, data, zs(band, plant), (env[0], env[1], env[2]), band)[0]

        def stab_rows(w: Any, norm: Any, c: int) -> tuple[Any, Any, Any]:
            b_m, b_s = syms["stab"][4 * c + 1], syms["stab"][4 * c + 3]
            stab_plant = tuple(syms["stab"][4 * c + i] for i in range(4))
            z11, z12, z21, z22 = zs_sampled(w, c) if self.sampled else zs(w, stab_plant)
            a = 2 * z11[0] * z22[0]
            p = mul(z12, z21)
            q = a * a - 2 * a * p[0] - p[1] * p[1] - mu * a * a
            return z11[0] / ca.fmax(b_m, 1e-9) - mu, z22[0] / ca.fmax(b_s, 1e-9) - mu, q / norm

        def chunk_rows(w: Any, norm: Any) -> Any:
            rows = [stab_rows(w, norm, c) for c in range(ns)]
            return ca.vertcat(*[r[i] for r in rows for i in ((0, 1, 2) if self.delayed else (2,))])

        # without delay (continuous) Re z11, Re z22 do not depend on ω: one row each, before the slots
        head = ca.SX(0, 1) if self.delayed else ca.vertcat(*[r for c in range(ns) for r in stab_rows(ca.SX(1.0), 1, c)[:2]])
        tail = noise_rows(ca, g, syms["noise"]) if data.noise is not None else ca.SX(0, 1)
        rest, rest_jac, rest_hess, n_rest = stability_pieces(ca, (y, par), chunk_rows, head, tail, at, n_omega)
        layout = band_layout(nb, ne, nc)
        pieces = Pieces(*objective_pieces(ca, (y, par, cc), chunk_err, layout, at, int(par.numel()), ne, nb, worst_metric),
                        rest, rest_jac, rest_hess, n_rest)
        n_noise = int(tail.numel())
        n_stab = n_rest - n_noise

        # the NLP, in MX over the mapped corner function
        n_epi_vars = (nc if worst_metric else 0) + (1 if nc > 1 and data.robust == "worst" else 0)
        ym, eps = ca.MX.sym("y", nf), ca.MX.sym("eps", n_epi_vars)
        pm = ca.MX.sym("p", int(par.numel()))
        corners_m = ca.reshape(pm[at["corners"][0]: at["corners"][0] + 4 * nc], 4, nc)
        totals, werrs = f_corner.map(nc)(ym, pm, corners_m)          # (1, nc), (ne·nb, nc)
        epi_cons, goal = epigraph(ca, data, totals, werrs, eps)
        gvec = ca.vertcat(rest(ym, pm), *epi_cons)
        self._n = {"stab": n_stab, "noise": n_noise, "epi": int(gvec.numel()) - n_stab - n_noise}
        self.n_g = int(gvec.numel())
        self.slot_rows = slot_rows(n_omega, (3 if self.delayed else 1) * ns, int(head.numel()))
        xvar = ca.vertcat(ym, eps)
        self.n_free, self.n_eps = nf, int(eps.numel())
        base = {"print_level": 0, "sb": "yes", "max_iter": 300, "tol": 1e-9, "acceptable_tol": 1e-6,
                "acceptable_iter": 5, "mu_init": 1e-4, **(ipopt or {})}
        problem = self.problem = {"x": xvar, "p": pm, "f": goal, "g": gvec}   # (tests check the derivatives on it)
        opts: dict[str, Any] = {"print_time": False, "ipopt": base}
        local_opts: dict[str, Any] = {"print_time": False}
        if nc > EXPAND_CORNERS:
            derivs = (ca, data, pieces, f_corner, xvar, pm, corners_m)
            opts["hess_lag"] = hess_lag(ca, data, pieces, xvar, pm, corners_m, int(gvec.numel()))
            local_opts["jac_g"] = opts["jac_g"] = jac_g(*derivs)
            local_opts["grad_f"] = opts["grad_f"] = grad_f(*derivs)
        else:   # (a reference for the tests: CasADi's own derivatives of the expanded graph)
            local_opts["expand"] = opts["expand"] = True
        self.solver = ca.nlpsol("synth_design", "ipopt", problem, opts)
        # the local solvers (see solve(local=True)), built on first use: L-BFGS, and L-BFGS restarted
        # from a solution's primal and dual point with a small barrier
        lbfgs = {**base, **LOCAL_OPTIONS, "max_iter": min(int(base["max_iter"]), LBFGS_ITER)}
        self._local: dict[bool, Any] = {}
        self._restart: Any = None      # the exact-Hessian solver restarted from a primal and dual point
        self._build_restart = lambda: ca.nlpsol("synth_design_restart", "ipopt", problem,
                                                {**opts, "ipopt": {**base, **WARM_OPTIONS}})
        self._build_local = lambda duals: ca.nlpsol(
            "synth_design_local", "ipopt", problem,
            {**local_opts, "ipopt": {**lbfgs, **(WARM_OPTIONS if duals else {})}})
        if self.n_eps:
            worst_c, mean_c = f_start.map(nc)(ym, pm, corners_m)
            self.corner_fn = ca.Function("corner_values", [ym, pm],
                                         [ca.vertcat(ca.transpose(worst_c), ca.transpose(mean_c))])
        else:
            self.corner_fn = None

    # ----------------------------------------------------------------------------------------

    def parameters(self, data: DesignData, omega: NDArray[np.float64]) -> NDArray[np.float64]:
        """The parameter vector for ``data`` and constraint frequencies ``omega`` (any length)."""
        parts = {"lo": data.lo, "hi": data.hi, "fixed": data.fixed, "corners": data.corners.ravel(),
                 "stab": data.stab.ravel(),
                 "env": data.env.ravel(), "weight": data.weight, "band": data.band, "tau": [data.tau],
                 "margin": [data.margin], "omega": omega, "norm": normaliser(data, omega),
                 "noise": list(data.noise) if data.noise is not None else [0.0, 0.0, 1.0, 1.0],
                 "rate": [data.rate_hz if data.sampled else 1.0], "dsamp": [float(data.delay_samples)]}
        return np.concatenate([np.asarray(parts[k], dtype=float).ravel() for k in self._order])

    def solve(self, data: DesignData, start: NDArray[np.float64], omega: NDArray[np.float64],
              offset: float = SAFETY, warm: NlpResult | None = None, local: bool = False,
              duals: tuple[NDArray[np.float64], NDArray[np.float64]] | None = None) -> NlpResult:
        """:meth:`NlpProblem.solve` on this solver; ``omega`` is padded to its ``n_omega`` slots;
        ``duals`` (``lam_x``, ``lam_g`` in this solver's rows) restart the exact-Hessian solver."""
        t0 = time.perf_counter()
        par = self.parameters(data, omega)
        y0 = data.to_unit(start)
        eps0 = self._eps_start(data, y0, par)
        n_stab, n_noise, n_epi = self._n["stab"], self._n["noise"], self._n["epi"]
        lbg = np.concatenate([np.full(n_stab, 0.0), np.full(n_noise, -np.inf), np.zeros(n_epi)])
        lbg[:n_stab] = offset
        ubg = np.concatenate([np.full(n_stab, np.inf), np.full(n_noise, 1.0 - 1e-6), np.full(n_epi, np.inf)])
        lbx = np.concatenate([np.zeros(self.n_free), np.zeros(self.n_eps)])
        ubx = np.concatenate([np.ones(self.n_free), np.full(self.n_eps, np.inf)])
        try:
            x0 = warm.primal if warm is not None and warm.primal is not None else np.concatenate([y0, eps0])
            bounds = {"p": par, "lbx": lbx, "ubx": ubx, "lbg": lbg, "ubg": ubg}
            solver = self.solver
            if duals is not None and not local:
                if self._restart is None:
                    self._restart = self._build_restart()
                solver = self._restart
                bounds.update(lam_x0=duals[0], lam_g0=duals[1])
            if local:
                duals = (warm is not None and warm.lam_x is not None and warm.lam_g is not None
                         and len(warm.lam_g) == len(lbg) and len(warm.lam_x) == len(lbx))
                if duals not in self._local:
                    self._local[duals] = self._build_local(duals)
                solver = self._local[duals]
                if duals:
                    bounds.update(lam_x0=warm.lam_x, lam_g0=warm.lam_g)   # type: ignore[union-attr]
            sol = solver(x0=x0, **bounds)
            stats = solver.stats()
            ret = str(stats.get("return_status", "unknown"))
            iters = int(stats.get("iter_count", 0))
            if local and not map_status(ret).has_solution and map_status(ret) is not Status.INTERRUPTED:
                bounds.pop("lam_x0", None), bounds.pop("lam_g0", None)
                sol = self.solver(x0=np.asarray(sol["x"]).ravel(), **bounds)   # L-BFGS stalled: the exact Hessian
                stats = self.solver.stats()
                ret = str(stats.get("return_status", "unknown"))
                iters += int(stats.get("iter_count", 0))
            x = np.asarray(sol["x"]).ravel()
            f = float(sol["f"])
        except RuntimeError as exc:   # CasADi raises on evaluation errors (NaN in the model)
            if "KeyboardInterrupt" in str(exc):
                raise KeyboardInterrupt from None
            return NlpResult(Status.NUMERICAL_ERROR, f"error: {exc}", data.gains_vector(start), math.nan, 0,
                             time.perf_counter() - t0)
        if map_status(ret) is Status.INTERRUPTED:  # the user stopped the run: stop, do not return a result
            raise KeyboardInterrupt
        gains = data.gains_vector(data.from_unit(x[: self.n_free]))
        return NlpResult(map_status(ret), ret, gains, f, iters, time.perf_counter() - t0, x,
                         np.asarray(sol["lam_x"]).ravel(), np.asarray(sol["lam_g"]).ravel(),
                         np.asarray(omega, dtype=float), par)

    def _eps_start(self, data: DesignData, y0: NDArray[np.float64], par: NDArray[np.float64]) -> NDArray[np.float64]:
        if self.n_eps == 0:
            return np.zeros(0)
        vals = np.asarray(self.corner_fn(y0, par)).ravel()
        nc = len(data.corners)
        worst, mean = vals[:nc], vals[nc:]
        out = []
        per = worst if data.metric == "worst_case" else mean
        if data.metric == "worst_case":
            out += list(worst * (1 + 1e-6))
        if nc > 1 and data.robust == "worst":
            out.append(float(np.max(per)) * (1 + 1e-6))
        return np.array(out, dtype=float)


class NlpProblem:
    """The compiled IPOPT problem for one structure, for constraint samples of up to ``n_omega``
    frequencies.

    A sample shorter than the compiled slots is padded by repeating its highest frequency, and
    each padding slot costs IPOPT a row (three with a delay or a sampled loop) like a real one:
    the first solver is compiled for ``first`` slots, the initial grid with a little room, and
    one for all ``n_omega`` slots only when a sample outgrows it (the exchange with the checker
    adds frequencies).  On the shipped sweep this cut the solves' CPU by a sixth against always
    compiling ``n_omega`` slots (grid + :data:`~synth.optimize.data.EXTRA_SLOTS`), with every
    objective equal or better.

    Parameters
    ----------
    data : DesignData
        Fixes the structure (free gains, counts, metric, robust aggregation, noise).
    n_omega : int
        Constraint-frequency slots at most (rounded up to whole chunks).
    ipopt : dict, optional
        Extra IPOPT options (defaults: ``tol`` 1e-9, ``mu_init`` 1e-4 so that a start near
        the constraint boundary is not pushed far into the interior first).
    first : int, optional
        Slots of the first compiled solver (default: ``n_omega``).
    """

    def __init__(self, data: DesignData, n_omega: int, ipopt: dict[str, Any] | None = None,
                 first: int | None = None) -> None:
        self.n_omega = slots(n_omega)
        self._ipopt = ipopt
        size = self.n_omega if first is None else min(slots(first), self.n_omega)
        self._solvers = [_Compiled(data, size, ipopt)]
        self._points: dict[tuple[float, ...], NlpResult] = {}

    # what the first compiled solver says of the structure (the tests read its graph)
    problem = property(lambda self: self._solvers[0].problem)
    solver = property(lambda self: self._solvers[0].solver)
    n_free = property(lambda self: self._solvers[0].n_free)
    n_eps = property(lambda self: self._solvers[0].n_eps)
    _n = property(lambda self: self._solvers[0]._n)

    def _duals(self, warm: NlpResult, to: _Compiled, w_to: NDArray[np.float64]
               ) -> tuple[NDArray[np.float64], NDArray[np.float64]] | None:
        """``warm``'s multipliers in the rows of solver ``to`` at its frequencies ``w_to`` (or None)."""
        old = None if warm.lam_g is None else next((c for c in self._solvers if c.n_g == len(warm.lam_g)), None)
        if old is None or warm.lam_x is None or warm.omega is None:
            return None
        w_old = padded(unpadded(warm.omega), old.n_omega)
        return warm.lam_x, carried(warm.lam_g, old.slot_rows, w_old, to.slot_rows, w_to, to.n_g)

    @property
    def slot_counts(self) -> tuple[int, ...]:
        """Slots of each solver compiled so far (the first, then the full one)."""
        return tuple(c.n_omega for c in self._solvers)

    def parameters(self, data: DesignData, omega: NDArray[np.float64]) -> NDArray[np.float64]:
        """The parameter vector for ``data`` and the (padded) constraint frequencies ``omega``.

        Parameters
        ----------
        data : DesignData
        omega : ndarray of float, shape (n,)

        Returns
        -------
        ndarray of float
        """
        return self._solvers[0].parameters(data, omega)

    def solve(self, data: DesignData, start: NDArray[np.float64], omega: NDArray[np.float64],
              offset: float = SAFETY, warm: NlpResult | None = None, local: bool = False) -> NlpResult:
        """Solve from the free-gain values ``start`` (shape (n_free,)) with constraint
        frequencies ``omega`` (sorted, at most ``n_omega``; a repeated highest frequency is
        padding) on the smallest compiled solver that holds them.  ``offset`` is the
        strict-interior distance ``ε`` asked of the normalised 3c form (and of 3a/3b).  With
        ``warm`` (an earlier result of this problem) IPOPT restarts from its primal point,
        epigraph variables included (``start`` ignored), and with ``local`` from its duals too
        when it was solved on the same solver.

        Parameters
        ----------
        data : DesignData
        start : ndarray of float, shape (n_free,)
        omega : ndarray of float, shape (n,), n <= n_omega
            Constraint frequencies, rad/s.
        offset : float
            Strict-interior distance of the normalised constraints.
        warm : NlpResult, optional
        local : bool
            A local re-solve near a known design: IPOPT with an L-BFGS Hessian, restarted from
            ``warm``'s primal and dual point when it has them; after :data:`LBFGS_ITER`
            iterations without a solution the exact-Hessian solver continues.

        Returns
        -------
        NlpResult
            Its ``omega`` and ``parameters`` are those of the sample padded to ``n_omega``,
            whichever solver ran.
        """
        w = padded(omega, self.n_omega)
        real = unpadded(w)
        fit = [c for c in self._solvers if c.n_omega >= len(real)]
        if not fit:
            fit = [_Compiled(data, self.n_omega, self._ipopt)]
            self._solvers.append(fit[0])
        w_run = padded(real, fit[0].n_omega)
        duals = None if local or warm is None else self._duals(warm, fit[0], w_run)
        r = fit[0].solve(data, start, w_run, offset, warm, local, duals)
        return r if r.omega is None else dataclasses.replace(r, omega=w, parameters=self.parameters(data, w))


    def remember(self, result: NlpResult) -> None:
        """Keep ``result`` (a solve whose gains were certified) as the IPOPT point of its gains,
        for :meth:`recall` (the last :data:`REMEMBERED` of them).

        Parameters
        ----------
        result : NlpResult
        """
        if result.primal is None:
            return
        key = tuple(float(x) for x in result.gains)
        self._points.pop(key, None)
        self._points[key] = result
        while len(self._points) > REMEMBERED:
            self._points.pop(next(iter(self._points)))

    def recall(self, gains: NDArray[np.float64]) -> NlpResult | None:
        """The remembered IPOPT point whose gains are exactly ``gains`` (shape (7,)), or None.

        Parameters
        ----------
        gains : ndarray of float, shape (7,)

        Returns
        -------
        NlpResult or None
        """
        return self._points.get(tuple(float(x) for x in gains))
