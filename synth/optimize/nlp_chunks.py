"""The derivatives of the NLP built for a few points at a time and mapped over the rest.

CasADi's symbolic derivatives cost time in proportion to the expression they differentiate: the
Hessian of one corner's objective over all ``ne·nb`` band points, or of every stability row at
every constraint slot, was most of the time to compile a problem (0.2–0.3 s).  The functions
here differentiate one *chunk* instead — :data:`BAND_CHUNK` band points of one environment, or
:data:`SLOT_CHUNK` constraint slots — and map that over the chunks, so a problem compiles in a
fraction of the time and evaluates at nearly the speed of the inlined form (a chunk is still a
vector of points: the per-call overhead of a map is paid once per chunk, not per point).

The values are unchanged: the same formulas (:class:`synth.optimize.nlp.NlpProblem` builds them
and hands them over as functions of a chunk), summed in chunks.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Callable

import numpy as np
from numpy.typing import NDArray

__all__ = ["BAND_CHUNK", "BAND_CHUNK_FEW", "FEW_CORNERS", "SLOT_CHUNK", "BandLayout", "Pieces", "band_layout", "objective_pieces", "slots",
           "stability_pieces"]

BAND_CHUNK = 50
"""Most band points of one environment in one objective chunk of a robust box (many corners:
the map's per-chunk overhead is paid corners × chunks times per evaluation)."""

BAND_CHUNK_FEW = 10
"""The same for :data:`FEW_CORNERS` corners or fewer, where the build dominates the solve
(paper_example: 0.05 s to compile instead of 0.095 s, the same time per iteration)."""

FEW_CORNERS = 4
"""Corners up to which the objective is chunked by :data:`BAND_CHUNK_FEW`.  A worst-corner box's
NLP is first solved on its 4 worst corners (:mod:`synth.optimize.corners`): with 10-point chunks
those problems compiled in 0.07 s instead of 0.11 s (davinci_psm, the 4-gain bench problem; cold
solves 13–22 % less CPU), the solves of the 32 shipped-sweep and bench joints took no more CPU
and reached the same objectives (to 6e-15)."""

SLOT_CHUNK = 32
"""Constraint slots per stability chunk (a compiled problem's slot count is a multiple of it)."""


def slots(n: int) -> int:
    """``n`` constraint slots rounded up to whole chunks of :data:`SLOT_CHUNK`.

    Parameters
    ----------
    n : int
        Slots asked for.

    Returns
    -------
    int
    """
    return -(-int(n) // SLOT_CHUNK) * SLOT_CHUNK


@dataclass(frozen=True)
class BandLayout:
    """Where each band point of each environment sits in the objective's chunks.

    Attributes
    ----------
    length : int
        Points per chunk (the last chunk of an environment is padded with its last point).
    per_env : int
        Chunks per environment; chunk ``q = e·per_env + k`` holds points ``k·length …`` of env ``e``.
    band_index : ndarray of int, shape (length, n_chunks)
        The band point of each chunk entry.
    env_index : ndarray of int, shape (n_chunks,)
        The environment of each chunk.
    valid : ndarray of float, shape (length, n_chunks)
        1 for a real point, 0 for padding.
    row_of_err : ndarray of int, shape (ne·nb,)
        For the objective rows ``e·nb + b``, their position in the flattened chunks (column-major).
    """

    length: int
    per_env: int
    band_index: NDArray[np.int64]
    env_index: NDArray[np.int64]
    valid: NDArray[np.float64]
    row_of_err: NDArray[np.int64]


def band_layout(nb: int, ne: int, corners: int = FEW_CORNERS + 1) -> BandLayout:
    """The chunks of ``ne`` environments' ``nb`` band points.

    Parameters
    ----------
    nb, ne : int
        Band points and environments.
    corners : int
        Robot corners the objective is mapped over (:data:`BAND_CHUNK` or :data:`BAND_CHUNK_FEW`).

    Returns
    -------
    BandLayout
    """
    per_env = max(1, math.ceil(nb / (BAND_CHUNK if corners > FEW_CORNERS else BAND_CHUNK_FEW)))
    length = math.ceil(nb / per_env)
    b = np.arange(per_env * length).reshape(per_env, length).T        # (length, per_env)
    valid = (b < nb).astype(float)
    band_index = np.tile(np.minimum(b, nb - 1), (1, ne))
    env_index = np.repeat(np.arange(ne), per_env)
    e, bb = np.divmod(np.arange(ne * nb), nb)
    row_of_err = (e * per_env + bb // length) * length + bb % length
    return BandLayout(length, per_env, band_index, env_index, np.tile(valid, (1, ne)), row_of_err)


@dataclass(frozen=True)
class Pieces:
    """The NLP's derivative pieces, each a function of MX arguments.

    Attributes
    ----------
    corner_jac : casadi.Function
        ``(y, p, corner) -> (∂J_c/∂y (1, nf), ∂(w_e² err_c)/∂y (ne·nb, nf))`` of one corner.
    corner_hess : casadi.Function
        ``(y, p, corner, α, β) -> ∇²_y (α J_c + βᵀ w_e² err_c)`` (nf, nf) of one corner.
    rest : callable
        ``(y, p) ->`` the stability (and noise) rows.
    rest_jac : callable
        ``(y, p) ->`` their Jacobian in ``y``, shape (n_rest, nf).
    rest_hess : callable
        ``(y, p, λ) -> ∇²_y λᵀ rows``, shape (nf, nf).
    n_rest : int
        Number of stability and noise rows.
    """

    corner_jac: Any
    corner_hess: Any
    rest: Callable[[Any, Any], Any]
    rest_jac: Callable[[Any, Any], Any]
    rest_hess: Callable[[Any, Any, Any], Any]
    n_rest: int


def _stack(ca: Any, blocks: Any, nf: int) -> Any:
    """A mapped ``(rows, nf·K)`` Jacobian as ``(K·rows, nf)``: chunk after chunk."""
    return ca.vertcat(*ca.horzsplit(blocks, nf))


def objective_pieces(ca: Any, symbols: tuple[Any, Any, Any], chunk_err: Callable[[Any, Any], Any], layout: BandLayout,
                     at: dict[str, tuple[int, int]], n_par: int, ne: int, nb: int, rows: bool) -> tuple[Any, Any]:
    """One corner's objective Jacobian and Hessian, from one chunk's SX errors mapped over the chunks.

    With ``err`` the metric at each point of a chunk, ``J_c = Σ_e w_e Σ_b err/(nb·ne)`` and the
    rows ``w_e² err`` (``worst_case``): ``∂J_c/∂y = Σ coef ∂err/∂y`` and
    ``∇²(α J_c + βᵀ w² err) = Σ (α coef + β w²) ∇² err`` over the chunk entries (padding weighs 0).

    Parameters
    ----------
    ca : module
        ``casadi``.
    symbols : tuple
        The SX symbols ``(y, par, corner)``.
    chunk_err : callable
        ``(band points (length,), environment (3,)) ->`` the metric at those points (SX, length).
    layout : BandLayout
    at : dict
        ``name -> (offset, length)`` of the parameter blocks (``band``, ``env``, ``weight``).
    n_par : int
        Length of the parameter vector.
    ne, nb : int
        Environments and band points.
    rows : bool
        The Jacobian of the rows ``w_e² err`` too (``worst_case``; else an empty (0, nf) output).

    Returns
    -------
    tuple of casadi.Function
        ``corner_jac`` and ``corner_hess`` of :class:`Pieces`.
    """
    y, par, cc = symbols
    nf, lb = int(y.numel()), layout.length
    n_ch = layout.band_index.shape[1]
    wb, e3, coef = ca.SX.sym("band_chunk", lb), ca.SX.sym("env", 3), ca.SX.sym("coef", lb)
    err = chunk_err(wb, e3)
    jac_ch = ca.Function("objective_chunk_jacobian", [y, par, cc, wb, e3], [ca.jacobian(err, y)])
    hess_ch = ca.Function("objective_chunk_hessian", [y, par, cc, wb, e3, coef], [ca.hessian(ca.dot(coef, err), y)[0]])
    ym, pm, cm = ca.MX.sym("y", nf), ca.MX.sym("p", n_par), ca.MX.sym("corner", 4)
    alpha, beta = ca.MX.sym("alpha"), ca.MX.sym("beta", ne * nb if rows else 0)
    block = {k: pm[o: o + n] for k, (o, n) in at.items()}
    band_ch = ca.reshape(block["band"][layout.band_index.ravel(order="F").tolist()], lb, n_ch)
    env_ch = ca.reshape(block["env"], 3, ne)[:, layout.env_index.tolist()]
    w_env = ca.reshape(block["weight"][layout.env_index.tolist()], 1, n_ch)   # (a 1x1 block indexes to a row)
    w_ch = ca.repmat(w_env, lb, 1)                                                      # (lb, n_ch)
    valid = ca.DM(layout.valid)
    coef_t = valid * w_ch / (nb * ne)
    jac_all = _stack(ca, jac_ch.map(n_ch)(ym, pm, cm, band_ch, env_ch), nf)                 # (lb·n_ch, nf)
    d_total = ca.mtimes(ca.transpose(ca.vec(coef_t)), jac_all)
    at_err = layout.row_of_err.tolist()
    w2_rows = ca.vec(w_ch * w_ch)[at_err]
    d_werr = jac_all[at_err, :] * ca.repmat(w2_rows, 1, nf) if rows else ca.MX(0, nf)
    corner_jac = ca.Function("corner_jacobian", [ym, pm, cm], [d_total, d_werr])
    coefs = alpha * coef_t
    if rows:
        beta_ch = ca.MX.zeros(lb * n_ch, 1)
        beta_ch[at_err] = beta
        coefs = coefs + ca.reshape(beta_ch, lb, n_ch) * w_ch * w_ch
    summed = hess_ch.map("objective_chunk_hessians", "serial", n_ch, [0, 1, 2], [0])
    corner_hess = ca.Function("corner_hessian", [ym, pm, cm, alpha, beta], [summed(ym, pm, cm, band_ch, env_ch, coefs)])
    return corner_jac, corner_hess


def stability_pieces(ca: Any, symbols: tuple[Any, Any], chunk_rows: Callable[[Any, Any], Any], head: Any, tail: Any,
                     at: dict[str, tuple[int, int]], n_omega: int) -> tuple[Callable[..., Any], Callable[..., Any],
                                                                           Callable[..., Any], int]:
    """The stability rows, their Jacobian and Hessian, from one chunk of slots mapped over the slots.

    Row order: ``head`` (rows that do not depend on a slot: 3a/3b of a continuous loop without
    delay), then chunk after chunk the rows of :data:`SLOT_CHUNK` slots as ``chunk_rows`` orders
    them, then ``tail`` (the force-noise rows).

    Parameters
    ----------
    ca : module
        ``casadi``.
    symbols : tuple
        The SX symbols ``(y, par)``.
    chunk_rows : callable
        ``(slot frequencies (SLOT_CHUNK,), normalisers (SLOT_CHUNK,)) ->`` the chunk's rows (SX).
    head, tail : casadi.SX
        The rows before and after the slots' rows (either may be empty).
    at : dict
        ``name -> (offset, length)`` of the parameter blocks (``omega``, ``norm``).
    n_omega : int
        Slots (a multiple of :data:`SLOT_CHUNK`).

    Returns
    -------
    tuple
        ``(rest, rest_jac, rest_hess, n_rest)`` of :class:`Pieces`.
    """
    y, par = symbols
    nf, lw = int(y.numel()), SLOT_CHUNK
    n_ch = n_omega // lw
    ws, nrm = ca.SX.sym("omega_chunk", lw), ca.SX.sym("norm_chunk", lw)
    rows = chunk_rows(ws, nrm)
    n_row = int(rows.numel())
    lam = ca.SX.sym("lam_chunk", n_row)
    f_rows = ca.Function("stability_chunk", [y, par, ws, nrm], [rows])
    f_jac = ca.Function("stability_chunk_jacobian", [y, par, ws, nrm], [ca.jacobian(rows, y)])
    f_hess = ca.Function("stability_chunk_hessian", [y, par, ws, nrm, lam], [ca.hessian(ca.dot(lam, rows), y)[0]])
    n_head, n_tail = int(head.numel()), int(tail.numel())
    ends = ca.vertcat(head, tail)
    lam_end = ca.SX.sym("lam_ends", n_head + n_tail)
    f_end = ca.Function("unsampled_rows", [y, par], [head, tail, ca.jacobian(head, y), ca.jacobian(tail, y)])
    h_end = ca.Function("unsampled_rows_hessian", [y, par, lam_end], [ca.hessian(ca.dot(lam_end, ends), y)[0]])
    summed = f_hess.map("stability_chunk_hessians", "serial", n_ch, [0, 1], [0])

    def chunks(pm: Any) -> tuple[Any, Any]:
        (ow, _), (on, _) = at["omega"], at["norm"]
        return ca.reshape(pm[ow: ow + n_omega], lw, n_ch), ca.reshape(pm[on: on + n_omega], lw, n_ch)

    n_mid = n_row * n_ch

    def rest(ym: Any, pm: Any) -> Any:
        w, n = chunks(pm)
        e = f_end(ym, pm)
        return ca.vertcat(e[0], ca.vec(f_rows.map(n_ch)(ym, pm, w, n)), e[1])

    def rest_jac(ym: Any, pm: Any) -> Any:
        w, n = chunks(pm)
        e = f_end(ym, pm)
        return ca.vertcat(e[2], _stack(ca, f_jac.map(n_ch)(ym, pm, w, n), nf), e[3])

    def rest_hess(ym: Any, pm: Any, lam_rest: Any) -> Any:
        w, n = chunks(pm)
        lam_ch = ca.reshape(lam_rest[n_head: n_head + n_mid], n_row, n_ch)
        lam_e = ca.vertcat(lam_rest[:n_head], lam_rest[n_head + n_mid:])
        return h_end(ym, pm, lam_e) + summed(ym, pm, w, n, lam_ch)

    return rest, rest_jac, rest_hess, n_head + n_mid + n_tail
