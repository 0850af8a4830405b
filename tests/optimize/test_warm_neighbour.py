"""synth.optimize.warm.beat_with: a sweep neighbour's design, one more candidate after the cold
search — refined when it is certified here and scores below the cold answer, skipped when it
scores below only by breaking this point's constraints."""

from __future__ import annotations

import dataclasses
import math

from synth.certify.joint import certify_design
from synth.model.objective import objective
from synth.model.twoport import plants
from synth.optimize.data import constraint_grid, design_data
from synth.optimize.search import compile_joint, optimize_joint
from synth.optimize.warm import beat_with
from helpers import problem_joints


def _setup():
    joint = problem_joints("davinci_psm")[0]
    cache: dict = {}
    cold = optimize_joint(joint, cache=cache)
    data = design_data(joint)
    return joint, data, compile_joint(joint, cache, data), plants(joint), cold


def test_a_certified_neighbour_below_the_cold_answer_is_refined_and_kept() -> None:
    joint, data, nlp, box, cold = _setup()
    reached = cold.objective * 1.01            # as if the cold search had stopped 1 % short
    info: dict = {}
    out = beat_with(joint, data, nlp, box, joint.controller, cold.gains, constraint_grid(data), nlp.n_omega,
                    reached, info)
    assert info["neighbour"]["design_here"] and info["neighbour"]["iterations"] >= 0
    assert out is not None
    g, j, v = out
    assert v.absolutely_stable and certify_design(box, g, joint.controller).absolutely_stable
    assert j < reached and math.isclose(j, objective(joint, g, box)) and j <= cold.objective * (1 + 1e-6)


def test_a_neighbour_below_the_cold_answer_only_outside_the_constraints_is_not_refined() -> None:
    joint, data, nlp, box, cold = _setup()
    greedy = dataclasses.replace(cold.gains, m_s_ff=0.3)        # more cancellation than 3c allows here
    assert objective(joint, greedy, box) < cold.objective
    assert not certify_design(box, greedy, joint.controller).absolutely_stable
    info: dict = {}
    assert beat_with(joint, data, nlp, box, joint.controller, greedy, constraint_grid(data), nlp.n_omega,
                     cold.objective, info) is None
    assert info["neighbour"]["design_here"] is False and "iterations" not in info["neighbour"]
