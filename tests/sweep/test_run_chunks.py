"""How the sweep driver (synth.sweep.run) packs points into tasks: cheap points in chunks, costly
points one per task, every point once, and the rows those of one point at a time."""

from __future__ import annotations

from concurrent.futures import Future
from typing import Any

import pandas as pd
import pytest

import synth.sweep.run as run
from synth.spec.sweep import load_sweep

from helpers import FakeExecutor, write_sweep


COLS = ["point", "point_key", "joint", "k", "w0", "m_s_ff", "objective", "absolutely_stable", "status"]


def _sweep(tmp_path):
    return load_sweep(write_sweep(tmp_path, {"grid": {"robot.master.damping": [1.0 + 0.1 * i for i in range(10)],
                                                      "robot.slave.damping": [1.2, 2.4, 3.6]}}))


@pytest.mark.parametrize("seconds, chunked", [(None, True), (1.0, False)])
def test_cheap_points_travel_in_chunks_costly_ones_alone(tmp_path, monkeypatch, seconds, chunked) -> None:
    sw = _sweep(tmp_path)
    ref = run.run_sweep(sw, tmp_path / "ref", workers=0).frame
    fake = FakeExecutor(2, seconds)
    monkeypatch.setattr(run, "_Local", lambda workers, method, simulate: fake)
    df = run.run_sweep(sw, tmp_path / "fake", workers=2).frame
    assert sum(fake.chunks) == 30 and fake.chunks[0] == 1        # every point once; the first alone (no cost known)
    # paper-rules points cost milliseconds: later chunks hold several (at most a window's share of what is left)
    assert (max(fake.chunks) > 1) is chunked
    assert max(fake.chunks) <= run.MAX_CHUNK
    pd.testing.assert_frame_equal(df[COLS], ref[COLS])


class DyingOnce(FakeExecutor):
    """The first chunk of several points dies with its worker (the future raises)."""

    def __init__(self, slots: int) -> None:
        super().__init__(slots)
        self.died: list[tuple[str, ...]] | None = None
        self.retried: list[int] = []

    def submit(self, tasks: list[dict[str, Any]], key: str) -> Future:
        if self.died is None and len(tasks) > 1:
            self.died = [tuple(t["overrides"]) for t in tasks]
            f: Future = Future()
            f.set_exception(RuntimeError("worker died"))
            return f
        if self.died is not None and any(tuple(t["overrides"]) in self.died for t in tasks):
            self.retried.append(len(tasks))
        return super().submit(tasks, key)


def test_points_of_a_chunk_whose_worker_died_are_retried_one_per_task(tmp_path, monkeypatch) -> None:
    sw = _sweep(tmp_path)
    ref = run.run_sweep(sw, tmp_path / "ref", workers=0).frame
    fake = DyingOnce(2)
    monkeypatch.setattr(run, "_Local", lambda workers, method, simulate: fake)
    df = run.run_sweep(sw, tmp_path / "fake", workers=2).frame
    assert fake.died and len(fake.died) > 1
    assert fake.retried == [1] * len(fake.died)      # each alone: a poison point takes no neighbour with it
    assert "lost" not in set(df["status"])
    pd.testing.assert_frame_equal(df[COLS], ref[COLS])
