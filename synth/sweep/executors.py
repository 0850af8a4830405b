"""Executors of a sweep: local worker processes or a Dask cluster, behind one small interface.

Both have ``slots`` (tasks that run at once), ``where`` (a phrase for the summary) and
``submit(tasks, key)`` (a chunk of points: :func:`synth.sweep.worker.solve_points`),
``wait(futures, timeout)``, ``broken(exceptions)``, ``close(cancel)``;
:class:`_Local` also ``restart()`` after a worker died and broke its pool, and ``chunk_s``
(:data:`LOCAL_CHUNK_S`: the work per task of cheap points, smaller than through Dask).  Signal handling lives
here too: local workers ignore Ctrl-C (the driver handles it) and exit with the driver, and
:class:`_terminate_as_interrupt` turns SIGTERM into :class:`KeyboardInterrupt` in the driver.
"""

from __future__ import annotations

import os
import signal
import threading
import time
from typing import Any

from synth.errors import InputError
from synth.sweep.server import ONE_THREAD, preload_modules, start_server
from synth.sweep.worker import solve_points, worker_cache

__all__ = ["LOCAL_CHUNK_S", "ONE_THREAD", "SCHEDULER_TIMEOUT", "_Dask", "_Local", "_terminate_as_interrupt",
           "exceptions", "preload_modules"]

LOCAL_CHUNK_S = 0.05
"""Seconds of work per task on local workers when points are cheap: a round trip to a local process
costs a few milliseconds (through a Dask scheduler tens: :data:`synth.sweep.run.CHUNK_S`), and a
smaller chunk keeps warm starts fresh and the end of the sweep balanced."""

SCHEDULER_TIMEOUT = 30.0
"""Seconds to reach a Dask scheduler and to see its first worker (``--scheduler-timeout``)."""


def _init_local_worker(driver_pid: int, modules: list[str]) -> None:
    """ProcessPoolExecutor initializer: the driver handles Ctrl-C; exit with the driver; the
    imports the points need (already done by a forkserver; what a spawned worker does first)."""
    import gc

    gc.enable()   # as the gc docs advise in a forked child (synth.sweep.gcpause resumed it already in the server)
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    threading.Thread(target=_exit_with, args=(driver_pid,), daemon=True, name="synth-sweep-watchdog").start()
    _warm_imports(modules)
    worker_cache()


def _warm_imports(modules: list[str]) -> int:
    """A task run first on every Dask worker: import ``modules`` while the driver prepares."""
    import importlib

    for m in modules:
        try:
            importlib.import_module(m)
        except ImportError:
            pass
    return os.getpid()


def _exit_with(pid: int) -> None:
    """Leave as soon as process ``pid`` has gone (a killed driver must not leave workers behind).

    A forkserver's children are not the driver's, so they get no SIGHUP or EOF when it dies.
    """
    try:
        import select

        fd = os.pidfd_open(pid)  # Linux >= 5.3: readable once the process has exited
        select.select([fd], [], [])
    except (AttributeError, OSError):
        while True:
            time.sleep(1.0)
            try:
                os.kill(pid, 0)
            except ProcessLookupError:
                break
            except PermissionError:
                continue
    os._exit(0)


class _Local:
    """Long-lived local worker processes (forkserver with synth preloaded, else spawn).

    The forkserver is started here without waiting for it: it imports synth (and CasADi for the
    optimizer) while the driver prepares the run; the worker processes are forked from it as the
    first points are submitted, each with one BLAS/OpenMP thread.
    """

    def __init__(self, workers: int, method: str = "paper-rules", simulate: bool = False) -> None:
        ctx = start_server(method, simulate)   # first: a server started early (synth.sweep.server) is reused
        from concurrent.futures import ProcessPoolExecutor   # imported while the server starts

        self.slots, self.method, self.simulate, self.chunk_s = workers, method, simulate, LOCAL_CHUNK_S
        self.pool = ProcessPoolExecutor(max_workers=workers, mp_context=ctx, initializer=_init_local_worker,
                                        initargs=(os.getpid(), preload_modules(method, simulate)))
        self.where = f"{workers} local worker process{'es' if workers != 1 else ''}"

    def submit(self, tasks: list[dict[str, Any]], key: str) -> Any:
        return self.pool.submit(solve_points, tasks)

    def wait(self, futures: list[Any], timeout: float) -> list[Any]:
        from concurrent.futures import FIRST_COMPLETED, wait

        return list(wait(futures, timeout=timeout, return_when=FIRST_COMPLETED).done)

    def restart(self) -> None:
        self.close(cancel=True)
        self.__init__(self.slots, self.method, self.simulate)  # type: ignore[misc]

    def broken(self, excs: list[BaseException]) -> bool:
        from concurrent.futures.process import BrokenProcessPool

        return any(isinstance(e, BrokenProcessPool) for e in excs)

    def close(self, cancel: bool = False) -> None:
        if not cancel:
            self.pool.shutdown(wait=True)
            return
        # cancel (an interrupt, or a broken pool): the points in flight are not saved, so their
        # workers are stopped now — waiting for them would hold Ctrl-C or SIGTERM for a whole solve
        procs = list((getattr(self.pool, "_processes", None) or {}).values())
        self.pool.shutdown(wait=False, cancel_futures=True)
        for proc in procs:
            if proc.is_alive():
                proc.terminate()
        for proc in procs:
            proc.join(timeout=1.0)


class _Dask:
    """An existing ``dask.distributed`` scheduler; each worker thread keeps its own cache."""

    def __init__(self, address: str, timeout: float = SCHEDULER_TIMEOUT, method: str = "paper-rules",
                 simulate: bool = False) -> None:
        if not (isinstance(timeout, (int, float)) and 0 < timeout < float("inf")):
            raise InputError(f"--scheduler-timeout: must be a number of seconds > 0, got {timeout!r}")
        try:
            from distributed import Client
        except ImportError:
            raise InputError("--scheduler: needs dask.distributed (pip install 'synth[distributed]')") from None
        try:  # a malformed address makes Client() fail half-built and hang 20 s in __del__ at exit
            from distributed.comm import parse_address
            from distributed.comm.addressing import parse_host_port
            from distributed.comm.registry import get_backend

            scheme, location = parse_address(address)
            get_backend(scheme)
            if scheme != "inproc":
                parse_host_port(location)
        except ValueError as exc:
            raise InputError(f"--scheduler: not a Dask scheduler address, got {address!r} ({exc}); "
                             "expected e.g. tcp://127.0.0.1:8786") from None
        try:
            self.client = Client(address, timeout=f"{timeout}s", set_as_default=False)
        except (OSError, TimeoutError, ValueError) as exc:
            first = (str(exc).strip().splitlines() or [type(exc).__name__])[0].rstrip(".")
            raise InputError(f"--scheduler: cannot connect to a Dask scheduler at {address!r} within "
                             f"{timeout:g} s ({first}); is it running, and is the address right?") from None
        try:
            self.client.wait_for_workers(1, timeout=timeout)
        except Exception as exc:  # noqa: BLE001 - distributed's TimeoutError is not always the builtin one
            self.client.close()
            if "Timeout" not in type(exc).__name__:
                raise
            raise InputError(f"--scheduler: the Dask scheduler at {address!r} has no workers after {timeout:g} s "
                             "(start some with `dask worker ADDRESS`, or raise --scheduler-timeout)") from None
        threads = sum(self.client.nthreads().values())
        self.slots = max(threads, 1)
        # every worker imports what the points need while the driver prepares (the futures are kept:
        # Dask forgets a task whose future is released); the first points queue behind them
        self._warm = [self.client.submit(_warm_imports, preload_modules(method, simulate), workers=[w],
                                         allow_other_workers=False, pure=False, key=f"synth-sweep-imports-{w}")
                      for w in self.client.nthreads()]
        self.where = f"Dask scheduler {address} ({len(self.client.nthreads())} workers, {threads} threads)"

    def submit(self, tasks: list[dict[str, Any]], key: str) -> Any:
        return self.client.submit(solve_points, tasks, key=key, pure=False, retries=1)

    def wait(self, futures: list[Any], timeout: float) -> list[Any]:
        from distributed import wait

        try:
            with self.client.as_current():
                return list(wait(futures, timeout=timeout, return_when="FIRST_COMPLETED").done)
        except TimeoutError:
            return []
        except Exception as exc:  # distributed's own TimeoutError on older versions
            if "Timeout" in type(exc).__name__:
                return []
            raise

    def broken(self, excs: list[BaseException]) -> bool:
        return False  # the scheduler reschedules on other workers itself

    def close(self, cancel: bool = False) -> None:
        self.client.close()


def exceptions(futures: list[Any]) -> list[BaseException]:
    """The exceptions of finished futures (a cancelled future's own error included).

    Parameters
    ----------
    futures : list
        Finished futures of either executor.

    Returns
    -------
    list of BaseException
    """
    out = []
    for f in futures:
        try:
            e = f.exception(timeout=0)
        except Exception as exc:  # noqa: BLE001 - a cancelled future raises here
            e = exc
        if e is not None:
            out.append(e)
    return out


class _terminate_as_interrupt:
    """Within the block, SIGTERM raises KeyboardInterrupt in the main thread (so a kill saves too)."""

    def __enter__(self) -> None:
        self.old = None
        if threading.current_thread() is threading.main_thread():
            def handler(signum: int, frame: Any) -> None:
                raise KeyboardInterrupt

            self.old = signal.signal(signal.SIGTERM, handler)

    def __exit__(self, *exc: Any) -> None:
        if self.old is not None:
            signal.signal(signal.SIGTERM, self.old)
