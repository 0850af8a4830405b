"""The forkserver's imports run with the garbage collector paused (synth.sweep.gcpause); its last
import resumes it and freezes what was loaded, so the workers start with it running."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap

from synth.sweep.gcpause import ENV
from synth.sweep.preload import ENV as COMPILE_ENV

from helpers import REPO


def _python(code: str, env: dict[str, str]) -> str:
    base = {k: v for k, v in os.environ.items() if k not in (ENV, COMPILE_ENV)}
    r = subprocess.run([sys.executable, "-c", textwrap.dedent(code)], cwd=REPO, capture_output=True, text=True,
                       timeout=300, env={**base, **env})
    assert r.returncode == 0, r.stderr[-2000:]
    return r.stdout.strip().splitlines()[-1]


PROBE = """
    import gc, os
    import synth.sweep.gcpause as g
    paused = (g.PAUSED, gc.isenabled(), os.environ.get({env!r}))
    import synth.sweep.preload                      # the server's last import
    print(paused, (g.PAUSED, gc.isenabled(), gc.get_freeze_count() > 0))
"""


def test_only_a_process_started_with_the_variable_pauses_and_the_last_import_resumes() -> None:
    code = PROBE.format(env=ENV)
    # the variable is taken out of the environment at once: nothing started from the server inherits it
    assert _python(code, {ENV: "1"}) == "(True, False, None) (False, True, True)"
    assert _python(code, {}) == "(False, True, None) (False, True, False)"
    assert _python(code, {ENV: "0"}) == "(False, True, None) (False, True, False)"


def test_a_local_worker_runs_the_collector_with_the_servers_objects_frozen(tmp_path) -> None:
    code = f"""
        import os
        from synth.sweep.executors import _Local

        if __name__ == "__main__":
            ex = _Local(1, "paper-rules")
            probe = "(__import__('gc').isenabled(), __import__('gc').get_freeze_count() > 1000, {ENV!r} in __import__('os').environ)"
            print(ex.pool.submit(eval, probe).result(timeout=120), {ENV!r} in os.environ)
            ex.close()
    """
    script = tmp_path / "main.py"            # a script: the server imports it as the workers' __main__
    script.write_text(textwrap.dedent(code), encoding="utf-8")
    base = {k: v for k, v in os.environ.items() if k not in (ENV, COMPILE_ENV)}
    r = subprocess.run([sys.executable, str(script)], cwd=tmp_path, capture_output=True, text=True, timeout=300,
                       env={**base, "PYTHONPATH": str(REPO)})
    assert r.returncode == 0, r.stderr[-2000:]
    assert r.stdout.strip().splitlines()[-1] == "(True, True, False) False"
