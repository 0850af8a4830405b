"""The forkserver local sweep workers are forked from: what it imports, and starting it early.

This module imports nothing heavy (no numpy, pydantic or synth.spec), so ``synth sweep`` can
start the server (:func:`start_early`) before it loads the sweep file: the server's imports
(~0.5 s: numpy, scipy, CasADi, synth) and its compiled problem (:mod:`synth.sweep.preload`)
then overlap the driver's own imports and validation instead of following them.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

from synth.forked import ONE_THREAD
from synth.sweep import gcpause

__all__ = ["ONE_THREAD", "preload_modules", "start_early", "start_server"]


def preload_modules(method: str, simulate: bool = False) -> list[str]:
    """The modules a worker needs for a sweep's points, imported before its first point.

    Parameters
    ----------
    method : str
        The sweep's method: ``optimize`` adds CasADi and the optimizer.
    simulate : bool
        The sweep simulates each design: adds the simulator (numba).

    Returns
    -------
    list of str
    """
    # the certificate and its controller (numpy/scipy.linalg), and for the optimizer CasADi and
    # its modules (~1 s), the simulator's numba (~0.5 s); nothing a point runs imports scipy.signal.
    # First the collector's pause and last its resumption (synth.sweep.gcpause: only in a forkserver
    # started by start_server), the compiled problem before it (synth.sweep.preload)
    mods = ["synth.sweep.gcpause", "synth.sweep.worker", "synth.pipeline", "synth.optimize", "synth.model.controller", "synth.certify.joint"]
    if method == "optimize":
        mods += ["casadi", "synth.optimize.search", "synth.optimize.nlp", "synth.optimize.screen"]
    if simulate:
        mods += ["synth.sim.experiments"]
    return mods + ["synth.sweep.preload"]   # compiles the sweep's problem when the driver asked for it


def start_server(method: str, simulate: bool) -> Any:
    """The multiprocessing context of local workers: a forkserver preloading :func:`preload_modules`
    (started now without waiting for it, each worker with one BLAS/OpenMP thread), else ``spawn``.

    Only the first call of a process starts the server; later ones reuse it as it is.

    Parameters
    ----------
    method : str
        The sweep's method.
    simulate : bool
        The sweep simulates each design.

    Returns
    -------
    multiprocessing context
    """
    import multiprocessing as mp

    saved = {k: os.environ.get(k) for k in (*ONE_THREAD, gcpause.ENV)}
    os.environ.update({k: "1" for k, v in saved.items() if v is None})
    try:
        ctx = mp.get_context("forkserver")
        # only the first start of a process uses it
        ctx.set_forkserver_preload(["__main__", *preload_modules(method, simulate)])
        from multiprocessing import forkserver

        forkserver.ensure_running()          # returns at once; the server preloads meanwhile
        return ctx
    except ValueError:
        return mp.get_context("spawn")
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)


def start_early(sweep_file: str | Path, workers: int | None = None, scheduler: str | None = None) -> bool:
    """Start the forkserver for the sweep in ``sweep_file`` before the file is validated.

    Reads only its ``method`` and ``simulate`` (defaults ``optimize`` and false); the server
    compiles the first point's problem itself (:mod:`synth.sweep.preload`).  Anything unexpected
    (no such file, not YAML, odd values) starts nothing: :func:`synth.spec.sweep.load_sweep` then
    reports it as usual.

    Parameters
    ----------
    sweep_file : str or Path
        The sweep YAML ``synth sweep`` was given.
    workers : int, optional
        ``--workers``: 0 (solve in the driver) starts nothing.
    scheduler : str, optional
        ``--scheduler``: a Dask cluster solves the points, nothing is started.

    Returns
    -------
    bool
        True when the server was started.
    """
    if workers == 0 or scheduler:
        return False
    try:
        from synth import files
        from synth.sweep.preload import ENV

        path = Path(sweep_file).resolve()
        raw = files.read_yaml(path, "a sweep YAML file")
        method, simulate = raw.get("method", "optimize"), raw.get("simulate", False)
        if method not in ("optimize", "paper-rules") or not isinstance(simulate, bool):
            return False
        if method == "optimize" and ENV not in os.environ:
            os.environ[ENV] = json.dumps({"sweep": str(path)})
            try:
                start_server(method, simulate)
            finally:
                os.environ.pop(ENV, None)
        else:
            start_server(method, simulate)
        return True
    except Exception:  # noqa: BLE001 - only a head start: the sweep's own loading reports any problem
        return False
