"""The ``synth simulate`` verb as a library function: every scenario of a problem, written to files.

For each joint and scenario, :func:`simulate_problem` writes to ``out_dir``: ``<stem>.npz`` (the
run as specified), ``<stem>.uncompensated.npz``, ``<stem>.png`` (positions and forces over
time) and ``<stem>.comparison.png`` (the paper's Fig. 4 / Fig. 5 comparison), where ``<stem>``
is the scenario name (``<joint>.<scenario>`` for several joints).

The files of a call are ONE set: they are written into a temporary sibling folder
``out_dir/.tmp-XXXX/`` and moved into ``out_dir`` only when every run is done (with SIGINT and
SIGTERM blocked for those few renames), so an interrupted or failed ``simulate`` leaves the
previous files as they were and never a half-written trace or figure (``simulate --witness``
writes its witness files through the same :func:`one_set`).
"""

from __future__ import annotations

import contextlib
import os
import shutil
import tempfile
from pathlib import Path
from typing import Any, Iterator

from synth.files import signals_held
from synth.model.twoport import Gains
from synth.sim.figures import experiment_figure, trace_figure
from synth.sim.inputs import resolve_gains, resolve_scenario, scenario_names
from synth.sim.run import run
from synth.spec.problem import Joint, Problem

__all__ = ["moved", "one_set", "simulate_problem"]


def simulate_problem(problem: Problem, gains: Any, scenario: str | None, out_dir: Path,
                     ) -> dict[str, Any]:
    """Run scenarios (each with its uncompensated twin) and write ``.npz`` traces and PNG figures.

    Parameters
    ----------
    problem : Problem
        The validated problem.
    gains : path to result.json, or None
        None uses each joint's ``controller.gains``.
    scenario : str, optional
        One scenario name (default: every scenario of each joint, or the paper's two).
    out_dir : Path
        Output folder.

    Returns
    -------
    dict
        ``{"problem", "out", "runs": [...]}``; each run has ``joint,
        scenario, compensated, metrics, info, metrics_uncompensated`` and its file paths.  Values
        may be numpy scalars or non-finite floats: clean them before writing JSON.
    """
    out_dir = Path(out_dir)
    with one_set(out_dir) as tmp:
        runs = _simulate_into(problem, gains, scenario, tmp)
    for r in runs:  # the paths where the files now are
        moved(r, out_dir)
    return {"problem": problem.name, "out": str(out_dir), "runs": runs}


@contextlib.contextmanager
def one_set(out_dir: Path) -> Iterator[Path]:
    """A temporary folder ``out_dir/.tmp-XXXX/`` whose files move into ``out_dir`` when the block ends cleanly.

    Parameters
    ----------
    out_dir : Path
        The output folder (created if missing).

    Yields
    ------
    Path
        Where to write; removed with whatever it holds if the block raises (an interrupt, an
        error), so ``out_dir`` keeps the previous files as they were.
    """
    out_dir.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=".tmp-", dir=out_dir))
    try:
        yield tmp
        _move_set(tmp, out_dir)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def moved(entry: dict[str, Any], out_dir: Path) -> dict[str, Any]:
    """``entry`` with its file paths (``trace``, ``figure``, …) pointing into ``out_dir`` (after :func:`one_set`).

    Parameters
    ----------
    entry : dict
        A run's (or a witness's) record; changed in place.
    out_dir : Path
        The folder the files were moved to.

    Returns
    -------
    dict
        ``entry``.
    """
    for key in ("trace", "figure", "trace_uncompensated", "comparison"):
        if entry.get(key):
            entry[key] = str(out_dir / Path(entry[key]).name)
    return entry


def _move_set(tmp: Path, out_dir: Path) -> None:
    """Move every file of ``tmp`` into ``out_dir`` (os.replace each), SIGINT and SIGTERM held meanwhile."""
    with signals_held():
        for f in sorted(tmp.iterdir()):
            os.replace(f, out_dir / f.name)


def _simulate_into(problem: Problem, gains: Any, scenario: str | None, out_dir: Path) -> list[dict[str, Any]]:
    """The runs of :func:`simulate_problem`, their files written to ``out_dir``."""
    joints = list(problem.joints or [])
    several = len(joints) > 1
    runs: list[dict[str, Any]] = []
    for joint in joints:
        g = resolve_gains(gains, joint, only_joint=not several)
        names = [scenario] if scenario else scenario_names(joint)
        for name in names:
            spec = resolve_scenario(problem, joint, name)
            stem = f"{joint.name}.{spec.name}" if several else spec.name
            trace = run(joint, g, spec)
            pair = {"compensated" if spec.compensation else "uncompensated": trace}
            if spec.compensation:
                pair["uncompensated"] = run(joint, g, spec.model_copy(update={"compensation": False}))
            files = {"trace": trace.save_npz(out_dir / f"{stem}.npz"),
                     "figure": trace_figure(trace, out_dir / f"{stem}.png")}
            if "uncompensated" in pair and spec.compensation:
                files["trace_uncompensated"] = pair["uncompensated"].save_npz(out_dir / f"{stem}.uncompensated.npz")
                files["comparison"] = experiment_figure(spec.name, pair, out_dir / f"{stem}.comparison.png")
            runs.append({"joint": joint.name, "scenario": spec.name, "compensated": spec.compensation,
                         "metrics": trace.metrics, "info": trace.info,
                         "metrics_uncompensated": pair["uncompensated"].metrics if spec.compensation else None,
                         **{k: str(v) for k, v in files.items()}})
    return runs
