"""The solve rounds of the search: IPOPT from several starts on a shared, growing constraint
sample (:func:`multistart`), the exchange with the independent checker (:func:`exchange`) and
the compiled problems they run on (:func:`compiled_nlp`).

:mod:`synth.optimize.search` (the cold search) and :mod:`synth.optimize.warm` (the warm paths)
both run them.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from synth.certify.checker import Verdict
from synth.certify.joint import certify_design
from synth.model.twoport import Gains, Plant
from synth.optimize.candidates import Candidate, free_values, gains_of, noise_ok, vector_of
from synth.optimize.data import EXTRA_SLOTS, SAFETY, DesignData, padded
from synth.optimize.dense import dense_violations, failing_frequencies
from synth.spec.problem import Controller

if TYPE_CHECKING:
    from synth.optimize.nlp import NlpProblem, NlpResult

__all__ = ["MAX_ROUNDS", "MAX_SHARED", "BEST_RTOL", "CLUSTER", "STRUCTURE_SLOTS", "compiled_nlp", "distinct",
           "exchange", "multistart", "same"]

MAX_ROUNDS = 10
"""Exchange rounds (checker-driven) before giving up on a candidate."""

MAX_SHARED = 4
"""Rounds of the multi-start stage's shared sample growth."""

BEST_RTOL = 1e-6
"""A start 'reaches the best' when its objective is within this relative distance."""

CLUSTER = np.array([0.92, 0.96, 0.98, 0.99, 1.0, 1.01, 1.02, 1.04, 1.08])
"""Relative spread of the frequencies added around each dip found between samples."""

STRUCTURE_SLOTS = 8
"""Position of the slot count in :meth:`synth.optimize.data.DesignData.structure`."""


def multistart(data: DesignData, nlp: NlpProblem, starts: list[Candidate], omega: NDArray[np.float64],
                size: int, first: list[NlpResult] | None = None, local: bool = False
                ) -> tuple[list[NlpResult], list[int], int, NDArray[np.float64]]:
    """IPOPT from every start (``first``: those solves, already made); then, while any distinct
    solution dips below its constraints between samples (refined dense check), add frequencies
    around each dip and re-solve the distinct solutions from themselves, deeper each round.

    Returns the results (one per start), IPOPT iterations per start, the rounds and the grown
    constraint sample.

    Parameters
    ----------
    data : DesignData
    nlp : NlpProblem
        The compiled problem of ``data``'s structure.
    starts : list of Candidate
    omega : ndarray of float, shape (n_omega,)
        The initial constraint sample, rad/s.
    size : int
        Constraint slots of ``nlp``.
    first : list of NlpResult, optional
        The solves from ``starts``, already made.
    local : bool
        IPOPT's local solver (``NlpProblem.solve(local=True)``).

    Returns
    -------
    tuple of (list of NlpResult, list of int, int, ndarray)
    """
    solved = first or [nlp.solve(data, free_values(data, c.gains), padded(omega, size), local=local) for c in starts]
    iterations = [r.iterations for r in solved]
    rounds = 0
    while rounds < MAX_SHARED:
        live = distinct(data, solved)
        new = [dense_violations(data, gains_of(solved[i].gains), omega, below=-1e-6)[0] for i in live]
        new_w = np.unique(np.concatenate(new)) if new else np.zeros(0)
        if new_w.size and len(omega) + CLUSTER.size * new_w.size <= size:
            new_w = np.unique(np.outer(new_w, CLUSTER).ravel())   # a cluster: the dip moves a little
        if not new_w.size or len(omega) + new_w.size > size:
            break
        omega = np.union1d(omega, new_w)
        rounds += 1
        offset = SAFETY * 10.0 ** min(rounds, 2)
        for i in live:   # duplicates of a solution follow it
            r = nlp.solve(data, free_values(data, solved[i].gains), padded(omega, size), offset=offset, warm=solved[i],
                          local=local)
            iterations[i] += r.iterations
            solved = [r if (j == i or same(data, solved[j], solved[i])) else solved[j] for j in range(len(solved))]
    return solved, iterations, rounds, omega


def same(data: DesignData, a: NlpResult, b: NlpResult, tol: float = 1e-4) -> bool:
    """True when two NLP results hold the same free gains (unit-box distance below ``tol``).

    Parameters
    ----------
    data : DesignData
    a, b : NlpResult
    tol : float
        Largest unit-box coordinate difference.

    Returns
    -------
    bool
    """
    ya, yb = data.to_unit(free_values(data, a.gains)), data.to_unit(free_values(data, b.gains))
    return a.status == b.status and float(np.max(np.abs(ya - yb), initial=0.0)) < tol


def distinct(data: DesignData, solved: list[NlpResult]) -> list[int]:
    """Indices of the solved starts that carry a solution, one per distinct design.

    Parameters
    ----------
    data : DesignData
    solved : list of NlpResult

    Returns
    -------
    list of int
    """
    keep: list[int] = []
    for i, r in enumerate(solved):
        if r.status.has_solution and not any(same(data, r, solved[j]) for j in keep):
            keep.append(i)
    return keep


def exchange(data: DesignData, nlp: NlpProblem, box: list[Plant], ctrl: Controller, g: Gains, omega: NDArray[np.float64],
              size: int, last: NlpResult | None = None, local: bool = False
              ) -> tuple[Gains | None, int, Verdict | None, NDArray[np.float64]]:
    """Certify ``g``; while the checker (or the noise limit) rejects it, add the frequencies
    where it fails and re-solve from it (``local``: with IPOPT's local solver).  Returns
    (certified gains or None, rounds, verdict, final constraint frequencies); the IPOPT point of
    certified gains is remembered by ``nlp`` (:meth:`~synth.optimize.nlp.NlpProblem.remember`).

    Parameters
    ----------
    data : DesignData
    nlp : NlpProblem
    box : list of Plant
        The corners of the robot box.
    ctrl : Controller
    g : Gains
        The design to certify first.
    omega : ndarray of float, shape (n_omega,)
        The constraint sample, rad/s.
    size : int
        Constraint slots of ``nlp``.
    last : NlpResult, optional
        The solve that gave ``g`` (its primal and dual point restart the re-solves).
    local : bool
        IPOPT's local solver for the re-solves.

    Returns
    -------
    tuple of (Gains or None, int, Verdict or None, ndarray)
    """
    w = np.array(omega, dtype=float)
    v = None
    for rounds in range(MAX_ROUNDS + 1):
        v = certify_design(box, g, ctrl)
        dense, worst = dense_violations(data, g, w)
        margin_ok = data.margin == 0 or worst >= -1e-9
        if v.absolutely_stable and noise_ok(data, g) and margin_ok:
            if last is not None:
                nlp.remember(last)
            return g, rounds, v, w
        if rounds == MAX_ROUNDS:
            break
        new = np.union1d(failing_frequencies(v, w) if not v.absolutely_stable else np.zeros(0), dense)
        if data.sampled:   # the verdict's frequencies are θ·rate_hz, θ ∈ (0, π]
            new = np.setdiff1d(np.unique(np.minimum(new, math.pi * data.rate_hz)), w)
        if len(w) + len(new) > size or not new.size:
            break
        w = np.union1d(w, new)
        offset = SAFETY * 10.0 ** min(rounds + 1, 2)    # a little deeper inside each round
        r = nlp.solve(data, free_values(data, vector_of(g)), padded(w, size), offset=offset, warm=last, local=local)
        if not r.status.has_solution:
            break
        g, last = gains_of(r.gains), r
    return None, MAX_ROUNDS, v, w


def compiled_nlp(cache: dict[Any, Any], data: DesignData, size: int, first: int | None = None) -> NlpProblem:
    """The compiled problem of ``data``'s structure with at least ``size`` constraint slots.

    A problem compiled for more slots serves a grid that leaves it at least half of
    :data:`~synth.optimize.data.EXTRA_SLOTS` free for the exchange rounds (a doubled loop rate adds
    a few frequencies to the grid: its re-solve reuses the design's problem); else one is built
    for ``size`` slots and kept in ``cache``.

    Parameters
    ----------
    cache : dict
        Compiled problems, keyed by structure.
    data : DesignData
    size : int
        Constraint slots wanted (the grid plus ``EXTRA_SLOTS``).
    first : int, optional
        Slots of the first solver a new problem compiles (:class:`~synth.optimize.nlp.NlpProblem`).

    Returns
    -------
    NlpProblem
        Its ``n_omega`` is the slot count to pad to.
    """
    from synth.optimize.nlp import NlpProblem

    flags = tuple(data.log_scaled(n) for n in data.free)
    key = ("nlp", data.structure(size), flags)
    if key in cache:
        return cache[key]
    shape = data.structure(0)
    fits = [v for k, v in cache.items() if isinstance(k, tuple) and len(k) == 3 and k[0] == "nlp" and k[2] == flags
            and _same_shape(k[1], shape) and size - EXTRA_SLOTS // 2 <= v.n_omega <= size + EXTRA_SLOTS]
    if fits:
        return min(fits, key=lambda v: v.n_omega)
    cache[key] = NlpProblem(data, size, first=first)
    return cache[key]


def _same_shape(a: tuple[object, ...], b: tuple[object, ...]) -> bool:
    """Two :meth:`DesignData.structure` keys equal but for their slot count."""
    i = STRUCTURE_SLOTS
    return len(a) == len(b) and a[:i] == b[:i] and a[i + 1:] == b[i + 1:]
