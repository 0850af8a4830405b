"""A warm re-solve from a remembered IPOPT point starts on the constraint sample that point was
solved on when it is the same problem (its multipliers belong to those rows), and on the
initial sample for a changed problem."""

from __future__ import annotations

import numpy as np

from synth.optimize.candidates import vector_of
from synth.optimize.corners import with_corners
from synth.optimize.data import EXTRA_SLOTS, constraint_grid, design_data
from synth.optimize.rounds import compiled_nlp
from synth.optimize.search import optimize_joint
from synth.optimize.warm import known_sample, warm_quick
from synth.spec.load import load_problem
from helpers import FOUR_GAIN


def test_same_problem_restarts_on_its_own_sample_and_a_changed_one_on_the_initial_sample() -> None:
    joint = load_problem(FOUR_GAIN).joints[0]
    cache: dict = {}
    cold = optimize_joint(joint, cache=cache)
    sub = np.array(cold.info["active_corners"], dtype=np.intp)     # the NLP ran on the active corners
    data = with_corners(design_data(joint), sub)
    omega = constraint_grid(data)
    nlp = compiled_nlp(cache, data, len(omega) + EXTRA_SLOTS)
    known = nlp.recall(vector_of(cold.gains))
    assert known is not None and known.omega is not None
    w = known_sample(nlp, data, known, omega, nlp.n_omega)
    assert np.array_equal(w, np.unique(known.omega))
    assert not np.array_equal(w, omega)                 # the rounds added frequencies to the initial grid
    changed = load_problem(FOUR_GAIN, ["robot.slave.damping=26"]).joints[0]
    data2 = with_corners(design_data(changed), sub)
    assert np.array_equal(known_sample(nlp, data2, known, constraint_grid(data2), nlp.n_omega), constraint_grid(data2))
    assert known_sample(nlp, data, None, omega, nlp.n_omega) is omega
    # and the re-solve of the same problem from its own design is a few iterations, no worse
    again = optimize_joint(joint, cache=cache, start=cold.gains, warm_first=warm_quick)
    assert again.info["warm_quick"]["iterations"] <= 6
    assert again.objective <= cold.objective * (1 + 1e-9)
