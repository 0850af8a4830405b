"""Report generation time: per joint, per stage, and what the in-memory cache saves.

``solve`` writes report.html, report.md and report.json one after the other; the content
(problem, curves, time-domain experiments) and the figures are computed once and reused.  The
baseline is the same three writes with the cache emptied before each one, in the same process:
the cache holds one report, so rendering another result file (untimed) empties it.

Then the figures of one joint (davinci_psm: Bode, transparency error, margins, two experiments)
drawn three ways in this process, median of 3, wall and CPU seconds (the forked child's CPU
included): matplotlib's ``savefig`` for each figure with garbage collection on (the path before
issue #12, the baseline); :func:`synth.report.canvas.png` (minor ticks as one line, one mathtext
parser, no collection; the same pixels); and the same with a forked child drawing about half
(:mod:`synth.report.parallel`, forced on here whatever the load: it only pays with an idle core).
"""

from __future__ import annotations

import io
import os
import statistics
import subprocess
import sys
import tempfile
import time
from contextlib import contextmanager
from pathlib import Path
from typing import Any, Iterator

ROOT = Path(__file__).resolve().parents[1]


def _solve(problem: str, out: Path) -> Path:
    """result.json of the paper rules (exit 3, no verified design, still writes one: its report is timed too)."""
    done = subprocess.run([sys.executable, "cli.py", "solve", problem, "--method", "paper-rules", "--out", str(out),
                           "--no-simulate", "--no-report"], cwd=ROOT, capture_output=True)
    if done.returncode not in (0, 3) or not (out / "result.json").is_file():
        raise RuntimeError(f"solve {problem} failed (exit {done.returncode}): {done.stderr.decode()[-500:]}")
    return out / "result.json"


def _three(result: Path, out: Path, evict: Path | None, clear: bool) -> float:
    """Time of the three writes of ``result``; the cache is emptied (untimed) before the first,
    and before each one if ``clear``, by rendering the other result file ``evict``."""
    from synth.report import FORMATS, render, write_report

    total = 0.0
    for i, fmt in enumerate(FORMATS):
        if evict is not None and (i == 0 or clear):
            render(evict, "json")
        t0 = time.perf_counter()
        write_report(result, fmt, out / f"report.{fmt}")
        total += time.perf_counter() - t0
    return total


def _savefig(fig: Any, dpi: float) -> bytes:
    """The PNG path before: matplotlib's savefig (its own draw, ticks and text)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    FigureCanvasAgg(fig)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi, metadata={"Software": None})
    return buf.getvalue()


@contextmanager
def _gc_on() -> Iterator[None]:
    yield


def _figure_paths(result: Path) -> None:
    """The figures of one joint drawn the old way, the cheap way, and the cheap way on two processes."""
    from synth import forked
    from synth.report import canvas, content, figures, parallel

    joint = content.build(result).joints[0]
    figures.render(joint)   # warm: fonts, mathtext
    png, quiet, par, cpus, idle = canvas.png, canvas.quiet_gc, parallel.PARALLEL, forked.cpus, forked.idle_cpu
    ways = {"matplotlib savefig, GC on (before; baseline)": (_savefig, _gc_on, False),
            "synth.report.canvas.png, serial": (png, quiet, False),
            "canvas.png, a forked child draws about half": (png, quiet, True)}
    rows = {}
    try:
        forked.cpus, forked.idle_cpu = (lambda: 2), (lambda: True)   # fork whatever the load
        for label, (draw, gc_ctx, fork) in ways.items():
            canvas.png, canvas.quiet_gc, parallel.PARALLEL = draw, gc_ctx, fork
            runs = []
            for _ in range(3):
                t0, w0 = os.times(), time.perf_counter()
                figs = figures.render(joint)
                t1, w1 = os.times(), time.perf_counter()
                runs.append((w1 - w0, t1.user + t1.system + t1.children_user + t1.children_system
                             - t0.user - t0.system - t0.children_user - t0.children_system))
            rows[label] = (statistics.median(r[0] for r in runs), statistics.median(r[1] for r in runs), len(figs))
    finally:
        canvas.png, canvas.quiet_gc, parallel.PARALLEL, forked.cpus, forked.idle_cpu = png, quiet, par, cpus, idle
    base = next(iter(rows.values()))
    print(f"figures of one joint (davinci_psm), median of 3; load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores:")
    for label, (w, c, n) in rows.items():
        print(f"  {label:<48} {n} figures {w:6.3f} s {c:6.3f} s CPU   {base[0] / w:5.2f}× faster (wall)")


def main() -> None:
    from synth.report import content, figures

    with tempfile.TemporaryDirectory() as tmp:
        tmp_p = Path(tmp)
        # warm-up: imports, numba cache, matplotlib font cache
        warm = _solve("problems/davinci_psm.yaml", tmp_p / "warm")
        _three(warm, tmp_p / "warm", None, clear=False)
        print(f"{'problem':<28}{'joints':>7}{'content s':>11}{'figures s':>11}{'3 formats s':>13}"
              f"{'uncached s':>12}{'ratio':>7}{'s/joint':>9}")
        for problem in ("problems/davinci_psm.yaml", "problems/davinci_psm_3dof.yaml", "problems/paper_example.yaml"):
            res = _solve(problem, tmp_p / Path(problem).stem)
            t0 = time.perf_counter()
            rep = content.build(res)
            t_content = time.perf_counter() - t0
            t0 = time.perf_counter()
            for j in rep.joints:
                figures.render(j)
            t_fig = time.perf_counter() - t0
            cached = _three(res, res.parent, warm, clear=False)     # warm: another result file
            uncached = _three(res, res.parent, warm, clear=True)
            n = len(rep.joints)
            print(f"{Path(problem).stem:<28}{n:>7}{t_content:>11.3f}{t_fig:>11.3f}{cached:>13.3f}"
                  f"{uncached:>12.3f}{uncached / cached:>7.2f}{cached / n:>9.3f}")
        sizes = {p.name: p.stat().st_size for p in sorted((tmp_p / "davinci_psm").glob("report.*"))}
        print("report sizes (davinci_psm): " + ", ".join(f"{k} {v / 1024:.0f} KiB" for k, v in sizes.items()))
        _figure_paths(tmp_p / "davinci_psm" / "result.json")


if __name__ == "__main__":
    main()
