"""Sensitivity speed: the re-solves of :func:`synth.sensitivity.timed_analyse` against as many
cold solves of the same changed problems, in the same process; and the whole of ``solve`` with
the default uncertainty, margins and sensitivity (the goal: < 5 s cold per joint).

The re-solves are warm-started from the design's gains through the optimizer's quick warm path
(one IPOPT start, no coarse screen; the curve chained level to level) and skip what only the final design
needs (baselines, rule limits, the delay-model comparison, margins: ``solve_joint(...,
details=False)``); a cold solve is what ``solve --set <change> --no-simulate`` runs.

Two cores (synth/forked.py): the analysis run serially (``synth.forked.PARALLEL`` off) against the
same analysis shared with a forked child (forced to fork whatever the load), each in a fresh fork
of this process taken right after the solve (so both start from the same compiled problems and
remembered IPOPT points), alternated ``PAIRS`` times; medians of wall and of the analysing
process's CPU time, their ratio, and whether the values are equal.  Usage:
``python bench/bench_sensitivity.py [PROBLEM.yaml]`` (default problems/davinci_psm.yaml); writes
``bench/out/bench_sensitivity.txt``.
"""

from __future__ import annotations

import os
import pickle
import statistics
import sys
import time
from pathlib import Path
from typing import Any, Callable

ROOT = Path(__file__).resolve().parents[1]
OUT = Path(__file__).resolve().parent / "out" / "bench_sensitivity.txt"
PAIRS = 3


def _in_fork(fn: Callable[[], Any]) -> Any:
    """``fn()`` in a fresh fork of this process (this state, untouched by earlier runs), pickled back."""
    r, w = os.pipe()
    pid = os.fork()
    if pid == 0:  # pragma: no cover - child
        code = 1
        try:
            os.close(r)
            with os.fdopen(w, "wb") as f:
                f.write(pickle.dumps(fn()))
            code = 0
        finally:
            os._exit(code)
    os.close(w)
    with os.fdopen(r, "rb") as f:
        data = f.read()
    os.waitpid(pid, 0)
    return pickle.loads(data)


def _children_cpu() -> float:
    """CPU seconds of this process's finished children (a forked child is reaped by synth.forked)."""
    import resource

    u = resource.getrusage(resource.RUSAGE_CHILDREN)
    return u.ru_utime + u.ru_stime


def _two_cores(problem: Any, jr: Any) -> list[str]:
    """Serial against forked analysis, alternated in fresh forks; lines to print."""
    from synth import forked
    from synth.sensitivity import timed_analyse

    def analysis(parallel: bool) -> tuple[float, float, float, Any, Any]:
        forked.PARALLEL = parallel
        forked.idle_cpu = lambda: True   # measure the forked path whatever the load
        t, c, k = time.perf_counter(), time.process_time(), _children_cpu()
        a = timed_analyse(problem, jr)
        return time.perf_counter() - t, time.process_time() - c, _children_cpu() - k, a.sensitivity, a.curve

    runs: dict[bool, list[tuple[float, float, Any, Any]]] = {False: [], True: []}
    loads = [os.getloadavg()[0]]
    for _ in range(PAIRS):
        for parallel in (False, True):
            runs[parallel].append(_in_fork(lambda parallel=parallel: analysis(parallel)))
        loads.append(os.getloadavg()[0])
    ser = statistics.median(r[0] for r in runs[False])
    par = statistics.median(r[0] for r in runs[True])
    c_ser = statistics.median(r[1] for r in runs[False])
    c_par = statistics.median(r[1] for r in runs[True])
    c_kid = statistics.median(r[2] for r in runs[True])
    same = all(r[3:] == runs[False][0][3:] for r in runs[False] + runs[True])
    return [
        f"two cores (synth/forked.py): sensitivity serial {ser:.2f} s, shared with a forked child {par:.2f} s wall, "
        f"ratio {par / ser:.2f} (median of {PAIRS} alternated pairs; runs serial "
        f"{', '.join(f'{r[0]:.2f}' for r in runs[False])}, forked {', '.join(f'{r[0]:.2f}' for r in runs[True])}); "
        f"values equal to the serial run: {same}; load average {min(loads):.2f}–{max(loads):.2f} on {os.cpu_count()} "
        f"cores (another busy core makes the wall ratio ~1)",
        f"  the same by CPU time (what two idle cores would take): serial {c_ser:.2f} s; forked: this process "
        f"{c_par:.2f} s, the child {c_kid:.2f} s, the longer of the two {max(c_par, c_kid):.2f} s, ratio "
        f"{max(c_par, c_kid) / c_ser:.2f} (total CPU {c_par + c_kid:.2f} s: the fork's own cost)",
    ]


def main(argv: list[str] | None = None) -> int:
    """Print the wall time of solve, margins and the analysis, of as many cold solves, and their ratio.

    Parameters
    ----------
    argv : list of str, optional
        Optional problem file (``bench/run.py`` passes none).
    """
    from synth.certify.margins import design_margins
    from synth.pipeline import solve, solve_joint
    from synth.sensitivity import CURVE_UNCERTAINTY, Change, changed_joint, changes, timed_analyse
    from synth.spec.load import load_problem

    problem = load_problem(argv[0] if argv else ROOT / "problems" / "davinci_psm.yaml")
    t0, c0 = time.perf_counter(), time.process_time()
    jr = solve(problem, simulate=False).joints[0]          # includes the margins of the design
    t_solve, c_solve = time.perf_counter() - t0, time.process_time() - c0
    if not jr.verified:
        print("no verified design; nothing to analyse")
        return 1
    joint = problem.joints[0]
    t = time.perf_counter()
    design_margins(joint, jr.gains)
    t_margins = time.perf_counter() - t
    two_cores = _two_cores(problem, jr)
    from synth import forked

    forked.PARALLEL = False   # the warm-against-cold comparison is of the work: serial
    c0 = time.process_time()
    a = timed_analyse(problem, jr)
    c_sens = time.process_time() - c0
    jobs = [changed_joint(joint, c) for c in changes(joint, jr.gains.as_dict())]  # type: ignore[union-attr]
    jobs += [changed_joint(joint, Change("robot.uncertainty", joint.robot.uncertainty.model_copy(update={"damping": u})))
             for u in CURVE_UNCERTAINTY]
    t0, c0 = time.perf_counter(), time.process_time()
    for j in jobs:
        solve_joint(problem, j, "optimize", simulate=False)
    cold, c_cold = time.perf_counter() - t0, time.process_time() - c0
    lines = [
        f"{problem.name}: solve (default uncertainty, with margins) {t_solve:.2f} s, of which margins "
        f"{1e3 * t_margins:.1f} ms; sensitivity {a.solves} re-solves "
        f"(warm, serial) {a.seconds:.2f} s",
        f"the time of the sensitivity re-solves, compared with as many cold solves: {a.seconds:.2f} s against "
        f"{len(jobs)} cold solves {cold:.2f} s, ratio {a.seconds / cold:.2f} (process CPU: {c_sens:.2f} s against "
        f"{c_cold:.2f} s, ratio {c_sens / c_cold:.2f})",
        f"solve + margins + sensitivity: {t_solve + a.seconds:.2f} s per joint, {c_solve + c_sens:.2f} s process CPU "
        f"(goal < 5 s cold); load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores",
        *two_cores,
    ]
    text = "\n".join(lines)
    print(text)
    OUT.parent.mkdir(exist_ok=True)
    OUT.write_text(text + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
