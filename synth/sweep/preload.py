"""Compile a sweep's optimization problem once, in the forkserver, before it forks the workers.

Local workers are forked from a forkserver that imports what the points need
(:func:`synth.sweep.executors.preload_modules`).  For method ``optimize`` this module is the last
of those imports: when the driver started the server inside :func:`compile_ahead`, importing it
builds the compiled NLP of each joint of the sweep's first point into :data:`CACHE`, and every
worker forked afterwards inherits it (:func:`synth.sweep.worker.worker_cache` starts from it), so
no worker compiles the problem itself (~0.25 s each on problems/davinci_psm.yaml).  Anything that
goes wrong here only leaves :data:`CACHE` empty: the workers then compile as before.  Being the
server's last import, it also resumes the garbage collector paused during the server's imports
(:mod:`synth.sweep.gcpause`).
"""

from __future__ import annotations

import json
import os
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

from synth.sweep import gcpause

__all__ = ["CACHE", "ENV", "MAX_ENV", "compile_ahead"]

ENV = "SYNTH_SWEEP_COMPILE_AHEAD"
"""Environment variable carrying the first point's problem to the forkserver: JSON ``{"base",
"overrides"}``, or ``{"sweep": path}`` (the sweep file, its first point)."""

MAX_ENV = 100_000
"""Characters at most in :data:`ENV` (a larger base problem is not compiled ahead)."""

CACHE: dict[Any, Any] = {}
"""Compiled problems built at import in the forkserver (empty anywhere else)."""


@contextmanager
def compile_ahead(base: dict[str, Any], overrides: list[str], method: str) -> Iterator[None]:
    """Within the block, a forkserver started compiles the problem ``base`` with ``overrides``.

    Parameters
    ----------
    base : dict
        The sweep's parsed base problem.
    overrides : list of str
        ``path=value`` strings of its first point.
    method : str
        The sweep's method: only ``optimize`` compiles anything.

    Yields
    ------
    None
    """
    text = json.dumps({"base": base, "overrides": overrides}) if method == "optimize" else ""
    if not text or len(text) > MAX_ENV or ENV in os.environ:
        yield
        return
    os.environ[ENV] = text
    try:
        yield
    finally:
        os.environ.pop(ENV, None)


def _compile(text: str) -> None:
    """Fill :data:`CACHE` with the compiled NLP of every joint of the problem in ``text``."""
    from synth.certify.delays import delayed
    from synth.optimize.search import compile_joint
    from synth.spec.load import load_problem

    job = json.loads(text)
    if "sweep" in job:   # started before the driver loaded the sweep (synth.sweep.server.start_early)
        from synth.spec.sweep import load_sweep

        sweep = load_sweep(job["sweep"])
        job = {"base": sweep.base_raw, "overrides": sweep.overrides(sweep.points[0])}
    problem = load_problem(job["base"], job["overrides"])
    for joint in problem.joints or []:
        compile_joint(delayed(joint), CACHE)   # as synth.pipeline.solve_joint designs: against the extra delay


if os.environ.get(ENV):
    try:
        _compile(os.environ[ENV])
    except Exception:  # noqa: BLE001 - a failure here must not stop the forkserver: workers compile themselves
        CACHE.clear()
gcpause.resume()   # the forkserver's last import: its collector runs again, what it loaded frozen
