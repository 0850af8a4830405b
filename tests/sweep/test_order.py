"""The order a warm sweep visits its points in (synth.sweep.order): a path of neighbours, one
segment per lane, a finished lane taking the tail of another's; and the driver following it."""

from __future__ import annotations

import math
from concurrent.futures import Future
from typing import Any

import pytest

import synth.sweep.run as run
from synth.spec.sweep import load_sweep
from synth.sweep.order import Lanes, path_order
from synth.sweep.warm import Neighbours
from synth.sweep.worker import solve_points

from helpers import write_sweep


def _grid(tmp_path, grid: dict[str, list[Any]], **body: Any):
    return load_sweep(write_sweep(tmp_path, {"grid": grid, **body}))


def _steps(sweep, order) -> list[int]:
    """For each step along ``order``: how many swept inputs change, summed over their value ranks."""
    ranks = {p: {v: i for i, v in enumerate(sorted(vs))} for p, vs in sweep.spec.grid.items()}
    return [sum(abs(ranks[k][a.inputs[k]] - ranks[k][b.inputs[k]]) for k in ranks) for a, b in zip(order, order[1:])]


def test_a_grid_is_walked_back_and_forth_one_value_at_a_time(tmp_path) -> None:
    # file order of the values is not their size: the path goes by size
    sw = _grid(tmp_path, {"robot.master.damping": [2.0, 0.5, 1.0], "robot.slave.damping": [1.2, 0.6, 2.4, 4.8]})
    near = Neighbours(sw)
    order = path_order(sw, sw.points, near.coordinates)
    assert sorted(p.index for p in order) == list(range(12))
    assert _steps(sw, order) == [1] * 11                    # every step: one input, one grid value
    assert [p.inputs["robot.slave.damping"] for p in order[:8]] == [0.6, 1.2, 2.4, 4.8, 4.8, 2.4, 1.2, 0.6]
    assert [p.inputs["robot.master.damping"] for p in order[::4]] == [0.5, 1.0, 2.0]
    # row-major (the file's order) jumps back to the start of each row: 3 grid values at each row change
    assert max(_steps(sw, sorted(sw.points, key=lambda p: p.index))) > 1


def test_three_inputs_and_a_subset_of_points_keep_single_steps(tmp_path) -> None:
    sw = _grid(tmp_path, {"robot.master.damping": [0.5, 1.0], "robot.slave.damping": [0.6, 1.2, 2.4],
                          "robot.slave.mass": [0.6, 0.7]})
    order = path_order(sw, sw.points, Neighbours(sw).coordinates)
    assert _steps(sw, order) == [1] * 11
    left = [p for p in sw.points if p.index % 3]            # what --resume leaves: still in path order
    assert [p.index for p in path_order(sw, left, Neighbours(sw).coordinates)] == [p.index for p in order if p.index % 3]


def test_samples_follow_a_nearest_neighbour_tour_from_the_first_draw(tmp_path) -> None:
    sw = load_sweep(write_sweep(tmp_path, {"samples": {"n": 40, "seed": 3, "ranges": {
        "robot.master.damping": [0.5, 2.0], "robot.slave.damping": [0.6, 2.4]}}}))
    near = Neighbours(sw)
    order = path_order(sw, sw.points, near.coordinates)
    assert order[0].index == 0 and sorted(p.index for p in order) == list(range(40))

    def d(a, b) -> float:
        return math.dist(near.coordinates(a), near.coordinates(b))

    for i in range(len(order) - 1):   # each next point is the nearest of those not yet visited
        rest = order[i + 1:]
        assert d(order[i], order[i + 1]) == pytest.approx(min(d(order[i], q) for q in rest))
    tour = sum(d(a, b) for a, b in zip(order, order[1:]))
    draws = sorted(sw.points, key=lambda p: p.index)
    assert tour < 0.5 * sum(d(a, b) for a, b in zip(draws, draws[1:]))


def test_lanes_cut_the_path_in_segments_and_a_free_lane_takes_the_tail_nearest_to_a_finished_point(tmp_path) -> None:
    sw = _grid(tmp_path, {"robot.slave.damping": [0.6 * 1.5 ** i for i in range(10)]})
    path = path_order(sw, sw.points, Neighbours(sw).coordinates)
    nearest = {}   # point index -> distance to the nearest finished point (a stand-in for Neighbours.distance)

    def distance(p) -> float:
        return nearest.get(p.index, math.inf)

    lanes = Lanes(path, 3, distance)
    assert [[p.index for p in s] for s in lanes.segments] == [[0, 1, 2], [3, 4, 5, 6], [7, 8, 9]]
    assert [lanes.take(i)[0].index for i in range(3)] == [0, 3, 7]            # each lane starts at its head
    assert [p.index for p in lanes.take(0, 2)] == [1, 2]                    # then walks on (a chunk of two)
    assert lanes.take(1)[0].index == 4
    # lane 0 has nothing left: of the tails 6 (lane 1) and 9 (lane 2), 6 is next to the finished 7
    nearest.update({6: 1.0, 9: 4.0})
    assert lanes.take(0)[0].index == 6
    nearest.update({5: 4.0, 9: 4.0})                                        # a tie: the longer segment
    assert len(lanes.segments[2]) == 2 and lanes.take(0)[0].index == 9
    lanes.put_back(path[0])                                                 # a point whose worker died: next, alone
    assert lanes.retried_first() and [p.index for p in lanes.take(2, 4)] == [0]
    rest = [p.index for lane in (2, 2, 1) for p in lanes.take(lane, 4)]
    assert sorted(rest) == [5, 8] and len(lanes) == 0 and lanes.take(0) == []


class Recorder:
    """A synchronous pool of ``slots`` that records the points of every task it is given."""

    def __init__(self, slots: int) -> None:
        self.slots, self.where, self.tasks = slots, "recorder", []

    def submit(self, tasks: list[dict[str, Any]], key: str) -> Future:
        self.tasks.append([(tuple(t["overrides"]), bool(t.get("starts"))) for t in tasks])
        f: Future = Future()
        f.set_result(solve_points([{**t, "method": "paper-rules"} for t in tasks]))
        return f

    def wait(self, futures: list[Future], timeout: float) -> list[Future]:
        return futures[:1]

    def broken(self, excs: list[BaseException]) -> bool:
        return False

    def close(self, cancel: bool = False) -> None:
        pass


def test_a_warm_sweep_on_two_slots_starts_both_segments_and_sends_each_point_once(tmp_path, monkeypatch) -> None:
    sw = _grid(tmp_path, {"robot.master.damping": [2.0, 4.0], "robot.slave.damping": [2.4, 4.8, 9.6]},
               method="optimize")
    pool = Recorder(2)
    monkeypatch.setattr(run, "_Local", lambda workers, method, simulate: pool)
    df = run.run_sweep(sw, tmp_path / "out", workers=2).frame
    sent = [t for task in pool.tasks for t in task]
    assert len(sent) == 6 and len({s[0] for s in sent}) == 6                 # every point once
    # the path: (2: 2.4, 4.8, 9.6), (4: 9.6, 4.8, 2.4); the two lanes start at 2/2.4 and 4/9.6
    assert [s[0] for s in sent[:2]] == [("robot.master.damping=2.0", "robot.slave.damping=2.4"),
                                        ("robot.master.damping=4.0", "robot.slave.damping=9.6")]
    assert not sent[0][1] and not sent[1][1] and all(s[1] for s in sent[2:])  # cold heads, warm after
    assert list(df["point"]) == list(range(6)) and set(df["status"]) == {"optimal"}
