"""Interrupts honoured by ``solve``, ``simulate`` and ``sweep`` on local worker processes (docs/problem-format.md).

SIGINT or SIGTERM, sent to the synth process alone (the harder case: its workers get nothing),
must end the run within 2 s with exit 130 and ``interrupted`` on stderr, and leave the outputs
complete or absent:

* ``solve``: 1 s into the optimizer of a large problem (16 environments, 1000 band points, six
  free gains: a search of about 30 s), where CasADi builds IPOPT's problem in C++ without looking
  at signals (the CLI's watchdog exits 130 when the main thread cannot see the signal within
  1.2 s), and 3 s in, inside IPOPT's iterations; the previous result.json and reports stay byte
  for byte.  (The shipped davinci_psm solve now ends 2.5 s after it starts: too soon to be
  interrupted reliably.)
* ``simulate``: a 6·10⁶-step run is interrupted inside its compiled loop (which runs in chunks so
  that Python sees the signal); the previous run's traces and figures stay byte for byte, and
  no temporary folder is left.
* ``sweep --workers 1`` and ``--workers 2`` (method optimize on a heavier davinci_psm: each point
  is a solve of 1–2 s, so a driver that waited for the points in flight would take far longer than 2 s):
  the finished points are saved in a readable table, no part or temporary file is left, and no
  worker goes on solving.

The time from the signal to the process's exit is measured with ``Popen.wait`` (stderr goes to a
file: a pipe is held open by the forkserver, whose teardown is not the run's).
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest
import yaml
from helpers import REPO as ROOT, heavy_psm, previous_set, reap_session


PAPER = ROOT / "problems" / "paper_example.yaml"
PSM = ROOT / "problems" / "davinci_psm.yaml"
LIMIT_S = 2.0
"""The promise: from the signal to the process's exit."""


def _start(args: list[str], err: Path) -> subprocess.Popen[bytes]:
    with open(err, "wb") as f:
        return subprocess.Popen([sys.executable, "cli.py", *args], cwd=ROOT, stdout=subprocess.DEVNULL, stderr=f,
                                start_new_session=True)


def _wait_for(p: subprocess.Popen[bytes], ready, what: str, err: Path, timeout: float = 300.0) -> None:
    """Poll ``ready()`` until true; fail if ``p`` ends first or ``timeout`` s pass."""
    deadline = time.monotonic() + timeout
    while not ready():
        if p.poll() is not None:
            pytest.fail(f"the run ended (exit {p.returncode}) before {what}: {err.read_text()[-2000:]}")
        if time.monotonic() > deadline:
            pytest.fail(f"no sign of {what} within {timeout} s")
        time.sleep(0.02)


def _signal_and_time(p: subprocess.Popen[bytes], sig: int) -> float:
    """Send ``sig`` to ``p`` alone; seconds until it exited (the test fails after 60 s)."""
    sent = time.monotonic()
    p.send_signal(sig)
    try:
        p.wait(timeout=60)
    except subprocess.TimeoutExpired:
        pytest.fail("the run did not stop within 60 s of the signal")
    return time.monotonic() - sent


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


# ------------------------------------------------------------------------------------------
# solve: the optimizer, including CasADi's long C++ build of IPOPT's derivatives (casadi.nlpsol)


def _large_solve(d: Path) -> Path:
    """davinci_psm with 16 environments, 1000 band points and six free gains (a search of ~30 s)."""
    return heavy_psm(d, 16, 1000, ["k", "w0", "m_s_ff", "b_s_ff", "m_m_ff", "b_m_ff"])


@pytest.mark.parametrize(("sig", "after_s"), [(signal.SIGINT, 1.0), (signal.SIGTERM, 1.0), (signal.SIGINT, 3.0)])
def test_solve_stops_within_2_s_even_inside_casadi_and_keeps_the_previous_set(tmp_path: Path, sig: int,
                                                                             after_s: float) -> None:
    out = tmp_path / "out"
    out.mkdir()
    before = previous_set(out)
    err = tmp_path / "err.txt"
    with open(err, "wb") as f:
        p = subprocess.Popen([sys.executable, "cli.py", "solve", str(_large_solve(tmp_path)), "--out", str(out)], cwd=ROOT,
                             stdout=subprocess.PIPE, stderr=f, start_new_session=True,
                             env={**os.environ, "PYTHONUNBUFFERED": "1"})
    try:
        assert p.stdout is not None
        header = p.stdout.readline().decode()    # printed once the problem is loaded; the search follows
        assert header.startswith("synth solve davinci_psm"), header + err.read_text()
        time.sleep(after_s)   # 1 s: CasADi builds the NLP in C++; 3 s: IPOPT iterates
        assert p.poll() is None, "the solve finished before it could be interrupted"
        seconds = _signal_and_time(p, sig)
    finally:
        reap_session(p)
    text = err.read_text()
    assert p.returncode == 130, text
    assert text.strip().splitlines()[-1] == "interrupted" and "Traceback" not in text
    assert seconds <= LIMIT_S, f"{seconds:.2f} s from the signal to the exit"
    assert {n: (out / n).read_bytes() for n in before} == before
    assert not (out / "report_figures").exists()


# ------------------------------------------------------------------------------------------
# simulate


def _long_problem(d: Path, duration_s: float, name: str) -> Path:
    raw = yaml.safe_load(PAPER.read_text(encoding="utf-8"))
    raw["scenarios"] = [{"name": "long", "duration_s": duration_s, "substeps": 10}]   # h = 25 µs
    path = d / name
    path.write_text(yaml.safe_dump(raw, sort_keys=False), encoding="utf-8")
    return path


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_simulate_stops_within_2_s_inside_the_kernel_and_keeps_the_previous_files(tmp_path: Path, sig: int) -> None:
    out = tmp_path / "out"
    short = _long_problem(tmp_path, 0.5, "short.yaml")
    done = subprocess.run([sys.executable, "cli.py", "simulate", str(short), "--out", str(out)], cwd=ROOT,
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    assert set(before) == {"long.npz", "long.uncompensated.npz", "long.png", "long.comparison.png"}
    err = tmp_path / "err.txt"
    p = _start(["simulate", str(_long_problem(tmp_path, 150.0, "long.yaml")), "--out", str(out)], err)  # 6e6 steps
    try:
        # the temporary folder appears just before the first run; its 6e6-step loop takes seconds
        _wait_for(p, lambda: any(out.glob(".tmp-*")), "the simulation starting", err)
        time.sleep(1.0)    # past the model assembly, into the compiled loop
        assert p.poll() is None, "the simulation finished before it could be interrupted"
        assert not list(next(out.glob(".tmp-*")).iterdir()), "the first run is already written"
        seconds = _signal_and_time(p, sig)
    finally:
        reap_session(p)
    text = err.read_text()
    assert p.returncode == 130, text
    assert text.strip().splitlines()[-1] == "interrupted" and "Traceback" not in text
    assert seconds <= LIMIT_S, f"{seconds:.2f} s from the signal to the exit"
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before    # no .tmp-* left either


# ------------------------------------------------------------------------------------------
# sweep on local worker processes


def _sweep_file(d: Path) -> Path:
    """30 points of davinci_psm with 8 environments and 300 band points: ~1-2 s a point (the
    shipped problem's points take 0.2 s now: a sweep of them could end before the signal)."""
    base = heavy_psm(d, 8, 300)
    path = d / "sw.yaml"
    path.write_text(yaml.safe_dump({"name": "sw", "base": str(base), "method": "optimize", "simulate": False,
                                    "grid": {"robot.master.damping": [0.5, 1.0, 2.0, 4.0, 8.0, 16.0],
                                             "robot.slave.damping": [0.6, 1.2, 2.4, 4.8, 9.6]}}, sort_keys=False),
                    encoding="utf-8")
    return path


@pytest.mark.parametrize("workers, sig", [(1, signal.SIGINT), (1, signal.SIGTERM), (2, signal.SIGINT), (2, signal.SIGTERM)])
def test_sweep_on_workers_stops_within_2_s_and_keeps_the_finished_points(tmp_path: Path, workers: int, sig: int) -> None:
    out = tmp_path / "out"
    err = tmp_path / "err.txt"
    p = _start(["sweep", str(_sweep_file(tmp_path)), "--workers", str(workers), "--out", str(out)], err)
    try:
        # a part file is a saved point; the window keeps the next points in flight on the workers
        _wait_for(p, lambda: any((out / "sw.parts").glob("part-*.parquet")), "a finished point", err)
        assert p.poll() is None
        seconds = _signal_and_time(p, sig)
        deadline = time.monotonic() + 30   # the workers (and the forkserver) go too: no orphan keeps solving
        while _session(p.pid) and time.monotonic() < deadline:
            time.sleep(0.1)
        left = _session(p.pid)
    finally:
        reap_session(p)
    text = err.read_text()
    assert p.returncode == 130, text
    assert "Traceback" not in text and text.strip().splitlines()[-1] == "interrupted"
    assert "run again with --resume to finish" in text
    assert seconds <= LIMIT_S, f"{seconds:.2f} s from the signal to the exit"
    assert not left, f"processes of the sweep still running 30 s after it exited: {left}"
    saved = pd.read_parquet(out / "sw.parquet")          # compacted on the way out, readable
    assert 1 <= saved["point_key"].nunique() < 30 and saved["point_key"].is_unique
    assert set(saved["status"]) <= {"optimal", "optimal_inaccurate", "not_verified", "infeasible", "no_design"}
    assert not list((out / "sw.parts").glob("*.parquet"))
    assert not [f for f in out.rglob("*") if f.name.endswith(".tmp") or f.name.startswith(".tmp")]
