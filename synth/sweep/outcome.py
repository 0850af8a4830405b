"""The record of one sweep run (:class:`SweepOutcome`), shared by the driver, summary and figures.

It depends on nothing else in :mod:`synth.sweep`, so :mod:`synth.sweep.summary` and
:mod:`synth.sweep.figures` read outcomes without importing the driver.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from synth.spec.sweep import Sweep

__all__ = ["OK", "SweepOutcome"]

OK = ("optimal", "optimal_inaccurate")
"""Row statuses of a verified design."""


@dataclass(frozen=True)
class SweepOutcome:
    """What :func:`synth.sweep.run.run_sweep` did.

    Attributes
    ----------
    sweep : Sweep
        The sweep that was run.
    frame : pandas.DataFrame
        The compacted table (every saved row of the sweep's points).
    parquet : Path
        The compacted table's file.
    computed, reused : int
        Points solved in this run, and points kept from an earlier run (``--resume``).
    elapsed_s : float
        Wall-clock time of this run's solving.
    interrupted : bool
        True when Ctrl-C or SIGTERM stopped the run (finished points are saved).
    where : str
        Where the points ran.
    dropped : int
        Saved rows of points no longer in the sweep (``--resume``).
    figures : list of Path
        Summary figures drawn for this outcome (none until :func:`synth.sweep.figures.with_figures`).
    run_id : str
        This run's id (the ``run_id`` of the rows it computed).
    """

    sweep: Sweep
    frame: Any
    parquet: Path
    computed: int
    reused: int
    elapsed_s: float
    interrupted: bool
    where: str
    dropped: int = 0
    figures: list[Path] = field(default_factory=list)
    run_id: str = ""

    @property
    def points_per_s(self) -> float:
        """Points solved per second of this run (NaN when none were solved)."""
        return self.computed / self.elapsed_s if self.elapsed_s > 0 and self.computed else math.nan

    @property
    def warm_share(self) -> float:
        """Share of this run's rows answered by a warm start (NaN when it computed none)."""
        df = self.frame
        if not len(df) or "run_id" not in df or "warm_start" not in df:
            return math.nan
        mine = df[df["run_id"] == self.run_id]
        return float(mine["warm_start"].astype(bool).mean()) if len(mine) else math.nan

    @property
    def point_times(self) -> dict[str, float | int]:
        """Wall seconds per point of this run on its worker (column ``time_s``): ``median`` and
        ``max`` over all points, and the median over the points answered warm (every row by a
        warm start) and cold, with their counts; empty when it computed none."""
        df = self.frame
        if not len(df) or "run_id" not in df or "time_s" not in df:
            return {}
        mine = df[df["run_id"] == self.run_id]
        if not len(mine):
            return {}
        warm = mine["warm_start"].astype(bool) if "warm_start" in mine else mine["time_s"] != mine["time_s"]
        per = mine.assign(_warm=warm).groupby("point_key").agg(t=("time_s", "max"), warm=("_warm", "all"))
        per = per[per["t"].notna()]
        if not len(per):
            return {}
        out: dict[str, float | int] = {"median": float(per["t"].median()), "max": float(per["t"].max()),
                                       "warm_points": int(per["warm"].sum()), "cold_points": int((~per["warm"]).sum())}
        if per["warm"].any():
            out["warm_median"] = float(per.loc[per["warm"], "t"].median())
        if (~per["warm"]).any():
            out["cold_median"] = float(per.loc[~per["warm"], "t"].median())
        return out
