"""Margins speed: :func:`synth.certify.margins.design_margins` on certified davinci_psm designs.

Baselines (same process): one call of :func:`synth.certify.joint.certify_design` at the
least-damped corner, so the ratio says how many certificates a margins computation costs, and
the certificate-bisection reference ``design_margins(..., locate=False)`` (the algorithm before
the sampled boundaries were located from the §2b quantities), with the speed-up against it.
Each design is timed best-of-3 (the machine is shared); the goal is < 50 ms per joint.

Run from the repository root: ``python bench/bench_margins.py``; writes ``bench/out/bench_margins.txt``.
"""

from __future__ import annotations

import statistics
import time
from pathlib import Path

from synth.certify.joint import certify_design
from synth.certify.margins import design_margins
from synth.model.twoport import Plant, joint_gains
from synth.spec.load import load_problem

ROOT = Path(__file__).resolve().parents[1]
OUT = Path(__file__).resolve().parent / "out" / "bench_margins.txt"
DESIGNS = [(200.0, 30.0), (300.0, 75.4), (500.0, 75.4), (800.0, 150.0), (872.6906657847953, 376.90670818463946),
           (1000.0, 300.0)]   # the fifth: solve's design, on the 3c boundary of the least-damped corner


def _best(fn, repeat: int = 3) -> float:
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return min(times)


def main() -> None:
    """Time the margins of each design and print the median ms, calls and ratio."""
    joint = load_problem(ROOT / "problems" / "davinci_psm.yaml").joints[0]
    rows, t_m, t_c, t_b, calls = [], [], [], [], []
    for k, w0 in DESIGNS:
        g = joint_gains(joint).with_(k=k, w0=w0)
        m = design_margins(joint, g)                              # warm-up
        if not m.certified:
            rows.append(f"k={k:g} w0={w0:g}: not certified, skipped")
            continue
        tm = _best(lambda: design_margins(joint, g))
        tc = _best(lambda: certify_design([Plant(0.18, 0.8, 0.639, 0.96)], g, joint.controller))
        ref = design_margins(joint, g, locate=False)
        tb = _best(lambda: design_margins(joint, g, locate=False))
        t_m.append(tm), t_c.append(tc), t_b.append(tb), calls.append(m.calls)
        rows.append(f"k={k:g} w0={w0:g}: {1e3 * tm:.1f} ms, {m.calls} calls, one certificate {1e3 * tc:.2f} ms "
                    f"(ratio {tm / tc:.0f}); bisection only {1e3 * tb:.1f} ms, {ref.calls} calls "
                    f"(speed-up {tb / tm:.1f}x); {m.sentence()}")
    rows.append(f"median {1e3 * statistics.median(t_m):.1f} ms per joint (goal < 50 ms), median "
                f"{statistics.median(calls):.0f} certificate calls, median one-certificate "
                f"{1e3 * statistics.median(t_c):.2f} ms; bisection only median {1e3 * statistics.median(t_b):.1f} ms "
                f"(speed-up {statistics.median(t_b) / statistics.median(t_m):.1f}x)")
    text = "\n".join(rows)
    print(text)
    OUT.parent.mkdir(exist_ok=True)
    OUT.write_text(text + "\n")


if __name__ == "__main__":
    main()
