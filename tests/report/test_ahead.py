"""synth.report.ahead: ``solve`` with its helper process gives the serial run's outputs, byte for byte.

The helper (forked before the search) simulates and draws the report ahead while the CLI's
process runs the re-solves.  ``solve problems/davinci_psm.yaml`` subprocesses: forking switched
off (the serial reference), forking forced (the helper runs: it says so in a marker file), and
forced with a helper that dies as soon as it is asked to prepare (the CLI's process then does
everything itself); and ``--no-sensitivity`` serial and forced (the CLI's process only waits:
the helper shares the figures with a forked child of its own).  result.json, report.json, report.md and its figures and
report.html must be equal up to what is not a value (timings, the run's own command line and
time).  Then the interrupt contract with a helper that is writing the reports: exit 130 within
2 s, the previous set kept byte for byte, no helper left, no scratch folder left.
"""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pytest

from helpers import REPO, alive, previous_set, reap_session

PSM = REPO / "problems" / "davinci_psm.yaml"
WRAP = """
import os, sys, time
import synth.forked as f
import synth.report.ahead as ahead
mode, marker = sys.argv[1], sys.argv[2]
if mode == "serial":
    f.PARALLEL = False
else:
    f.idle_cpu = lambda: True
    f.cpus = lambda: 2
    real_setup, real_prepare, real_reports = ahead.setup, ahead.prepare, ahead.reports
    def setup(*a):
        open(marker, "a").write(f"helper {os.getpid()}\\n")
        real_setup(*a)
    def prepare(*a):
        if mode == "dies":
            os._exit(3)
        return real_prepare(*a)
    def reports(*a):
        if mode == "slow":
            open(marker, "a").write("reports\\n")
            time.sleep(600)
        return real_reports(*a)
    ahead.setup, ahead.prepare, ahead.reports = setup, prepare, reports
import synth.cli as cli
sys.argv[1:] = sys.argv[3:]                # the command line result.json records: the CLI's own
sys.exit(cli.main(sys.argv[1:]))
"""
VOLATILE = ("timings_s", "runtime_s", "solver", "command", "command_line", "generated_utc", "out")
STAMP = re.compile(rb"\d{4}-\d\d-\d\dT\d\d:\d\d:\d\d\+00:00")
RUNTIME = re.compile(rb"(runtime \(s\)(?:</td><td>| \| ))[0-9.e+-]+")


def _solve(mode: str, out: Path, marker: Path, *extra: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-c", WRAP, mode, str(marker), "solve", str(PSM), "--out", str(out), *extra],
                          cwd=REPO, capture_output=True, text=True, env={**os.environ, "PYTHONPATH": str(REPO)},
                          timeout=600)


def _strip(v: Any) -> Any:
    if isinstance(v, dict):
        return {k: _strip(x) for k, x in v.items() if k not in VOLATILE}
    if isinstance(v, list):
        return [_strip(x) for x in v]
    return v


def _text(path: Path, out: Path) -> bytes:
    data = path.read_bytes().replace(str(out).encode(), b"OUT")
    return RUNTIME.sub(rb"\1T", STAMP.sub(b"STAMP", data))


@pytest.fixture(scope="module")
def runs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, tuple[Path, Path]]:
    base = tmp_path_factory.mktemp("ahead")
    got = {}
    for mode, extra in (("serial", ()), ("forced", ()), ("dies", ()), ("serial", ("--no-sensitivity",)),
                        ("forced", ("--no-sensitivity",))):
        name = mode + "".join(extra)
        out, marker = base / name, base / f"{name}.marker"
        proc = _solve(mode, out, marker, *extra)
        assert proc.returncode == 0, proc.stderr[-3000:]
        got[name] = out, marker
    return got


@pytest.mark.parametrize("mode, ref, n_figures", [("forced", "serial", 6), ("dies", "serial", 6),
                                                   ("forced--no-sensitivity", "serial--no-sensitivity", 5)])
def test_the_helper_gives_the_serial_outputs(runs: dict[str, tuple[Path, Path]], mode: str, ref: str,
                                             n_figures: int) -> None:
    (ref, ref_marker), (out, marker) = runs[ref], runs[mode]
    assert not ref_marker.exists()                                   # serial: no helper
    assert marker.read_text().startswith("helper ")                  # the helper ran
    a, b = (json.loads((d / "result.json").read_text()) for d in (ref, out))
    assert _strip(a) == _strip(b)
    assert a["joints"][0]["verification"]["simulation"]["position_rms_m"] > 0     # simulated
    analysed = n_figures == 6
    assert (len(a["joints"][0]["robustness_curve"] or []) == 6) is analysed and bool(a["joints"][0]["sensitivity"]) is analysed
    assert _strip(json.loads((ref / "report.json").read_text())) == _strip(json.loads((out / "report.json").read_text()))
    figs = sorted(p.name for p in (ref / "report_figures").iterdir())
    assert len(figs) == n_figures and figs == sorted(p.name for p in (out / "report_figures").iterdir())
    for name in figs:
        assert (ref / "report_figures" / name).read_bytes() == (out / "report_figures" / name).read_bytes(), name
    for name in ("report.md", "report.html"):
        assert _text(ref / name, ref) == _text(out / name, out), name
    assert not list(out.glob(".tmp-*"))


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_interrupted_while_the_helper_writes_the_reports(tmp_path: Path, sig: int) -> None:
    out, marker, err = tmp_path / "out", tmp_path / "marker", tmp_path / "err.txt"
    out.mkdir()
    before = previous_set(out)
    scratch_before = set(Path(os.environ.get("TMPDIR", "/tmp")).glob("synth-ahead-*"))
    with open(err, "wb") as f:
        p = subprocess.Popen([sys.executable, "-c", WRAP, "slow", str(marker), "solve", str(PSM), "--out", str(out)],
                             cwd=REPO, stdout=subprocess.DEVNULL, stderr=f, start_new_session=True,
                             env={**os.environ, "PYTHONPATH": str(REPO)})
    try:
        deadline = time.monotonic() + 300
        while "reports" not in (marker.read_text() if marker.exists() else ""):
            assert p.poll() is None, err.read_text()[-3000:]
            assert time.monotonic() < deadline, "the helper did not reach the reports within 300 s"
            time.sleep(0.02)
        helper = int(marker.read_text().split()[1])
        sent = time.monotonic()
        p.send_signal(sig)                      # to the synth process alone
        p.wait(timeout=60)
        seconds = time.monotonic() - sent
        deadline = time.monotonic() + 5
        while alive(helper) and time.monotonic() < deadline:
            time.sleep(0.05)
    finally:
        reap_session(p)
    text = err.read_text()
    assert p.returncode == 130, text
    assert text.strip().splitlines()[-1] == "interrupted" and "Traceback" not in text, text
    assert seconds <= 2.0, f"{seconds:.2f} s from the signal to the exit"
    assert not alive(helper)
    assert {n: (out / n).read_bytes() for n in before} == before
    assert not list(out.glob(".tmp-*")) and not (out / "report_figures").exists()
    assert set(Path(os.environ.get("TMPDIR", "/tmp")).glob("synth-ahead-*")) <= scratch_before
