"""Sweeps: many solves of one base problem, on local worker processes or a Dask cluster.

:func:`run_sweep` solves every point of a :class:`~synth.spec.sweep.Sweep` (one full
:func:`synth.pipeline.solve_joint` per point and joint, with its certificate) and streams one row
per point and joint into ``DIR/<name>.parquet``:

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
* ``warm_start``: True when the row was answered by a warm start from the gains of the nearest
  finished point (:mod:`.warm`; method ``optimize`` only, when the optimizer takes a start).

Execution (:mod:`.executors`, :mod:`.worker`) keeps long-lived workers — a :class:`concurrent.futures.ProcessPoolExecutor` (forkserver,
synth preloaded) or the workers of a ``dask.distributed`` scheduler — each holding a per-thread
``cache`` dict that :func:`~synth.pipeline.solve_joint` reuses, so compiled problems survive from
point to point.  Storage (:mod:`.store`) is crash-safe: every batch of finished points is written as its own
Parquet part file in ``DIR/<name>.parts/`` through a temporary file and :func:`os.replace`; the
parts are compacted into ``DIR/<name>.parquet`` (again tmp + rename) at the end, on interruption
and on ``--resume``.  Rows are keyed by ``(point_key, joint)``; readers drop duplicates, so a
kill between any two steps loses nothing and duplicates nothing.
"""

from __future__ import annotations

import time
import uuid
from datetime import datetime, timezone
from pathlib import Path
from typing import Any, Callable

from synth.errors import InputError
from synth.spec.sweep import Point, Sweep, load_sweep
from synth.sweep.executors import SCHEDULER_TIMEOUT, _Dask, _Local, _terminate_as_interrupt, cores, exceptions
from synth.sweep.outcome import SweepOutcome
from synth.sweep.progress import ProgressBar
from synth.sweep.store import Store
from synth.sweep.warm import Neighbours
from synth.sweep.worker import failed_row, solve_point

__all__ = ["COMPACT_EVERY", "run_sweep"]

COMPACT_EVERY = 256  # part files before an intermediate compaction


def run_sweep(sweep: Sweep | str | Path, out_dir: Path | str | None = None, workers: int | None = None,
              scheduler: str | None = None, resume: bool = False,
              progress: Callable[[int, int, int], None] | bool = False,
              scheduler_timeout: float = SCHEDULER_TIMEOUT) -> SweepOutcome:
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
        return _run_locked(sweep, store, out, workers, scheduler, resume, progress, scheduler_timeout)
    finally:
        store.unlock()


def _run_locked(sweep: Sweep, store: Store, out: Path, workers: int | None, scheduler: str | None, resume: bool,
                progress: Callable[[int, int, int], None] | bool, scheduler_timeout: float) -> SweepOutcome:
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
        executor = _Dask(scheduler, scheduler_timeout)
    elif workers != 0 and todo:
        executor = _Local(max(1, min(workers or cores(), len(todo))), sweep.spec.method)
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
            _drive(sweep, todo, executor, store, store.run_id, reused, callback, counter, near)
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
           callback: Callable[[int, int, int], None] | None, counter: list[int], near: Neighbours) -> None:
    """Submit points (a bounded window in flight) and save each batch of results as it arrives.

    Each task carries the gains of the nearest finished point (``near``) as warm starts.  A warm
    sweep keeps one point in flight per slot, so every task is sent with the freshest neighbours;
    finished points are remembered and the freed slots refilled before the batch is written, so
    a worker never waits for the driver's Parquet write.

    ``counter[0]`` is the number of points saved so far (valid after an interruption too).
    """
    total = len(sweep.points)
    done = failed = 0
    warm = sweep.spec.method == "optimize"
    kinds = sweep.column_kinds()

    def remember(pairs: list[tuple[Point, list[dict[str, Any]]]]) -> None:
        if warm:
            for point, res in pairs:
                near.add(point, res)

    def save(pairs: list[tuple[Point, list[dict[str, Any]]]]) -> None:
        nonlocal done, failed
        rows = []
        stamp = datetime.now(timezone.utc)
        for point, res in pairs:
            inputs = {k: sweep.column_value(kinds[k], v) for k, v in point.inputs.items()}
            for r in res:
                rows.append({"point": point.index, "point_key": point.key, **inputs, **r,
                             "run_id": run_id, "finished_at": stamp})
            failed += any(r["status"] not in ("optimal", "optimal_inaccurate") for r in res)
        store.append(rows)
        done += len(pairs)
        counter[0] = done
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
    if executor is None:
        for point in todo:
            pair = [(point, solve_point(task(point)))]
            remember(pair)
            save(pair)
        return
    queue = list(reversed(todo))
    window = executor.slots if warm else max(2 * executor.slots, 2)
    inflight: dict[Any, Point] = {}
    attempts: dict[str, int] = {}

    def refill() -> None:
        while queue and len(inflight) < window:
            p = queue.pop()
            key = f"synth-sweep-{sweep.name}-{p.key}-{run_id[:8]}-{attempts.get(p.key, 0)}"
            inflight[executor.submit(task(p), key)] = p

    try:
        while queue or inflight:
            refill()
            finished = executor.wait(list(inflight), timeout=0.5)
            batch: list[tuple[Point, list[dict[str, Any]]]] = []
            for f in finished:
                p = inflight.pop(f)
                try:
                    batch.append((p, f.result()))
                except Exception as exc:  # noqa: BLE001 - solve_point never raises: the worker died
                    attempts[p.key] = attempts.get(p.key, 0) + 1
                    if attempts[p.key] < 2:
                        queue.append(p)
                    else:
                        msg = f"the worker died while solving this point ({type(exc).__name__}: {exc})"
                        batch.append((p, [failed_row(j, "lost", msg, time.perf_counter(), "") for j in sweep.joints]))
            if executor.broken(exceptions(finished)):
                queue.extend(inflight.values())  # a broken pool: a fresh one solves what is left
                inflight.clear()
                executor.restart()
            if batch:
                remember(batch)
                refill()      # the freed slots work while this batch is written
                save(batch)
    except BaseException:
        executor.close(cancel=True)
        raise
    executor.close()
