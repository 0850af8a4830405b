"""Sweep throughput on a local Dask cluster: ≥ 500 cheap points on a scheduler and 2 worker
processes on 127.0.0.1.

The points are ``method: paper-rules``, ``simulate: false`` over a grid of the dampings and
masses of problems/davinci_psm.yaml (a full solve with its certificate each).  Baseline in the
same process: the same points solved one after another here (:func:`synth.sweep.solve_point`,
one warm cache).  Prints points/s of both, their ratio, the cluster's start-up, and the share of
rows answered by a warm start (0 for paper-rules: warm starts are for the optimizer); then the
shipped optimizer sweep (problems/sweep_damping.yaml, 25 points) on the same cluster, with its
throughput and warm share.
"""

from __future__ import annotations

import os
import tempfile
import time
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]
PSM = ROOT / "problems" / "davinci_psm.yaml"
GRID = {"robot.master.damping": [0.6, 0.8, 1.0, 1.5, 2.0, 3.0],
        "robot.slave.damping": [0.8, 1.2, 1.8, 2.4, 3.6, 4.8],
        "robot.master.mass": [0.15, 0.2, 0.3, 0.4],
        "robot.slave.mass": [0.5, 0.71, 1.0, 1.4]}   # 6 · 6 · 4 · 4 = 576 points


def _in_process(sweep, n: int) -> float:
    """Seconds to solve the first ``n`` points here, one after another."""
    from synth.sweep.worker import solve_point

    t = time.perf_counter()
    for p in sweep.points[:n]:
        solve_point({"base": sweep.base_raw, "overrides": sweep.overrides(p), "method": sweep.spec.method,
                     "simulate": False, "joints": list(sweep.joints)})
    return time.perf_counter() - t


def main() -> None:
    import distributed

    from synth.spec.sweep import load_sweep
    from synth.sweep.run import run_sweep

    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "dask_bench.yaml"
        path.write_text(yaml.safe_dump({"name": "dask_bench", "base": str(PSM), "method": "paper-rules",
                                        "simulate": False, "grid": GRID}, sort_keys=False), encoding="utf-8")
        sweep = load_sweep(path)
        n = len(sweep.points)
        print(f"{n} points (paper-rules, no simulation); load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores")
        _in_process(sweep, 3)  # imports and first-call costs out of the baseline
        k = 100
        base = _in_process(sweep, k)
        print(f"in-process baseline: {k / base:.2f} points/s ({base / k * 1e3:.1f} ms/point over {k} points)")
        t = time.perf_counter()
        with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                                      dashboard_address=None, silence_logs=40) as cluster:
            t_up = time.perf_counter() - t
            t = time.perf_counter()
            out = run_sweep(sweep, Path(tmp) / "out", scheduler=cluster.scheduler_address)
            wall = time.perf_counter() - t
            # the optimizer's warm starts on the same cluster: the shipped 25-point damping sweep
            shipped = load_sweep(ROOT / "problems" / "sweep_damping.yaml")
            t = time.perf_counter()
            opt = run_sweep(shipped, Path(tmp) / "opt", scheduler=cluster.scheduler_address)
            w_opt = time.perf_counter() - t
        df = out.frame
        ok = int(df["status"].isin(["optimal", "optimal_inaccurate"]).sum())
        print(f"cluster start-up (scheduler + 2 workers): {t_up:.2f} s")
        print(f"Dask, 2 workers: {n} points in {wall:.2f} s = {n / wall:.2f} points/s "
              f"({out.points_per_s:.2f} points/s by the sweep's own clock); {ok}/{len(df)} rows verified; "
              f"mean time_s on the workers {df['time_s'].mean() * 1e3:.1f} ms")
        print(f"ratio Dask (2 workers) / in-process: {n / wall / (k / base):.2f}x; warm share {out.warm_share:.2f}")
        pt = opt.point_times
        print(f"Dask, 2 workers, optimizer ({shipped.name}, {len(shipped.points)} points, after the sweep above): "
              f"{len(shipped.points) / w_opt:.2f} points/s, warm share {opt.warm_share:.2f}, median "
              f"{pt.get('median', float('nan')):.3f} s per point on the workers")
        print(f"load average after: {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
