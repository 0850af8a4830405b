"""Worker side of a sweep: solve one point (:func:`solve_point`) into rows, never raising.

Each worker thread keeps a :func:`worker_cache` of compiled problems that
:func:`synth.pipeline.solve_joint` reuses from point to point; a point that cannot be loaded or
solved becomes rows of :func:`failed_row` with its status and the sentence saying why.
"""

from __future__ import annotations

import math
import os
import socket
import threading
import time
from typing import Any

from synth.errors import InputError
from synth.spec.bounds import gains_on_bound
from synth.spec.problem import GAIN_NAMES, gain_bounds

__all__ = ["RESULT_COLUMNS", "failed_row", "solve_point", "solve_points", "warm_start_supported", "worker_cache"]

RESULT_COLUMNS: tuple[str, ...] = (*GAIN_NAMES, "objective", "inertia_cancellation", "absolutely_stable", "min_eta",
                                   "worst_frequency_rad_s", "certificate", "status", "error",
                                   "t_point_s", "t_solve_s", "t_certify_s", "t_cpu_s", "worker", "warm_start", "time_s",
                                   "on_bound")
"""Columns a worker returns for each joint of a point (besides ``joint``)."""

_LOCAL = threading.local()
_TAKE = threading.Lock()


def worker_cache() -> dict[str, Any]:
    """This worker thread's cache of compiled problems (lives as long as the worker process).

    The first thread of a local worker starts from the problems its forkserver compiled
    (:mod:`synth.sweep.preload`).

    Returns
    -------
    dict
        The same mapping on every call from one thread.
    """
    cache = getattr(_LOCAL, "cache", None)
    if cache is None:
        cache = _LOCAL.cache = {}
        with _TAKE:   # the problems a forkserver compiled before forking this worker go to its first thread only
            from synth.sweep.preload import CACHE

            cache.update(CACHE)
            CACHE.clear()
    return cache


def warm_start_supported() -> bool:
    """True when :func:`synth.pipeline.solve_joint` takes a warm start (``start=Gains``).

    The warm path itself — NLP from the given gains and the best coarse-screen point, certified by the independent
    checker in the optimizer's exchange loop, else the full search — belongs to the optimizer;
    its answer says it was used with ``solver["warm_start"] = True``.

    Returns
    -------
    bool
    """
    ok = getattr(_LOCAL, "warm_ok", None)
    if ok is None:
        import inspect

        from synth.pipeline import solve_joint

        ok = _LOCAL.warm_ok = "start" in inspect.signature(solve_joint).parameters
    return bool(ok)


def solve_point(task: dict[str, Any]) -> list[dict[str, Any]]:
    """Solve one point; never raises.

    Parameters
    ----------
    task : dict
        ``base`` (the parsed base problem), ``overrides`` (``path=value`` strings), ``method``,
        ``simulate``, ``joints`` (joint names of the base, used when the point cannot be loaded),
        optional ``starts`` (joint name → gains of the nearest finished point, a warm start).

    Returns
    -------
    list of dict
        One row of :data:`RESULT_COLUMNS` (plus ``joint`` and any ``sim.*`` metrics) per joint.
    """
    t0, c0 = time.perf_counter(), time.process_time()
    who = f"{socket.gethostname()}:{os.getpid()}"
    try:
        from synth.pipeline import solve_joint
        from synth.spec.load import load_problem

        problem = load_problem(task["base"], task["overrides"])
        t_load = time.perf_counter() - t0
    except InputError as exc:
        return [failed_row(j, "input_error", str(exc), t0, who) for j in task["joints"]]
    except Exception as exc:  # noqa: BLE001 - a failing point is a row, never a crashed sweep
        return [failed_row(j, "error", f"{type(exc).__name__}: {exc}", t0, who) for j in task["joints"]]
    rows = []
    cache = worker_cache()
    starts = task.get("starts") or {}
    for joint in problem.joints or []:
        t1 = time.perf_counter()
        kw: dict[str, Any] = {}
        if joint.name in starts and task["method"] == "optimize" and warm_start_supported():
            from synth.model.twoport import Gains

            kw["start"] = Gains(**starts[joint.name])
        try:
            # details=False: a row records the design, its verdict, objective and simulation, not the
            # baselines, rule limits, delay-model comparison or margins of result.json (docs/problem-format.md)
            r = solve_joint(problem, joint, task["method"], task["simulate"], cache=cache, details=False, **kw)
        except InputError as exc:
            rows.append(failed_row(joint.name, "input_error", str(exc), t1, who))
            continue
        except Exception as exc:  # noqa: BLE001
            rows.append(failed_row(joint.name, "error", f"{type(exc).__name__}: {exc}", t1, who))
            continue
        v = r.verdict
        gains = r.gains.as_dict() if r.gains is not None else dict.fromkeys(GAIN_NAMES, math.nan)
        row: dict[str, Any] = {"joint": joint.name, **gains, "objective": float(r.objective),
                               "inertia_cancellation": float(r.inertia_cancellation),
                               "absolutely_stable": bool(v.absolutely_stable) if v is not None else None,
                               "min_eta": float(v.min_eta) if v is not None else math.nan,
                               "worst_frequency_rad_s": float(v.worst_frequency_rad_s) if v is not None else math.nan,
                               "certificate": v.certificate if v is not None else None,
                               "status": r.status.value, "error": r.reason if not r.verified else None,
                               "t_point_s": time.perf_counter() - t1, "t_solve_s": float(r.timings_s.get("solve", math.nan)),
                               "t_certify_s": float(r.timings_s.get("certify", math.nan)), "t_cpu_s": math.nan,
                               "worker": who, "warm_start": bool(kw) and bool((r.solver or {}).get("warm_start")),
                               "time_s": math.nan, "on_bound": ",".join(gains_on_bound(gains, gain_bounds(joint)))}
        for key, value in (r.simulation or {}).items():
            if isinstance(value, (int, float)) and not isinstance(value, bool):
                row[f"sim.{key}"] = float(value)
        rows.append(row)
    if rows:  # loading the problem belongs to the point: charge it to its first joint
        rows[0]["t_point_s"] += t_load
        rows[0]["t_cpu_s"] = time.process_time() - c0
    for row in rows:  # the whole point's wall time on the worker, on each of its rows
        row["time_s"] = time.perf_counter() - t0
    return rows


def solve_points(tasks: list[dict[str, Any]]) -> list[list[dict[str, Any]]]:
    """Solve a chunk of points one after another (:func:`solve_point` each); never raises.

    Cheap points travel in chunks so that the per-task cost of the executor (a round trip to
    a local process or through a Dask scheduler) is paid once per chunk, not once per point.

    Parameters
    ----------
    tasks : list of dict
        Tasks of :func:`solve_point`.

    Returns
    -------
    list of list of dict
        The rows of each task, in order.
    """
    return [solve_point(t) for t in tasks]


def failed_row(joint: str, status: str, message: str, t0: float, who: str) -> dict[str, Any]:
    """The row of a joint without a design: NaN gains and metrics, ``status`` and ``error``.

    Parameters
    ----------
    joint : str
        Joint name.
    status : str
        ``input_error``, ``error`` or ``lost``.
    message : str
        The sentence saying why there is no design.
    t0 : float
        :func:`time.perf_counter` at the start of the point (for ``t_point_s``).
    who : str
        ``host:pid`` of the worker (empty when it died).

    Returns
    -------
    dict
        One row of :data:`RESULT_COLUMNS` plus ``joint``.
    """
    row: dict[str, Any] = {"joint": joint, **dict.fromkeys(GAIN_NAMES, math.nan), "objective": math.nan,
                           "inertia_cancellation": math.nan, "absolutely_stable": None, "min_eta": math.nan,
                           "worst_frequency_rad_s": math.nan, "certificate": None, "status": status, "error": message,
                           "t_point_s": time.perf_counter() - t0, "t_solve_s": math.nan, "t_certify_s": math.nan,
                           "t_cpu_s": math.nan, "worker": who, "warm_start": False, "on_bound": ""}
    row["time_s"] = row["t_point_s"]
    return row
