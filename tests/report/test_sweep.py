"""The report of a sweep table (synth.report.sweep)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from synth.cli import main as cli_main
from synth.report import write_report


def test_report_of_a_sweep_table(tmp_path: Path) -> None:
    """``synth report sweep.parquet``: status counts, spread of the verified designs, the points."""
    import pandas as pd

    df = pd.DataFrame({
        "point": [0, 1, 2, 3], "joint": ["j"] * 4,
        "robot.master.damping": [0.5, 1.0, 2.0, 4.0], "robot.slave.damping": [1.2, 1.2, 2.4, 2.4],
        "k": [np.nan, 1000.0, 1200.0, 1500.0], "w0": [np.nan, 75.4, 80.0, 90.0],
        "m_s_ff": [np.nan, 0.01, 0.05, 0.2], "objective": [np.nan, 1.7, 1.5, 1.2],
        "inertia_cancellation": [np.nan, 0.01 / 0.71, 0.05 / 0.71, 0.2 / 0.71],
        "absolutely_stable": [False, True, True, True],
        "status": ["not_verified", "optimal", "optimal", "optimal"],
        "error": ["3c fails at 1948 rad/s (310 Hz), min η = 0.07436", None, None, None],
    })
    path = tmp_path / "s.parquet"
    df.to_parquet(path)
    for fmt in ("html", "json", "md"):
        write_report(path, fmt, tmp_path / f"report.{fmt}")
    rep = json.loads((tmp_path / "report.json").read_text())
    assert rep["by_status"] == {"optimal": 3, "not_verified": 1}
    j = rep["joints"]["j"]
    assert j["verified"] == 3 and j["inertia_cancellation"]["max"] == pytest.approx(0.2 / 0.71)
    assert j["best_inertia_cancellation_at"] == {"robot.master.damping": 4.0, "robot.slave.damping": 2.4}
    assert rep["points"][0]["k"] is None and rep["points"][3]["k"] == 1500.0
    page = (tmp_path / "report.html").read_text()
    assert "3c fails at 1948 rad/s" in page and "https://" not in page
    md = (tmp_path / "report.md").read_text()
    assert "| 4.0 | 2.4 | j | optimal | 15 | 14.32 | 0.2 | 28.17 | 1.2 |  |" in md
    (tmp_path / "bad.parquet").write_text("not parquet")
    assert cli_main(["report", str(tmp_path / "bad.parquet"), "--format", "json"]) == 2


# --------------------------------------------------------------------------------------------
# regressions found by the interface audit (each was a traceback or a misleading sentence)

def test_sweep_report_rows_with_missing_verdict() -> None:
    import pandas as pd

    from synth.report.sweep import rows

    df = pd.DataFrame({"robot.master.damping": [0.05, 1.0], "joint": ["j", "j"],
                       "status": ["infeasible", "optimal"], "k": [math.nan, 1000.0], "w0": [math.nan, 2 * math.pi * 10],
                       "m_s_ff": [math.nan, 0.05], "inertia_cancellation": [math.nan, 0.07],
                       "objective": [math.nan, 1.2], "error": ["3a fails", None],
                       "absolutely_stable": pd.array([pd.NA, True], dtype="boolean")})
    header, table = rows(df)
    assert header[-1] == "why no design"
    assert table[0][-1] == "3a fails" and table[0][header.index("k (N/cm)")] == "—"
    assert table[1][-1] == "" and table[1][header.index("k (N/cm)")] == "10"
