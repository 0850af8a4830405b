"""synth.forked under the CLI: ``solve`` interrupted while a forked child runs part of the
sensitivity re-solves exits 130 within 2 s (docs/problem-format.md), keeps the previous result
set byte for byte and leaves no process behind (the child is killed before the exit).

The run is forced to fork whatever the machine's load (``synth.forked.idle_cpu`` replaced in
the subprocess); the signal goes to the synth process alone, as soon as it has a child.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from helpers import REPO

PSM = REPO / "problems" / "davinci_psm.yaml"
LIMIT_S = 2.0
FORCED = ("import sys; import synth.forked as f; f.idle_cpu = lambda: True; f.cpus = lambda: 2; "
          "import synth.cli as c; sys.exit(c.main(sys.argv[1:]))")


def _children(pid: int) -> list[int]:
    out = []
    for task in Path(f"/proc/{pid}/task").glob("*"):
        try:
            out += [int(x) for x in (task / "children").read_text().split()]
        except OSError:
            pass
    return out


def _session(sid: int) -> list[int]:
    """Live (not zombie) processes of session ``sid``."""
    out = []
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                fields = (d / "stat").read_text().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if int(fields[3]) == sid and fields[0] not in ("Z", "X"):
                out.append(int(d.name))
    return out


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_solve_interrupted_during_the_forked_re_solves_leaves_no_child(tmp_path: Path, sig: int) -> None:
    out = tmp_path / "out"
    out.mkdir()
    before = {n: f"previous {n}".encode() for n in ("result.json", "report.html", "report.md", "report.json")}
    for n, data in before.items():
        (out / n).write_bytes(data)
    err = tmp_path / "err.txt"
    with open(err, "wb") as f:
        p = subprocess.Popen([sys.executable, "-c", FORCED, "solve", str(PSM), "--out", str(out)], cwd=REPO,
                             stdout=subprocess.DEVNULL, stderr=f, start_new_session=True,
                             env={**os.environ, "PYTHONPATH": str(REPO)})
    try:
        deadline = time.monotonic() + 300
        while not (kids := _children(p.pid)):
            assert p.poll() is None, f"the solve ended (exit {p.returncode}) before it forked: {err.read_text()[-2000:]}"
            assert time.monotonic() < deadline, "no child within 300 s"
            time.sleep(0.005)
        sent = time.monotonic()
        p.send_signal(sig)
        p.wait(timeout=60)
        seconds = time.monotonic() - sent
        deadline = time.monotonic() + 5
        while _session(p.pid) and time.monotonic() < deadline:
            time.sleep(0.05)
        left = _session(p.pid)
    finally:
        try:
            os.killpg(p.pid, signal.SIGKILL)
        except (ProcessLookupError, PermissionError):
            pass
        p.wait()
    text = err.read_text()
    assert p.returncode == 130, text
    assert text.strip().splitlines()[-1] == "interrupted" and "Traceback" not in text
    assert seconds <= LIMIT_S, f"{seconds:.2f} s from the signal to the exit"
    assert not left, f"processes still running after the exit: {left} (the child was {kids})"
    assert {n: (out / n).read_bytes() for n in before} == before
