"""Sweep throughput: points/s with 1 local worker on the shipped sweep, and 2 workers against 1
on a 12-point grid, start-up included, with the share of rows answered by warm starts and the per-point
time on the worker (median, warm and cold).

Baseline (same process, same points): :func:`synth.sweep.solve_point` called in a loop with one
warm cache and no warm starts — cold solves with nothing around them.  Goals: ≥ 5 points/s per
worker on the shipped sweep (problems/sweep_damping.yaml), and 2 workers ≥ 1.8× one on the
12-point grid, wall clock from :func:`run_sweep`'s call to its return (pool start included).

The 1-worker run also prints its start-up (the call to the first point's start on the worker: the
forkserver's imports and compiled problem), its share of the wall clock, the tail, the driver's
seconds in the store, and the split of a point on the worker (optimizer, certificate, loading the
problem — timed here, as the worker does it — and the rest), then ``cli.py sweep --workers 1``
end to end (figures included).  The 12-point grid runs each in a fresh interpreter, 1 and 2
workers in turn, :data:`REPEATS` pairs; the ratio is their median, also computed from the workers'
CPU seconds (start-up + the busiest worker's CPU + tail), which other work on the machine moves
least.  The start-up is split into the forkserver's CPU seconds (its interpreter, imports and the
first point's compiled NLP, read from ``/proc``) and the rest, and the Amdahl bound is printed: the
start-up and the tail are paid once with either worker count, so even a perfect split of the points
gives (S + W + T) / (S + W/2 + T), and 1.8x needs S + T <= W/8 (W: the 1-worker run's CPU seconds).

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
import statistics
import subprocess
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
SWEEP = ROOT / "problems" / "sweep_damping.yaml"
GRID = 12      # points of the 2-vs-1 grid (the shipped sweep's first)
REPEATS = 3    # 1-worker / 2-worker pairs of the grid; the ratio is their median


def _task(sweep: Any, p: Any) -> dict[str, Any]:
    """The task of point ``p`` as the driver sends it (no warm start)."""
    return {"base": sweep.base_raw, "overrides": sweep.overrides(p), "method": sweep.spec.method,
            "simulate": sweep.spec.simulate, "joints": list(sweep.joints)}


def _in_process(sweep: Any) -> tuple[float, float]:
    """(seconds to cold-solve every point of ``sweep`` here one after another, after one warm-up;
    median seconds of loading one point's problem from the parsed base, as the worker does)."""
    from synth.spec.load import load_problem
    from synth.sweep.worker import solve_point

    solve_point(_task(sweep, sweep.points[0]))   # imports and compiled problems out of the baseline
    loads = []
    for p in sweep.points:
        t = time.perf_counter()
        load_problem(sweep.base_raw, sweep.overrides(p))
        loads.append(time.perf_counter() - t)
    t = time.perf_counter()
    for p in sweep.points:
        assert solve_point(_task(sweep, p))[0]["status"]
    return time.perf_counter() - t, statistics.median(loads)


def _run(sweep: Any, workers: int) -> dict[str, Any]:
    """One sweep on ``workers`` local processes, timed from :func:`run_sweep`'s call to its return.

    Returns wall seconds, the outcome, the start-up (call to the first point's start on a worker),
    the tail (last point's end to the return), and the driver's seconds in the store (part files
    and the final compaction).
    """
    from synth.sweep.run import run_sweep
    from synth.sweep.store import Store

    spent = {"append": 0.0, "compact": 0.0}
    saved = {k: getattr(Store, k) for k in spent}

    def timed(name: str) -> Any:
        def call(self: Any, *a: Any, **kw: Any) -> Any:
            t = time.perf_counter()
            try:
                return saved[name](self, *a, **kw)
            finally:
                spent[name] += time.perf_counter() - t
        return call

    for k in spent:
        setattr(Store, k, timed(k))
    try:
        with tempfile.TemporaryDirectory() as tmp:
            t, clock = time.perf_counter(), time.time()
            out = run_sweep(sweep, Path(tmp), workers=workers)
            wall = time.perf_counter() - t
    finally:
        for k, f in saved.items():
            setattr(Store, k, f)
    df = out.frame
    per = df.groupby("point_key").agg(t=("time_s", "max"), at=("finished_at", "max"))
    at = per["at"].map(lambda v: v.timestamp())
    startup = float((at - per["t"]).min() - clock)
    return {"wall": wall, "out": out, "startup": startup, "tail": float(clock + wall - at.max()), **spent}


def _server_cpu() -> float:
    """CPU seconds the workers' forkserver has used so far (its interpreter, imports and compiled
    problem: the start-up that every local sweep waits for), NaN when there is none."""
    from multiprocessing import forkserver

    pid = getattr(forkserver._forkserver, "_forkserver_pid", None)
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
        return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")
    except (OSError, ValueError, IndexError, TypeError):
        return float("nan")


def _split(df: Any, load_s: float) -> dict[str, float]:
    """Median seconds per point on the worker: the whole point and its solve, certificate, load and the rest."""
    per = df.groupby("point_key").agg(total=("time_s", "max"), solve=("t_solve_s", "sum"), certify=("t_certify_s", "sum"))
    med = {k: float(per[k].median()) for k in per}
    return {**med, "load": load_s, "other": med["total"] - med["solve"] - med["certify"] - load_s}


def _same_synth() -> dict[str, str]:
    """The environment of a child process that imports the ``synth`` this one runs (an absolute path first)."""
    import synth

    root = str(Path(synth.__file__).resolve().parents[1])
    return {**os.environ, "PYTHONPATH": os.pathsep.join([root, os.environ.get("PYTHONPATH", "")]).rstrip(os.pathsep)}


def _grid_child(workers: int) -> dict[str, Any]:
    """The 12-point grid on ``workers`` processes in a fresh interpreter (start-up as the CLI pays it)."""
    with tempfile.TemporaryDirectory() as cwd:   # not ROOT: a forkserver puts its working folder first on sys.path
        proc = subprocess.run([sys.executable, str(Path(__file__).resolve()), "--grid", str(workers)], cwd=cwd,
                              capture_output=True, text=True, env=_same_synth())
    if proc.returncode != 0:
        raise SystemExit(f"the 12-point grid on {workers} workers failed:\n{proc.stderr[-3000:]}")
    return json.loads(proc.stdout.strip().splitlines()[-1])


def _grid(workers: int) -> dict[str, Any]:
    """Wall seconds, start-up and worker CPU seconds of the 12-point grid here (:func:`_grid_child`)."""
    from synth.spec.sweep import load_sweep

    sweep = load_sweep(SWEEP)
    r = _run(replace(sweep, points=sweep.points[:GRID]), workers)
    df = r["out"].frame
    # what an idle machine would show: start-up, then the busiest worker's CPU seconds, then the tail
    busiest = float(df.groupby("worker")["t_cpu_s"].sum().max())
    return {"wall": r["wall"], "startup": r["startup"], "cpu": float(df["t_cpu_s"].sum()),
            "cpu_bound": r["startup"] + busiest + r["tail"], "warm": float(r["out"].warm_share),
            "busiest": busiest, "tail": r["tail"], "server_cpu": _server_cpu(), "load": os.getloadavg()[0]}


def _cli(workers: int) -> float:
    """Wall seconds of ``python cli.py sweep problems/sweep_damping.yaml --workers N --json`` (figures included)."""
    code = "import sys; from synth.cli import main; sys.exit(main(sys.argv[1:]))"   # this process's synth
    with tempfile.TemporaryDirectory() as tmp:
        t = time.perf_counter()
        subprocess.run([sys.executable, "-c", code, "sweep", str(SWEEP), "--workers", str(workers), "--out", tmp,
                        "--json"], cwd=tmp, capture_output=True, check=True, env=_same_synth())
        return time.perf_counter() - t


def measure(repeats: int = REPEATS) -> dict[str, Any]:
    """Every figure of this benchmark for the ``synth`` on ``sys.path``, as a dict.

    Parameters
    ----------
    repeats : int
        1-worker / 2-worker pairs of the 12-point grid, each run in a fresh interpreter.

    Returns
    -------
    dict
        ``points``, ``baseline_pps`` (in-process cold solves), ``one_pps``, ``one_warm_share``,
        ``one_verified``, ``point_times``, ``split`` (median seconds per point: total, solve, certify,
        load, other), ``startup_s``, ``startup_share``, ``tail_s``, ``store_s``, ``cpu_per_point``,
        ``cli_s``, the grid pairs (``grid``: wall, start-up and CPU of each run) with
        ``ratio_2_vs_1`` (median of the pairs) and ``ratio_cpu_bound`` (the same from start-up plus
        the busiest worker's CPU seconds plus the tail), ``ratio_server_running`` (pairs in this
        process, its forkserver already started), and the load averages around each part.
    """
    import synth
    from synth.spec.sweep import load_sweep

    sweep = load_sweep(SWEEP)
    n = len(sweep.points)
    out: dict[str, Any] = {"synth": str(Path(synth.__file__).parent), "points": n, "load_start": os.getloadavg()[0]}
    base, load_s = _in_process(sweep)
    out["baseline_pps"] = n / base
    r = _run(sweep, 1)
    res, df = r["out"], r["out"].frame
    out |= {"one_pps": n / r["wall"], "one_warm_share": res.warm_share, "load_one": os.getloadavg()[0],
            "one_verified": f"{int(df['status'].isin(['optimal', 'optimal_inaccurate']).sum())}/{len(df)}",
            "point_times": res.point_times, "split": _split(df, load_s), "startup_s": r["startup"],
            "startup_share": r["startup"] / r["wall"], "tail_s": r["tail"], "wall_one": r["wall"],
            "server_cpu": _server_cpu(),
            "store_s": {"append": r["append"], "compact": r["compact"]},
            # process CPU seconds per point on the worker: the figure least moved by other work on the machine
            "cpu_per_point": float(df.groupby("point_key")["t_cpu_s"].max().median())}
    out["cli_s"] = _cli(1)
    grid = replace(sweep, points=sweep.points[:GRID])
    here = [(_run(grid, 1)["wall"], _run(grid, 2)["wall"]) for _ in range(repeats)]   # this process's server
    out["ratio_server_running"] = statistics.median(a / b for a, b in here)
    out["grid_server_running"] = here
    pairs = []
    for _ in range(repeats):
        one, two = _grid_child(1), _grid_child(2)
        pairs.append({"one": one, "two": two, "ratio": one["wall"] / two["wall"],
                      "ratio_cpu": one["cpu_bound"] / two["cpu_bound"]})
    # Amdahl: the start-up and the tail are paid once either way, only the workers' CPU divides by two
    s, w, tail = (statistics.median(p["one"][k] for p in pairs) for k in ("startup", "busiest", "tail"))
    out["ratio_best"] = (s + w + tail) / (s + w / 2 + tail)
    out["overhead_for_goal"] = w / 8    # (s + w + t) / (s + w/2 + t) >= 1.8  <=>  s + t <= w / 8
    out |= {"grid": pairs, "ratio_2_vs_1": statistics.median(p["ratio"] for p in pairs),
            "ratio_cpu_bound": statistics.median(p["ratio_cpu"] for p in pairs),
            "grid_1_pps": GRID / statistics.median(p["one"]["wall"] for p in pairs),
            "grid_2_pps": GRID / statistics.median(p["two"]["wall"] for p in pairs),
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
    if "startup_s" in m:
        st = m["store_s"]
        print(f"    start-up (call to the first point's start on the worker) {m['startup_s']:.2f} s = "
              f"{100 * m['startup_share']:.0f}% of {m['wall_one']:.2f} s, of which the forkserver's CPU (interpreter, "
              f"imports, the first point's NLP) {m.get('server_cpu', float('nan')):.2f} s; tail (last point's end to "
              f"the return) {m['tail_s']:.2f} s; the driver's store: part files {st['append']:.3f} s, compaction "
              f"{st['compact']:.3f} s")
    if pt:
        print(f"    per point on the worker: median {pt['median']:.3f} s, max {pt['max']:.3f} s; warm "
              f"{pt.get('warm_median', float('nan')):.3f} s ({pt['warm_points']} points), cold "
              f"{pt.get('cold_median', float('nan')):.3f} s ({pt['cold_points']} points)")
    if "split" in m:
        sp = m["split"]
        print(f"    split of a point (medians): solve {sp['solve'] * 1e3:.0f} ms, certify {sp['certify'] * 1e3:.1f} ms, "
              f"load {sp['load'] * 1e3:.2f} ms, other (verdict, objective, row) {sp['other'] * 1e3:.1f} ms "
              f"of {sp['total'] * 1e3:.0f} ms")
    if "cpu_per_point" in m:
        print(f"    CPU per point on the worker: median {m['cpu_per_point']:.3f} s = {1 / m['cpu_per_point']:.2f} "
              "points per CPU-second")
    if "cli_s" in m:
        print(f"  cli.py sweep --workers 1 (fresh process, figures and table included): {m['cli_s']:.2f} s = "
              f"{m['points'] / m['cli_s']:.2f} points/s")
    if "grid" in m:
        pairs = "; ".join(f"{p['one']['wall']:.2f}/{p['two']['wall']:.2f} s = {p['ratio']:.2f}x (start-up "
                          f"{p['one']['startup']:.2f}/{p['two']['startup']:.2f} s, worker CPU {p['one']['cpu']:.2f}/"
                          f"{p['two']['cpu']:.2f} s, load {p['two']['load']:.2f})" for p in m["grid"])
        print(f"  12-point grid, each run in a fresh interpreter (start-up included), 1/2 workers: {pairs}")
        print(f"    median: 1 worker {m['grid_1_pps']:.2f} points/s, 2 workers {m['grid_2_pps']:.2f} points/s; "
              f"2-vs-1 {m['ratio_2_vs_1']:.2f}x over {len(m['grid'])} pairs (goal >= 1.8x); from the workers' CPU "
              f"seconds (start-up + busiest worker's CPU + tail: what an idle machine would show) "
              f"{m['ratio_cpu_bound']:.2f}x")
        if "ratio_best" in m:
            cpu = statistics.median(p["one"]["server_cpu"] for p in m["grid"])
            print(f"    bound: with the 1-worker run's start-up, CPU and tail (medians; forkserver CPU {cpu:.2f} s) a "
                  f"perfect split of the points gives {m['ratio_best']:.2f}x; 1.8x needs start-up + tail <= "
                  f"{m['overhead_for_goal']:.2f} s (the busiest CPU / 8)")
    if "ratio_server_running" in m:
        walls = ", ".join(f"{a:.2f}/{b:.2f} s" for a, b in m["grid_server_running"])
        print(f"  12-point grid in this process after the runs above (the forkserver already running, its problem "
              f"compiled: the pool's start only, as this benchmark measured before), 1/2 workers: {walls}; median "
              f"2-vs-1 {m['ratio_server_running']:.2f}x")
    if "grid" not in m:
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
    ap.add_argument("--grid", type=int, metavar="WORKERS", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.grid:
        print(json.dumps(_grid(args.grid)))
    elif args.measure:
        print(json.dumps(measure()))
    else:
        main(args.against, args.rounds)
