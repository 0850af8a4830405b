"""Spectral radii of many terminated exact ZOH closed loops at once (stacked numpy arrays).

The loop is the one of :mod:`synth.certify.zoh` (:func:`synth.certify.zoh.closed_loop_matrix`),
built for a batch of termination pairs that share the controller and the arms: the pairs are
grouped by their number of active branches (one state dimension per group), each group's
continuous matrices are filled by fancy indexing, discretised by the stacked exponential
:func:`synth.certify.zoh_plant.expm_stack` (the one :func:`synth.certify.zoh.expm` uses) and
their eigenvalues taken by one stacked :func:`numpy.linalg.eigvals` call, the
structural eigenvalue ``z = 1`` of a free common mode deflated exactly as in
:func:`synth.certify.zoh.eigenvalues`.  The result agrees with
:func:`synth.certify.zoh.spectral_radius` to round-off (tests compare them).
"""

from __future__ import annotations

import math
from typing import Any, Sequence

import numpy as np
from numpy.typing import NDArray

from synth.certify.zoh import Termination, _controller_ss, common_mode, deflate
from synth.certify.zoh_plant import expm_stack

Array = NDArray[np.float64]

__all__ = ["batch_closed_loop", "batch_eigenvalues", "batch_spectral_radius"]


def _fill_arm(A: Array, B: Array, col: int, off: int, m: float, b: float, terms: Sequence[Termination],
              nb: int) -> None:
    """Write one arm's continuous ``(A, B)`` for a stack of terminations with ``nb`` active branches each.

    States of the arm start at row ``off``: ``[x, v, x_1, v_1, …]``; the held force is input ``col``.
    """
    g = len(terms)
    mt = m + np.array([t.mass for t in terms])
    kg = np.array([t.stiffness for t in terms])
    bg = b + np.array([t.damping for t in terms])
    idx = np.arange(g)
    br = [[x for x in t.branches if x.active] for t in terms]
    A[idx, off, off + 1] = 1.0
    a10 = -kg / mt
    a11 = -bg / mt
    B[idx, off + 1, col] = 1.0 / mt
    for i in range(nb):
        mi = np.array([x[i].mass for x in br])
        ki = np.array([x[i].stiffness for x in br])
        di = np.array([x[i].damping for x in br])
        r = off + 2 + 2 * i
        a10 = a10 - ki / mt
        a11 = a11 - di / mt
        A[idx, off + 1, r] = ki / mt
        A[idx, off + 1, r + 1] = di / mt
        A[idx, r, r + 1] = 1.0
        A[idx, r + 1, off] = ki / mi
        A[idx, r + 1, off + 1] = di / mi
        A[idx, r + 1, r] = -ki / mi
        A[idx, r + 1, r + 1] = -di / mi
    A[idx, off + 1, off] = a10
    A[idx, off + 1, off + 1] = a11


def batch_closed_loop(ctrl: Any, m_m: float, b_m: float, m_s: float, b_s: float,
                      pairs: Sequence[tuple[Termination, Termination]]) -> Array:
    """Stacked exact closed-loop matrices for pairs that all have the same numbers of active branches.

    Parameters
    ----------
    ctrl : DiscreteController
    m_m, b_m, m_s, b_s : float
        Arm masses (kg) and viscous dampings (N·s/m).
    pairs : sequence of (Termination, Termination)
        ``(hand, environment)``; every hand must have the same number of active branches, and
        every environment too.

    Returns
    -------
    ndarray, shape (len(pairs), n, n)
        The matrices :func:`synth.certify.zoh.closed_loop_matrix` builds, in the same state order.
    """
    g = len(pairs)
    nbh = sum(x.active for x in pairs[0][0].branches)
    nbe = sum(x.active for x in pairs[0][1].branches)
    nm, ns = 2 + 2 * nbh, 2 + 2 * nbe
    n = nm + ns
    M = np.zeros((g, n + 2, n + 2))                  # [[A, B], [0, 0]]·T, exponentiated at once
    A = M[:, :n, :n]
    Bu = M[:, :n, n:]
    _fill_arm(A, Bu, 0, 0, m_m, b_m, [p[0] for p in pairs], nbh)
    _fill_arm(A, Bu, 1, nm, m_s, b_s, [p[1] for p in pairs], nbe)
    T = ctrl.period
    E = expm_stack(M * T)
    Ad, Bd = E[:, :n, :n], E[:, :n, n:]
    Ac, Bc, Cc, Dc = _controller_ss(ctrl)
    C = np.zeros((2, n))
    C[0, 0] = C[1, nm] = 1.0
    nc = Ac.shape[0]
    Phi = np.zeros((g, n + nc, n + nc))
    Phi[:, :n, :n] = Ad + Bd @ (Dc @ C)
    Phi[:, :n, n:] = Bd @ Cc
    Phi[:, n:, :n] = Bc @ C
    Phi[:, n:, n:] = Ac
    return Phi


def batch_eigenvalues(ctrl: Any, m_m: float, b_m: float, m_s: float, b_s: float,
                      pairs: Sequence[tuple[Termination, Termination]]) -> NDArray[np.complex128]:
    """Eigenvalues of the exact closed loops of pairs with one branch layout (as :func:`batch_closed_loop`).

    A pair without ground springs gets its structural ``z = 1`` exactly (first entry) and the
    other eigenvalues from the deflated matrix (:func:`synth.certify.zoh.deflate`); rows whose
    matrix is not finite are NaN.

    Parameters
    ----------
    ctrl : DiscreteController
    m_m, b_m, m_s, b_s : float
        Arm masses (kg) and viscous dampings (N·s/m).
    pairs : sequence of (Termination, Termination)
        One branch layout (the same numbers of active branches) for all.

    Returns
    -------
    ndarray of complex, shape (len(pairs), n)
    """
    phi = batch_closed_loop(ctrl, m_m, b_m, m_s, b_s, pairs)
    out = np.full(phi.shape[:2], np.nan, dtype=complex)
    ok = np.all(np.isfinite(phi), axis=(1, 2))
    free = np.array([p[0].stiffness == 0 and p[1].stiffness == 0 for p in pairs]) & ok
    plain = ok & ~free
    if plain.any():
        out[plain] = np.linalg.eigvals(phi[plain])
    if free.any():
        i = int(np.flatnonzero(free)[0])
        v = common_mode(ctrl, *pairs[i])         # the same vector for every pair of one layout
        out[free, 0] = 1.0
        out[free, 1:] = np.linalg.eigvals(deflate(phi[free], np.broadcast_to(v, (int(free.sum()), v.size))))
    return out


def batch_spectral_radius(ctrl: Any, m_m: float, b_m: float, m_s: float, b_s: float,
                          pairs: Sequence[tuple[Any, Any]]) -> Array:
    """``max |eig Φ|`` of the exact closed loop for each ``(hand, environment)`` pair (``inf`` if not finite).

    Parameters
    ----------
    ctrl : DiscreteController
    m_m, b_m, m_s, b_s : float
        Arm masses (kg) and viscous dampings (N·s/m).
    pairs : sequence of (hand, environment)
        Terminations (Termination, JSON dict or None), any mix of branch counts.

    Returns
    -------
    ndarray, shape (len(pairs),)
    """
    terms = [(Termination.from_json(h), Termination.from_json(e)) for h, e in pairs]
    out = np.full(len(terms), math.inf)
    groups: dict[tuple[int, int], list[int]] = {}
    for i, (h, e) in enumerate(terms):
        key = (sum(x.active for x in h.branches), sum(x.active for x in e.branches))
        groups.setdefault(key, []).append(i)
    for idx in groups.values():
        ev = batch_eigenvalues(ctrl, m_m, b_m, m_s, b_s, [terms[i] for i in idx])
        fin = np.all(np.isfinite(ev), axis=1)
        out[idx] = np.where(fin, np.max(np.abs(np.nan_to_num(ev)), axis=1), math.inf)
    return out
