"""Crash-safe sweep storage (synth.sweep.store): damaged part files and tables are named and
recomputed."""

from __future__ import annotations

import json
from pathlib import Path

import pandas as pd
import pytest

from synth.cli import main as cli_main

from helpers import write_sweep


# ------------------------------------------------------------------------------------------
# sweep --resume over damaged files


@pytest.mark.parametrize("damaged", ["part", "table"])
def test_resume_names_and_recomputes_a_truncated_file(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                                      damaged: str) -> None:
    # slave damping 2.4 and 4.8: both certified at the default box's corners (1.2 is not at k = 1000, and an
    # unverified point's gains are NaN, which would leave nothing to compare after the recompute)
    sw = write_sweep(tmp_path, {"simulate": False, "grid": {"robot.slave.damping": [2.4, 4.8]}})
    out = tmp_path / "out"
    assert cli_main(["sweep", str(sw), "--workers", "0", "--out", str(out), "--json"]) == 0
    table = out / "sw.parquet"
    full = pd.read_parquet(table)
    assert len(full) == 2
    assert list(full["status"]) == ["optimal", "optimal"] and full[["k", "w0", "m_s_ff"]].notna().all().all()
    if damaged == "part":   # one point's rows as a part file, cut short; the table keeps the other point
        parts = out / "sw.parts"
        parts.mkdir()
        keep = full.iloc[[0]]
        keep.to_parquet(table)
        full.iloc[[1]].to_parquet(parts / "part-x-0000001.parquet")
        bad = parts / "part-x-0000001.parquet"
    else:
        bad = table
    data = bad.read_bytes()
    bad.write_bytes(data[: len(data) // 2])
    capsys.readouterr()
    assert cli_main(["sweep", str(sw), "--workers", "0", "--out", str(out), "--resume", "--json"]) == 0
    captured = capsys.readouterr()
    lines = [ln for ln in captured.err.splitlines() if "damaged" in ln]
    assert len(lines) == 1 and str(bad) in lines[0] and "recomputed" in lines[0]
    assert "Traceback" not in captured.err and "ArrowInvalid" not in captured.err
    info = json.loads(captured.out)
    assert info["computed"] == (1 if damaged == "part" else 2)
    again = pd.read_parquet(table)
    assert sorted(again["point_key"]) == sorted(full["point_key"])
    for g in ("k", "w0", "m_s_ff"):
        assert sorted(again[g]) == pytest.approx(sorted(full[g]), rel=1e-12)
