"""The summary plots of a sweep (synth.sweep.figures): grid, line and samples."""

from __future__ import annotations


import numpy as np

from synth.spec.sweep import load_sweep
from synth.sweep.figures import summary_figures
from synth.sweep.run import run_sweep


def test_summary_figures_for_grid_line_and_samples(grid_sweep, tmp_path):
    df = run_sweep(load_sweep(grid_sweep), tmp_path / "g", workers=0).frame
    paths = summary_figures(df, tmp_path / "figs", name="g")
    assert [p.name for p in paths] == ["g_inertia_cancellation.png", "g_objective.png", "g_gains.png"]
    for p in paths:
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and p.stat().st_size > 5000
    one = df[df["robot.slave.damping"] == 1.2].drop(columns="robot.slave.damping")
    assert len(summary_figures(one, tmp_path / "figs", name="one")) == 3
    scattered = df.assign(**{"robot.slave.damping": df["robot.slave.damping"] + np.arange(len(df)) * 0.01})
    assert len(summary_figures(scattered, tmp_path / "figs", name="scatter")) == 3
    assert summary_figures(df[["point", "status"]], tmp_path / "figs") == []
