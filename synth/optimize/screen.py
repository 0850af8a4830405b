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
``K_ij``), so the terms of any outer combination are the terms of unit gains weighted by its
gains — a few :func:`terms` calls per distinct ``w0``, not one per point.  Everything else is
evaluated in blocks of outer combinations whose arrays stay in cache, with the objective's
arrays shaped ``(master part, slave part, outer, inner, band × environment)``: the robot
box's corners enter ``z11`` (master mass and damping) and ``z22`` (slave) separately, so the
division by ``z22 + z_e`` is done once per slave part, not per corner.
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

__all__ = ["BLOCK", "CHUNK", "COUNTS", "WORK", "Screen", "axes", "screen"]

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
    feasible, objective = _evaluate(data, g, inner, inner_grid, omega)
    return Screen(gains, objective.ravel(), feasible.ravel(), index)


def _grid(ax: dict[str, NDArray[np.float64]], names: list[str]) -> NDArray[np.int64]:
    """Every combination of grid indices along ``names`` (the last varying fastest), shape
    (n_combinations, len(names)); one empty combination when ``names`` is empty."""
    sizes = [len(ax[n]) for n in names]
    combos = list(itertools.product(*[range(k) for k in sizes]))
    return np.array(combos, dtype=int).reshape(math.prod(sizes), len(names))


@dataclass(frozen=True)
class _Affine:
    """:func:`terms` of outer rows of gains through unit gains.

    For one ``w0`` the entries are the corner's part (``terms`` with every other gain at zero)
    plus the gains times the entries of unit gains at a zero corner (they are affine in every
    gain but ``w0``), so there are ``1 + n_gains`` calls of :func:`terms` per distinct ``w0``
    (``n_gains``: the gains other than ``w0`` and the inner ones that are nonzero in a row).
    """

    which: NDArray[np.int64]
    """(n_o,): each row's ``w0`` among the distinct ones."""
    coef: NDArray[np.complex128]
    """(n_o, n_gains): each row's values of those gains."""
    base: dict[str, NDArray[np.complex128]]
    """Field -> the corner's part, (n_w0, n); ``basis`` -> (n_w0, n_inner, n)."""
    piece: dict[str, NDArray[np.complex128]]
    """Field -> the unit gains' entries, (n_gains, n_w0, n)."""
    shared: tuple[int, ...]
    """The gains whose unit entries are the same (and not zero) in every field."""
    own: dict[str, tuple[int, ...]]
    """Field -> the other gains whose unit entries there are not all zero."""

    @classmethod
    def build(cls, points: EvalPoints, g: NDArray[np.float64], corner: NDArray[np.float64],
              inner: list[str]) -> "_Affine":
        """The unit-gain terms of the rows of ``g`` (shape (n_o, 7)) at ``points`` and ``corner``."""
        w0_at = GAIN_NAMES.index("w0")
        linear = [i for i, n in enumerate(GAIN_NAMES) if i != w0_at and n not in inner and np.any(g[:, i] != 0.0)]
        w0s, which = np.unique(g[:, w0_at], return_inverse=True)
        base: dict[str, list[NDArray[np.complex128]]] = {f: [] for f in (*_FIELDS, "basis")}
        piece: dict[str, list[NDArray[np.complex128]]] = {f: [] for f in _FIELDS}
        for i in [None, *linear]:
            for w0 in w0s:
                unit = np.zeros(7)
                unit[w0_at] = w0
                if i is None:
                    t = terms(points, unit, corner, inner)
                    for f in base:
                        base[f].append(getattr(t, f))
                else:
                    unit[i] = 1.0
                    t = terms(points, unit, np.zeros(4), inner)
                    for f in _FIELDS:
                        piece[f].append(getattr(t, f))
        n = len(points.omega)
        p = {f: np.array(v, dtype=complex).reshape(len(linear), len(w0s), n) for f, v in piece.items()}
        shared = tuple(c for c in range(len(linear))
                       if np.any(p["z11"][c] != 0) and all(np.array_equal(p["z11"][c], p[f][c]) for f in _FIELDS))
        own = {f: tuple(c for c in range(len(linear)) if c not in shared and np.any(p[f][c] != 0)) for f in _FIELDS}
        return cls(which=which.ravel(), coef=g[:, linear].astype(complex),   # complex × complex: no casting
                   base={f: np.array(v) for f, v in base.items()}, piece=p, shared=shared, own=own)

    def at(self, rows: slice) -> Terms:
        """The terms of the outer ``rows``, each field with a leading row axis (``basis``:
        (n_rows, n_inner, n)).

        A gain's unit entries that are zero in a field are skipped (exactly); those equal in
        every field (``k`` and ``b_c`` through ``D ι K``) are weighted once and added to each.
        """
        which, coef = self.which[rows], self.coef[rows]
        tmp = np.empty((len(which), self.base["z11"].shape[1]), dtype=complex)
        common: NDArray[np.complex128] | None = None
        for c in self.shared:
            np.take(self.piece["z11"][c], which, axis=0, out=tmp)
            tmp *= coef[:, c, None]
            common = tmp.copy() if common is None else common + tmp
        out = {}
        for f in _FIELDS:
            z = np.take(self.base[f], which, axis=0)
            if common is not None:
                z += common
            for c in self.own[f]:
                np.take(self.piece[f][c], which, axis=0, out=tmp)
                tmp *= coef[:, c, None]
                z += tmp
            out[f] = z
        return Terms(z11=out["z11"], z12=out["z12"], z21=out["z21"], z22=out["z22"],
                     basis=np.take(self.base["basis"], which, axis=0))


_FIELDS = ("z11", "z12", "z21", "z22")


def _rows(t: Terms, rows: slice) -> Terms:
    """The outer ``rows`` of stacked terms (views)."""
    return Terms(z11=t.z11[rows], z12=t.z12[rows], z21=t.z21[rows], z22=t.z22[rows], basis=t.basis[rows])


BLOCK = 1 << 16
"""Values per block of the evaluation (the block's arrays stay in cache)."""

CHUNK = 1 << 15
"""Complex values per entry of the terms of a chunk of outer rows (evaluated block by block)."""


def _evaluate(data: DesignData, g: NDArray[np.float64], inner: list[str], x: NDArray[np.float64],
              omega: NDArray[np.float64]) -> tuple[NDArray[np.bool_], NDArray[np.float64]]:
    """Feasibility and objective of each outer row of ``g`` (shape (n_o, 7)) and inner-gain
    row of ``x`` (shape (n_x, n_inner)), each shape (n_o, n_x): the terms of a chunk of outer
    rows at a time, evaluated in blocks of rows."""
    n_o = len(g)
    cons = constraint_points(data, omega)
    stab = [(corner, _Affine.build(cons, g, corner, inner)) for corner in data.stab]
    band = _Affine.build(EvalPoints.continuous(data.band, data.tau), g, np.zeros(4), inner)
    obj = _Objective(data, len(x))
    feasible = np.empty((n_o, len(x)), dtype=bool)
    objective = np.empty((n_o, len(x)))
    chunk = max(1, CHUNK // max(len(omega), len(data.band)))
    f_step = max(1, BLOCK // (len(x) * len(omega)))
    o_step = max(1, BLOCK // obj.per_row)
    for c0 in range(0, n_o, chunk):
        c1 = min(n_o, c0 + chunk)
        at_stab = [(corner, a.at(slice(c0, c1))) for corner, a in stab]
        for o in range(c0, c1, f_step):
            o1 = min(c1, o + f_step)
            rows = slice(o - c0, o1 - c0)
            feasible[o:o1] = _feasible(data, [(c, _rows(t, rows)) for c, t in at_stab], g[o:o1], inner, x)
        at_band = band.at(slice(c0, c1))
        for o in range(c0, c1, o_step):
            o1 = min(c1, o + o_step)
            objective[o:o1] = obj(_rows(at_band, slice(o - c0, o1 - c0)), x)
    return feasible, objective


def _z21_at(t: Terms, x: NDArray[np.float64]) -> NDArray[np.complex128]:
    """``z21`` of stacked terms ``t`` at the inner-gain rows ``x`` (shape (n_x, n_inner)):
    shape (n_rows, n_x, n) (:meth:`Terms.z21_at` for every outer row)."""
    xc = x.astype(complex)                   # complex × complex: no casting inside the broadcast
    if x.shape[1] == 0:
        return np.repeat(t.z21[:, None, :], len(x), axis=1)
    z = t.z21[:, None, :] + xc[None, :, 0, None] * t.basis[:, None, 0, :]
    for c in range(1, x.shape[1]):
        z += xc[None, :, c, None] * t.basis[:, None, c, :]
    return z


def _feasible(data: DesignData, stab: list[tuple[NDArray[np.float64], Terms]], g: NDArray[np.float64],
              inner: list[str], x: NDArray[np.float64]) -> NDArray[np.bool_]:
    """3a–3c with margin at the sample frequencies (``stab``: each least damped corner with
    the terms of the outer rows ``g`` there) and the noise limit, for each outer row and
    inner-gain row of ``x``; shape (n_rows, n_x).  Rows that fail 3a/3b or 3c are not
    evaluated further."""
    mu = data.margin
    ok = np.ones((len(g), len(x)), dtype=bool)
    for corner, t in stab:
        ok &= ~(np.any(t.z11.real < mu * corner[1], axis=1) | np.any(t.z22.real < mu * corner[3], axis=1))[:, None]
        live = np.flatnonzero(ok.any(axis=1))
        if live.size == 0:
            return ok
        t = Terms(*(getattr(t, f)[live] for f in ("z11", "z12", "z21", "z22", "basis")))
        a = (2 * t.z11.real * t.z22.real)[:, None, :]                                   # (n_live, 1, n_omega)
        p = t.z12[:, None, :] * _z21_at(t, x)                                           # (n_live, n_x, n_omega)
        q = (1 - mu) * a * a - 2 * a * p.real - p.imag ** 2
        ok[live] &= np.all(q >= 0, axis=2)
    if data.noise is not None:
        q_m, q_s, rate, limit = data.noise
        for o in np.flatnonzero(ok.any(axis=1)):
            master, slave = noise_terms(g[o], rate, inner).variances(q_m, q_s, x)
            ok[o] &= (master <= limit ** 2) & (slave <= limit ** 2)
    return ok


class _Objective:
    """The objective of blocks of outer rows; the work arrays of a block are allocated once.

    ``z_t / z_e = z11 / z_e − p / ((z22 + z_e) z_e)`` in real and imaginary parts, band and
    environment flattened into one last axis (long inner loops): the ``head`` per master part,
    the ``tail`` per slave part, ``p = z12 z21`` per inner row.
    """

    def __init__(self, data: DesignData, n_x: int) -> None:
        self.data = data
        s = 1j * data.band[:, None]
        self.ze = data.env[None, :, 0] * s + data.env[None, :, 1] + data.env[None, :, 2] / s    # (n_band, n_env)
        self.mass = EvalPoints.continuous(data.band, data.tau).mass          # the arms' masses' weight, jω
        self.masters, m_of = np.unique(data.corners[:, :2], axis=0, return_inverse=True)
        self.slaves, s_of = np.unique(data.corners[:, 2:], axis=0, return_inverse=True)
        self.m_of, self.s_of = m_of.ravel(), s_of.ravel()
        self.n_x = n_x
        self.per_row = len(self.masters) * len(self.slaves) * n_x * self.ze.size
        size = max(self.per_row, BLOCK)
        self.work = [np.empty(size) for _ in range(3)]                  # z_t / z_e (re, im) and the metric's scratch
        self.q = [np.empty(size // len(self.masters)) for _ in range(3)]  # p · tail (re, im) and a product

    def __call__(self, t: Terms, x: NDArray[np.float64]) -> NDArray[np.float64]:
        """The objective of the outer rows of ``t`` (terms at the band, zero corner) and each
        inner row of ``x``: shape (n_rows, n_x).

        Parameters
        ----------
        t : Terms
            Stacked terms of the rows.
        x : ndarray, shape (n_x, n_inner)

        Returns
        -------
        ndarray of float, shape (n_rows, n_x)
        """
        data, ze, n_m, n_s = self.data, self.ze, len(self.masters), len(self.slaves)
        n_band, n_env = ze.shape
        k = len(t.z11)
        mass = self.mass[None, None, :]
        z11 = mass * self.masters[:, 0, None, None] + self.masters[:, 1, None, None] + t.z11[None]   # (n_m, k, n_band)
        z22 = mass * self.slaves[:, 0, None, None] + self.slaves[:, 1, None, None] + t.z22[None]    # (n_s, k, n_band)
        head = (z11[..., None] / ze).reshape(n_m, 1, k, 1, ze.size)
        tail = (1.0 / ((z22[..., None] + ze) * ze)).reshape(n_s, k, 1, ze.size)
        p = t.z12[:, None, :] * _z21_at(t, x)                                                     # (k, n_x, n_band)
        p_re, p_im = np.repeat(p.real, n_env, axis=-1), np.repeat(p.imag, n_env, axis=-1)         # (k, n_x, L)
        h_re, h_im, t_re, t_im = (np.ascontiguousarray(a) for a in (head.real, head.imag, tail.real, tail.imag))
        shape = (n_s, k, self.n_x, ze.size)
        qr, qi, qt = (b[:math.prod(shape)].reshape(shape) for b in self.q)
        np.multiply(p_re, t_re, out=qr)                                                           # q = p · tail
        np.multiply(p_im, t_im, out=qt)
        qr -= qt
        np.multiply(p_re, t_im, out=qi)
        np.multiply(p_im, t_re, out=qt)
        qi += qt
        shape = (n_m, n_s, k, self.n_x, ze.size)
        rr, ri, scratch = (b[:math.prod(shape)].reshape(shape) for b in self.work)
        np.subtract(h_re, qr, out=rr)                                                             # z_t / z_e = head - q
        np.subtract(h_im, qi, out=ri)
        shape = (n_m, n_s, k, self.n_x, n_band, n_env)
        vals = metric_values_parts(rr.reshape(shape), ri.reshape(shape), data.metric, data.weight,
                                   scratch=scratch.reshape(shape))                                 # (n_m, n_s, k, n_x)
        per_corner = vals[self.m_of, self.s_of]                                                   # (n_corner, k, n_x)
        return per_corner.max(axis=0) if data.robust == "worst" else per_corner.mean(axis=0)
