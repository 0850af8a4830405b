"""The NLP's active set over the robot box's corners (synth.optimize.corners): solved on the
corners worst at the starts, kept only when no other corner is worse at the answer, else the
whole box — and either way the answer of a whole-box solve."""

from __future__ import annotations

import numpy as np
import pytest

import synth.optimize.search as search
from synth.model.objective import objective
from synth.model.twoport import plants
from synth.optimize.corners import NLP_CORNERS, active_corners, covers, with_corners
from synth.optimize.data import constraint_grid, design_data
from helpers import FOUR_GAIN, problem_joints
from synth.spec.load import load_problem


def _four_gain():
    return load_problem(FOUR_GAIN, []).joints[0]


def test_the_active_set_is_the_worst_corners_at_the_starts_in_index_order() -> None:
    joint = _four_gain()
    data, box = design_data(joint), plants(joint)
    g = search.optimize_joint(joint).gains
    assert g is not None and len(box) == 16
    values = np.array([objective(joint, g, [p]) for p in box])
    idx = active_corners(joint, data, box, [g])
    assert idx is not None and list(idx) == sorted(np.argsort(-values, kind="stable")[:NLP_CORNERS].tolist())
    # two designs: each one's worst corner is in, ahead of either's second worst
    other = g.with_(k=g.k * 0.5)
    v2 = np.array([objective(joint, other, [p]) for p in box])
    pair = active_corners(joint, data, box, [g, other], size=2)
    assert int(np.argmax(values)) != int(np.argmax(v2))           # (the test needs two different worst corners)
    assert pair is not None and set(pair.tolist()) == {int(np.argmax(values)), int(np.argmax(v2))}


def test_no_active_set_for_a_mean_objective_a_small_box_or_no_start() -> None:
    joint = _four_gain()
    data, box = design_data(joint), plants(joint)
    g = search.optimize_joint(joint).gains
    mean = joint.model_copy(update={"objective": joint.objective.model_copy(update={"robust": "mean"})})
    assert active_corners(mean, design_data(mean), box, [g]) is None
    assert active_corners(joint, data, box, [g], size=16) is None
    assert active_corners(joint, data, box, []) is None
    assert active_corners(joint, data, box, [g], size=15) is not None


def test_the_subset_keeps_stability_and_the_grids_of_the_whole_box() -> None:
    joint = _four_gain()
    data = design_data(joint)
    idx = np.array([0, 5], dtype=np.intp)
    sub = with_corners(data, idx)
    assert sub.corners.shape == (2, 4) and np.array_equal(sub.corners, data.corners[idx])
    assert np.array_equal(sub.stab, data.stab) and np.array_equal(sub.masses, data.masses)
    assert np.array_equal(constraint_grid(sub), constraint_grid(data))


def test_covers_on_both_sides_of_the_worst_outside_corner() -> None:
    joint = _four_gain()
    box = plants(joint)
    g = search.optimize_joint(joint).gains.with_(k=300.0)   # off the optimum: no two corners tie
    values = np.array([objective(joint, g, [p]) for p in box])
    worst = int(np.argmax(values))
    others = np.array([i for i in range(16) if i != worst], dtype=np.intp)
    assert covers(joint, box, np.array([worst], dtype=np.intp), g)
    assert not covers(joint, box, others, g)                      # the worst corner left out
    # relative tolerance: the outside corner's excess against rtol on both sides
    second = float(np.sort(values)[-2])
    excess = values[worst] / second - 1.0
    assert excess > 1e-6
    assert covers(joint, box, others, g, rtol=excess * (1 + 1e-6))
    assert not covers(joint, box, others, g, rtol=excess * (1 - 1e-6))


@pytest.mark.parametrize("name", ["four_gain", "opt_worst_case", "davinci_psm"])
def test_cold_and_warm_solves_on_the_active_set_equal_whole_box_solves(monkeypatch: pytest.MonkeyPatch,
                                                                        name: str) -> None:
    joint = _four_gain() if name == "four_gain" else problem_joints(name)[0]
    cold = search.optimize_joint(joint, cache={})
    warm = search.optimize_joint(joint, cache={}, start=cold.gains)
    assert cold.info["nlp_corners"] == NLP_CORNERS and warm.info["nlp_corners"] == NLP_CORNERS
    with monkeypatch.context() as m:
        m.setattr(search, "active_corners", lambda *a, **k: None)
        whole = search.optimize_joint(joint, cache={})
        whole_warm = search.optimize_joint(joint, cache={}, start=whole.gains)
    assert whole.info["nlp_corners"] == 16
    assert cold.objective == pytest.approx(whole.objective, rel=1e-7)
    assert warm.objective == pytest.approx(whole_warm.objective, rel=1e-7)
    assert cold.status == whole.status and cold.info["certificate"] == whole.info["certificate"]


def test_a_subset_that_misses_the_worst_corner_falls_back_to_the_whole_box(monkeypatch: pytest.MonkeyPatch) -> None:
    joint = _four_gain()
    box = plants(joint)
    whole = search.optimize_joint(joint, cache={})
    values = np.array([objective(joint, whole.gains, [p]) for p in box])
    best4 = np.sort(np.argsort(values, kind="stable")[:NLP_CORNERS]).astype(np.intp)   # the LEAST bad corners
    monkeypatch.setattr(search, "active_corners", lambda *a, **k: best4)
    out = search.optimize_joint(joint, cache={})
    assert out.info["nlp_corners"] == 16                           # the subset's answer was not kept
    assert out.objective == pytest.approx(whole.objective, rel=1e-9)
    warm = search.optimize_joint(joint, cache={}, start=whole.gains)    # the cold search, then the start
    assert warm.info["nlp_corners"] == 16 and not warm.info["warm_start"]   # (it does not beat the cold answer)
    assert warm.objective == pytest.approx(whole.objective, rel=1e-9)
