"""Batch solves over robot parameters: local processes or a Dask cluster, Parquet output.

See docs/architecture.md.  The names below are imported on first use, so that
:mod:`synth.sweep.server` can start the workers' forkserver before anything heavy is imported.
"""

from __future__ import annotations

from importlib import import_module
from typing import Any

__all__ = ["SweepOutcome", "run_sweep", "solve_point"]

_HOME = {"SweepOutcome": "synth.sweep.outcome", "run_sweep": "synth.sweep.run", "solve_point": "synth.sweep.worker"}


def __getattr__(name: str) -> Any:
    """``synth.sweep.run_sweep`` and the other public names, imported when first asked for.

    Parameters
    ----------
    name : str
        One of :data:`__all__`.
    """
    if name in _HOME:
        return getattr(import_module(_HOME[name]), name)
    raise AttributeError(f"module 'synth.sweep' has no attribute {name!r}")
