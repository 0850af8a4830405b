"""Helpers shared by the test modules (import them as ``from helpers import ...``).

``tests/`` is on pytest's ``pythonpath`` (pyproject.toml), so every test module can import this
file by its plain name.  Fixtures live in ``tests/conftest.py``; the independent reference
formulas live in ``tests/oracle.py``.
"""

from __future__ import annotations

import dataclasses
import contextlib
import math
import os
import signal
import subprocess
import sys
from pathlib import Path
from typing import Any

import yaml

from synth.model import Gains
from synth.model.controller import DiscreteController, DiscreteFilter
from synth.spec.load import load_problem


SMALL_CONTINUOUS: dict[str, Any] = {
    "name": "small_continuous",
    "robot": {"master": {"mass": 0.2, "damping": 5.0}, "slave": {"mass": 0.7, "damping": 25.0}},
    "controller": {"gains": {"k": 1000.0, "w0": 75.0}, "free": ["k", "w0", "m_s_ff"],
                   "bounds": {"k": [200, 3000], "w0": [12.566, 314.16], "m_s_ff": [0.0, 1.0]}},
    "environments": [{"stiffness": 300.0, "damping": 2.0}, {"stiffness": 1000.0, "damping": 2.0}],
    "objective": {"band_hz": [0.1, 5.0], "points": 20},
}
"""A small continuous problem (3 free gains, 2 environments) the optimizer and the brute force both solve."""


def _repo() -> Path:
    """The repository root: the nearest folder above this file that holds ``pyproject.toml``."""
    here = Path(__file__).resolve().parent
    for folder in (here, *here.parents):
        if (folder / "pyproject.toml").is_file():
            return folder
    raise RuntimeError(f"no pyproject.toml above {here}")


REPO = _repo()
"""The repository root (where ``cli.py`` and ``pyproject.toml`` live), the cwd of every CLI run."""

PROBLEMS = REPO / "problems"
"""The shipped problem files."""

FOUR_GAIN = REPO / "bench" / "four_gain_continuous.yaml"
"""The speed issue's continuous 4-gain problem (the benchmarks' file)."""


def heavy_psm(d: Path, environments: int, points: int, free: list[str] | None = None) -> Path:
    """``d/davinci_psm.yaml``: the shipped davinci_psm with ``environments`` tissues (stiffness
    50·1.5^i N/m, damping 0.5 + 0.2·i N·s/m) and ``points`` band points, optionally other free
    gains (bounds for the feed-forward gains included): a solve that lasts long enough to be
    interrupted (the shipped one ends about 1.7 s after its header now).

    Parameters
    ----------
    d : Path
        Folder to write into.
    environments, points : int
    free : list of str, optional
        ``controller.free`` (default the shipped one).

    Returns
    -------
    Path
    """
    raw = yaml.safe_load((PROBLEMS / "davinci_psm.yaml").read_text(encoding="utf-8"))
    raw["environments"] = [{"name": f"tissue {i}", "stiffness": 50.0 * 1.5 ** i, "damping": 0.5 + 0.2 * i}
                           for i in range(environments)]
    raw["objective"]["points"] = points
    if free is not None:
        raw["controller"]["free"] = free
        raw["controller"]["bounds"].update({"b_s_ff": [0.0, 1.2], "m_m_ff": [0.0, 0.2], "b_m_ff": [0.0, 1.0]})
    path = d / "davinci_psm.yaml"
    path.write_text(yaml.safe_dump(raw, sort_keys=False), encoding="utf-8")
    return path

FIRST = """name: first
robot:
  master: {mass: 0.3, damping: 2.0}
  slave: {mass: 0.8, damping: 4.0}
controller:
  rate_hz: 1000
  free: [k, w0, m_s_ff]
  bounds: {k: [200, 2000], w0: [12.566, 314.16], m_s_ff: [0.0, 0.8]}
environments:
  - {stiffness: 100.0, damping: 1.0}
"""
"""A first problem as a new user writes it: k, w0 and m_s_ff free, no gains stated."""

__all__ = ["REPO", "PROBLEMS", "FIRST", "cli", "problem_joints", "solve_paper_rules", "write_sweep", "paper_plant",
           "build", "backward_difference", "assert_passive"]


def cli(*args: object, timeout: float = 300.0) -> subprocess.CompletedProcess[str]:
    """Run ``python cli.py ARGS...`` from the repository root and return the completed process.

    ``timeout`` only bounds a hung run; the arguments are passed through ``str``.
    """
    return subprocess.run([sys.executable, "cli.py", *map(str, args)], cwd=REPO, capture_output=True,
                          text=True, timeout=timeout)


def problem_joints(name: str, overrides: list[str] | None = None) -> Any:
    """The joints of the shipped problem ``problems/NAME.yaml`` (with ``--set`` overrides)."""
    return load_problem(PROBLEMS / f"{name}.yaml", overrides).joints


def solve_paper_rules(out: Path, problem: str = "problems/davinci_psm.yaml", *extra: str) -> Path:
    """``solve --method paper-rules --no-simulate --no-report`` into ``out``; the result.json path."""
    done = cli("solve", problem, "--method", "paper-rules", "--out", str(out), "--no-simulate", "--no-report", *extra)
    assert done.returncode == 0, done.stderr
    return out / "result.json"


def write_sweep(tmp_path: Path, body: dict[str, Any], name: str = "sw.yaml") -> Path:
    """A sweep file over the shipped davinci_psm problem (paper rules) with ``body``'s keys added."""
    data = {"name": "sw", "base": str(PROBLEMS / "davinci_psm.yaml"), "method": "paper-rules", **body}
    path = tmp_path / name
    path.write_text(yaml.safe_dump(data, sort_keys=False), encoding="utf-8")
    return path


def paper_plant(rate_hz: float | None = 1000.0, level: float = 1.0, **gains: float) -> dict[str, Any]:
    """The docs/theory.md worked plant with the paper's gains (k = 10 N/cm, w0 = 12 Hz, m_s_ff = 0.75 m_s)
    and friction, encoders and a 1 kHz loop added."""
    g = {"k": 1000.0, "w0": 2 * math.pi * 12, "m_s_ff": 0.75 * 0.7, **gains}
    ctl: dict[str, Any] = {"gains": g, "friction_compensation": {"level": level}}
    if rate_hz:
        ctl["rate_hz"] = rate_hz
    return {"name": "paper_friction",
            "robot": {"master": {"mass": 0.2, "damping": 5.0, "coulomb": 0.3, "encoder_resolution": 5e-6},
                      "slave": {"mass": 0.7, "damping": 25.0, "coulomb": 0.6, "encoder_resolution": 2e-6}},
            "controller": ctl, "environments": [{"stiffness": 300.0, "damping": 2.0}]}


def build(rate: float = 1000.0, **g: float) -> DiscreteController:
    """The shipped discrete controller of gains ``g`` (w0 = 100 rad/s unless given) at ``rate`` Hz."""
    return DiscreteController.build(Gains(**{"w0": 100.0, **g}), rate)


def backward_difference(ctrl: DiscreteController) -> DiscreteController:
    """``ctrl`` with its coupling damper acting through a backward difference ``(1 - z⁻¹)/T``."""
    r = ctrl.rate_hz
    return dataclasses.replace(ctrl, damper=DiscreteFilter((r, -r), (1.0,), r))


def assert_passive(w: dict[str, Any]) -> None:
    """A witness's hand and environment are mass-damper-springs with finite, non-negative values."""
    for side in ("hand", "environment"):
        assert set(w[side]) == {"mass", "damping", "stiffness"}
        assert all(v >= 0 and math.isfinite(v) for v in w[side].values()), w


class FakeExecutor:
    """Synchronous stand-in for a sweep's pool of ``slots`` workers (synth.sweep.run's executor
    interface): solves each chunk on submit, records its size in ``chunks``, optionally reports every
    point as taking ``seconds`` on the worker, and has ``chunk_s`` (its work per task) when given one."""

    def __init__(self, slots: int, seconds: float | None = None, chunk_s: float | None = None) -> None:
        self.slots, self.seconds, self.chunks, self.where = slots, seconds, [], "fake"
        if chunk_s is not None:
            self.chunk_s = chunk_s

    def submit(self, tasks: list[dict[str, Any]], key: str) -> Any:
        from concurrent.futures import Future

        from synth.sweep.worker import solve_points

        self.chunks.append(len(tasks))
        results = solve_points(tasks)
        if self.seconds is not None:
            results = [[{**r, "time_s": self.seconds} for r in rows] for rows in results]
        f: Future = Future()
        f.set_result(results)
        return f

    def wait(self, futures: list[Any], timeout: float) -> list[Any]:
        return futures

    def broken(self, excs: list[BaseException]) -> bool:
        return False

    def close(self, cancel: bool = False) -> None:
        pass


PREVIOUS_SET = ("result.json", "report.html", "report.md", "report.json")
"""The files of a solve's output set, as an interrupt test leaves them before the run."""


def previous_set(out: Path) -> dict[str, bytes]:
    """Write a previous run's output set into ``out`` (one line per file); its contents by name.

    Parameters
    ----------
    out : Path
        An existing folder.

    Returns
    -------
    dict of str to bytes
    """
    before = {n: f"previous {n}".encode() for n in PREVIOUS_SET}
    for n, data in before.items():
        (out / n).write_bytes(data)
    return before


def alive(pid: int) -> bool:
    """``pid`` exists and is not a zombie (Linux ``/proc``).

    Parameters
    ----------
    pid : int

    Returns
    -------
    bool
    """
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except OSError:
        return False
    return fields[0] not in ("Z", "X")


def reap_session(p: subprocess.Popen[Any]) -> None:
    """Kill whatever is left of ``p``'s session (workers, helpers, forkserver) and wait for ``p``.

    Parameters
    ----------
    p : subprocess.Popen
        Started with ``start_new_session=True``.
    """
    with contextlib.suppress(ProcessLookupError, PermissionError):
        os.killpg(p.pid, signal.SIGKILL)
    p.wait()
