"""The forkserver compiles a sweep's problem once before forking the workers (synth.sweep.preload)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap

import pytest

from synth.spec.sweep import load_sweep
from synth.sweep.preload import ENV, MAX_ENV, compile_ahead

from helpers import REPO, write_sweep


def _first(tmp_path, method: str = "optimize"):
    sw = load_sweep(write_sweep(tmp_path, {"method": method, "grid": {"robot.slave.damping": [1.2, 2.4]}}))
    return sw.base_raw, sw.overrides(sw.points[0])


def test_the_problem_rides_in_the_environment_only_inside_the_block_and_only_for_the_optimizer(tmp_path, monkeypatch):
    monkeypatch.delenv(ENV, raising=False)
    base, over = _first(tmp_path)
    with compile_ahead(base, over, "optimize"):
        assert json.loads(os.environ[ENV]) == {"base": base, "overrides": over}
    assert ENV not in os.environ
    with compile_ahead(base, over, "paper-rules"):     # nothing to compile
        assert ENV not in os.environ
    big = {**base, "description": "x" * MAX_ENV}
    with compile_ahead(big, over, "optimize"):        # too large for an environment variable: not sent
        assert ENV not in os.environ


def _python(code: str, env: dict[str, str] | None = None) -> str:
    r = subprocess.run([sys.executable, "-c", textwrap.dedent(code)], cwd=REPO, capture_output=True, text=True,
                       timeout=300, env={**os.environ, **(env or {})})
    assert r.returncode == 0, r.stderr[-2000:]
    return r.stdout.strip().splitlines()[-1]


def test_importing_it_with_the_problem_set_compiles_each_joint_and_the_first_thread_takes_them(tmp_path):
    base, over = _first(tmp_path)
    code = """
        import threading
        import synth.sweep.preload as p
        from synth.sweep.worker import worker_cache
        n = len(p.CACHE)
        kinds = sorted({k[0] for k in p.CACHE})
        first = len(worker_cache())
        other = []
        t = threading.Thread(target=lambda: other.append(len(worker_cache())))
        t.start(); t.join()
        print(n, kinds, first, other[0], len(p.CACHE))
    """
    assert _python(code, {ENV: json.dumps({"base": base, "overrides": over})}) == "1 ['nlp'] 1 0 0"
    assert _python(code, {ENV: "{not json"}) == "0 [] 0 0 0"     # a failure leaves it empty, no error
    env = {k: v for k, v in os.environ.items() if k != ENV}
    r = subprocess.run([sys.executable, "-c", textwrap.dedent(code)], cwd=REPO, capture_output=True, text=True,
                       timeout=300, env=env)
    assert r.stdout.strip() == "0 [] 0 0 0"


@pytest.mark.parametrize("ahead, compiled", [(True, 1), (False, 0)])
def test_a_local_worker_forked_inside_the_block_holds_the_compiled_problem_before_its_first_point(tmp_path, ahead,
                                                                                                 compiled):
    path = write_sweep(tmp_path, {"method": "optimize", "grid": {"robot.slave.damping": [1.2, 2.4]}})
    code = f"""
        import contextlib
        from synth.spec.sweep import load_sweep
        from synth.sweep.executors import _Local
        from synth.sweep.preload import compile_ahead

        if __name__ == "__main__":
            sw = load_sweep({str(path)!r})
            block = compile_ahead(sw.base_raw, sw.overrides(sw.points[0]), "optimize") if {ahead} else contextlib.nullcontext()
            with block:
                ex = _Local(1, "optimize")
            probe = "len(__import__('synth.sweep.worker', fromlist=['_']).worker_cache())"
            try:
                print(ex.pool.submit(eval, probe).result(timeout=240))
            finally:
                ex.close()
    """
    env = {k: v for k, v in os.environ.items() if k != ENV}
    r = subprocess.run([sys.executable, "-c", textwrap.dedent(code)], cwd=tmp_path, capture_output=True, text=True,
                       timeout=300, env={**env, "PYTHONPATH": str(REPO)})
    assert r.returncode == 0, r.stderr[-2000:]
    assert int(r.stdout.strip().splitlines()[-1]) == compiled

