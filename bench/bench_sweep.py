"""Sweep throughput: points/s with 1 local worker on the shipped sweep, and 2 workers against 1
on a 12-point grid, start-up included, with the share of rows answered by warm starts and the per-point
time on the worker (median, warm and cold).

Baseline (same process, same points): :func:`synth.sweep.solve_point` called in a loop with one
warm cache and no warm starts — cold solves with nothing around them.  Goals: ≥ 5 points/s per
worker on the shipped sweep (problems/sweep_damping.yaml), and 2 workers ≥ 1.8× one on the
12-point grid, wall clock from :func:`run_sweep`'s call to its return (pool start included).

``python bench/bench_sweep.py --against REV`` also measures the synth of git revision ``REV``
(``git archive`` into a temporary folder) in the same run, the two versions one after the other,
each in its own process (``PYTHONPATH``, so its local workers import it too), and prints the
ratios after/before.  The load average is printed with every figure: other work on the machine
makes the wall-clock figures pessimistic, the 2-vs-1 ratio most of all.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
SWEEP = ROOT / "problems" / "sweep_damping.yaml"


def _in_process(sweep: Any) -> float:
    """Seconds to cold-solve every point of ``sweep`` here, one after another (after one warm-up)."""
    from synth.sweep.worker import solve_point

    def task(p: Any) -> dict[str, Any]:
        return {"base": sweep.base_raw, "overrides": sweep.overrides(p), "method": sweep.spec.method,
                "simulate": sweep.spec.simulate, "joints": list(sweep.joints)}

    solve_point(task(sweep.points[0]))   # imports and compiled problems out of the baseline
    t = time.perf_counter()
    for p in sweep.points:
        assert solve_point(task(p))[0]["status"]
    return time.perf_counter() - t


def _run(sweep: Any, workers: int) -> tuple[float, float, Any]:
    """(wall seconds incl. start-up, warm share, outcome) of a sweep on ``workers`` local processes."""
    from synth.sweep.run import run_sweep

    with tempfile.TemporaryDirectory() as tmp:
        t = time.perf_counter()
        out = run_sweep(sweep, Path(tmp), workers=workers)
        return time.perf_counter() - t, out.warm_share, out


def measure() -> dict[str, Any]:
    """Every figure of this benchmark for the ``synth`` on ``sys.path``, as a dict.

    Returns
    -------
    dict
        ``points``, ``baseline_pps`` (in-process cold solves), ``one_pps``, ``one_warm_share``,
        ``one_verified``, ``point_times``, ``grid_1_pps``, ``grid_2_pps``, ``ratio_2_vs_1``, the
        warm shares of the grid runs, and the load averages around each part.
    """
    import synth
    from synth.spec.sweep import load_sweep

    sweep = load_sweep(SWEEP)
    n = len(sweep.points)
    out: dict[str, Any] = {"synth": str(Path(synth.__file__).parent), "points": n, "load_start": os.getloadavg()[0]}
    base = _in_process(sweep)
    out["baseline_pps"] = n / base
    wall, share, res = _run(sweep, 1)
    df = res.frame
    out |= {"one_pps": n / wall, "one_warm_share": share, "load_one": os.getloadavg()[0],
            "one_verified": f"{int(df['status'].isin(['optimal', 'optimal_inaccurate']).sum())}/{len(df)}",
            "point_times": res.point_times,
            # process CPU seconds per point on the worker: the figure least moved by other work on the machine
            "cpu_per_point": float(df.groupby("point_key")["t_cpu_s"].max().median())}
    grid = replace(sweep, points=sweep.points[:12])
    w1, s1, _ = _run(grid, 1)
    w2, s2, _ = _run(grid, 2)
    out |= {"grid_1_pps": 12 / w1, "grid_2_pps": 12 / w2, "ratio_2_vs_1": w1 / w2, "grid_warm_share": [s1, s2],
            "load_end": os.getloadavg()[0]}
    return out


def _print(label: str, m: dict[str, Any]) -> None:
    pt = m.get("point_times") or {}
    print(f"[{label}] synth from {m['synth']}; sweep {SWEEP.name}: {m['points']} points; load average "
          f"{m['load_start']:.2f} / {m['load_one']:.2f} / {m['load_end']:.2f} (start / after 1 worker / end) "
          f"on {os.cpu_count()} cores")
    print(f"  in-process baseline (cold solves): {m['baseline_pps']:.2f} points/s")
    print(f"  1 worker, shipped sweep: {m['one_pps']:.2f} points/s incl. start-up (goal >= 5), warm share "
          f"{m['one_warm_share']:.2f}, {m['one_verified']} rows verified; ratio to the in-process baseline "
          f"{m['one_pps'] / m['baseline_pps']:.2f}x")
    if pt:
        print(f"    per point on the worker: median {pt['median']:.3f} s, max {pt['max']:.3f} s; warm "
              f"{pt.get('warm_median', float('nan')):.3f} s ({pt['warm_points']} points), cold "
              f"{pt.get('cold_median', float('nan')):.3f} s ({pt['cold_points']} points)")
    if "cpu_per_point" in m:
        print(f"    CPU per point on the worker: median {m['cpu_per_point']:.3f} s = {1 / m['cpu_per_point']:.2f} "
              "points per CPU-second")
    s1, s2 = m["grid_warm_share"]
    print(f"  12-point grid, start-up included: 1 worker {m['grid_1_pps']:.2f} points/s, 2 workers "
          f"{m['grid_2_pps']:.2f} points/s = {m['ratio_2_vs_1']:.2f}x (goal >= 1.8x); warm share {s1:.2f} / {s2:.2f}")


def _child(code_root: Path) -> dict[str, Any]:
    """:func:`measure` in a fresh process importing synth from ``code_root``."""
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(code_root), os.environ.get("PYTHONPATH", "")]).rstrip(os.pathsep)}
    with tempfile.TemporaryDirectory() as cwd:   # not ROOT: a forkserver puts its working folder first on sys.path
        proc = subprocess.run([sys.executable, str(Path(__file__).resolve()), "--measure"], cwd=cwd, env=env,
                              capture_output=True, text=True)
    if proc.returncode != 0:
        raise SystemExit(f"the measurement of the synth in {code_root} failed:\n{proc.stderr[-3000:]}")
    return json.loads(proc.stdout.strip().splitlines()[-1])


def main(against: str | None = None, rounds: int = 1) -> None:
    """Print the figures of this checkout's synth; with ``against``, also those of git revision
    ``against``, the two measured one after the other in the same run (``rounds`` times, before
    first), and the ratios after/before of each round.

    Parameters
    ----------
    against : str, optional
        A git revision of this repository (e.g. ``HEAD~3``, a branch or a commit).
    rounds : int
        Before/after pairs measured with ``against``.
    """
    if against is None:
        _print("this checkout", measure())
        return
    import synth

    here = Path(synth.__file__).resolve().parents[1]
    with tempfile.TemporaryDirectory() as tmp:
        archive = subprocess.run(["git", "-C", str(ROOT), "archive", against, "synth"], capture_output=True, check=True)
        subprocess.run(["tar", "-x", "-C", tmp], input=archive.stdout, check=True)
        for i in range(rounds):
            before = _child(Path(tmp))
            after = _child(here)
            _print(f"round {i + 1}, before: {against}", before)
            _print(f"round {i + 1}, after: this checkout", after)
            cpu = (f", CPU per point {before['cpu_per_point'] / after['cpu_per_point']:.2f}x fewer"
                   if "cpu_per_point" in before and "cpu_per_point" in after else "")
            print(f"round {i + 1}, after/before: 1 worker points/s {after['one_pps'] / before['one_pps']:.2f}x{cpu}, "
                  f"in-process {after['baseline_pps'] / before['baseline_pps']:.2f}x, 12-point grid 2 workers "
                  f"{after['grid_2_pps'] / before['grid_2_pps']:.2f}x; 2-vs-1 ratio {before['ratio_2_vs_1']:.2f}x -> "
                  f"{after['ratio_2_vs_1']:.2f}x", flush=True)


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--against", metavar="REV", help="also measure the synth of this git revision, in the same run")
    ap.add_argument("--rounds", type=int, default=1, help="before/after pairs with --against (default 1)")
    ap.add_argument("--measure", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.measure:
        print(json.dumps(measure()))
    else:
        main(args.against, args.rounds)
