"""Dense numpy screen of the design space, to seed the NLP's starts.

The objective is rippled in ``k``: a lightly damped environment's resonance with the robot
sweeps across the discrete band points as the coupling stiffens, so ``J`` has many shallow
local minima that a coarse grid and a local solver can miss.  The screen evaluates, fully
vectorised, every point of a dense grid over the free gains — objective (over every corner of
the box) and the sampled constraints 3a–3c with margin (at the least damped corner) and the
force-noise limit — and :mod:`synth.optimize` starts IPOPT from the best, mutually distant,
feasible points.  Nothing here is a certificate.

For each combination of the gains that shape ``z11``, ``z12``, ``z22`` (``k, w0, b_c`` and
the master feed-forward: the *outer* gains) the slave feed-forward ``x`` enters
``z21 = z21⁰ + x·(D s F2, D F1)`` linearly, so all inner combinations are one broadcast.  The
outer combinations are a leading axis too: for one ``w0`` every entry of
:func:`~synth.optimize.constraints.terms` is affine in the other gains (its docstring's
``K_ij``), so the terms of all outer combinations are a matrix product of their gains with
the terms of unit gains — a few :func:`terms` calls per distinct ``w0``, not one per point.
The objective's arrays are ``(master part, slave part, outer, inner, band, environment)``,
evaluated in blocks of outer combinations that stay in cache; the robot box's corners enter
``z11`` (master mass and damping) and ``z22`` (slave) separately, so the division by
``z22 + z_e`` is done once per slave part, not per corner.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from synth.spec.problem import GAIN_NAMES
from synth.model.objective import metric_values_parts
from synth.optimize.constraints import INNER, EvalPoints, Terms, noise_terms, terms
from synth.optimize.data import DesignData, constraint_points

__all__ = ["BLOCK", "COUNTS", "WORK", "Screen", "axes", "screen"]

COUNTS = {"k": 24, "w0": 12, "b_c": 5, "m_m_ff": 4, "b_m_ff": 4, "m_s_ff": 20, "b_s_ff": 7}
"""Grid points per free gain (log-spaced for k and w0)."""

WORK = 4.0e6
"""Budget of complex evaluations: points × (corners · band · environments + constraint
frequencies).  The axes are thinned (feed-forward first, then w0, then k) to fit it."""


@dataclass(frozen=True)
class Screen:
    """Every screened point.

    Attributes
    ----------
    gains : ndarray, shape (n, 7)
    objective : ndarray, shape (n,)
    feasible : ndarray of bool, shape (n,)
    index : ndarray of int, shape (n, n_free)
        Grid index of each point along each free gain (``data.free`` order).
    """

    gains: NDArray[np.float64]
    objective: NDArray[np.float64]
    feasible: NDArray[np.bool_]
    index: NDArray[np.int64]


def axes(data: DesignData, n_omega: int, work: float = WORK) -> dict[str, NDArray[np.float64]]:
    """Grid values of each free gain, thinned to the :data:`WORK` budget (the longest axis
    other than ``k`` first: the objective's ripple in ``k`` needs the finest grid).

    Parameters
    ----------
    data : DesignData
    n_omega : int
        Constraint frequencies (part of the work per point).
    work : float
        Budget of complex evaluations (:data:`WORK` by default).

    Returns
    -------
    dict of str to ndarray of float
    """
    counts = {n: COUNTS[n] for n in data.free}
    per_point = len(data.corners) * len(data.band) * len(data.env) + n_omega
    floor = {"k": 12, "w0": 6}
    while math.prod(counts.values()) * per_point > work:
        thinnable = [n for n in counts if n != "k" and counts[n] > floor.get(n, 3)]
        if not thinnable:
            thinnable = [n for n in counts if counts[n] > floor.get(n, 3)]
        if not thinnable:
            break
        name = max(thinnable, key=lambda n: (counts[n], -data.free.index(n)))
        counts[name] = max(floor.get(name, 3), int(counts[name] * 0.7))
    out = {}
    for i, name in enumerate(data.free):
        lo, hi = data.lo[i], data.hi[i]
        out[name] = np.geomspace(lo, hi, counts[name]) if data.log_scaled(name) else np.linspace(lo, hi, counts[name])
    return out


def screen(data: DesignData, omega: NDArray[np.float64], work: float = WORK) -> Screen:
    """Objective and sampled feasibility on the dense grid of :func:`axes`.

    Parameters
    ----------
    data : DesignData
    omega : ndarray, shape (n_omega,)
        Constraint sample frequencies, rad/s.
    work : float
        Budget of complex evaluations (:data:`WORK` by default; a warm start's vetting uses less).

    Returns
    -------
    Screen
        Points in outer-major order (the outer gains' grid indices vary slowest).
    """
    ax = axes(data, len(omega), work)
    inner = [n for n in data.free if n in INNER]
    outer = [n for n in data.free if n not in INNER]
    inner_idx, outer_idx = _grid(ax, inner), _grid(ax, outer)
    inner_grid = np.zeros(inner_idx.shape)
    for c, n in enumerate(inner):
        inner_grid[:, c] = ax[n][inner_idx[:, c]]
    n_o, n_x = len(outer_idx), len(inner_grid)
    g = np.repeat(data.fixed[None, :], n_o, axis=0)          # (n_o, 7): outer gains set, inner at 0
    for c, n in enumerate(outer):
        g[:, GAIN_NAMES.index(n)] = ax[n][outer_idx[:, c]]
    for n in inner:
        g[:, GAIN_NAMES.index(n)] = 0.0
    gains = np.repeat(g, n_x, axis=0)
    index = np.zeros((n_o * n_x, len(data.free)), dtype=int)
    for c, n in enumerate(outer):
        index[:, data.free.index(n)] = np.repeat(outer_idx[:, c], n_x)
    for c, n in enumerate(inner):
        gains[:, GAIN_NAMES.index(n)] = np.tile(inner_grid[:, c], n_o)
        index[:, data.free.index(n)] = np.tile(inner_idx[:, c], n_o)
    feasible = _feasible(data, g, inner, inner_grid, omega)
    objective = _objective(data, g, inner, inner_grid)
    return Screen(gains, objective.ravel(), feasible.ravel(), index)


def _grid(ax: dict[str, NDArray[np.float64]], names: list[str]) -> NDArray[np.int64]:
    """Every combination of grid indices along ``names`` (the last varying fastest), shape
    (n_combinations, len(names)); one empty combination when ``names`` is empty."""
    sizes = [len(ax[n]) for n in names]
    return np.array(list(itertools.product(*[range(k) for k in sizes])), dtype=int).reshape(math.prod(sizes), len(names))


def _stacked_terms(points: EvalPoints, g: NDArray[np.float64], corner: NDArray[np.float64],
                   inner: list[str]) -> Terms:
    """:func:`terms` of every row of ``g`` (shape (n_o, 7)) at once: each field gains a leading
    axis of length ``n_o`` (``basis``: shape (n_o, n_inner, n)).

    For one ``w0`` the entries are the corner's part (``terms`` at zero gains) plus the gains
    times the entries of unit gains at a zero corner (they are affine in every gain but ``w0``),
    so there are ``1 + n_gains`` calls of :func:`terms` per distinct ``w0``.
    """
    w0_at = GAIN_NAMES.index("w0")
    linear = [i for i, n in enumerate(GAIN_NAMES) if i != w0_at and n not in inner and np.any(g[:, i] != 0.0)]
    w0s, which = np.unique(g[:, w0_at], return_inverse=True)
    which = which.ravel()
    fields = ("z11", "z12", "z21", "z22")
    base: dict[str, list[NDArray[np.complex128]]] = {f: [] for f in (*fields, "basis")}
    piece: dict[str, list[list[NDArray[np.complex128]]]] = {f: [[] for _ in linear] for f in fields}
    zero = np.zeros(4)
    for w0 in w0s:
        unit = np.zeros(7)
        unit[w0_at] = w0
        t = terms(points, unit, corner, inner)
        for f in base:
            base[f].append(getattr(t, f))
        for c, i in enumerate(linear):
            unit[i] = 1.0
            t = terms(points, unit, zero, inner)
            unit[i] = 0.0
            for f in fields:
                piece[f][c].append(getattr(t, f))
    coef = g[:, linear].astype(complex)      # complex × complex: no casting inside the broadcast
    out = {}
    for f in fields:
        z = np.array(base[f])[which]                                                    # (n_o, n)
        for c in range(len(linear)):
            z += coef[:, c, None] * np.array(piece[f][c])[which]
        out[f] = z
    basis = np.array(base["basis"])[which]
    return Terms(z11=out["z11"], z12=out["z12"], z21=out["z21"], z22=out["z22"], basis=basis)


def _z21_at(z21: NDArray[np.complex128], basis: NDArray[np.complex128], x: NDArray[np.float64]) -> NDArray[np.complex128]:
    """``z21`` of stacked terms (``z21`` shape (n_o, n), ``basis`` (n_o, n_inner, n)) at the
    inner-gain rows ``x`` (shape (n_x, n_inner)): shape (n_o, n_x, n) (:meth:`Terms.z21_at`
    for every outer row)."""
    z = np.repeat(z21[:, None, :], len(x), axis=1)
    xc = x.astype(complex)                   # complex × complex: no casting inside the broadcast
    for c in range(x.shape[1]):
        z += xc[None, :, c, None] * basis[:, None, c, :]
    return z


def _feasible(data: DesignData, g: NDArray[np.float64], inner: list[str], x: NDArray[np.float64],
              omega: NDArray[np.float64]) -> NDArray[np.bool_]:
    """3a–3c with margin at the sample frequencies (least damped corner) and the noise limit,
    for each outer row of ``g`` (shape (n_o, 7)) and inner-gain row of ``x`` (shape
    (n_x, n_inner)); shape (n_o, n_x).  The outer rows that fail 3a/3b (or an earlier test)
    are not evaluated further."""
    mu = data.margin
    ok = np.ones((len(g), len(x)), dtype=bool)
    points = constraint_points(data, omega)
    step = max(1, BLOCK // (len(x) * len(omega)))
    for corner in data.stab:
        t = _stacked_terms(points, g, corner, inner)
        ok &= ~(np.any(t.z11.real < mu * corner[1], axis=1) | np.any(t.z22.real < mu * corner[3], axis=1))[:, None]
        a_all = 2 * t.z11.real * t.z22.real                                             # (n_o, n_omega)
        live = np.flatnonzero(ok.any(axis=1))
        for i in range(0, len(live), step):
            rows = live[i:i + step]
            a = a_all[rows][:, None, :]                                                 # (block, 1, n_omega)
            p = t.z12[rows][:, None, :] * _z21_at(t.z21[rows], t.basis[rows], x)        # (block, n_x, n_omega)
            q = (1 - mu) * a * a - 2 * a * p.real - p.imag ** 2
            ok[rows] &= np.all(q >= 0, axis=2)
    if data.noise is not None:
        q_m, q_s, rate, limit = data.noise
        for o in np.flatnonzero(ok.any(axis=1)):
            master, slave = noise_terms(g[o], rate, inner).variances(q_m, q_s, x)
            ok[o] &= (master <= limit ** 2) & (slave <= limit ** 2)
    return ok


BLOCK = 1 << 14
"""Values per block of the objective's evaluation (the block's temporaries stay in cache)."""


def _objective(data: DesignData, g: NDArray[np.float64], inner: list[str], x: NDArray[np.float64]) -> NDArray[np.float64]:
    """The objective of each outer row of ``g`` (shape (n_o, 7)) and inner row of ``x``; shape (n_o, n_x)."""
    s = 1j * data.band[:, None]
    ze = data.env[None, :, 0] * s + data.env[None, :, 1] + data.env[None, :, 2] / s     # (n_band, n_env)
    points = EvalPoints.continuous(data.band, data.tau)
    # the corner enters z11 and z22 only, additively (m s + b): one set of terms, all corners at once
    t = _stacked_terms(points, g, np.zeros(4), inner)
    p = t.z12[:, None, :] * _z21_at(t.z21, t.basis, x)                                             # (n_o, n_x, n_band)
    masters, m_of = np.unique(data.corners[:, :2], axis=0, return_inverse=True)
    slaves, s_of = np.unique(data.corners[:, 2:], axis=0, return_inverse=True)
    mass = points.mass[None, None, :]
    z11 = mass * masters[:, 0, None, None] + masters[:, 1, None, None] + t.z11[None]    # (n_m, n_o, n_band)
    z22 = mass * slaves[:, 0, None, None] + slaves[:, 1, None, None] + t.z22[None]      # (n_s, n_o, n_band)
    # z_t / z_e = z11 / z_e - p / ((z22 + z_e) z_e), in real and imaginary parts, with band and
    # environment flattened into the last axis (long inner loops)
    n_o, n_x, n_band = p.shape
    n_env = ze.shape[1]
    head = (z11[..., None] / ze).reshape(len(masters), 1, n_o, 1, ze.size)
    tail = (1.0 / ((z22[..., None] + ze) * ze)).reshape(len(slaves), n_o, 1, ze.size)
    h_re, h_im, t_re, t_im = head.real.copy(), head.imag.copy(), tail.real.copy(), tail.imag.copy()
    p_re, p_im = p.real.copy(), p.imag.copy()
    vals = np.empty((len(masters), len(slaves), n_o, n_x))
    step = max(1, BLOCK // (len(masters) * len(slaves) * n_x * ze.size))
    per_row = n_x * ze.size                                                               # values per outer row and part
    q_re, q_im, q_tmp = (np.empty(len(slaves) * step * per_row) for _ in range(3))
    r_re, r_im = (np.empty(len(masters) * len(slaves) * step * per_row) for _ in range(2))
    for o in range(0, n_o, step):
        sl = slice(o, o + step)
        k = len(p_re[sl])
        pr, pi = np.repeat(p_re[sl], n_env, axis=-1), np.repeat(p_im[sl], n_env, axis=-1)   # (block, n_x, L)
        shape = (len(slaves), k, n_x, ze.size)
        qr, qi, qt = (b[:math.prod(shape)].reshape(shape) for b in (q_re, q_im, q_tmp))
        np.multiply(pr, t_re[:, sl], out=qr)                                              # q = p · tail
        np.multiply(pi, t_im[:, sl], out=qt)
        qr -= qt
        np.multiply(pr, t_im[:, sl], out=qi)
        np.multiply(pi, t_re[:, sl], out=qt)
        qi += qt
        shape = (len(masters), len(slaves), k, n_x, ze.size)
        rr, ri = (b[:math.prod(shape)].reshape(shape) for b in (r_re, r_im))
        np.subtract(h_re[:, :, sl], qr, out=rr)                                           # z_t / z_e = head - q
        np.subtract(h_im[:, :, sl], qi, out=ri)
        shape = (len(masters), len(slaves), k, n_x, n_band, n_env)
        vals[:, :, sl] = metric_values_parts(rr.reshape(shape), ri.reshape(shape), data.metric, data.weight, overwrite=True)
    per_corner = vals[m_of.ravel(), s_of.ravel()]                                       # (n_corner, n_o, n_x)
    return per_corner.max(axis=0) if data.robust == "worst" else per_corner.mean(axis=0)
