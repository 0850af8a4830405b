"""Drawing a joint's report figures on two cores: a forked child draws some while this process draws the rest.

A report's figures (~0.15 s each) are independent: :func:`draw` hands them to
:func:`synth.forked.run`, which forks once where it can (``os.fork``, two CPUs, one of them idle
by the 1-minute load average), has the child draw about half the figures (by their expected cost,
:data:`WEIGHTS`) and send the PNG records back through a pipe, and draws the others here
meanwhile.  The child starts from a copy of this process (its imports, matplotlib, the report's
content), so nothing is imported or computed twice; before drawing it opens its own font files
(a file offset shared across the fork could garble glyphs) and a fresh mathtext parser.
Whatever the child does not deliver is drawn here, so the result is the serial one in every
case; an interrupt here kills the child before it propagates (all of that is
:mod:`synth.forked`'s).
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
from typing import Any, Callable

import numpy as np

from synth import forked

__all__ = ["PARALLEL", "WEIGHTS", "digest", "draw", "remember", "split"]

PARALLEL = True
"""Fork a child to draw part of the figures when the machine allows it (tests switch it off)."""

WEIGHTS = {"Bode plot": 3.0, "transparency error": 2.0, "margins": 3.0, "price of robustness": 1.0}
"""Relative cost of each figure (``scenario *`` figures: 2.5), measured on problems/davinci_psm.yaml."""
HEAD_START = 0.5
"""The child's fork and font set-up, in units of :data:`WEIGHTS`."""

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
    return forked.split(_weights(whats), HEAD_START)


def _weights(whats: list[str]) -> list[float]:
    return [WEIGHTS.get(w, 2.5) for w in whats]


def _one(job: Job) -> Outcome:
    try:
        return True, job[1]()
    except Exception as exc:  # one figure that cannot be drawn must not sink the report
        return False, f"{type(exc).__name__}: {exc}"


def _usable(n_jobs: int) -> bool:
    return PARALLEL and n_jobs >= 3 and forked.should_fork(n_jobs)


def _fresh_fonts() -> None:
    """The child's set-up: its own font files and mathtext parser."""
    from matplotlib import font_manager

    from synth.report import canvas

    font_manager._get_font.cache_clear()               # open the font files afresh: no shared offsets
    canvas.reset_parser()


_DRAWN: dict[tuple[str, str], Any] | None = None   # remember(): figures drawn, by what and the digest of their inputs


def remember() -> None:
    """From now on, keep every figure drawn in this process, keyed by its name, its function and
    the :func:`digest` of its arguments: a job of :func:`draw` whose key is kept is not drawn
    again (the same inputs draw the same PNG bytes).  Used by the process that draws a report
    ahead (:mod:`synth.report.ahead`)."""
    global _DRAWN
    if _DRAWN is None:
        _DRAWN = {}


def digest(value: Any) -> str:
    """SHA-256 of ``value``'s content: dicts (in order), lists, tuples, strings, numbers, numpy arrays
    (dtype, shape, bytes), dataclasses and pydantic models (their fields); others by ``repr``.

    Parameters
    ----------
    value : Any

    Returns
    -------
    str
        64 hex digits.
    """
    h = hashlib.sha256()
    _feed(h, value)
    return h.hexdigest()


def _feed(h: Any, v: Any) -> None:
    if isinstance(v, np.ndarray):
        h.update(f"a{v.dtype.str}{v.shape}".encode())
        h.update(np.ascontiguousarray(v).tobytes())
    elif isinstance(v, dict):
        h.update(f"d{len(v)}".encode())
        for k, x in v.items():
            _feed(h, k), _feed(h, x)
    elif isinstance(v, (list, tuple)):
        h.update(f"{type(v).__name__}{len(v)}".encode())
        for x in v:
            _feed(h, x)
    elif dataclasses.is_dataclass(v) and not isinstance(v, type):
        h.update(f"D{type(v).__qualname__}".encode())
        _feed(h, {f.name: getattr(v, f.name) for f in dataclasses.fields(v)})
    elif hasattr(v, "model_dump") and not isinstance(v, type):
        h.update(f"M{type(v).__qualname__}".encode())
        _feed(h, v.model_dump())
    else:   # str, int, float (repr is exact), bool, None, numpy scalars
        h.update(f"{type(v).__name__}:{v!r};".encode())


def _key(job: Job) -> tuple[str, str] | None:
    fn = job[1]
    if _DRAWN is None or not isinstance(fn, functools.partial):
        return None
    return job[0], digest((fn.func.__module__, fn.func.__qualname__, fn.args, fn.keywords))


def draw(jobs: list[Job]) -> list[Outcome]:
    """Run the drawing jobs, in parallel with one forked child when possible; outcomes in job order.

    Parameters
    ----------
    jobs : list of (str, callable)
        ``(name, draw)`` pairs; ``draw()`` returns a Figure record (picklable) or raises.

    Returns
    -------
    list of Outcome
        ``(True, figure)`` or ``(False, "ExceptionName: message")`` for each job, in order; after
        :func:`remember`, a figure kept from a job of the same key is not drawn again, and the
        others are drawn here one at a time until the helper's caller only waits
        (:func:`synth.forked.caller_waiting`), the rest then shared with a forked child.
    """
    keys = [_key(j) for j in jobs]
    kept = {i: (True, _DRAWN[k]) for i, k in enumerate(keys) if _DRAWN is not None and k in _DRAWN}
    todo, outs = [i for i in range(len(jobs)) if i not in kept], []
    if _DRAWN is not None:   # a solve's helper: one at a time, until its caller only waits
        while len(outs) < len(todo) and not forked.caller_waiting():
            outs.append(_one(jobs[todo[len(outs)]]))
    rest = todo[len(outs):]
    with forked.lent():   # the caller only waits: its core draws part of the rest
        outs += forked.run([lambda j=jobs[i]: _one(j) for i in rest], _weights([jobs[i][0] for i in rest]),
                           setup=_fresh_fonts, head_start=HEAD_START, fork=_usable(len(rest)))
    for i, out in zip(todo, outs):
        kept[i] = out
        if _DRAWN is not None and keys[i] is not None and out[0]:
            _DRAWN[keys[i]] = out[1]
    return [kept[i] for i in range(len(jobs))]
