"""The summary plots of a sweep drawn on two cores (synth.sweep.figures through synth.forked): the
same files, byte for byte and in the same order, as drawn one after the other in this process."""

from __future__ import annotations

import os

import pytest

import synth.forked as forked
from synth.spec.sweep import load_sweep
from synth.sweep.figures import summary_figures
from synth.sweep.run import run_sweep


@pytest.mark.skipif(not hasattr(os, "fork"), reason="needs os.fork")
def test_figures_drawn_in_a_forked_child_equal_the_serial_ones(grid_sweep, tmp_path, monkeypatch):
    df = run_sweep(load_sweep(grid_sweep), tmp_path / "g", workers=0).frame
    children: list[int] = []
    real_fork = os.fork

    def counting_fork() -> int:
        pid = real_fork()
        if pid > 0:
            children.append(pid)
        return pid

    monkeypatch.setattr(forked, "should_fork", lambda n: False)
    serial = summary_figures(df, tmp_path / "serial", name="g")
    assert children == []
    monkeypatch.setattr(forked, "should_fork", lambda n: n == 3)   # the three figures are the jobs
    monkeypatch.setattr(os, "fork", counting_fork)
    parallel = summary_figures(df, tmp_path / "forked", name="g")
    assert len(children) == 1                                       # one child drew part of them
    assert [p.name for p in parallel] == [p.name for p in serial] == [
        "g_inertia_cancellation.png", "g_objective.png", "g_gains.png"]
    assert all(p.parent == tmp_path / "forked" for p in parallel)
    for a, b in zip(serial, parallel):
        assert a.read_bytes() == b.read_bytes()
