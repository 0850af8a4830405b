"""The sweep summary (synth.sweep.summary): status counts, warm-start share."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd

from synth.cli import main as cli_main


def test_sweep_summary_without_a_stability_column_counts_inaccurate_designs(tmp_path: Path) -> None:
    """A sweep table without ``absolutely_stable`` counts every status with a solution as verified
    (it used to compare with ``"optimal"`` and drop ``optimal_inaccurate``)."""
    import pandas as pd

    from synth.report.sweep import summary

    df = pd.DataFrame({"joint": ["j", "j", "j"], "status": ["optimal", "optimal_inaccurate", "not_verified"],
                       "objective": [1.0, 2.0, np.nan]})
    assert summary(df, tmp_path / "s.parquet")["joints"]["j"]["verified"] == 2


def test_rows_carry_time_and_warm_start_and_the_summary_its_share(grid_sweep, tmp_path, capsys):
    code = cli_main(["sweep", str(grid_sweep), "--workers", "0", "--out", str(tmp_path), "--json"])
    assert code == 0
    info = json.loads(capsys.readouterr().out)
    df = pd.read_parquet(tmp_path / "sw.parquet")
    assert df["warm_start"].dtype == bool and not df["warm_start"].any()   # paper-rules: never warm
    assert (df["time_s"] > 0).all() and (df["time_s"] >= df["t_point_s"] - 1e-9).all()
    assert info["warm_share"] == 0.0 and info["points_per_s"] > 0
