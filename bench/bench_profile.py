"""Benchmark: where the time of one joint's ``solve`` goes, phase by phase, cold and warm.

For problems/davinci_psm.yaml and a continuous 4-gain problem (k, w0, m_s_ff, b_s_ff free,
3 environments; master 0.2 kg / 5 N·s/m, slave 1 kg / 25 N·s/m), in one process:

* imports (first import of each stage, so cold: numpy, the spec, the pipeline — and how many scipy
  modules it pulled in: none since the certificates stopped importing scipy — then scipy, CasADi,
  the simulator, the report);
* a **cold** solve (``optimize_joint(joint, cache={})``: the NLP is compiled in the call) broken
  into the optimizer's own phases (the ``timings`` dict it fills: build, screen, nlp, exchange,
  report), then the pipeline's extras timed here around the same calls :func:`synth.pipeline.solve_joint`
  makes (certificate, baselines, rule bounds and the delay-model comparison — each beside the plain
  bisection it replaced, with the certificate calls of both and whether the answers are equal —
  margins, all design details), the time-domain simulation and the three report formats;
* a **warm** solve (compiled problems reused, as a sweep's worker does) and a **warm-started**
  one (``start=`` the cold design, as a sweep's neighbouring point gives it).

Prints wall and CPU seconds per phase (median of ``REPEAT`` runs where a phase is repeatable); asserts
nothing.  Run from the repository root: ``python bench/bench_profile.py``.
"""

from __future__ import annotations

import os
import statistics
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]

REPEAT = 3

FOUR_GAIN = Path(__file__).resolve().parent / "four_gain_continuous.yaml"
"""The issue's continuous 4-gain problem (also used by bench/bench_solve.py and the tests)."""


def _timed(fn: Any, *args: Any, **kw: Any) -> tuple[float, Any]:
    t0 = time.perf_counter()
    out = fn(*args, **kw)
    return time.perf_counter() - t0, out


def _cpu(fn: Any, *args: Any, **kw: Any) -> tuple[float, float, Any]:
    """(wall s, process CPU s, result): on a shared machine the CPU time is the steadier figure."""
    t0, c0 = time.perf_counter(), time.process_time()
    out = fn(*args, **kw)
    return time.perf_counter() - t0, time.process_time() - c0, out


def _imports() -> dict[str, float]:
    out = {}
    for mod in ("numpy", "synth.spec.load", "synth.certify.joint", "synth.pipeline"):
        out[mod] = _timed(__import__, mod)[0]
    out["scipy modules loaded by then (count)"] = float(len([m for m in sys.modules
                                                             if m == "scipy" or m.startswith("scipy.")]))
    for mod in ("scipy.linalg", "scipy.signal", "casadi", "synth.optimize.search", "synth.sim.experiments",
                "matplotlib.figure", "synth.report"):
        out[mod] = _timed(__import__, mod)[0]
    return out


def _boundaries(least: list[Any], g: Any, ctl: Any) -> None:
    """Rule bounds and the delay-model comparison as solve_joint computes them (hinted bisection)
    beside the plain bisection on the same certificate, with the certificate calls of each."""
    import synth.certify.rules as rules
    from synth.certify.checker import certify_box
    from synth.certify.joint import certify_design

    hi = 4 * max(min(p.m_s for p in least), 1e-6)
    calls = {"n": 0}
    cd, cb = rules.certify_design, rules.certify_box

    def counted(fn: Any) -> Any:
        def inner(*a: Any, **k: Any) -> Any:
            calls["n"] += 1
            return fn(*a, **k)
        return inner

    rules.certify_design, rules.certify_box = counted(cd), counted(cb)
    try:
        w, c, rb = _cpu(rules.rule_bounds, least, g.k, g.w0, ctl)
        _row("rule bounds (hinted bisection, as solve_joint)", w, f"{calls['n']} certificates", cpu=c)
        calls["n"] = 0
        w, c, cmp_ = _cpu(rules.delay_model_comparison, least, ctl, g.k, g.w0, rb.exact)
        if cmp_ is not None:
            _row("delay-model comparison (hinted bisection)", w, f"{calls['n']} certificates", cpu=c)
    finally:
        rules.certify_design, rules.certify_box = cd, cb
    ref = g.__class__(k=g.k, w0=g.w0)
    n = {"n": 0}

    def ok_exact(x: float) -> bool:
        n["n"] += 1
        return certify_design(least, ref.with_(m_s_ff=x), ctl).absolutely_stable

    w, c, plain = _cpu(rules._bisect, ok_exact, 0.0, hi, 1e-7)   # no hint: the plain bisection
    _row("  exact boundary, plain bisection (before)", w, f"{n['n']} certificates; same answer: "
         f"{plain == rb.exact}", cpu=c)
    if cmp_ is not None:
        n["n"] = 0

        def ok_model(x: float) -> bool:
            n["n"] += 1
            return certify_box(least, ref.with_(m_s_ff=x), ctl.tau).absolutely_stable

        w, c, plain = _cpu(rules._bisect, ok_model, 0.0, hi, 1e-7)
        _row("  delay-model boundary, plain bisection (before)", w, f"{n['n']} certificates; same answer: "
             f"{plain == cmp_['m_s_ff_delay_model_kg']}", cpu=c)


def _row(label: str, seconds: float, note: str = "", cpu: float | None = None) -> None:
    c = f"{cpu:8.3f} s cpu" if cpu is not None else " " * 14
    print(f"  {label:<50} {seconds:8.3f} s {c}  {note}")


def _profile(problem: Any, joint: Any, source: Path) -> None:
    from synth.certify.joint import certify_design
    from synth.model.twoport import plants
    from synth.optimize.search import optimize_joint
    import synth.pipeline as pipeline
    from synth.sim.experiments import verification_metrics

    box, ctl = plants(joint), joint.controller
    print(f"\n{problem.name}/{joint.name}: free {', '.join(joint.controller.free)}, "
          f"{'sampled %g Hz' % ctl.rate_hz if ctl.rate_hz else 'continuous'}, {len(box)} corner(s)")
    timings: dict[str, float] = {}
    cold, cold_cpu, out = _cpu(optimize_joint, joint, cache={}, timings=timings)
    print(f"cold solve (compiled in the call): {cold:.3f} s, {cold_cpu:.3f} s cpu, J = {out.objective:.6f} "
          f"({out.status.value})")
    for k in ("build", "screen", "nlp", "exchange", "report"):
        if k in timings:
            _row(f"optimizer: {k}", timings[k])
    g = out.gains
    if g is None:
        return
    w, c, _ = _cpu(certify_design, box, g, ctl)
    _row("certificate (certify_design)", w, cpu=c)
    w, c, _ = _cpu(pipeline.baseline_designs, joint, box, g)
    _row("baselines (2 designs certified)", w, cpu=c)
    from synth.certify.margins import design_margins
    from synth.design_details import design_details
    from synth.model.twoport import least_damped

    _boundaries(least_damped(box), g, ctl)
    w, c, _ = _cpu(design_margins, joint, g)
    _row("margins (design_margins)", w, cpu=c)
    w, c, _ = _cpu(design_details, joint, box, g, True)
    _row("design details (all of the above, as solve_joint)", w, cpu=c)
    w, c, _ = _cpu(verification_metrics, problem, joint, g)
    _row("simulation (verification_metrics)", w, cpu=c)
    w, c, result = _cpu(pipeline.solve_joint, problem, joint, "optimize", False, cache={})
    _row("solve_joint, cold, no simulation", w, cpu=c)
    with tempfile.TemporaryDirectory() as tmp:
        from synth.files import jsonable, write_json_atomic
        from synth.report import FORMATS, write_report
        from synth.result import DesignResult

        path = Path(tmp) / "result.json"
        data = DesignResult(problem.name, "optimize", (result,)).to_json()
        data["problem_file"] = data["problem_file_resolved"] = str(source)
        write_json_atomic(path, jsonable(data))
        for fmt in FORMATS:
            w, c, _ = _cpu(write_report, path, fmt, Path(tmp) / f"report.{fmt}")
            _row(f"report.{fmt}" + (" (content + figures)" if fmt == FORMATS[0] else " (cached)"), w, cpu=c)
    cache: dict = {}
    optimize_joint(joint, cache=cache)
    warm = [_cpu(optimize_joint, joint, cache=cache) for _ in range(REPEAT)]
    _row("warm solve (compiled problems reused)", statistics.median(x[0] for x in warm), f"median of {REPEAT}",
         cpu=statistics.median(x[1] for x in warm))
    ws = [_cpu(optimize_joint, joint, cache=cache, start=g) for _ in range(REPEAT)]
    o = ws[-1][2]
    _row("warm-started solve (start = cold design)", statistics.median(x[0] for x in ws),
         f"median of {REPEAT}; warm_start={o.info.get('warm_start')}, J = {o.objective:.6f}",
         cpu=statistics.median(x[1] for x in ws))


def main() -> None:
    from synth.spec.load import load_problem

    t_all = time.perf_counter()
    imports = _imports()
    print("imports (cold, in this order):")
    for mod, t in imports.items():
        if mod.startswith("scipy modules"):
            print(f"  {mod:<50} {int(t):8d}    (the solve path stops here)")
        else:
            _row(mod, t)
    for source in (ROOT / "problems" / "davinci_psm.yaml", FOUR_GAIN):
        problem = load_problem(source)
        for joint in problem.joints or []:
            _profile(problem, joint, source)
    print(f"\nbench total {time.perf_counter() - t_all:.1f} s, {time.process_time():.1f} s cpu; load average "
          f"{os.getloadavg()[0]:.2f} on {os.cpu_count()} cores")


if __name__ == "__main__":
    main()
