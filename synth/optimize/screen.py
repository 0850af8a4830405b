"""Dense numpy screen of the design space, to seed the NLP's starts.

The objective is rippled in ``k``: a lightly damped environment's resonance with the robot
sweeps across the discrete band points as the coupling stiffens, so ``J`` has many shallow
local minima that a coarse grid and a local solver can miss.  The screen evaluates, fully
vectorised, every point of a dense grid over the free gains — objective (over every corner of
the box) and the sampled constraints 3a–3c with margin (at the least damped corner) and the
force-noise limit — and :mod:`synth.optimize` starts IPOPT from the best, mutually distant,
feasible points.  Nothing here is a certificate.

For each combination of the gains that shape ``z11``, ``z12``, ``z22`` (``k, w0, b_c`` and
the master feed-forward) the slave feed-forward ``x`` enters ``z21 = z21⁰ + x·(D s F2, D F1)``
linearly, so all inner combinations are one broadcast.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from synth.spec.problem import GAIN_NAMES
from synth.model.objective import metric_values
from synth.optimize.constraints import INNER, EvalPoints, noise_terms, terms
from synth.optimize.data import DesignData, constraint_points

__all__ = ["COUNTS", "WORK", "Screen", "axes", "screen"]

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
    """
    ax = axes(data, len(omega), work)
    inner = [n for n in data.free if n in INNER]
    outer = [n for n in data.free if n not in INNER]
    inner_grid = np.array(list(itertools.product(*[ax[n] for n in inner]))) if inner else np.zeros((1, 0))
    inner_idx = np.array(list(itertools.product(*[range(len(ax[n])) for n in inner])), dtype=int) \
        if inner else np.zeros((1, 0), dtype=int)
    pos = {n: data.free.index(n) for n in data.free}
    gains, objs, feas, idx = [], [], [], []
    for oi in itertools.product(*[range(len(ax[n])) for n in outer]):
        g = data.fixed.copy()
        for n, i in zip(outer, oi):
            g[GAIN_NAMES.index(n)] = ax[n][i]
        for n in inner:
            g[GAIN_NAMES.index(n)] = 0.0
        cand = np.repeat(g[None, :], len(inner_grid), axis=0)
        for c, n in enumerate(inner):
            cand[:, GAIN_NAMES.index(n)] = inner_grid[:, c]
        ok = _feasible(data, g, inner, inner_grid, omega)
        j = _objective(data, g, inner, inner_grid)
        full = np.zeros((len(inner_grid), len(data.free)), dtype=int)
        for n, i in zip(outer, oi):
            full[:, pos[n]] = i
        for c, n in enumerate(inner):
            full[:, pos[n]] = inner_idx[:, c]
        gains.append(cand), objs.append(j), feas.append(ok), idx.append(full)
    return Screen(np.concatenate(gains), np.concatenate(objs), np.concatenate(feas), np.concatenate(idx))


def _feasible(data: DesignData, g: NDArray[np.float64], inner: list[str], x: NDArray[np.float64],
              omega: NDArray[np.float64]) -> NDArray[np.bool_]:
    """3a–3c with margin at the sample frequencies (least damped corner) and the noise limit,
    for each inner-gain row of ``x`` (shape (n_x, n_inner)); shape (n_x,)."""
    mu = data.margin
    ok = np.ones(len(x), dtype=bool)
    points = constraint_points(data, omega)
    for corner in data.stab:
        t = terms(points, g, corner, inner)
        if np.any(t.z11.real < mu * corner[1]) or np.any(t.z22.real < mu * corner[3]):
            return np.zeros(len(x), dtype=bool)
        a = 2 * t.z11.real * t.z22.real
        p = t.z12[None, :] * t.z21_at(x)
        q = (1 - mu) * a * a - 2 * a * p.real - p.imag ** 2
        ok &= np.all(q >= 0, axis=1)
    if data.noise is not None:
        q_m, q_s, rate, limit = data.noise
        master, slave = noise_terms(g, rate, inner).variances(q_m, q_s, x)
        ok &= (master <= limit ** 2) & (slave <= limit ** 2)
    return ok


def _objective(data: DesignData, g: NDArray[np.float64], inner: list[str], x: NDArray[np.float64]) -> NDArray[np.float64]:
    s = 1j * data.band[:, None]
    ze = data.env[None, :, 0] * s + data.env[None, :, 1] + data.env[None, :, 2] / s     # (n_band, n_env)
    points = EvalPoints.continuous(data.band, data.tau)
    # the corner enters z11 and z22 only, additively (m s + b): one set of terms, all corners at once
    t = terms(points, g, np.zeros(4), inner)
    c = data.corners
    z11 = points.mass[None, :] * c[:, 0, None] + c[:, 1, None] + t.z11[None, :]          # (n_corner, n_band)
    z22 = points.mass[None, :] * c[:, 2, None] + c[:, 3, None] + t.z22[None, :]
    p = t.z12[None, :] * t.z21_at(x)                                                     # (n_x, n_band)
    zt = z11[:, None, :, None] - p[None, :, :, None] / (z22[:, None, :, None] + ze[None, None])
    vals = metric_values(zt / ze[None, None], data.metric, data.weight)                  # (n_corner, n_x)
    return vals.max(axis=0) if data.robust == "worst" else vals.mean(axis=0)
