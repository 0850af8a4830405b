"""Where the constraint rows of a slot are, and an IPOPT solution's multipliers carried over to
another constraint sample, for :class:`synth.optimize.nlp.NlpProblem`.

An exchange or shared round adds frequencies to the sample and re-solves from the last
solution.  Restarted from its primal point alone, IPOPT walks its barrier down from
``mu_init`` again (20–25 iterations on the shipped sweep's points); restarted from its primal
and dual point with a small barrier (:data:`synth.optimize.nlp_options.WARM_OPTIONS`), 9–15.  The rows of
a frequency move when frequencies are inserted below it, and a padded frequency fills several
slots, so the multipliers are carried frequency by frequency (:func:`carried`).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from synth.optimize.nlp_chunks import SLOT_CHUNK

__all__ = ["carried", "slot_rows"]


def slot_rows(n_omega: int, per_slot: int, head: int) -> NDArray[np.intp]:
    """Row indices of each slot's constraints in the order of
    :func:`~synth.optimize.nlp_chunks.stability_pieces`: ``head`` rows, then chunk after chunk of
    :data:`~synth.optimize.nlp_chunks.SLOT_CHUNK` slots, each chunk its ``per_slot`` row kinds
    one after another, ``SLOT_CHUNK`` rows each.

    Parameters
    ----------
    n_omega : int
        Slots (a multiple of ``SLOT_CHUNK``).
    per_slot : int
        Rows of one slot (3a, 3b, 3c per stability corner; 3c alone for a continuous loop).
    head : int
        Rows before the first slot's.

    Returns
    -------
    ndarray of int, shape (n_omega, per_slot)
    """
    ch, k, q = np.meshgrid(np.arange(n_omega // SLOT_CHUNK), np.arange(per_slot), np.arange(SLOT_CHUNK), indexing="ij")
    rows = np.zeros((n_omega, per_slot), dtype=np.intp)
    rows[(ch * SLOT_CHUNK + q).ravel(), k.ravel()] = (head + (ch * per_slot + k) * SLOT_CHUNK + q).ravel()
    return rows


def carried(lam: NDArray[np.float64], rows: NDArray[np.intp], omega: NDArray[np.float64],
            rows_to: NDArray[np.intp], omega_to: NDArray[np.float64], n_to: int) -> NDArray[np.float64]:
    """Multipliers ``lam`` of a solve at slot frequencies ``omega`` in the rows of another at
    ``omega_to``.

    Rows outside the slots keep their places, counted from either end (the rows before the first
    slot, and the force-noise and epigraph rows after the last).  A frequency's slot rows take the
    sum of the multipliers its slots had, shared evenly by its slots now; a frequency new to the
    sample starts at 0.

    Parameters
    ----------
    lam : ndarray of float, shape (n,)
        Constraint multipliers of the solve.
    rows : ndarray of int, shape (n_slots, per_slot)
        :func:`slot_rows` of the solve.
    omega : ndarray of float, shape (n_slots,)
        Its slot frequencies (padded), rad/s.
    rows_to : ndarray of int, shape (n_slots_to, per_slot)
    omega_to : ndarray of float, shape (n_slots_to,)
    n_to : int
        Constraint rows of the other solve.

    Returns
    -------
    ndarray of float, shape (n_to,)
    """
    out = np.zeros(n_to)
    head, tail = int(rows.min()), len(lam) - int(rows.max()) - 1
    out[:head], out[n_to - tail:] = lam[:head], lam[len(lam) - tail:]
    u, inv = np.unique(omega, return_inverse=True)
    sums = np.zeros((len(u), rows.shape[1]))
    np.add.at(sums, inv, lam[rows])
    _, inv_to, count = np.unique(omega_to, return_inverse=True, return_counts=True)
    at = np.minimum(np.searchsorted(u, omega_to), len(u) - 1)
    known = u[at] == omega_to
    out[rows_to[known]] = sums[at[known]] / count[inv_to[known]][:, None]
    return out
