"""Independent jobs on two cores: a forked child runs part of them while this process runs the rest.

:func:`run` takes jobs (callables without arguments) and returns their values in order, what
running them one after the other here would return.  Where it can, it forks once: the child (a
copy of this process: imports, compiled problems, caches) runs about half of the jobs, balanced
by their expected costs (:func:`split`), and sends each value back through a pipe (pickled) while
this process runs the others.  What the child does not deliver (a job that raised there, a child
that died or is overdue) is run here, so exceptions and, for independent jobs, values are the
serial ones in every case.

It runs everything here instead when forking cannot pay or is unsafe: :data:`PARALLEL` is off,
fewer than two jobs, no ``os.fork``, one CPU, not the main thread, another :func:`run` or a
:class:`Helper` active in this process (no third process on two cores), or a busy machine
(:func:`idle_cpu`: the 1-minute load average and the tasks running right now).

The child takes the default SIGINT and SIGTERM, no wake-up pipe, dies with this process (Linux
``PR_SET_PDEATHSIG``) and leaves through ``os._exit``; an interrupt here kills it first.
:class:`Helper` is the other shape: one forked process serving calls in order (forked early).
"""

from __future__ import annotations

import contextlib
import os
import pickle
import select
import signal
import struct
import sys
import threading
import time
from typing import Any, Callable, Iterator, Sequence

from synth.files import signals_held

__all__ = ["ONE_THREAD", "GRACE_FACTOR", "GRACE_S", "HELPER_TIMEOUT_S", "PARALLEL", "Helper", "caller_waiting", "cpus",
           "idle_cpu", "lent", "run", "should_fork", "split"]

ONE_THREAD = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")
"""Thread-count variables synth sets to 1 unless set (the CLI, a sweep's local workers): its arrays
are small, so a BLAS pool only spins, and two processes on two cores should not each run one."""

PARALLEL = True
"""Fork a child for part of the jobs when the machine allows it (switch off for a serial reference)."""
GRACE_S = 2.0
"""Seconds the child is given beyond the expected time of its share once this process is done."""
GRACE_FACTOR = 4.0
"""The expected time of the child's share, from this process's own pace, times this factor."""
HELPER_TIMEOUT_S = 600.0
"""Seconds :meth:`Helper.reply` waits before it gives the helper up (the caller does the work; long runs are legitimate)."""

_FRAME = struct.Struct("<Q")
_active, _requests = False, -1   # a run forks here (or this is a child): nested runs stay serial; a helper's requests


def cpus() -> int:
    """CPUs this process may run on.

    Returns
    -------
    int
    """
    with contextlib.suppress(AttributeError, OSError):   # not Linux
        return len(os.sched_getaffinity(0))
    return os.cpu_count() or 1  # pragma: no cover - not Linux


def idle_cpu() -> bool:
    """A CPU is free for a child: the 1-minute load (this process counts ~1) leaves half of one idle,
    and no other process's task runs on it now (``/proc/loadavg``'s runnable count less this process's).

    Returns
    -------
    bool
    """
    try:
        if os.getloadavg()[0] >= cpus() - 0.5:
            return False
    except OSError:  # pragma: no cover - no load average
        return True
    others = _running_elsewhere()
    return others is None or others <= cpus() - 2


def _running_elsewhere(samples: int = 3) -> int | None:
    """Tasks running or runnable outside this process, the least of ``samples`` looks 1 ms apart
    (a kernel thread's moment on a CPU is not a busy machine); None where /proc cannot tell."""
    seen = []
    try:
        for k in range(samples):
            if k:
                time.sleep(0.001)
            with open("/proc/loadavg", encoding="ascii") as f:
                running = int(f.read().split()[3].split("/")[0])
            mine = 0
            for task in os.listdir("/proc/self/task"):
                with open(f"/proc/self/task/{task}/stat", encoding="ascii", errors="replace") as f:
                    mine += f.read().rsplit(")", 1)[1].split()[0] == "R"
            seen.append(max(running - mine, 0))
    except (OSError, ValueError, IndexError):  # pragma: no cover - not Linux
        return None
    return min(seen)


def should_fork(n_jobs: int) -> bool:
    """Whether :func:`run` would fork for ``n_jobs`` jobs now.

    Parameters
    ----------
    n_jobs : int
        Number of jobs.

    Returns
    -------
    bool
    """
    return (PARALLEL and n_jobs >= 2 and not _active and hasattr(os, "fork") and cpus() >= 2
            and threading.current_thread() is threading.main_thread() and idle_cpu())


def split(weights: Sequence[float], head_start: float = 0.0, here: Sequence[int] = ()) -> tuple[list[int], list[int]]:
    """Indices of the jobs this process runs and of those the child runs, balanced by ``weights``.

    Longest first, each to the lighter side (this side on a tie); the child starts ``head_start`` behind.

    Parameters
    ----------
    weights : sequence of float
        Expected cost of each job (any unit).
    head_start : float
        The child's start-up, in the same unit.
    here : sequence of int
        Jobs that must run in this process (e.g. what they load is needed here afterwards).

    Returns
    -------
    tuple of list of int
        ``(here, child)``, each in increasing order.
    """
    pinned = set(here)
    load = [sum(float(weights[i]) for i in pinned), float(head_start)]
    sides: tuple[list[int], list[int]] = (list(pinned), [])
    for i in sorted((i for i in range(len(weights)) if i not in pinned), key=lambda i: -float(weights[i])):
        side = 0 if load[0] <= load[1] else 1
        sides[side].append(i)
        load[side] += float(weights[i])
    return sorted(sides[0]), sorted(sides[1])


def _die_with_parent(parent: int) -> None:
    """Ask Linux to SIGKILL this child when its parent dies; leave now if it already has."""
    with contextlib.suppress(OSError, AttributeError):   # not Linux
        import ctypes

        ctypes.CDLL(None, use_errno=True).prctl(1, int(signal.SIGKILL), 0, 0, 0)   # PR_SET_PDEATHSIG
    if os.getppid() != parent:  # pragma: no cover - the parent died before prctl
        os._exit(1)


def _as_child(parent: int) -> None:  # pragma: no cover - runs in the child
    """A forked child: default signals (the parent kills it), no wake-up pipe, dies with the parent."""
    global _requests
    _requests = -1   # not a helper (unless it is one: set after this)
    signal.signal(signal.SIGINT, signal.SIG_DFL)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    with contextlib.suppress(ValueError):
        signal.set_wakeup_fd(-1)
    _die_with_parent(parent)


def _child(jobs: Sequence[Callable[[], Any]], mine: list[int], w: int, parent: int,
           setup: Callable[[], None] | None) -> None:  # pragma: no cover - runs in the child
    """The forked child: run ``mine``, send one ``(index, value)`` frame per job that returned, exit."""
    code = 1
    try:
        _as_child(parent)
        setup() if setup is not None else None
        with os.fdopen(w, "wb", buffering=0) as pipe:
            for i in mine:
                try:
                    value = jobs[i]()
                    data = pickle.dumps((i, value), protocol=pickle.HIGHEST_PROTOCOL)
                except Exception:   # not delivered: the parent runs it again and raises it there
                    continue
                pipe.write(_FRAME.pack(len(data)) + data)
        code = 0
    finally:
        os._exit(code)


def _drain(r: int, chunks: list[bytes]) -> None:
    """Read the pipe as the child writes (a full pipe would stall it).  After an interrupt ``run``
    may close the pipe under this thread: EBADF, nothing left to read (and no traceback)."""
    with contextlib.suppress(OSError):
        while chunk := os.read(r, 1 << 20):
            chunks.append(chunk)


def _frames(data: bytes) -> dict[int, Any]:
    """The complete ``(index, value)`` frames of ``data`` (a frame cut short by the child's death is dropped)."""
    got: dict[int, Any] = {}
    at = 0
    while at + _FRAME.size <= len(data):
        (n,) = _FRAME.unpack_from(data, at)
        if at + _FRAME.size + n > len(data):
            break
        i, value = pickle.loads(data[at + _FRAME.size: at + _FRAME.size + n])   # our own fork wrote it
        got[i] = value
        at += _FRAME.size + n
    return got


def _kill(pid: int) -> None:
    with contextlib.suppress(OSError):
        os.kill(pid, signal.SIGKILL)
    with contextlib.suppress(OSError):   # already reaped
        os.waitpid(pid, 0)


def run(jobs: Sequence[Callable[[], Any]], weights: Sequence[float] | None = None, *,
        setup: Callable[[], None] | None = None, head_start: float = 0.0, here: Sequence[int] = (),
        fork: bool | None = None) -> list[Any]:
    """Run independent ``jobs``, in parallel with one forked child when possible; values in job order.

    Parameters
    ----------
    jobs : sequence of callable
        Each takes no argument; its value must pickle to come back from the child.
    weights : sequence of float, optional
        Expected cost of each job (default: all equal), for :func:`split`.
    setup : callable, optional
        Run in the child before its jobs (e.g. re-open files whose offsets the fork shares); if
        it raises, the child delivers nothing.
    head_start : float
        The child's start-up in the unit of ``weights``.
    here : sequence of int
        Jobs that always run in this process.
    fork : bool, optional
        Fork or not; by default :func:`should_fork`.  Even when true, never from another thread,
        inside another run or without ``os.fork``.

    Returns
    -------
    list
        ``[job() for job in jobs]``, the same values as that serial run.
    """
    global _active
    jobs = list(jobs)
    cost = [1.0] * len(jobs) if weights is None else [float(x) for x in weights]
    if len(cost) != len(jobs):
        raise ValueError(f"weights: {len(cost)} given for {len(jobs)} jobs")
    wanted = should_fork(len(jobs)) if fork is None else fork
    if (not wanted or len(jobs) < 2 or _active or not hasattr(os, "fork")
            or threading.current_thread() is not threading.main_thread()):
        return [job() for job in jobs]
    mine, there = split(cost, head_start, here)
    if not there:
        return [job() for job in jobs]
    r, w = os.pipe()
    parent, pid, reaped = os.getpid(), -1, False
    chunks: list[bytes] = []
    reader = threading.Thread(target=_drain, args=(r, chunks), daemon=True, name="synth-forked-reader")
    done: dict[int, Any] = {}
    _active = True
    try:
        with signals_held():   # a signal inside the fork's own (Python) hooks would be lost: raised on leaving
            try:
                pid = os.fork()
            except OSError:   # no process to spare: everything here
                pid = -1
            if pid == 0:  # pragma: no cover - the child leaves through os._exit
                os.close(r)
                _child(jobs, there, w, parent, setup)
        os.close(w)
        w = -1
        if pid < 0:
            mine, there = list(range(len(jobs))), []
        else:
            reader.start()
        t0 = time.perf_counter()
        for i in mine:
            done[i] = jobs[i]()
        if pid > 0:
            pace = (time.perf_counter() - t0) / max(sum(cost[i] for i in mine), 1e-12)
            reader.join(GRACE_S + GRACE_FACTOR * pace * sum(cost[i] for i in there))
            if reader.is_alive():   # overdue (stuck, or starved on a machine that became busy): its jobs run here
                os.kill(pid, signal.SIGKILL)
                reader.join()
            os.waitpid(pid, 0)
            reaped = True
    except BaseException:
        if pid > 0 and not reaped:
            _kill(pid)          # its end of the pipe closes: the reader sees the end
        if reader.is_alive():
            reader.join()
        raise
    finally:
        _active = False
        os.close(r)
        if w >= 0:
            os.close(w)
    got = _frames(b"".join(chunks))
    for i in there:
        done[i] = got[i] if i in got else jobs[i]()
    return [done[i] for i in range(len(jobs))]


class Helper:
    """A forked process that runs the calls sent to it, in order, while this process goes on.

    Forked early (e.g. before a long search, to import and prepare what follows it), it starts
    from a copy of this process as it is then; :meth:`call` sends ``(function, args)`` (pickled),
    :meth:`reply` returns the oldest call's outcome.  While it lives, :func:`run` stays serial
    here and in it (no third process on two cores) unless this process only waits (:func:`lent`).
    The child is set up as :func:`run`'s; :meth:`close` kills it.
    """

    def __init__(self, pid: int, send: int, receive: int) -> None:
        self.pid, self._send, self._receive = pid, send, receive

    @classmethod
    def start(cls, setup: Callable[[], None] | None = None, fork: bool | None = None) -> "Helper | None":
        """Fork a helper when :func:`should_fork` allows a second process now (or ``fork``); None otherwise.

        Parameters
        ----------
        setup : callable, optional
            Run in the helper first (e.g. imports); an exception there is ignored.
        fork : bool, optional
            Override :func:`should_fork` (never from another thread or inside a run).
        """
        global _active
        wanted = should_fork(2) if fork is None else fork
        if not wanted or _active or not hasattr(os, "fork") or threading.current_thread() is not threading.main_thread():
            return None
        (r1, w1), (r2, w2), parent = os.pipe(), os.pipe(), os.getpid()
        with contextlib.suppress(Exception):   # nothing buffered here is written twice
            sys.stdout.flush(), sys.stderr.flush()
        with signals_held():
            try:
                pid = os.fork()
            except OSError:
                pid = -1
            if pid == 0:  # pragma: no cover - the helper leaves through os._exit
                os.close(w1), os.close(r2)
                _serve(r1, w2, parent, setup)
        os.close(r1), os.close(w2)
        if pid < 0:
            os.close(w1), os.close(r2)
        _active = pid > 0
        return cls(pid, w1, r2) if pid > 0 else None

    def call(self, fn: Callable[..., Any], *args: Any) -> None:
        """Send one call (its outcome is a later :meth:`reply`).

        Parameters
        ----------
        fn : callable
            A module-level function (pickled by name).
        *args
            Its arguments.
        """
        try:
            _write_all(self._send, pickle.dumps((fn, args), protocol=pickle.HIGHEST_PROTOCOL)) if self.pid > 0 else None
        except OSError:   # the helper is gone: its reply says so
            self.close()

    def reply(self, timeout: float = HELPER_TIMEOUT_S) -> tuple[bool, Any]:
        """The outcome of the oldest call not yet replied to.

        Parameters
        ----------
        timeout : float
            Seconds to wait; then the helper is killed.

        Returns
        -------
        tuple
            ``(True, value)``, or ``(False, reason)``: it raised there, or the helper is gone.
        """
        if self.pid <= 0:
            return False, "the helper is closed"
        deadline, got = time.monotonic() + timeout, b""
        while len(got) < (need := _FRAME.size + (_FRAME.unpack_from(got)[0] if len(got) >= _FRAME.size else 0)):
            left = deadline - time.monotonic()   # this frame's bytes only: the next reply stays in the pipe
            chunk = os.read(self._receive, need - len(got)) if left > 0 and select.select([self._receive], [], [], left)[0] else b""
            if not chunk:
                self.close()
                return False, "the helper died or is overdue"
            got += chunk
        return pickle.loads(got[_FRAME.size:])   # our own fork wrote it

    def close(self) -> None:
        """Kill the helper and wait for it (idempotent); :func:`run` may fork again."""
        global _active
        if self.pid > 0:
            _kill(self.pid)
            os.close(self._send), os.close(self._receive)
            self.pid, _active = -1, False


def caller_waiting() -> bool:
    """In a :class:`Helper`: its caller has sent its next call, so it only waits (False elsewhere)."""
    return _requests >= 0 and bool(select.select([_requests], [], [], 0)[0])


@contextlib.contextmanager
def lent() -> Iterator[None]:
    """In a :class:`Helper` whose caller waits (:func:`caller_waiting`), :func:`run` may fork inside."""
    global _active
    lend = _active and caller_waiting()
    _active = _active and not lend
    try:
        yield
    finally:
        _active = _active or lend


def _read(fd: int, n: int) -> bytes:
    """``n`` bytes from ``fd`` (fewer at its end), unbuffered: what is not read stays in the pipe."""
    got = b""
    while len(got) < n and (chunk := os.read(fd, n - len(got))):
        got += chunk
    return got


def _write_all(fd: int, data: bytes) -> None:  # one frame (its length, then ``data``) in full
    view = memoryview(_FRAME.pack(len(data)) + data)
    while view:
        view = view[os.write(fd, view):]


def _serve(r: int, w: int, parent: int, setup: Callable[[], None] | None) -> None:  # pragma: no cover - the helper
    """The helper's loop: read ``(fn, args)`` frames, run each, write ``(ok, value)`` frames; leave at EOF."""
    global _active, _requests
    try:
        _as_child(parent)
        _active, _requests = True, r
        with contextlib.suppress(Exception):
            setup() if setup is not None else None
        while len(head := _read(r, _FRAME.size)) == _FRAME.size:   # unbuffered: caller_waiting sees the pipe
            fn, args = pickle.loads(_read(r, _FRAME.unpack(head)[0]))
            try:
                data = pickle.dumps((True, fn(*args)), protocol=pickle.HIGHEST_PROTOCOL)
            except Exception as exc:   # the caller does it itself, and raises it there
                data = pickle.dumps((False, f"{type(exc).__name__}: {exc}"), protocol=pickle.HIGHEST_PROTOCOL)
            _write_all(w, data)
    finally:
        os._exit(0)
