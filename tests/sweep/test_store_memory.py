"""The store keeps the tables it wrote (synth.sweep.store): its compaction takes its own parts from
memory, with the rows and types a reader of the files gets."""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from synth.spec.sweep import load_sweep
from synth.sweep.run import run_sweep
from synth.sweep.store import Store

from helpers import write_sweep


def test_parts_from_memory_equal_the_files_and_only_this_stores_parts_come_from_memory(tmp_path: Path) -> None:
    sw = load_sweep(write_sweep(tmp_path, {"grid": {"robot.slave.damping": [1.2, 2.4, 4.8]}}))
    done = run_sweep(sw, tmp_path / "ref", workers=0).frame
    rows = done.to_dict("records")
    mine = Store(tmp_path / "out", sw.name, "a" * 32)
    mine.begin({"fingerprint": sw.fingerprint()})
    for r in rows[:2]:
        mine.append([r])
    other = Store(tmp_path / "out", sw.name, "b" * 32)   # another run's part in the same folder
    other.begin({"fingerprint": sw.fingerprint()})
    other.append(rows[2:])
    assert len(mine.part_files()) == 3 and len(mine._written) == 2
    from_memory = mine.load()
    from_files = Store(tmp_path / "out", sw.name, "c" * 32).load()
    pd.testing.assert_frame_equal(from_memory, from_files)
    assert sorted(from_memory["point_key"]) == sorted(done["point_key"])
    table = mine.compact(sw)
    assert mine._written == {} and not (tmp_path / "out" / f"{sw.name}.parts").exists()
    pd.testing.assert_frame_equal(table, pd.read_parquet(tmp_path / "out" / f"{sw.name}.parquet"))
