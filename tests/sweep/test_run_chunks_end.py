"""How big the sweep driver's chunks are (synth.sweep.run): the executor's own target of seconds per
task, and small tasks at the end of a sweep so no slot idles while another finishes a big chunk."""

from __future__ import annotations

from concurrent.futures import Future
from typing import Any

import pandas as pd
import pytest

import synth.sweep.run as run
from synth.spec.sweep import load_sweep
from synth.sweep.executors import LOCAL_CHUNK_S, _Local
from synth.sweep.worker import solve_points

from helpers import write_sweep


class Timed:
    """Synchronous stand-in for ``slots`` workers reporting every point as taking ``seconds``; records
    each chunk's size and how many points were left to send when it was sent."""

    def __init__(self, slots: int, seconds: float, chunk_s: float | None = None) -> None:
        self.slots, self.seconds, self.where = slots, seconds, "fake"
        if chunk_s is not None:
            self.chunk_s = chunk_s
        self.sent: list[tuple[int, int]] = []    # (chunk size, points not yet sent before it)
        self.total = 0

    def submit(self, tasks: list[dict[str, Any]], key: str) -> Future:
        self.sent.append((len(tasks), self.total - sum(n for n, _ in self.sent)))
        results = [[{**r, "time_s": self.seconds} for r in rows] for rows in solve_points(tasks)]
        f: Future = Future()
        f.set_result(results)
        return f

    def wait(self, futures: list[Future], timeout: float) -> list[Future]:
        return futures

    def broken(self, excs: list[BaseException]) -> bool:
        return False

    def close(self, cancel: bool = False) -> None:
        pass


def _sweep(tmp_path):
    return load_sweep(write_sweep(tmp_path, {"grid": {"robot.master.damping": [1.0 + 0.1 * i for i in range(20)],
                                                      "robot.slave.damping": [1.2, 2.4, 3.6]}}))


def _run(tmp_path, monkeypatch, fake: Timed, name: str) -> pd.DataFrame:
    sw = _sweep(tmp_path)
    fake.total = len(sw.points)
    monkeypatch.setattr(run, "_Local", lambda workers, method, simulate: fake)
    return run.run_sweep(sw, tmp_path / name, workers=2).frame


def test_local_workers_take_smaller_chunks_than_a_dask_cluster() -> None:
    assert 0 < LOCAL_CHUNK_S < run.CHUNK_S
    ex = _Local(1, "paper-rules")
    try:
        assert ex.chunk_s == LOCAL_CHUNK_S
    finally:
        ex.close()


@pytest.mark.parametrize("chunk_s, seconds, biggest", [
    (None, 0.01, 7),      # no chunk_s: CHUNK_S = 0.2 s of 0.01 s points, capped by half a slot's share (59 // 8)
    (0.05, 0.01, 5),      # 0.05 s of 0.01 s points
    (0.05, 0.03, 1),      # a point longer than half the target: one per task
])
def test_the_chunk_follows_the_executors_target(tmp_path, monkeypatch, chunk_s, seconds, biggest) -> None:
    fake = Timed(2, seconds, chunk_s)
    _run(tmp_path, monkeypatch, fake, "a")
    sizes = [n for n, _ in fake.sent]
    assert sum(sizes) == 60 and sizes[0] == 1     # every point once; the first alone (no cost known yet)
    assert max(sizes) == biggest


def test_the_last_chunks_are_small_and_rows_equal_a_serial_run(tmp_path, monkeypatch) -> None:
    fake = Timed(2, 0.001)                          # 0.2 s / 0.001 s: only the share caps the chunk
    df = _run(tmp_path, monkeypatch, fake, "b")
    window = 4                                      # paper-rules: two tasks in flight per slot
    assert [n for n, _ in fake.sent[:window]] == [1] * window     # sent before any cost is known
    for n, left in fake.sent[window:]:
        assert n == max(1, min(run.MAX_CHUNK, left // (2 * window)))
    assert max(n for n, _ in fake.sent) > 1
    assert fake.sent[-1][0] == 1 and fake.sent[-2][0] == 1
    ref = run.run_sweep(_sweep(tmp_path), tmp_path / "ref", workers=0).frame
    cols = ["point", "point_key", "joint", "k", "objective", "absolutely_stable", "status"]
    pd.testing.assert_frame_equal(df[cols], ref[cols])
