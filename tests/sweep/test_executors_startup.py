"""How sweep workers start (synth.sweep.executors): what they import before the first point, one
BLAS thread each, and the Dask workers' import task at connect."""

from __future__ import annotations

import os

import pytest

from synth.spec.sweep import load_sweep
from synth.sweep.executors import ONE_THREAD, _Dask, _Local, preload_modules
from synth.sweep.run import run_sweep

from helpers import write_sweep

SESSION_VALUE = os.environ.get("OPENBLAS_NUM_THREADS")


def test_preload_follows_the_method_and_the_simulation() -> None:
    rules = preload_modules("paper-rules")
    assert "synth.pipeline" in rules and "casadi" not in rules and "synth.sim.experiments" not in rules
    opt = preload_modules("optimize")
    assert {"casadi", "synth.optimize.search", "synth.optimize.nlp"} <= set(opt)
    assert "synth.sim.experiments" in preload_modules("paper-rules", simulate=True)


def test_local_workers_run_one_blas_thread_and_the_driver_keeps_its_environment(monkeypatch) -> None:
    for k in ONE_THREAD:
        monkeypatch.delenv(k, raising=False)
    ex = _Local(1, "paper-rules")
    try:
        assert all(k not in os.environ for k in ONE_THREAD)       # set only around the server's start
        pid = ex.pool.submit(os.getpid).result(timeout=120)
        env = ex.pool.submit(os.getenv, "OPENBLAS_NUM_THREADS").result(timeout=60)
    finally:
        ex.close()
    assert pid != os.getpid()
    # the forkserver of this test process may predate the test: then it was started by synth's
    # sweep code too, with the value the session began with, or 1 when it had none
    assert env == (SESSION_VALUE or "1")


def test_dask_workers_import_before_the_first_point(cluster, tmp_path) -> None:
    ex = _Dask(cluster.scheduler_address, 30.0, "paper-rules")
    try:
        pids = [f.result(timeout=120) for f in ex._warm]
        assert len(pids) == len(ex.client.nthreads()) == 2 and len(set(pids)) == 2
        loaded = ex.client.run(lambda: "synth.pipeline" in __import__("sys").modules)
        assert all(loaded.values())
    finally:
        ex.close()
    sw = load_sweep(write_sweep(tmp_path, {"grid": {"robot.slave.damping": [1.2, 2.4, 3.6]}}))
    out = run_sweep(sw, tmp_path / "dask", scheduler=cluster.scheduler_address)
    ref = run_sweep(sw, tmp_path / "here", workers=0)
    assert list(out.frame["objective"]) == pytest.approx(list(ref.frame["objective"]), rel=1e-12)
    assert set(out.frame["status"]) == set(ref.frame["status"])
