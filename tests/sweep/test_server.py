"""Starting the workers' forkserver before the sweep file is loaded (synth.sweep.server)."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap

import pytest

from synth.sweep.preload import ENV
from synth.sweep.server import start_early

from helpers import REPO, write_sweep


def _run(code: str, cwd) -> list[str]:
    env = {k: v for k, v in os.environ.items() if k != ENV}
    r = subprocess.run([sys.executable, "-c", textwrap.dedent(code)], cwd=cwd, capture_output=True, text=True,
                       timeout=300, env={**env, "PYTHONPATH": str(REPO)})
    assert r.returncode == 0, r.stderr[-2000:]
    return r.stdout.strip().splitlines()


def test_the_server_module_imports_nothing_heavy(tmp_path) -> None:
    out = _run("""
        import sys
        import synth.sweep.server
        print(sorted(m for m in ("numpy", "pydantic", "synth.spec", "synth.sweep.run", "pandas") if m in sys.modules))
    """, tmp_path)
    assert out[-1] == "[]"


@pytest.mark.parametrize("body", ["name: [unclosed", "method: gradient-descent\n", "simulate: maybe\n", None])
def test_a_file_it_cannot_read_starts_nothing(tmp_path, body) -> None:
    path = tmp_path / "sw.yaml"
    if body is not None:
        path.write_text(body, encoding="utf-8")
    assert start_early(path) is False


def test_no_local_workers_start_nothing(tmp_path) -> None:
    path = write_sweep(tmp_path, {"method": "optimize", "grid": {"robot.slave.damping": [1.2, 2.4]}})
    assert start_early(path, workers=0) is False                          # solved in the driver
    assert start_early(path, scheduler="tcp://127.0.0.1:8786") is False   # solved by a Dask cluster


def test_an_early_server_compiles_the_first_point_and_the_run_reuses_it(tmp_path) -> None:
    sweep = write_sweep(tmp_path, {"method": "optimize", "grid": {"robot.slave.damping": [1.2, 2.4]}})
    out = _run(f"""
        import os
        from synth.sweep.server import start_early

        if __name__ == "__main__":
            print(start_early({str(sweep)!r}), {ENV!r} in os.environ)
            from synth.sweep.executors import _Local

            pool = _Local(1, "optimize").pool   # the worker's compiled problems, before it solved anything
            print(pool.submit(eval, "sorted(k[0] for k in __import__('synth.sweep.worker').sweep.worker.worker_cache())")
                  .result(timeout=240))
            pool.shutdown()
    """, tmp_path)
    assert out[-2:] == ["True False", "['nlp']"]     # started, the environment restored, the worker holds the NLP
