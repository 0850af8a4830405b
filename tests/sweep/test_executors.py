"""Executors of a sweep (synth.sweep.executors): a real Dask cluster on loopback, bad and
unreachable schedulers."""

from __future__ import annotations

import os
import subprocess
import sys
import time

import pandas as pd
import pytest

from synth.cli import main as cli_main
from synth.errors import InputError
from synth.spec.sweep import load_sweep
from synth.sweep.run import run_sweep

from helpers import REPO


GAINS = ["k", "w0", "m_m_ff", "b_m_ff", "m_s_ff", "b_s_ff", "b_c"]


# ------------------------------------------------------------------------------------------
# a real Dask cluster on loopback


def test_dask_gives_the_local_results_and_failure_rows(cluster, grid_sweep, tmp_path):
    sw = load_sweep(grid_sweep)
    local = run_sweep(sw, tmp_path / "local", workers=0).frame
    out = run_sweep(sw, tmp_path / "dask", scheduler=cluster.scheduler_address)
    df = out.frame
    assert out.where.startswith("Dask scheduler tcp://127.0.0.1:") and out.computed == 6
    cols = ["point", "point_key", "joint", "robot.master.damping", "robot.slave.damping", *GAINS, "objective",
            "inertia_cancellation", "absolutely_stable", "min_eta", "status", "error"]
    pd.testing.assert_frame_equal(df[cols], local[cols])
    assert set(df["status"]) == {"optimal", "not_verified", "input_error"}
    pids = set(df["worker"])
    assert 1 <= len(pids) <= 2 and os.getpid() not in {int(w.rsplit(":", 1)[1]) for w in pids}


# --------------------------------------------------------------------------------------------
# regressions found by the interface audit (each was a traceback or a misleading sentence)

@pytest.mark.parametrize("address", ["notanaddress", "tcp://localhost", "foo://bar:1"])
def test_malformed_scheduler_address_is_refused_at_once(address: str) -> None:
    from synth.sweep.executors import _Dask

    with pytest.raises(InputError, match=r"--scheduler: not a Dask scheduler address"):
        _Dask(address)


def test_unreachable_scheduler_fails_within_its_timeout(grid_sweep, tmp_path):
    t = time.monotonic()
    r = subprocess.run([sys.executable, "cli.py", "sweep", str(grid_sweep), "--scheduler", "tcp://127.0.0.1:1",
                        "--scheduler-timeout", "2", "--out", str(tmp_path)], cwd=REPO, capture_output=True, text=True,
                       timeout=60)
    assert r.returncode == 2 and time.monotonic() - t < 5 + 5   # ~2 s plus the interpreter's start
    err = r.stderr.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("--scheduler: cannot connect to a Dask scheduler at 'tcp://127.0.0.1:1'")


def test_scheduler_without_workers_fails_within_its_timeout(grid_sweep, tmp_path, capsys):
    import distributed

    with distributed.LocalCluster(n_workers=0, processes=True, host="127.0.0.1", dashboard_address=None,
                                  silence_logs=40) as c:
        t = time.monotonic()
        code = cli_main(["sweep", str(grid_sweep), "--scheduler", c.scheduler_address, "--scheduler-timeout", "2",
                         "--out", str(tmp_path)])
        took = time.monotonic() - t
    assert code == 2 and 2 <= took < 2 + 4
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"--scheduler: the Dask scheduler at '{c.scheduler_address}' has no workers after 2 s "
                   "(start some with `dask worker ADDRESS`, or raise --scheduler-timeout)"]
    assert not (tmp_path / "sw.parquet").exists()
