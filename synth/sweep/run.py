"""Sweeps: many solves of one base problem, on local worker processes or a Dask cluster.

:func:`run_sweep` solves every point of a :class:`~synth.spec.sweep.Sweep` (one
:func:`synth.pipeline.solve_joint` per point and joint, with its certificate, without the
result.json details a row does not record: baselines, rule limits, delay-model comparison,
margins) and streams one row per point and joint into ``DIR/<name>.parquet``:

* the swept inputs as dotted columns (``robot.master.damping``), ``point``, ``point_key``, ``joint``;
* the seven gains ``k, w0, m_m_ff, b_m_ff, m_s_ff, b_s_ff, b_c`` (SI, NaN without a design),
  ``objective``, ``inertia_cancellation``, ``absolutely_stable``, ``min_eta``,
  ``worst_frequency_rad_s``, ``certificate``;
* ``status`` (a :class:`~synth.errors.Status` value, ``input_error`` when the point's problem is
  invalid, ``error`` when the solve raised, ``lost`` when its worker died) and ``error`` (the
  sentence saying why there is no design);
* timings ``t_point_s`` (load + solve on the worker, wall clock), ``t_solve_s``, ``t_certify_s``
  (of :func:`~synth.pipeline.solve_joint`), ``t_cpu_s`` (process CPU time of the whole point, on its
  first joint's row), ``time_s`` (the whole point's wall time on the worker, on each of its rows),
  ``worker`` (host:pid), ``run_id``, ``finished_at`` (UTC);
* ``warm_start``: True when the gains of the nearest finished point (:mod:`.warm`), refined after
  the full search, beat it (:func:`synth.optimize.warm.beat_with`; method ``optimize`` only);
* ``on_bound`` (free gains at a bound) and ``sim.*`` (the simulation's metrics, with ``simulate``).

Execution (:mod:`.executors`, :mod:`.worker`) keeps long-lived workers — a :class:`concurrent.futures.ProcessPoolExecutor` (forkserver,
synth preloaded) or the workers of a ``dask.distributed`` scheduler — each holding a per-thread
``cache`` dict that :func:`~synth.pipeline.solve_joint` reuses, so compiled problems survive from
point to point; a warm sweep's points are solved along a path of neighbours, one segment per
worker (:mod:`.order`).  Storage (:mod:`.store`) is crash-safe: every batch of finished points is written as its own
Parquet part file in ``DIR/<name>.parts/`` through a temporary file and :func:`os.replace`; the
parts are compacted into ``DIR/<name>.parquet`` (again tmp + rename) at the end, on interruption
and on ``--resume``.  Rows are keyed by ``(point_key, joint)``; readers drop duplicates, so a
kill between any two steps loses nothing and duplicates nothing.
"""

from __future__ import annotations

import math
import time
import uuid
from datetime import datetime, timezone
from pathlib import Path
from typing import Any, Callable

from synth.errors import InputError
from synth.spec.sweep import Point, Sweep, load_sweep
from synth.sweep.executors import SCHEDULER_TIMEOUT, _Dask, _Local, _terminate_as_interrupt, exceptions
from synth.forked import cpus
from synth.sweep.order import Lanes, path_order
from synth.sweep.preload import compile_ahead
from synth.sweep.outcome import SweepOutcome
from synth.sweep.progress import ProgressBar
from synth.sweep.store import Store
from synth.sweep.warm import Neighbours
from synth.sweep.worker import failed_row, solve_point

__all__ = ["CHUNK_S", "COMPACT_EVERY", "MAX_CHUNK", "WRITE_EVERY_S", "run_sweep"]

COMPACT_EVERY = 256  # part files before an intermediate compaction
CHUNK_S = 0.2        # seconds of work per task when points are cheap (one point per task otherwise);
                     # an executor's own ``chunk_s`` wins (local workers: a round trip costs milliseconds)
MAX_CHUNK = 64       # points per task at most
WRITE_EVERY_S = 0.25  # rows arriving sooner than this after the last write wait for the next one


def run_sweep(sweep: Sweep | str | Path, out_dir: Path | str | None = None, workers: int | None = None,
              scheduler: str | None = None, resume: bool = False,
              progress: Callable[[int, int, int], None] | bool = False,
              scheduler_timeout: float = SCHEDULER_TIMEOUT, while_waiting: Callable[[], None] | None = None) -> SweepOutcome:
    """Solve every point of ``sweep`` and save the rows to ``out_dir/<name>.parquet``.

    Parameters
    ----------
    sweep : Sweep or path
        A loaded sweep or a sweep YAML.
    out_dir : path, optional
        Default ``results/<sweep name>/``.
    workers : int, optional
        Local worker processes (default: every core); ``0`` solves in this process.
    scheduler : str, optional
        Address of a running Dask scheduler; its workers solve the points instead.
    resume : bool
        Keep the saved points and solve only the rest (the sweep and base problem must be unchanged).
    progress : bool or callable
        True for a rich progress bar on stderr, or ``callback(done, total, failed)``.
    scheduler_timeout : float
        Seconds to reach the Dask scheduler and to see its first worker; then an
        :class:`~synth.errors.InputError` (exit 2) instead of a hang.
    while_waiting : callable, optional
        Called once, right after the first points are sent to the workers (the driver then mostly
        waits for them): ``synth sweep`` starts the imports of its figures there
        (:func:`synth.sweep.figures.prepare`).

    Returns
    -------
    SweepOutcome

    Notes
    -----
    Local workers are started with multiprocessing's ``forkserver`` (``spawn`` where it is
    missing), so a script that calls this must guard its entry point with
    ``if __name__ == "__main__":``.  Dask workers need synth importable (``pip install
    'synth[distributed]'``); each point's task carries the parsed base problem, so workers need
    no shared file system.
    """
    if not isinstance(sweep, Sweep):
        sweep = load_sweep(sweep)
    out = Path(out_dir) if out_dir is not None else Path("results") / sweep.name
    if workers is not None and workers < 0:
        raise InputError(f"--workers: must be >= 0 (0 solves in this process), got {workers}")
    run_id = uuid.uuid4().hex
    store = Store(out, sweep.name, run_id)
    store.lock()
    try:
        return _run_locked(sweep, store, out, workers, scheduler, resume, progress, scheduler_timeout, while_waiting)
    finally:
        store.unlock()


def _run_locked(sweep: Sweep, store: Store, out: Path, workers: int | None, scheduler: str | None, resume: bool,
                progress: Callable[[int, int, int], None] | bool, scheduler_timeout: float,
                while_waiting: Callable[[], None] | None = None) -> SweepOutcome:
    meta = {"fingerprint": sweep.fingerprint(), "sweep": sweep.name, "base": str(sweep.base_path),
            "sweep_file": str(sweep.path) if sweep.path else None, "inputs": sweep.input_columns}
    reused = dropped = 0
    todo = list(sweep.points)
    near = Neighbours(sweep)
    if resume:
        saved = store.saved_fingerprint()
        if saved is not None and saved != sweep.fingerprint():
            now = sweep.fingerprint()
            diff = sorted(k for k in saved.keys() | now.keys() if saved.get(k) != now.get(k))
            raise InputError(f"--resume: the saved results in {out} were made with a different {', '.join(diff)} "
                             "(base problem, method, simulate and set must not change); run without --resume to start over")
        prior = store.load()
        keys = {p.key for p in sweep.points}
        dropped = int((~prior["point_key"].isin(keys)).sum()) if len(prior) else 0
        finished = set(prior.loc[prior["status"] != "lost", "point_key"]) if len(prior) else set()
        todo = [p for p in sweep.points if p.key not in finished]
        reused = len(sweep.points) - len(todo)
        if sweep.spec.method == "optimize" and len(prior):  # saved designs are warm starts too
            by_key = {p.key: p for p in sweep.points}
            for key, rows in prior[prior["point_key"].isin(finished)].groupby("point_key", sort=False):
                near.add(by_key[key], rows.to_dict("records"))
    executor: Any = None  # connect before touching saved results: a bad --scheduler changes nothing
    if scheduler:
        executor = _Dask(scheduler, scheduler_timeout, sweep.spec.method, sweep.spec.simulate)
    elif workers != 0 and todo:
        with compile_ahead(sweep.base_raw, sweep.overrides(todo[0]), sweep.spec.method):   # in the forkserver
            executor = _Local(max(1, min(workers or cpus(), len(todo))), sweep.spec.method, sweep.spec.simulate)
    if executor is not None:
        store.warm_up()   # the driver's own imports overlap the workers' start-up
    where = executor.where if executor is not None else ("this process" if todo else "nothing left to solve")
    if not resume:
        store.reset()
    store.begin(meta)
    bar = ProgressBar(sweep.name, len(sweep.points), reused) if progress is True else None
    callback = bar.update if bar is not None else (progress if callable(progress) else None)
    t0 = time.perf_counter()
    interrupted = False
    counter = [0]  # points saved by this run, kept by _drive even when it is interrupted
    with _terminate_as_interrupt():
        try:
            if bar is not None:
                bar.start()
            _drive(sweep, todo, executor, store, store.run_id, reused, callback, counter, near, while_waiting)
        except KeyboardInterrupt:
            interrupted = True
        finally:
            if bar is not None:
                bar.stop()
    elapsed = time.perf_counter() - t0
    frame = store.compact(sweep)
    return SweepOutcome(sweep, frame, store.parquet, counter[0], reused, elapsed, interrupted, where, dropped,
                        run_id=store.run_id)


def _drive(sweep: Sweep, todo: list[Point], executor: Any, store: Store, run_id: str, reused: int,
           callback: Callable[[int, int, int], None] | None, counter: list[int], near: Neighbours,
           while_waiting: Callable[[], None] | None = None) -> None:
    """Submit points (a bounded window in flight) and save the results as they arrive.

    Each task carries the gains of the nearest finished point (``near``) as warm starts.  A warm
    sweep visits the points along a path of neighbours (:func:`~synth.sweep.order.path_order`) and
    keeps one task in flight per slot, each slot a lane walking its own segment of the path
    (:class:`~synth.sweep.order.Lanes`), so every task is sent with the freshest neighbours;
    finished points are remembered and the freed slots refilled before their rows are written, so
    a worker never waits for the driver's Parquet write.  Cheap points travel in chunks of about
    :data:`CHUNK_S` seconds of work (the executor's ``chunk_s`` if it has one; measured on the points
    already solved), at most half a slot's share of the points left, and rows arriving
    within :data:`WRITE_EVERY_S` of the last write are written together with the next ones (at
    the latest when the run ends or is interrupted).

    ``counter[0]`` is the number of points saved so far (valid after an interruption too).
    """
    total = len(sweep.points)
    done = failed = 0
    warm = sweep.spec.method == "optimize"
    kinds = sweep.column_kinds()
    pending: list[tuple[Point, list[dict[str, Any]]]] = []   # received, not yet written
    last_write = [-math.inf]

    def remember(pairs: list[tuple[Point, list[dict[str, Any]]]]) -> None:
        if warm:
            for point, res in pairs:
                near.add(point, res)

    def flush() -> None:
        nonlocal done, failed
        if not pending:
            return
        rows = []
        stamp = datetime.now(timezone.utc)
        for point, res in pending:
            inputs = {k: sweep.column_value(kinds[k], v) for k, v in point.inputs.items()}
            for r in res:
                rows.append({"point": point.index, "point_key": point.key, **inputs, **r,
                             "run_id": run_id, "finished_at": stamp})
            failed += any(r["status"] not in ("optimal", "optimal_inaccurate") for r in res)
        store.append(rows)
        done += len(pending)
        counter[0] = done
        pending.clear()
        last_write[0] = time.perf_counter()
        if len(store.part_files()) >= COMPACT_EVERY:  # keep the folder small on long sweeps
            store.compact(sweep)
        if callback is not None:
            callback(reused + done, total, failed)

    def task(point: Point) -> dict[str, Any]:
        return {"base": sweep.base_raw, "overrides": sweep.overrides(point), "method": sweep.spec.method,
                "simulate": sweep.spec.simulate, "joints": list(sweep.joints),
                "starts": near.starts(point, sweep.joints) if warm else {}}

    if callback is not None:
        callback(reused, total, 0)
    path = path_order(sweep, todo, near.coordinates) if warm else list(todo)
    if executor is None:
        if while_waiting is not None:
            while_waiting()
        for point in path:
            pending.append((point, solve_point(task(point))))
            remember(pending[-1:])
            flush()
        return
    # a warm sweep: one lane per slot, each walking its own segment of the path (its previous point
    # is the next one's nearest finished point); otherwise one queue and two tasks per slot in flight
    window = executor.slots if warm else max(2 * executor.slots, 2)
    plan = Lanes(path, window if warm else 1, near.distance)
    free = list(range(window))
    inflight: dict[Any, tuple[list[Point], int]] = {}
    attempts: dict[str, int] = {}
    per_point = [math.nan]   # seconds of work per point on a worker (running mean of what came back)
    chunk_s = float(getattr(executor, "chunk_s", CHUNK_S))

    def refill() -> None:
        while plan and free:
            t = per_point[0]
            # at most half a slot's share of what is left: the last tasks are small, so no slot
            # idles for long while another finishes a big chunk
            size = 1 if not t > 0 else max(1, min(MAX_CHUNK, int(chunk_s / t), len(plan) // (2 * max(window, 1))))
            lane = free.pop(0)
            chunk = plan.take(lane if warm else 0, size)   # a point retried after its worker died goes alone
            p = chunk[0]
            key = f"synth-sweep-{sweep.name}-{p.key}-{len(chunk)}-{run_id[:8]}-{attempts.get(p.key, 0)}"
            inflight[executor.submit([task(q) for q in chunk], key)] = (chunk, lane)

    try:
        refill()
        if while_waiting is not None:
            while_waiting()
        while plan or inflight:
            refill()
            due = WRITE_EVERY_S - (time.perf_counter() - last_write[0])   # rows waiting are written on time
            finished = executor.wait(list(inflight), timeout=max(0.01, min(0.5, due)) if pending else 0.5)
            batch: list[tuple[Point, list[dict[str, Any]]]] = []
            for f in finished:
                chunk, lane = inflight.pop(f)
                free.append(lane)
                try:
                    results = f.result()
                except Exception as exc:  # noqa: BLE001 - solve_points never raises: the worker died
                    for p in chunk:
                        attempts[p.key] = attempts.get(p.key, 0) + 1
                        if attempts[p.key] < 2:
                            plan.put_back(p)
                        else:
                            msg = f"the worker died while solving this point ({type(exc).__name__}: {exc})"
                            batch.append((p, [failed_row(j, "lost", msg, time.perf_counter(), "")
                                              for j in sweep.joints]))
                    continue
                batch.extend(zip(chunk, results))
                times = [res[0]["time_s"] for res in results if res and res[0].get("time_s", math.nan) > 0]
                if times:
                    mean = sum(times) / len(times)
                    per_point[0] = mean if math.isnan(per_point[0]) else 0.5 * (per_point[0] + mean)
            if executor.broken(exceptions(finished)):
                for chunk, lane in inflight.values():   # a fresh pool solves what is left
                    for p in chunk:
                        plan.put_back(p)
                    free.append(lane)
                inflight.clear()
                executor.restart()
            if batch:
                remember(batch)
                refill()      # the freed slots work while these rows are written
                pending.extend(batch)
            if pending and (not (plan or inflight) or time.perf_counter() - last_write[0] >= WRITE_EVERY_S):
                flush()
    except BaseException:
        try:
            flush()           # what came back before an interrupt is saved
        finally:
            executor.close(cancel=True)
        raise
    flush()
    executor.close()
