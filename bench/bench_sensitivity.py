"""Sensitivity speed: the re-solves of :func:`synth.sensitivity.timed_analyse` against as many
cold solves of the same changed problems, in the same process; and the whole of ``solve`` with
the default uncertainty, margins and sensitivity (the goal: < 5 s cold per joint).

The re-solves are warm-started from the design's gains through the optimizer's quick warm path
(one IPOPT start, no coarse screen; the curve chained level to level) and skip what only the final design
needs (baselines, rule limits, the delay-model comparison, margins: ``solve_joint(...,
details=False)``); a cold solve is what ``solve --set <change> --no-simulate`` runs.  Usage:
``python bench/bench_sensitivity.py [PROBLEM.yaml]`` (default problems/davinci_psm.yaml); writes
``bench/out/bench_sensitivity.txt``.
"""

from __future__ import annotations

import os
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
OUT = Path(__file__).resolve().parent / "out" / "bench_sensitivity.txt"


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
        f"(warm) {a.seconds:.2f} s",
        f"the time of the sensitivity re-solves, compared with as many cold solves: {a.seconds:.2f} s against "
        f"{len(jobs)} cold solves {cold:.2f} s, ratio {a.seconds / cold:.2f} (process CPU: {c_sens:.2f} s against "
        f"{c_cold:.2f} s, ratio {c_sens / c_cold:.2f})",
        f"solve + margins + sensitivity: {t_solve + a.seconds:.2f} s per joint, {c_solve + c_sens:.2f} s process CPU "
        f"(goal < 5 s cold); load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores",
    ]
    text = "\n".join(lines)
    print(text)
    OUT.parent.mkdir(exist_ok=True)
    OUT.write_text(text + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
