"""synth.optimize.nlp_duals: the slot-row map, multipliers carried between constraint samples,
and the re-solves restarted from them (synth.optimize.nlp.NlpProblem)."""

from __future__ import annotations

import numpy as np

from synth.optimize.candidates import free_values, gains_of
from synth.optimize.data import EXTRA_SLOTS, FIRST_SLOTS, constraint_grid, design_data, padded
from synth.optimize.dense import dense_violations
from synth.optimize.nlp import NlpProblem
from synth.optimize.nlp_chunks import SLOT_CHUNK
from synth.optimize.nlp_duals import carried, slot_rows
from synth.optimize.rounds import CLUSTER
from helpers import problem_joints


def test_slot_rows_are_every_row_between_the_head_and_the_tail_once() -> None:
    rows = slot_rows(2 * SLOT_CHUNK, 3, 5)
    assert rows.shape == (2 * SLOT_CHUNK, 3)
    assert sorted(rows.ravel()) == list(range(5, 5 + 6 * SLOT_CHUNK))
    # chunk 0: kind 0 of its slots, then kind 1, then kind 2; then chunk 1
    assert rows[0, 0] == 5 and rows[1, 0] == 6 and rows[0, 1] == 5 + SLOT_CHUNK and rows[SLOT_CHUNK, 0] == 5 + 3 * SLOT_CHUNK


def test_carried_multipliers_follow_their_frequency_and_keep_a_padded_ones_sum() -> None:
    n = SLOT_CHUNK
    w = padded(np.array([1.0, 2.0, 3.0]), n)                   # 3.0 fills n - 2 slots
    rows = slot_rows(n, 2, 1)
    lam = np.zeros(1 + 2 * n + 2)
    lam[0], lam[-2:] = 7.0, (8.0, 9.0)                        # the head row and two tail rows
    lam[rows[0]] = (1.0, 10.0)                                # frequency 1.0
    lam[rows[1]] = (2.0, 20.0)                                # 2.0
    lam[rows[2:]] = (0.5, 5.0)                                # 3.0: sum (n - 2)·(0.5, 5)
    w_to = padded(np.array([1.0, 1.5, 2.0, 3.0]), 2 * n)      # 1.5 is new; 3.0 fills 2n - 3 slots
    rows_to = slot_rows(2 * n, 2, 1)
    out = carried(lam, rows, w, rows_to, w_to, 1 + 4 * n + 2)
    assert out[0] == 7.0 and tuple(out[-2:]) == (8.0, 9.0)
    assert tuple(out[rows_to[0]]) == (1.0, 10.0) and tuple(out[rows_to[1]]) == (0.0, 0.0)
    assert tuple(out[rows_to[2]]) == (2.0, 20.0)
    assert np.allclose(out[rows_to[3:]].sum(axis=0), (0.5 * (n - 2), 5.0 * (n - 2)))
    assert np.allclose(out[rows_to[3:]], out[rows_to[3]])
    assert np.isclose(out.sum(), lam.sum())


def test_a_re_solve_on_a_grown_sample_restarted_from_the_duals_reaches_the_same_design_sooner() -> None:
    """The shared-round re-solve of the search: a cluster of frequencies around the dip the dense
    check finds between the grid's, from the last solution, a little deeper inside.  Restarted
    from its primal and dual point it lands on the design a start from the primal point alone
    reaches (to 1e-7 in the unit box), in fewer IPOPT iterations; the dip's constraint binds (the
    design moves)."""
    data = design_data(problem_joints("davinci_psm", ["robot.master.damping=2.0", "robot.slave.damping=4.8"])[0])
    w = constraint_grid(data)
    nlp = NlpProblem(data, len(w) + EXTRA_SLOTS, first=len(w) + FIRST_SLOTS)
    first = nlp.solve(data, np.array([1000.0, 100.0, 0.05]), padded(w, nlp.n_omega))
    assert first.status.has_solution
    dips = dense_violations(data, gains_of(first.gains), w, below=-1e-6)[0]
    assert dips.size
    grown = np.union1d(w, np.outer(dips, CLUSTER).ravel())
    again = nlp.solve(data, free_values(data, first.gains), padded(grown, nlp.n_omega), warm=first, offset=1e-4)
    primal_only = NlpProblem(data, len(w) + EXTRA_SLOTS, first=len(w) + FIRST_SLOTS).solve(
        data, free_values(data, first.gains), padded(grown, nlp.n_omega),
        warm=type(first)(**{**first.__dict__, "lam_g": None, "lam_x": None}), offset=1e-4)
    assert again.status.has_solution and primal_only.status.has_solution
    ya, yb = data.to_unit(free_values(data, again.gains)), data.to_unit(free_values(data, primal_only.gains))
    assert np.max(np.abs(ya - yb)) < 1e-7 and abs(again.objective - primal_only.objective) < 1e-9 * primal_only.objective
    assert data.free == ("k", "w0", "m_s_ff") and again.iterations < primal_only.iterations
    assert again.objective > first.objective * (1 + 1e-5)
