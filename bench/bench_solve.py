"""Benchmark: one joint's synthesis (optimize + certify) against a brute-force grid search.

For each joint of the shipped problems: the time of :func:`synth.optimize.optimize_joint` plus
the independent certificate of its answer, cold (compiled problems built in the call) and warm
(reusing them, as a sweep does), against :func:`synth.optimize.brute_force` — every point of a
(k, w0, m_s_ff) grid checked by the same checker — run in the same process.  The brute force is
run in its "ordered" form (candidates certified in increasing objective until the first passes,
the same answer as checking all of them); for two problems the exhaustive form (every candidate
certified) is timed as well.  Prints times, objectives and ratios; asserts nothing.

Also the continuous 4-gain problem of bench/bench_profile.py (k, w0, m_s_ff, b_s_ff free; its
brute force on a coarser :data:`GRID4`, four gains being 16²·40² points on the usual grid), and for
each joint the warm-started solve (``start=`` the cold design, as a sweep's neighbour gives it).
The final check of every answer is :func:`synth.certify.joint.certify_design` (the exact
sampled-data certificate for a sampled controller).

Goals (issues "sampled certificate" and "speed"): under 2 s cold per joint, at least 20× (speed:
60×) faster than the brute force at equal or better objective; warm ≤ 0.15 s.
"""

from __future__ import annotations

import statistics
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
GRID = (16, 40)          # points per log gain (k, w0), per linear gain (m_s_ff)
EXHAUSTIVE = {"paper_example", "davinci_psm"}
LADDER = ((16, 40), (24, 80), (32, 160))
GRID4 = (8, 12)          # the 4-gain problem: 8 x 8 x 12 x 12 points


def _time_optimize(joint, cache, start=None) -> tuple[float, object]:
    from synth.certify.joint import certify_design
    from synth.model.twoport import plants
    from synth.optimize.search import optimize_joint

    t0 = time.perf_counter()
    out = optimize_joint(joint, cache=cache, start=start)
    if out.gains is not None:
        assert certify_design(plants(joint), out.gains, joint.controller).absolutely_stable
    return time.perf_counter() - t0, out


def main() -> None:
    from bench_profile import FOUR_GAIN
    from synth.optimize.brute_force import brute_force
    from synth.spec.load import load_problem

    rows = []
    print(f"{'joint':<28} {'1st s':>6} {'cold s':>7} {'warm s':>7} {'start s':>7} {'J opt':>9} {'brute s':>8} {'J brute':>9} "
          f"{'calls':>6} {'x cold':>7} {'x warm':>7} {'J ratio':>8}")
    problems = [(name, load_problem(ROOT / "problems" / f"{name}.yaml"), GRID)
                for name in ("davinci_psm", "paper_example", "davinci_psm_3dof")]
    problems.append(("four_gain_continuous", load_problem(FOUR_GAIN), GRID4))
    for name, problem, grid in problems:
        for joint in problem.joints or []:
            colds = [_time_optimize(joint, {}) for _ in range(3)]
            cold, out = statistics.median(t for t, _ in colds), colds[0][1]
            cache: dict = {}
            _time_optimize(joint, cache)
            warm = statistics.median(_time_optimize(joint, cache)[0] for _ in range(3))
            started = [_time_optimize(joint, cache, start=out.gains) for _ in range(3)]
            t_start = statistics.median(t for t, _ in started)
            ref = brute_force(joint, *grid, ordered=True)
            label = f"{name}/{joint.name}" if len(problem.joints or []) > 1 else name
            print(f"{label:<28} {colds[0][0]:6.3f} {cold:7.3f} {warm:7.3f} {t_start:7.3f} {out.objective:9.5f} {ref.seconds:8.2f} "
                  f"{ref.objective:9.5f} {ref.certified_calls:6d} {ref.seconds / cold:6.1f}x {ref.seconds / warm:6.1f}x "
                  f"{out.objective / ref.objective:8.4f}", flush=True)
            j_start = started[-1][1].objective
            if not j_start <= out.objective * (1 + 1e-6):
                print(f"  warm-started J = {j_start:.6f} is worse than the cold J", flush=True)
            rows.append((label, cold, warm, ref.seconds / cold, out.objective <= ref.objective, t_start))
            if name in EXHAUSTIVE:
                full = brute_force(joint, *grid, ordered=False)
                print(f"{'  exhaustive (all ' + str(full.candidates) + ' certified)':<28} {'':6} {'':7} {'':7} {'':7} {'':9} "
                      f"{full.seconds:8.2f} {full.objective:9.5f} {full.certified_calls:6d} "
                      f"{full.seconds / cold:6.1f}x {full.seconds / warm:6.1f}x {out.objective / full.objective:8.4f}",
                      flush=True)
    # how fine must the brute force be to match the optimizer? (continuous example: fast checker)
    joint = load_problem(ROOT / "problems" / "paper_example.yaml").joints[0]
    cache: dict = {}
    _time_optimize(joint, cache)
    warm, out = _time_optimize(joint, cache)
    print(f"\npaper_example: brute force refined until it matches the optimizer (J = {out.objective:.5f}, "
          f"{warm:.3f} s)")
    for grid in LADDER:
        ref = brute_force(joint, *grid, ordered=True)
        print(f"  grid {grid[0]}x{grid[0]}x{grid[1]:<4} J = {ref.objective:.5f} ({ref.objective / out.objective - 1:+.2%})"
              f"  {ref.seconds:7.2f} s  = {ref.seconds / warm:6.1f}x the optimizer", flush=True)
    worst_cold = max(r[1] for r in rows)
    worst_warm = max(r[2] for r in rows)
    worst_start = max(r[5] for r in rows)
    least_speed = min(r[3] for r in rows)
    print(f"\nslowest joint: cold {worst_cold:.3f} s (goal < 2 s), warm {worst_warm:.3f} s, warm-started "
          f"{worst_start:.3f} s (goal <= 0.15 s); cold times are medians of 3 fresh-cache solves")
    print(f"smallest cold speed-up over the ordered brute force on the same grid: {least_speed:.1f}x (goal >= 20x "
          f"at equal or better objective: see the exhaustive rows and the ladder); optimizer objective <= brute "
          f"force on {sum(r[4] for r in rows)}/{len(rows)} joints")
    four = next(r for r in rows if r[0] == "four_gain_continuous")
    print(f"4-gain continuous problem (issue 12): cold {four[1]:.3f} s = {four[3]:.1f}x the ordered brute force "
          f"(goal >= 60x at equal or better objective: {'met' if four[3] >= 60 and four[4] else 'not met'}); "
          f"warm {four[2]:.3f} s, warm-started {four[5]:.3f} s (goal <= 0.15 s: "
          f"{'met' if max(four[2], four[5]) <= 0.15 else 'not met'})")


if __name__ == "__main__":
    main()
