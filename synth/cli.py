"""Command line: ``synth VERB ...`` (or ``python cli.py VERB ...``).

Exit codes (docs/problem-format.md): ``check`` 0 stable / 1 not stable; ``solve`` 0 verified design /
3 none found; ``report`` 1 when the gains fail the certificate re-checked against the problem as
it is now; every verb 2 on bad input, with one sentence on stderr and no traceback, and 130 when
interrupted (SIGINT or SIGTERM; "interrupted" on stderr, nothing half-written).
``--json`` prints exactly one JSON object on stdout.  Heavy packages are imported inside the
commands so ``--help`` is instant.
"""

from __future__ import annotations

import argparse
import gc
import json
import os
import shutil
import signal
import sys
import tempfile
from pathlib import Path
from typing import Any, Callable

from synth.forked import ONE_THREAD
from synth.interrupts import EXIT_INTERRUPTED, sigterm_as_interrupt, start_watchdog

__all__ = ["COMMANDS", "EXIT_INPUT", "EXIT_INTERRUPTED", "EXIT_NO_DESIGN", "EXIT_OK", "EXIT_UNSTABLE", "build_parser", "main", "run"]

for _var in ONE_THREAD:   # one BLAS thread per process unless set (solve davinci_psm: 0.99 -> 0.80 s CPU)
    os.environ.setdefault(_var, "1")

EXIT_OK, EXIT_UNSTABLE, EXIT_INPUT, EXIT_NO_DESIGN = 0, 1, 2, 3


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # one sentence, exit 2 (argparse's default is a usage dump)
        sys.stderr.write(f"{self.prog}: {message}\n")
        raise SystemExit(EXIT_INPUT)


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of every verb.

    Returns
    -------
    argparse.ArgumentParser
    """
    p = _Parser(prog="synth", description="Certified transparent gains for position-exchange teleoperators.")
    sub = p.add_subparsers(dest="verb", required=True, parser_class=_Parser, metavar="VERB")

    c = sub.add_parser("check", help="verdict for the gains in controller.gains (exit 0 stable, 1 not)")
    c.add_argument("problem", help="problem YAML")
    c.add_argument("--set", dest="sets", action="append", default=[], metavar="PATH=VALUE",
                   help="override a problem value, e.g. controller.gains.m_s_ff=0.3 (repeatable)")
    c.add_argument("--json", action="store_true", help="print one JSON object")
    c.add_argument("--no-witness", action="store_true", help="skip the search for destabilising terminations")

    s = sub.add_parser("solve", help="choose gains, verify them, write DIR/result.json (exit 0, or 3 if none)")
    s.add_argument("problem")
    s.add_argument("--method", choices=["optimize", "paper-rules"], default="optimize")
    s.add_argument("--out", type=Path, help="output folder (default results/<problem name>/)")
    s.add_argument("--set", dest="sets", action="append", default=[], metavar="PATH=VALUE")
    s.add_argument("--json", action="store_true")
    s.add_argument("--no-simulate", action="store_true", help="skip the time-domain verification")
    s.add_argument("--no-sensitivity", action="store_true",
                   help="skip the re-solves of what limits the design and of the price of robustness")
    s.add_argument("--no-report", action="store_true", help="do not write report.{html,md,json}")

    m = sub.add_parser("simulate", help="time-domain run: traces and figures")
    m.add_argument("problem")
    m.add_argument("--gains", type=Path, help="result.json whose gains to use (default controller.gains)")
    m.add_argument("--scenario", help="scenario name (default: every scenario of the problem)")
    m.add_argument("--out", type=Path)
    m.add_argument("--set", dest="sets", action="append", default=[], metavar="PATH=VALUE")
    m.add_argument("--witness", action="store_true", help="simulate the destabilising terminations of an unstable design")
    m.add_argument("--json", action="store_true")

    w = sub.add_parser("sweep", help="batch of solves over robot parameters, DIR/<name>.parquet")
    w.add_argument("sweep", help="sweep YAML")
    w.add_argument("--workers", type=int, help="local worker processes (default: all cores; 0 solves in this process)")
    w.add_argument("--scheduler", help="address of a running Dask scheduler, e.g. tcp://127.0.0.1:8786")
    w.add_argument("--scheduler-timeout", type=float, default=30.0, metavar="SECONDS",
                   help="give up on a Dask scheduler that cannot be reached or has no workers after this long (default 30)")
    w.add_argument("--resume", action="store_true", help="keep finished points, compute the rest")
    w.add_argument("--out", type=Path)
    w.add_argument("--json", action="store_true")

    r = sub.add_parser("report", help="exported report of chosen gains")
    r.add_argument("result", type=Path, help="result.json written by solve")
    r.add_argument("--format", choices=["md", "html", "json"], default="html")
    r.add_argument("--out", type=Path, help="output file (default beside result.json)")
    return p


def main(argv: list[str] | None = None) -> int:
    """Run one verb; return its exit code.

    Parameters
    ----------
    argv : list of str, optional
        The arguments after the program name (default ``sys.argv[1:]``).

    Returns
    -------
    int
        The exit code (0, 1, 2, 3, or 130 when interrupted).
    """
    args = build_parser().parse_args(argv)
    from synth.errors import InputError

    command: Callable[[argparse.Namespace], int] = COMMANDS[args.verb]
    old_term = sigterm_as_interrupt()
    stop_watchdog = start_watchdog()
    try:
        return command(args)
    except InputError as exc:
        sys.stderr.write(f"{exc}\n")
        return EXIT_INPUT
    except OSError as exc:  # e.g. an unusable --out (not a directory, read-only): one sentence, exit 2
        where = exc.filename if exc.filename is not None else "output"
        sys.stderr.write(f"{where}: {exc.strerror or exc} (check the path, or choose another --out)\n")
        return EXIT_INPUT
    except KeyboardInterrupt:  # SIGINT, or SIGTERM through sigterm_as_interrupt
        sys.unraisablehook = lambda _u: None  # no __del__ noise from a library stopped mid-call (numba's LLVM)
        sys.stderr.write("interrupted\n")
        return EXIT_INTERRUPTED
    finally:
        stop_watchdog()
        if old_term is not None:
            signal.signal(signal.SIGTERM, old_term)


def run() -> None:
    """The program: :func:`main` on ``sys.argv``, then exit with its code (``synth`` and ``cli.py``).

    Before the interpreter shuts down, every live object is moved to the collector's permanent
    generation (:func:`gc.freeze`): the shutdown's garbage collections then skip the ~2·10⁵
    objects that numpy, CasADi, numba and matplotlib leave, which took 0.3 s after ``solve``
    had written everything (0.04 s now).  Nothing is skipped that writes: outputs are complete
    and closed when :func:`main` returns, and ``atexit`` handlers still run.
    """
    code = main()
    gc.freeze()
    sys.exit(code)


# ----------------------------------------------------------------------------------------------
# verbs


def _cmd_check(args: argparse.Namespace) -> int:
    from synth.spec.load import load_problem

    problem = load_problem(args.problem, args.sets)   # validate before the numerical imports
    from synth.pipeline import check, verdict_summary
    from synth.certify.joint import controller_of
    from synth.model.twoport import joint_gains

    from synth.spec.load import bounds_notes

    verdicts = check(problem, witness=not args.no_witness)
    stable = all(v.absolutely_stable for v in verdicts.values())
    notes = bounds_notes(problem)   # bounds limit solve only: a note, not an error
    if args.json:
        def discrete(j: Any) -> Any:       # the discrete controller the verdict is for (null: continuous)
            ctrl = controller_of(joint_gains(j), j.controller)
            return None if ctrl is None else ctrl.to_json()

        worst = min(verdicts.values(), key=lambda v: (v.absolutely_stable, v.min_eta))
        out = {"problem": problem.name, **verdict_summary(worst), **({"notes": notes} if notes else {}),
               "joints": [{"name": j.name, "gains": joint_gains(j).as_dict(), "discrete": discrete(j),
                           "certificate_class": verdicts[j.name].certificate_class,
                           "verification": verdicts[j.name].to_json()}
                          for j in problem.joints or []]}
        from synth.files import jsonable

        _print_json(jsonable(out))        # e.g. an infinite DC margin of a sampled verdict → null
    else:
        from synth import console as display

        display.check_table(problem, verdicts)
        for note in notes:
            print(f"note: {note}")
    return EXIT_OK if stable else EXIT_UNSTABLE


def _cmd_solve(args: argparse.Namespace) -> int:
    from synth.spec.load import load_problem, problem_digest

    problem = load_problem(args.problem, args.sets)
    show = None
    if not args.json:
        from synth import console as display

        show = display.console()
        show.print(f"[bold]synth solve[/] {problem.name} — method {args.method}")
    sensitivity = args.method == "optimize" and not args.no_sensitivity
    extras = {"command": ["synth", *sys.argv[1:]], "problem_file": str(args.problem),
              "problem_file_resolved": str(Path(args.problem).resolve()),  # lets `report` find it from any directory
              "problem_sha256": problem_digest(args.problem)}
    # a helper process simulates and draws the report (beside the re-solves): two cores, the same values
    ahead = None
    if not (args.no_simulate and args.no_report):
        from synth.report.ahead import Ahead

        ahead = Ahead.start(problem, simulate=not args.no_simulate, reports=not args.no_report)
    from synth.pipeline import solve   # after the helper's fork: it does not need the optimizer

    try:
        result = solve(problem, method=args.method, simulate=not args.no_simulate and not sensitivity and ahead is None)
        if sensitivity or ahead is not None:
            result = _with_sensitivity(problem, result, show, simulate=not args.no_simulate, ahead=ahead, extras=extras,
                                       analyse=sensitivity)
        out_dir = args.out or Path("results") / problem.name
        data = {**result.to_json(), **extras}
        path = out_dir / "result.json"
        _write_set(out_dir, data, reports=not args.no_report, ahead=ahead)
    finally:
        if ahead is not None:
            ahead.close()
    if args.json:
        _print_json(data)
    else:
        from synth import console as display

        display.solve_tables(result, path, problem)
        display.sensitivity_tables(result)
    return EXIT_OK if result.verified else EXIT_NO_DESIGN


def _with_sensitivity(problem: Any, result: Any, show: Any, simulate: bool = False, ahead: Any = None,
                      extras: dict[str, Any] | None = None, analyse: bool = True) -> Any:
    """``result`` with (``analyse``) each verified joint's sensitivity and robustness curve, and with
    ``simulate`` its simulation too, run beside the re-solves: by the ``ahead`` helper (with the
    report's first figures) while this process runs every re-solve, else in this process while a
    forked child runs part of them (:func:`synth.sensitivity.with_analyses`); prints the re-solves' time."""
    from synth.sensitivity import with_analyses

    if ahead is not None:
        ahead.prepare(problem, result, extras or {})
    solves, seconds = 0, 0.0
    if analyse:
        result, solves, seconds = with_analyses(problem, result, simulate=simulate and ahead is None)
    if ahead is not None and simulate:
        from synth.report.ahead import simulations, with_simulations

        sims = ahead.simulations()
        result = with_simulations(result, sims if sims is not None else simulations(problem, result))
    if show is not None and solves:
        show.print(f"sensitivity: {solves} re-solves in {seconds:.1f} s")
    return result


REPORT_SET = ("report.html", "report.md", "report.json", "report_figures")
"""The reports ``solve`` writes beside ``result.json``: one set with it."""


def _write_set(out_dir: Path, data: dict[str, Any], reports: bool = True, ahead: Any = None) -> None:
    """Write ``result.json`` and its reports as ONE set: all or nothing of a run replaces the last.

    Everything is written into a temporary sibling folder ``DIR/.tmp-XXXX/`` first (result.json,
    then report.html/md/json and ``report_figures/`` rendered from it); only then is each moved into
    ``DIR`` with :func:`os.replace` (a folder: the old one renamed aside, the new one renamed in),
    reports first and ``result.json`` LAST, with SIGINT and SIGTERM blocked for those few renames.
    An interrupted or failed run therefore leaves the previous complete set; other files in
    ``DIR`` (simulation traces, figures) are not touched.  With ``reports=False`` the previous
    run's reports are removed (they describe other gains) before the new result.json lands.

    Parameters
    ----------
    out_dir : Path
        The output folder (created if missing).
    data : dict
        The result.json content.
    reports : bool
        Also render report.{html,md,json}.
    ahead : synth.report.ahead.Ahead, optional
        The solve's helper process: it writes the reports (this process does when it does not).
    """
    from synth.files import signals_held, write_json_atomic

    out_dir.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=".tmp-", dir=out_dir))
    try:
        write_json_atomic(tmp / "result.json", data)
        if reports and (ahead is None or not ahead.write_reports(tmp / "result.json")):
            _write_reports(tmp / "result.json")
        with signals_held():
            for name in REPORT_SET:
                new, dest = tmp / name, out_dir / name
                if new.is_dir():
                    _replace_dir(new, dest)
                elif new.exists():
                    os.replace(new, dest)
                elif dest.is_dir():
                    shutil.rmtree(dest, ignore_errors=True)
                elif dest.exists():
                    dest.unlink()
            os.replace(tmp / "result.json", out_dir / "result.json")
    finally:
        if ahead is not None:
            ahead.close()   # killed before its folder goes: it writes nothing more
        shutil.rmtree(tmp, ignore_errors=True)


def _replace_dir(new: Path, dest: Path) -> None:
    """Put folder ``new`` at ``dest``: the old one renamed aside (rename cannot replace a non-empty folder)."""
    aside = None
    if dest.exists():
        aside = new.parent / f"{dest.name}.old"
        os.replace(dest, aside)
    os.replace(new, dest)
    if aside is not None:
        shutil.rmtree(aside, ignore_errors=True)


def _write_reports(result_path: Path) -> None:
    try:
        from synth.report import write_report
    except ImportError:
        return
    for fmt in ("html", "md", "json"):
        write_report(result_path, fmt, result_path.with_name(f"report.{fmt}"))


def _cmd_simulate(args: argparse.Namespace) -> int:
    """Run scenarios (each with its uncompensated twin), write ``.npz`` traces and PNG figures.

    Output folder ``--out`` (default ``results/<problem name>/``); the files are those of
    :func:`synth.sim.batch.simulate_problem`.
    """
    from synth.spec.load import load_problem

    problem = load_problem(args.problem, args.sets)
    from synth.files import jsonable
    from synth.sim.batch import moved, one_set, simulate_problem

    out_dir = args.out or Path("results") / problem.name
    data = simulate_problem(problem, args.gains, args.scenario, out_dir) | {"witness": None}
    if args.witness:
        from synth.pipeline import simulate_witness
        from synth.sim.inputs import resolve_gains

        several = len(problem.joints) > 1
        with one_set(out_dir) as tmp:   # complete or absent, like the scenario runs
            data["witness"] = [simulate_witness(j, resolve_gains(args.gains, j, only_joint=not several), tmp,
                                                f"{j.name}.witness" if several else "witness") for j in problem.joints]
        data["witness"] = [moved(w, out_dir) for w in data["witness"]]
    if args.json:
        _print_json(jsonable(data))
    else:
        for r in data["runs"]:
            m = r["metrics"]
            sys.stdout.write(f"{r['joint']} / {r['scenario']}: position tracking error RMS {m['position_rms_m'] * 1000:.3g} mm, "
                             f"force tracking error RMS {m['force_rms_N']:.3g} N, energy growth {m['energy_growth_1_per_s']:.3g} 1/s -> {r['trace']}\n")
        for w in data["witness"] or []:
            sys.stdout.write(f"{w['joint']} witness: {w['status']}" + (f" -> {w['trace']}" if w.get("trace") else "") + "\n")
    return EXIT_OK


def _cmd_sweep(args: argparse.Namespace) -> int:
    """``synth sweep SWEEP.yaml [--workers N] [--scheduler ADDRESS] [--scheduler-timeout S] [--resume] [--out DIR] [--json]``."""
    from synth.errors import InputError
    from synth.sweep.server import start_early

    start_early(args.sweep, args.workers, args.scheduler)   # local workers' imports overlap loading the sweep
    from synth.spec.sweep import load_sweep

    sweep = load_sweep(args.sweep)
    if args.scheduler and args.workers is not None:
        raise InputError("--workers: not used with --scheduler (the Dask cluster's workers solve the points); give one of them")
    if args.workers is not None and args.workers < 0:
        raise InputError(f"--workers: must be >= 0 (0 solves in this process), got {args.workers}")
    if not 0 < args.scheduler_timeout < float("inf"):
        raise InputError(f"--scheduler-timeout: must be a number of seconds > 0, got {args.scheduler_timeout:g}")
    out = args.out or Path("results") / sweep.name
    if not args.json:
        from synth.console import console

        console().print(f"[bold]synth sweep[/] {sweep.name}: {len(sweep.points)} points × {len(sweep.joints)} "
                        f"joint{'s' if len(sweep.joints) != 1 else ''} of {sweep.base_path.name}, method {sweep.spec.method}")
    from synth.sweep.figures import prepare, with_figures
    from synth.sweep.run import run_sweep
    from synth.sweep.summary import summary

    outcome = run_sweep(sweep, out, workers=args.workers, scheduler=args.scheduler, resume=args.resume, progress=True,
                        scheduler_timeout=args.scheduler_timeout, while_waiting=prepare)
    if outcome.interrupted:  # be quick: no figures, no table
        if args.json:
            _print_json(summary(outcome))
        saved = int(outcome.frame["point_key"].nunique()) if len(outcome.frame) else 0
        sys.stderr.write(f"interrupted: {saved} of {len(sweep.points)} points are saved in {outcome.parquet}; "
                         "run again with --resume to finish\n")
        raise KeyboardInterrupt
    outcome = with_figures(outcome, out)
    info = summary(outcome)
    if args.json:
        _print_json(info)
    else:
        from synth.console import sweep_table

        sweep_table(outcome.frame, info)
    return EXIT_OK


def _cmd_report(args: argparse.Namespace) -> int:
    from synth.errors import InputError
    from synth.report import write_report

    if not args.result.is_file():  # /dev/zero, a FIFO, a folder: refused before anything reads it
        raise InputError(f"{args.result}: " + ("is not a regular file (a folder, device or FIFO), expected the result.json "
                                               "written by synth solve" if args.result.exists() else "no such result file (run synth solve first)"))
    out = args.out or args.result.with_name(f"report.{args.format}")
    passes = write_report(args.result, args.format, out)
    sys.stdout.write(f"wrote {out}\n")
    if not passes:  # the gains in result.json fail the certificate re-checked now: the report says so
        sys.stderr.write(f"{args.result}: the gains fail the certificate re-checked against the problem file; "
                         f"{out} says why and gives no gains to run\n")
        return EXIT_UNSTABLE
    return EXIT_OK


COMMANDS: dict[str, Callable[[argparse.Namespace], int]] = {
    "check": _cmd_check, "solve": _cmd_solve, "simulate": _cmd_simulate, "sweep": _cmd_sweep, "report": _cmd_report,
}


def _print_json(data: dict[str, Any]) -> None:
    sys.stdout.write(json.dumps(data, indent=2, allow_nan=False) + "\n")


if __name__ == "__main__":
    sys.exit(main())
