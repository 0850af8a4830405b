"""Bounded input everywhere: every file a verb reads goes through :func:`synth.files.read_bytes_file`.

The problem file's cap (tests/test_hostile_input.py) holds for the other inputs too:
``simulate --gains result.json``, ``report RESULT``, ``sweep`` files and their base problem, and a
scenario's recorded trajectory (``operator: {motion: file}``, CSV or ``.npy``).  Each refuses
``/dev/zero`` and a FIFO before reading (no hang) and a file over 1 MiB with its size, in one
exit-2 sentence naming the file; a file of exactly 1 MiB is read.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

from synth import files
from synth.cli import main as cli_main
from synth.errors import InputError
from synth.spec.load import load_problem
from helpers import REPO as ROOT


PAPER = ROOT / "problems" / "paper_example.yaml"
CAP = files.MAX_INPUT_BYTES
TOO_BIG = rf"is {CAP + 1} bytes, more than the 1 MiB \({CAP} bytes\) an input file may hold"
NOT_REGULAR = r"is not a regular file \(a (device, FIFO or socket|folder, device or FIFO)\)"


def _cli(capsys: pytest.CaptureFixture[str], *args: str) -> tuple[int, str]:
    code = cli_main([str(a) for a in args])
    err = capsys.readouterr().err
    return code, err


def _one_sentence(err: str) -> str:
    assert err.count("\n") == 1 and "Traceback" not in err, err
    return err.strip()


def _sized(path: Path, size: int, head: str = "") -> Path:
    """A text file of exactly ``size`` bytes: ``head``, then a comment filling the rest."""
    pad = size - len(head.encode()) - 2
    path.write_text(head + "#" + "x" * pad + "\n", encoding="utf-8")
    assert path.stat().st_size == size
    return path


def _fifo_cli(*args: str) -> subprocess.CompletedProcess[str]:
    """A verb on a FIFO, in a subprocess: a reader that opened it would block forever (timeout 60 s)."""
    t0 = time.monotonic()
    r = subprocess.run([sys.executable, "cli.py", *map(str, args)], cwd=ROOT, capture_output=True, text=True, timeout=60)
    assert time.monotonic() - t0 < 60
    return r


# ------------------------------------------------------------------------------------------
# the one reader


def test_read_bytes_file_bounds_both_sides_of_the_cap(tmp_path: Path) -> None:
    at = _sized(tmp_path / "at.csv", CAP)
    assert len(files.read_bytes_file(at, "a file")) == CAP
    over = _sized(tmp_path / "over.csv", CAP + 1)
    with pytest.raises(InputError, match=rf"^{over}: {TOO_BIG}$"):
        files.read_bytes_file(over, "a file")
    with pytest.raises(InputError, match=rf"^/dev/zero: {NOT_REGULAR}, expected a file$"):
        files.read_bytes_file(Path("/dev/zero"), "a file")
    fifo = tmp_path / "f.csv"
    os.mkfifo(fifo)
    with pytest.raises(InputError, match=rf"f\.csv: {NOT_REGULAR}"):
        files.read_bytes_file(fifo, "a file")
    with pytest.raises(InputError, match=r"nope\.csv: no such trajectory file$"):
        files.read_bytes_file(tmp_path / "nope.csv", "a file", "no such trajectory file")


# ------------------------------------------------------------------------------------------
# simulate --gains result.json


def _result(path: Path, pad: int = 0) -> Path:
    data = {"problem": "paper_example", "joints": [{"name": "paper_example", "gains": {
        "k": 1000.0, "w0": 75.4, "m_m_ff": 0.0, "b_m_ff": 0.0, "m_s_ff": 0.096, "b_s_ff": 0.0, "b_c": 0.0}}]}
    text = json.dumps(data)
    if pad:
        text = text[:-1] + ', "pad": "' + "x" * (pad - len(text) - 11) + '"}'
    path.write_text(text, encoding="utf-8")
    return path


def test_simulate_gains_result_json_is_capped(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    big = _result(tmp_path / "big.json", pad=CAP + 1)
    assert big.stat().st_size == CAP + 1
    code, err = _cli(capsys, "simulate", PAPER, "--gains", big, "--scenario", "free-space", "--out", tmp_path / "o")
    assert code == 2
    assert _one_sentence(err) == f"--gains {big}: is {CAP + 1} bytes, more than the 1 MiB ({CAP} bytes) an input file may hold"
    assert not (tmp_path / "o").exists() or not any((tmp_path / "o").iterdir())
    code, err = _cli(capsys, "simulate", PAPER, "--gains", "/dev/zero", "--out", tmp_path / "o")
    assert code == 2 and _one_sentence(err).startswith("--gains /dev/zero: is not a regular file")


def test_simulate_gains_at_the_cap_is_read(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    at = _result(tmp_path / "at.json", pad=CAP)
    assert at.stat().st_size == CAP
    from synth.sim.inputs import resolve_gains

    j = load_problem(PAPER).joints[0]
    assert resolve_gains(at, j).m_s_ff == pytest.approx(0.096)


def test_simulate_gains_fifo_is_refused_without_blocking(tmp_path: Path) -> None:
    fifo = tmp_path / "result.json"
    os.mkfifo(fifo)
    r = _fifo_cli("simulate", PAPER, "--gains", fifo, "--out", tmp_path / "o")
    assert r.returncode == 2 and r.stderr.startswith(f"--gains {fifo}: is not a regular file"), r.stderr


# ------------------------------------------------------------------------------------------
# report RESULT


def test_report_refuses_a_big_result_dev_zero_and_a_fifo(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    big = _result(tmp_path / "result.json", pad=CAP + 1)
    code, err = _cli(capsys, "report", big, "--format", "json", "--out", tmp_path / "r.json")
    assert code == 2 and _one_sentence(err) == f"{big}: {TOO_BIG}".replace("\\", "")
    assert not (tmp_path / "r.json").exists()
    code, err = _cli(capsys, "report", "/dev/zero", "--format", "json", "--out", tmp_path / "r.json")
    assert code == 2 and _one_sentence(err).startswith("/dev/zero: is not a regular file")
    fifo = tmp_path / "fifo.json"
    os.mkfifo(fifo)
    r = _fifo_cli("report", fifo, "--format", "json", "--out", tmp_path / "r.json")
    assert r.returncode == 2 and r.stderr.startswith(f"{fifo}: is not a regular file"), r.stderr


# ------------------------------------------------------------------------------------------
# sweep files and their base problem


def _sweep(path: Path, base: Path | str) -> Path:
    path.write_text(yaml.safe_dump({"name": "sw", "base": str(base), "method": "paper-rules", "simulate": False,
                                    "grid": {"robot.slave.damping": [20.0, 25.0]}}, sort_keys=False), encoding="utf-8")
    return path


def test_sweep_file_and_base_are_capped(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    head = _sweep(tmp_path / "h.yaml", PAPER).read_text(encoding="utf-8")
    big = _sized(tmp_path / "big.yaml", CAP + 1, head)
    code, err = _cli(capsys, "sweep", big, "--workers", "0", "--out", tmp_path / "o")
    assert code == 2 and _one_sentence(err) == f"{big}: {TOO_BIG}".replace("\\", "")
    at = _sized(tmp_path / "at.yaml", CAP, head)
    from synth.spec.sweep import load_sweep

    assert len(load_sweep(at).points) == 2
    base = _sized(tmp_path / "base.yaml", CAP + 1, PAPER.read_text(encoding="utf-8"))
    code, err = _cli(capsys, "sweep", _sweep(tmp_path / "s.yaml", base), "--workers", "0", "--out", tmp_path / "o")
    assert code == 2 and _one_sentence(err) == f"{base}: {TOO_BIG}".replace("\\", "")
    code, err = _cli(capsys, "sweep", "/dev/zero", "--workers", "0", "--out", tmp_path / "o")
    assert code == 2 and _one_sentence(err).startswith("/dev/zero: is not a regular file")
    assert not (tmp_path / "o").exists()


def test_sweep_fifo_is_refused_without_blocking(tmp_path: Path) -> None:
    fifo = tmp_path / "sw.yaml"
    os.mkfifo(fifo)
    r = _fifo_cli("sweep", fifo, "--workers", "0", "--out", tmp_path / "o")
    assert r.returncode == 2 and r.stderr.startswith(f"{fifo}: is not a regular file"), r.stderr


# ------------------------------------------------------------------------------------------
# recorded trajectories (operator: {motion: file})


def _with_trajectory(tmp_path: Path, traj: Path | str) -> Path:
    raw = yaml.safe_load(PAPER.read_text(encoding="utf-8"))
    raw["scenarios"] = [{"name": "rec", "duration_s": 0.2, "operator": {"motion": "file", "path": str(traj)}}]
    path = tmp_path / "rec.yaml"
    path.write_text(yaml.safe_dump(raw, sort_keys=False), encoding="utf-8")
    return path


def _csv(path: Path, size: int) -> Path:
    """``t, x_d`` rows (a header line first), padded with a comment line to exactly ``size`` bytes."""
    body = "t,x_d\n" + "".join(f"{i * 0.01:.2f},{0.001 * (i % 7):.3f}\n" for i in range(40))
    return _sized(path, size, body)


def test_trajectory_csv_is_capped_both_sides(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    at = _csv(tmp_path / "at.csv", CAP)
    code, err = _cli(capsys, "simulate", _with_trajectory(tmp_path, at), "--scenario", "rec", "--out", tmp_path / "o")
    assert code == 0, err
    assert (tmp_path / "o" / "rec.npz").is_file()
    big = _csv(tmp_path / "big.csv", CAP + 1)
    code, err = _cli(capsys, "simulate", _with_trajectory(tmp_path, big), "--scenario", "rec", "--out", tmp_path / "o2")
    assert code == 2
    assert _one_sentence(err) == f"scenarios.0.operator.path: {big}: {TOO_BIG}".replace("\\", "")


def test_trajectory_npy_over_the_cap_and_dev_zero_are_refused(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    t = np.linspace(0.0, 1.0, CAP // 16 + 8)      # (n, 2) float64: 16 bytes a row, over 1 MiB
    big = tmp_path / "big.npy"
    np.save(big, np.column_stack([t, 0.001 * t]))
    assert big.stat().st_size > CAP
    code, err = _cli(capsys, "simulate", _with_trajectory(tmp_path, big), "--scenario", "rec", "--out", tmp_path / "o")
    assert code == 2
    assert _one_sentence(err).startswith(f"scenarios.0.operator.path: {big}: is {big.stat().st_size} bytes, more than the 1 MiB")
    small = tmp_path / "small.npy"
    np.save(small, np.column_stack([t[:100], 0.001 * t[:100]]))
    code, err = _cli(capsys, "simulate", _with_trajectory(tmp_path, small), "--scenario", "rec", "--out", tmp_path / "o")
    assert code == 0, err
    code, err = _cli(capsys, "simulate", _with_trajectory(tmp_path, "/dev/zero"), "--scenario", "rec", "--out", tmp_path / "o")
    assert code == 2
    assert _one_sentence(err).startswith("scenarios.0.operator.path: /dev/zero: is not a regular file (a device, FIFO or socket)")


def test_trajectory_fifo_is_refused_without_blocking(tmp_path: Path) -> None:
    fifo = tmp_path / "rec.csv"
    os.mkfifo(fifo)
    r = _fifo_cli("simulate", _with_trajectory(tmp_path, fifo), "--scenario", "rec", "--out", tmp_path / "o")
    assert r.returncode == 2, r.stderr
    assert r.stderr.startswith(f"scenarios.0.operator.path: {fifo}: is not a regular file"), r.stderr
