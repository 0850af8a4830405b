"""How big the sweep driver's chunks are (synth.sweep.run): the executor's own target of seconds per
task, and small tasks at the end of a sweep so no slot idles while another finishes a big chunk."""

from __future__ import annotations

import pandas as pd
import pytest

import synth.sweep.run as run
from synth.spec.sweep import load_sweep
from synth.sweep.executors import LOCAL_CHUNK_S, _Local

from helpers import FakeExecutor, write_sweep


def _sweep(tmp_path):
    return load_sweep(write_sweep(tmp_path, {"grid": {"robot.master.damping": [1.0 + 0.1 * i for i in range(20)],
                                                      "robot.slave.damping": [1.2, 2.4, 3.6]}}))


def _run(tmp_path, monkeypatch, fake: FakeExecutor, name: str) -> tuple[pd.DataFrame, list[tuple[int, int]]]:
    """The frame, and (size, points not yet sent before it) of each chunk sent."""
    sw = _sweep(tmp_path)
    monkeypatch.setattr(run, "_Local", lambda workers, method, simulate: fake)
    df = run.run_sweep(sw, tmp_path / name, workers=2).frame
    left = [len(sw.points) - sum(fake.chunks[:i]) for i in range(len(fake.chunks))]
    return df, list(zip(fake.chunks, left))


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
    fake = FakeExecutor(2, seconds, chunk_s)
    _run(tmp_path, monkeypatch, fake, "a")
    sizes = fake.chunks
    assert sum(sizes) == 60 and sizes[0] == 1     # every point once; the first alone (no cost known yet)
    assert max(sizes) == biggest


def test_the_last_chunks_are_small_and_rows_equal_a_serial_run(tmp_path, monkeypatch) -> None:
    df, sent = _run(tmp_path, monkeypatch, FakeExecutor(2, 0.001), "b")   # 0.2 s / 0.001 s: only the share caps
    window = 4                                      # paper-rules: two tasks in flight per slot
    assert [n for n, _ in sent[:window]] == [1] * window     # sent before any cost is known
    for n, left in sent[window:]:
        assert n == max(1, min(run.MAX_CHUNK, left // (2 * window)))
    assert max(n for n, _ in sent) > 1
    assert sent[-1][0] == 1 and sent[-2][0] == 1
    ref = run.run_sweep(_sweep(tmp_path), tmp_path / "ref", workers=0).frame
    cols = ["point", "point_key", "joint", "k", "objective", "absolutely_stable", "status"]
    pd.testing.assert_frame_equal(df[cols], ref[cols])
