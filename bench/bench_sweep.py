"""Sweep throughput: points/s with 1 local worker on the shipped sweep, and 2 workers against 1
on a 12-point grid, start-up included, with the share of rows answered by warm starts and the per-point
time on the worker (median, warm and cold).

Baseline (same process, same points): :func:`synth.sweep.solve_point` called in a loop with one
warm cache and no warm starts — cold solves with nothing around them.  Goals: ≥ 5 points/s per
worker on the shipped sweep (problems/sweep_damping.yaml), and 2 workers ≥ 1.8× one on the
12-point grid, wall clock from :func:`run_sweep`'s call to its return (pool start included).
"""

from __future__ import annotations

import os
import tempfile
import time
from dataclasses import replace
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SWEEP = ROOT / "problems" / "sweep_damping.yaml"


def _in_process(sweep) -> float:
    """Seconds to cold-solve every point of ``sweep`` here, one after another (after one warm-up)."""
    from synth.sweep.worker import solve_point

    def task(p):
        return {"base": sweep.base_raw, "overrides": sweep.overrides(p), "method": sweep.spec.method,
                "simulate": sweep.spec.simulate, "joints": list(sweep.joints)}

    solve_point(task(sweep.points[0]))   # imports and compiled problems out of the baseline
    t = time.perf_counter()
    for p in sweep.points:
        assert solve_point(task(p))[0]["status"]
    return time.perf_counter() - t


def _run(sweep, workers: int) -> tuple[float, float, object]:
    """(wall seconds incl. start-up, warm share, outcome) of a sweep on ``workers`` local processes."""
    from synth.sweep.run import run_sweep

    with tempfile.TemporaryDirectory() as tmp:
        t = time.perf_counter()
        out = run_sweep(sweep, Path(tmp), workers=workers)
        return time.perf_counter() - t, out.warm_share, out


def main() -> None:
    from synth.spec.sweep import load_sweep

    sweep = load_sweep(SWEEP)
    n = len(sweep.points)
    print(f"sweep {sweep.name}: {n} points, method {sweep.spec.method}; load average {os.getloadavg()[0]:.2f} "
          f"on {os.cpu_count()} cores (other work on the machine makes wall-clock figures pessimistic)")
    base = _in_process(sweep)
    print(f"in-process baseline (cold solves): {n / base:.2f} points/s ({base / n:.3f} s/point)")
    wall, share, out = _run(sweep, 1)
    df = out.frame
    print(f"1 worker, shipped sweep: {n / wall:.2f} points/s incl. start-up (goal >= 5), warm share {share:.2f}, "
          f"{int(df['status'].isin(['optimal', 'optimal_inaccurate']).sum())}/{len(df)} rows verified; "
          f"ratio to the in-process baseline {n / wall / (n / base):.2f}x")
    pt = out.point_times
    if pt:
        print(f"  per point on the worker: median {pt['median']:.3f} s, max {pt['max']:.3f} s; warm "
              f"{pt.get('warm_median', float('nan')):.3f} s ({pt['warm_points']} points), cold "
              f"{pt.get('cold_median', float('nan')):.3f} s ({pt['cold_points']} points)")

    grid = replace(sweep, points=sweep.points[:12])
    w1, s1, _ = _run(grid, 1)
    w2, s2, _ = _run(grid, 2)
    print(f"12-point grid, start-up included: 1 worker {12 / w1:.2f} points/s, 2 workers {12 / w2:.2f} points/s "
          f"= {w1 / w2:.2f}x (goal >= 1.8x); warm share {s1:.2f} / {s2:.2f}")
    print(f"load average after: {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
