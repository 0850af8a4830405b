"""The end-of-sweep summary: the JSON object of ``synth sweep --json`` (the table: :mod:`synth.console`).

Over the verified rows of each joint (status ``optimal`` or ``optimal_inaccurate``): how many,
the spread (min / median / max) of the inertia cancellation ``m_s_ff / m_s`` and of the
objective, and the swept inputs of the most inertia cancelled.
"""

from __future__ import annotations

from typing import Any

from synth.files import jsonable
from synth.sweep.outcome import OK, SweepOutcome

__all__ = ["summary"]


def summary(outcome: SweepOutcome) -> dict[str, Any]:
    """The JSON summary of a sweep (``--json``).

    Parameters
    ----------
    outcome : SweepOutcome
        A finished (or interrupted) sweep.

    Returns
    -------
    dict
        ``sweep, base, method, points, rows, complete, computed, reused, dropped_stale_rows,
        by_status, joints, elapsed_s, points_per_s, warm_share, point_time_s, where, interrupted, parquet, figures``
        (``warm_share``: the share of this run's rows answered by a warm start; ``point_time_s``: the
        per-point wall time on the worker, :attr:`~synth.sweep.outcome.SweepOutcome.point_times`);
        JSON-ready (non-finite values are None).
    """
    df = outcome.frame
    by_status = {str(k): int(v) for k, v in df["status"].value_counts().items()} if len(df) else {}
    joints: dict[str, Any] = {}
    for name in outcome.sweep.joints:
        sub = df[df["joint"] == name] if len(df) else df
        ok = sub[sub["status"].isin(list(OK))] if len(sub) else sub
        entry: dict[str, Any] = {"rows": int(len(sub)), "verified": int(len(ok))}
        for col in ("inertia_cancellation", "objective"):
            vals = ok[col].dropna() if len(ok) else ok
            entry[col] = ({"min": float(vals.min()), "median": float(vals.median()), "max": float(vals.max())}
                          if len(vals) else None)
        if len(ok) and ok["inertia_cancellation"].notna().any():
            best = ok.loc[ok["inertia_cancellation"].idxmax()]
            entry["best_inertia_cancellation_at"] = {c: jsonable(best[c]) for c in outcome.sweep.input_columns}
        joints[name] = entry
    return {"sweep": outcome.sweep.name, "base": str(outcome.sweep.base_path), "method": outcome.sweep.spec.method,
            "points": len(outcome.sweep.points), "rows": int(len(df)),
            "complete": int(df["point_key"].nunique()) == len(outcome.sweep.points) if len(df) else False,
            "computed": outcome.computed, "reused": outcome.reused, "dropped_stale_rows": outcome.dropped,
            "by_status": by_status, "joints": joints, "elapsed_s": round(outcome.elapsed_s, 3),
            "points_per_s": jsonable(outcome.points_per_s), "warm_share": jsonable(outcome.warm_share),
            "point_time_s": jsonable(outcome.point_times), "where": outcome.where,
            "interrupted": outcome.interrupted, "parquet": str(outcome.parquet),
            "figures": [str(p) for p in outcome.figures]}
