"""Drawing a joint's report figures on two cores: a forked child draws some while this process draws the rest.

A report's figures (~0.15 s each) are independent: where ``os.fork`` exists and two CPUs are
available and one of them is idle (by the 1-minute load average: on a busy machine the child
would only compete with this process), :func:`draw` forks once, the child draws about half the figures (by their expected
cost) and sends the PNG records back through a pipe, and this process draws the others
meanwhile.  The child starts from a copy of this process (its imports, matplotlib, the report's
content), so nothing is imported or computed twice; it opens its own font files (a file offset
shared across the fork could garble glyphs) and leaves with ``os._exit`` (no clean-up of the
parent's runs twice).  Whatever the child does not deliver (it failed, was killed, sent nothing)
is drawn here, so the result is the serial one in every case.  An interrupt here kills the
child before it propagates.
"""

from __future__ import annotations

import os
import pickle
import signal
import threading
from typing import Any, Callable

__all__ = ["PARALLEL", "WEIGHTS", "draw", "split"]

PARALLEL = True
"""Fork a child to draw part of the figures when the machine allows it (tests switch it off)."""

WEIGHTS = {"Bode plot": 3.0, "transparency error": 2.0, "margins": 3.0, "price of robustness": 1.0}
"""Relative cost of each figure (``scenario *`` figures: 2.5), measured on problems/davinci_psm.yaml."""

Job = tuple[str, Callable[[], Any]]
Outcome = tuple[bool, Any]
"""``(True, Figure)``, or ``(False, "ExceptionName: message")`` for a figure that could not be drawn."""


def split(whats: list[str]) -> tuple[list[int], list[int]]:
    """Indices of the jobs this process draws and of those the child draws, balanced by :data:`WEIGHTS`.

    Longest first, each to the lighter side; this process starts with a small head start (the
    child pays for the fork and for opening its fonts).

    Parameters
    ----------
    whats : list of str
        The jobs' names (``"Bode plot"``, ``"scenario rubber-band"``, …).

    Returns
    -------
    tuple of list of int
        ``(here, child)``, each in increasing order.
    """
    cost = [WEIGHTS.get(w, 2.5) for w in whats]
    load = [0.0, 0.5]
    sides: tuple[list[int], list[int]] = ([], [])
    for i in sorted(range(len(whats)), key=lambda i: -cost[i]):
        side = 0 if load[0] <= load[1] else 1
        sides[side].append(i)
        load[side] += cost[i]
    return sorted(sides[0]), sorted(sides[1])


def _one(job: Job) -> Outcome:
    try:
        return True, job[1]()
    except Exception as exc:  # one figure that cannot be drawn must not sink the report
        return False, f"{type(exc).__name__}: {exc}"


def _cpus() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except (AttributeError, OSError):  # pragma: no cover - not Linux
        return os.cpu_count() or 1


def _idle_cpu() -> bool:
    """A CPU is mostly free for the child: the 1-minute load (this process counts ~1) leaves at least half of one idle."""
    try:
        return os.getloadavg()[0] < _cpus() - 0.5
    except OSError:  # pragma: no cover - no load average
        return True


def _usable(n_jobs: int) -> bool:
    return (PARALLEL and n_jobs >= 3 and hasattr(os, "fork") and _cpus() >= 2
            and threading.current_thread() is threading.main_thread() and _idle_cpu())


def _child(jobs: list[Job], mine: list[int], w: int) -> None:
    """The forked child: draw ``mine``, send ``{index: Outcome}``, exit without the parent's clean-up."""
    code = 1
    try:
        signal.signal(signal.SIGINT, signal.SIG_DFL)    # the parent handles interrupts and kills the child
        signal.signal(signal.SIGTERM, signal.SIG_DFL)
        try:
            signal.set_wakeup_fd(-1)                      # the parent's watchdog pipe is not the child's
        except ValueError:  # pragma: no cover - not the main thread
            pass
        from matplotlib import font_manager

        from synth.report import canvas

        font_manager._get_font.cache_clear()               # open the font files afresh: no shared offsets
        canvas.reset_parser()
        data = pickle.dumps({i: _one(jobs[i]) for i in mine}, protocol=pickle.HIGHEST_PROTOCOL)
        with os.fdopen(w, "wb") as pipe:
            pipe.write(data)
        code = 0
    finally:
        os._exit(code)


def draw(jobs: list[Job]) -> list[Outcome]:
    """Run the drawing jobs, in parallel with one forked child when possible; outcomes in job order.

    Parameters
    ----------
    jobs : list of (str, callable)
        ``(name, draw)`` pairs; ``draw()`` returns a Figure record (picklable) or raises.

    Returns
    -------
    list of Outcome
        ``(True, figure)`` or ``(False, "ExceptionName: message")`` for each job, in order.
    """
    if not _usable(len(jobs)):
        return [_one(j) for j in jobs]
    here, there = split([what for what, _ in jobs])
    r, w = os.pipe()
    try:
        pid = os.fork()
    except OSError:  # no process to spare: draw everything here
        os.close(r), os.close(w)
        return [_one(j) for j in jobs]
    if pid == 0:  # pragma: no cover - runs in the child (it leaves through os._exit)
        os.close(r)
        _child(jobs, there, w)
    os.close(w)
    reader = os.fdopen(r, "rb")
    got: dict[int, Outcome] = {}
    try:
        done = {i: _one(jobs[i]) for i in here}
        data = reader.read()
        _, status = os.waitpid(pid, 0)
        pid = 0
        if status == 0 and data:
            got = pickle.loads(data)   # written by our own fork a moment ago
    except BaseException:
        if pid:
            try:
                os.kill(pid, signal.SIGKILL)
                os.waitpid(pid, 0)
            except OSError:
                pass
        raise
    finally:
        reader.close()
    done.update({i: got[i] if i in got else _one(jobs[i]) for i in there})
    return [done[i] for i in range(len(jobs))]
