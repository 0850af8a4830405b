"""Benchmark: ``python cli.py solve problems/davinci_psm.yaml`` end to end, as a user runs it.

Each command runs as a fresh subprocess (interpreter start-up, imports, numba's cache load,
the search, the simulation, the reports and the tables all count), median of ``REPEAT`` runs,
after one untimed warm-up run (numba's on-disk cache and matplotlib's font cache filled):

* with sensitivity (the default), ``--no-sensitivity``, ``--no-simulate --no-report`` and
  ``--no-simulate --no-report --no-sensitivity``; ``cli.py --help``;
* the baseline, measured in the same run: ``python -c "import numpy"`` (the start-up every command
  pays), so the ratios compare machines and loads;
* the issue's goals (#12): the whole command ≤ 2.0 s, and ≤ 1.0 s with ``--no-simulate --no-report``;
* two cores (the default command forks a helper before its search, synth/report/ahead.py: it
  imports the simulator and matplotlib meanwhile, then simulates and draws the report while this
  process runs the sensitivity re-solves; ``--no-simulate --no-report`` shares its re-solves with
  a forked child, synth/forked.py): the default command with forking switched off
  (``synth.forked.PARALLEL = False``) against forking forced whatever the load, alternated
  ``REPEAT`` times in the same run, medians and their ratio (on a machine whose other core is
  busy the ratio tends to 1: there is no idle core to gain); and the CPU time on either side of
  the first fork, which estimates what two idle cores would take even on a loaded machine;
* one serial ``--no-sensitivity`` run split into phases, timed inside the subprocess by wrapping the
  functions the CLI calls (start-up and the first imports; load; the search and certificate; the
  simulation, numba's start-up included; report content, figures and the three writes; the tables).

Prints seconds and the load average; asserts nothing.  Also writes ``bench/out/bench_end_to_end.txt``.
Run from anywhere: ``python bench/bench_end_to_end.py``.
"""

from __future__ import annotations

import io
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from contextlib import redirect_stdout
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
REPEAT = 3
PROBLEM = "problems/davinci_psm.yaml"
VARIANTS: tuple[tuple[str, tuple[str, ...], float | None], ...] = (
    ("solve (simulation, reports, sensitivity)", (), 2.0),
    ("solve --no-sensitivity", ("--no-sensitivity",), 2.0),
    ("solve --no-simulate --no-report", ("--no-simulate", "--no-report"), 1.0),
    ("solve --no-simulate --no-report --no-sensitivity", ("--no-simulate", "--no-report", "--no-sensitivity"), 1.0),
)
"""(label, extra arguments, the issue's goal in seconds)."""

FORKING = {
    "forking off": "import synth.forked as f; f.PARALLEL = False",
    "forking forced": "import synth.forked as f; f.idle_cpu = lambda: True",
}
"""The two-cores comparison: what each variant sets before running the CLI's main()."""
WRAP = "import sys\n{setup}\nimport synth.cli as cli\nsys.exit(cli.main(sys.argv[1:]))"
# CPU time on either side of the first fork (the solve's helper, or a forked child): this process's
# before and after it, and its (reaped) children's.
CPU_PROBE = r"""
import sys, time, json, resource
{setup}
import synth.cli as cli, synth.forked as forked
at = []
def mark():
    if not at:
        at.append(time.process_time())
real_run, real_start = forked.run, forked.Helper.start.__func__
def run(*a, **k):
    mark()
    return real_run(*a, **k)
def start(cls, *a, **k):
    mark()
    return real_start(cls, *a, **k)
forked.run, forked.Helper.start = run, classmethod(start)
code = cli.main(sys.argv[1:])
u, s = resource.getrusage(resource.RUSAGE_CHILDREN), resource.getrusage(resource.RUSAGE_SELF)
here = s.ru_utime + s.ru_stime
fork = at[0] if at else time.process_time()
sys.stderr.write("CPU " + json.dumps({{"before": here - (time.process_time() - fork), "after": time.process_time() - fork,
                                      "children": u.ru_utime + u.ru_stime}}) + "\n")
sys.exit(code)
"""

# The phase probe: runs the CLI's main() in this subprocess with the functions it calls wrapped.
PROBE = r"""
import sys, time, json
T0, C0 = time.perf_counter(), time.process_time()
import synth.forked; synth.forked.PARALLEL = False   # serial: every phase in this process (no helper)
laps = {}
class lap:
    def __init__(self, label): self.label = label
    def __enter__(self): self.t, self.c = time.perf_counter(), time.process_time()
    def __exit__(self, *exc):
        w, c = laps.get(self.label, (0.0, 0.0))
        laps[self.label] = (w + time.perf_counter() - self.t, c + time.process_time() - self.c)
def wrap(mod, name, label):
    f = getattr(mod, name)
    def timed(*a, **k):
        with lap(label):
            return f(*a, **k)
    setattr(mod, name, timed)
with lap("import synth.cli"):
    import synth.cli as cli
with lap("import synth.pipeline"):
    import synth.spec.load as load, synth.pipeline as pipeline, synth.optimize.search as search
with lap("import synth.sim.experiments"):
    import synth.sim.experiments as ex
with lap("import synth.report"):
    import synth.report as report, synth.report.content as content, synth.report.figures as figures
with lap("import matplotlib (figure, Agg)"):
    import matplotlib.figure, matplotlib.backends.backend_agg
wrap(load, "load_problem", "load problem")
wrap(pipeline, "solve", "solve (total)")
wrap(search, "optimize_joint", "  search (optimize_joint)")
wrap(ex, "verification_metrics", "  simulation (verification_metrics)")
wrap(report, "write_report", "reports (3 formats, total)")
wrap(content, "build", "  report content")
wrap(figures, "render", "  report figures")
wrap(cli, "_with_sensitivity", "sensitivity")
import synth.console as console
wrap(console, "solve_tables", "tables")
code = cli.main(sys.argv[1:])
laps["in the process"] = (time.perf_counter() - T0, time.process_time() - C0)
sys.stderr.write("PHASES " + json.dumps(laps) + "\n")
sys.exit(code)
"""


def _wall(cmd: list[str]) -> float:
    t0 = time.perf_counter()
    subprocess.run(cmd, cwd=ROOT, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return time.perf_counter() - t0


def _median(cmd: list[str]) -> tuple[float, list[float]]:
    runs = [_wall(cmd) for _ in range(REPEAT)]
    return statistics.median(runs), runs


def _load() -> str:
    return "{:.2f} {:.2f} {:.2f}".format(*os.getloadavg())


def _phases(out: Path) -> dict[str, list[float]]:
    proc = subprocess.run([sys.executable, "-c", PROBE, "solve", PROBLEM, "--no-sensitivity", "--out", str(out)],
                          cwd=ROOT, check=True, capture_output=True, text=True)
    line = next(x for x in proc.stderr.splitlines() if x.startswith("PHASES "))
    return json.loads(line.removeprefix("PHASES "))


def _two_cores(py: str, out: Path) -> None:
    """Print the default command with forking off against forking forced, alternated."""
    runs: dict[str, list[float]] = {k: [] for k in FORKING}
    for _ in range(REPEAT):
        for label, setup in FORKING.items():
            runs[label].append(_wall([py, "-c", WRAP.format(setup=setup), "solve", PROBLEM, "--out", str(out)]))
    off, on = (statistics.median(runs[k]) for k in FORKING)
    print(f"two cores (synth/forked.py), the default command, alternated, median of {REPEAT}: forking off {off:.3f} s, "
          f"forced {on:.3f} s, ratio {on / off:.2f}  (runs off {', '.join(f'{r:.2f}' for r in runs['forking off'])}; "
          f"forced {', '.join(f'{r:.2f}' for r in runs['forking forced'])}); load average now {_load()}")
    print("  CPU s on either side of the first fork, one run each (this process before it, after it, and its "
          "children; two idle cores would take about before + the longer of after and children; steady under load):")
    for label, setup in FORKING.items():
        for extra in ((), ("--no-simulate", "--no-report")):
            proc = subprocess.run([py, "-c", CPU_PROBE.format(setup=setup), "solve", PROBLEM, "--out", str(out), *extra],
                                  cwd=ROOT, check=True, capture_output=True, text=True)
            c = json.loads(next(x for x in proc.stderr.splitlines() if x.startswith("CPU ")).removeprefix("CPU "))
            print(f"    {label:<16}{' '.join(extra) or 'default':<28} before {c['before']:.2f}, after {c['after']:.2f}, "
                  f"children {c['children']:.2f}: about {c['before'] + max(c['after'], c['children']):.2f} s on two idle cores")


def run() -> None:
    """Print the end-to-end figures (one run of the whole benchmark)."""
    py = sys.executable
    print(f"{PROBLEM}, median of {REPEAT} subprocess runs each; load average at start {_load()} on {os.cpu_count()} cores")
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "out"
        solve = [py, "cli.py", "solve", PROBLEM, "--out", str(out)]
        _wall(solve + ["--no-sensitivity"])             # warm-up: numba's cache, matplotlib's font cache
        base, base_runs = _median([py, "-c", "import numpy"])
        label = 'baseline: python -c "import numpy"'
        print(f"  {label:<52} {base:7.3f} s   (runs {', '.join(f'{r:.2f}' for r in base_runs)})")
        t, _ = _median([py, "cli.py", "--help"])
        print(f"  {'cli.py --help':<52} {t:7.3f} s  {t / base:5.1f}× baseline")
        for label, extra, goal in VARIANTS:
            t, runs = _median(solve + list(extra))
            verdict = "" if goal is None else f"  goal ≤ {goal:.1f} s: {'met' if t <= goal else 'not met'}"
            print(f"  {label:<52} {t:7.3f} s  {t / base:5.1f}× baseline  (runs {', '.join(f'{r:.2f}' for r in runs)})"
                  f"{verdict}")
        _two_cores(py, out)
        phases = _phases(Path(tmp) / "phases")
    wall, cpu = phases.pop("in the process")
    print(f"phases of one serial (forking off) `solve --no-sensitivity` run, timed inside the process (wall and CPU s; {wall:.3f} s, "
          f"{cpu:.3f} s CPU from the first import of synth.cli to the exit, interpreter start-up not included; "
          "on a loaded machine the CPU figures are the steadier):")
    for k, (w, c) in phases.items():
        print(f"  {k:<52} {w:7.3f} s {c:7.3f} s CPU")
    print(f"load average at end {_load()}")


def main() -> None:
    """Run the benchmark and save its output to ``bench/out/bench_end_to_end.txt``."""
    buf, outer = io.StringIO(), sys.stdout   # outer: bench/run.py's own tee, when it runs this

    class Tee(io.TextIOBase):
        def write(self, s: str) -> int:
            outer.write(s)
            outer.flush()
            return buf.write(s)

    with redirect_stdout(Tee()):
        run()
    out_dir = ROOT / "bench" / "out"
    out_dir.mkdir(exist_ok=True)
    (out_dir / "bench_end_to_end.txt").write_text(buf.getvalue(), encoding="utf-8")


if __name__ == "__main__":
    main()
