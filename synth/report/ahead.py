"""A solve's report drawn ahead, in a helper process forked before the search (:class:`synth.forked.Helper`).

``solve`` with its sensitivity re-solves (the default) runs, after the search, three kinds of
work: the re-solves (which must run where the search ran: they start from its compiled problems
and remembered points), the time-domain verification, and the report (its figures are most of
it).  The CLI forks a helper right after loading the problem (whenever it will simulate or
report); while this process searches, the helper imports the simulator, matplotlib and the
report modules (:func:`setup`).  After the
search, :func:`prepare` there simulates each verified design and draws the report figures that
do not depend on the re-solves (Bode, transparency error, margins, the experiments), from a
provisional result.json holding everything but the re-solves; the figures are kept by their
inputs (:func:`synth.report.parallel.remember`).  This process meanwhile runs every re-solve.
Then :func:`reports` there writes the three reports of the final result.json: its content is
built afresh, and each figure whose inputs equal the provisional one's is the kept PNG, the
others (the price-of-robustness curve) are drawn then.  The same inputs draw the same bytes, so
the reports are those of a serial run; whatever the helper does not deliver, the CLI does itself.
Once this process only waits (its re-solves done, or none: ``--no-sensitivity``), it says so
(:func:`waiting`) and the helper shares the figures still to draw with a forked child.
"""

from __future__ import annotations

import dataclasses
import functools
import os
import shutil
import tempfile
from pathlib import Path
from typing import Any

__all__ = ["PROVISIONAL", "Ahead", "prepare", "reports", "setup", "simulations", "waiting", "with_simulations"]

PROVISIONAL = "provisional-result.json"
"""Name of the provisional result.json, in the scratch folder the CLI gives (removed once read)."""


def setup(problem: Any = None, reports: bool = True) -> None:
    """The helper's start, while the CLI's process searches: import the simulator and (``reports``)
    matplotlib's Agg canvas and the report modules, load the compiled simulation kernel (a short
    run of the first joint at its starting gains, whose result is dropped), keep figures from now
    on, and move what is loaded out of the garbage collector's way (:func:`gc.freeze`).

    Parameters
    ----------
    problem : Problem, optional
        The problem being solved (its first joint's short run).
    reports : bool
        The helper will draw and write the reports.
    """
    import gc

    if reports:
        import matplotlib.backends.backend_agg  # noqa: F401
        import matplotlib.figure  # noqa: F401

        import synth.report.content  # noqa: F401
        import synth.report.document  # noqa: F401
        import synth.report.html  # noqa: F401
        import synth.report.markdown  # noqa: F401
        from synth.report import canvas, parallel

        canvas._mathtext_parser()
        parallel.remember()
    try:
        from synth.model.twoport import joint_gains
        from synth.sim.inputs import resolve_scenario
        from synth.sim.run import run

        for joint in (problem.joints or [])[:1] if problem is not None else []:
            spec = resolve_scenario(problem, joint, "rubber-band")
            run(joint, joint_gains(joint, start=True), spec.model_copy(update={"duration_s": 0.01}))
    except Exception:   # a warm-up only: the real runs say what is wrong
        pass
    gc.freeze()


def prepare(problem: Any, result: Any, extras: dict[str, Any], simulate: bool, scratch: str | None) -> list[Any] | None:
    """In the helper: each verified joint's simulation, then the figures of the provisional report.

    Parameters
    ----------
    problem : Problem
    result : DesignResult
        The search's result, solved without simulation.
    extras : dict
        The keys the CLI adds to ``result.to_json()`` (command, problem file, its digest).
    simulate : bool
        Run :func:`synth.pipeline.simulations` (else the result has none).
    scratch : str, optional
        A folder of the CLI's for the provisional result.json; None: no report, no figures.

    Returns
    -------
    list of dict or None
        The simulations (one per verified joint), or None without ``simulate``.
    """
    sims = simulations(problem, result) if simulate else None
    if scratch is not None:
        from synth import report
        from synth.files import write_json_atomic

        path = Path(scratch) / PROVISIONAL
        write_json_atomic(path, {**(with_simulations(result, sims) if sims is not None else result).to_json(), **extras})
        try:
            report._report_with_figures(path)   # content and figures; the figures are kept
        finally:
            os.unlink(path)
    return sims


def waiting() -> None:
    """Nothing: the call the CLI's process sends when it only waits for the helper (its arrival is
    the news, :func:`synth.forked.caller_waiting`)."""


def simulations(problem: Any, result: Any) -> list[dict[str, Any]]:
    """The time-domain verification of each verified joint of ``result`` (solved without it), in order.

    Here rather than in :mod:`synth.pipeline`: the helper needs no optimizer.

    Parameters
    ----------
    problem : Problem
    result : DesignResult

    Returns
    -------
    list of dict
        :func:`synth.sim.experiments.verification_metrics` of each verified joint.
    """
    from synth.sim.experiments import verification_metrics

    joints = {j.name: j for j in problem.joints or []}
    return [verification_metrics(problem, joints[j.name], j.gains) for j in result.joints if j.verified]


def with_simulations(result: Any, sims: list[dict[str, Any]]) -> Any:
    """``result`` with :func:`simulations`' values as its verified joints' ``simulation``.

    Parameters
    ----------
    result : DesignResult
    sims : list of dict
        One per verified joint, in order.

    Returns
    -------
    DesignResult
    """
    it = iter(sims)
    return dataclasses.replace(result, joints=tuple(dataclasses.replace(j, simulation=next(it)) if j.verified else j
                                                    for j in result.joints))


def reports(result_path: str) -> bool:
    """In the helper: write report.html, report.md (and its figures) and report.json beside ``result_path``.

    Parameters
    ----------
    result_path : str
        The final result.json.

    Returns
    -------
    bool
        True once written.
    """
    from synth.report import FORMATS, write_report

    path = Path(result_path)
    for fmt in FORMATS:
        write_report(path, fmt, path.with_name(f"report.{fmt}"))
    return True


class Ahead:
    """The CLI's side of a solve's helper: what it asks of it, in order (:func:`prepare`, then
    :func:`reports`), and its scratch folder; every answer it does not get is None or False, and
    the caller then does that work itself."""

    def __init__(self, helper: Any, simulate: bool, reports: bool) -> None:
        self.helper, self.simulate, self.reports, self.pending = helper, simulate, reports, 0
        self.scratch = tempfile.mkdtemp(prefix="synth-ahead-") if reports else None

    @classmethod
    def start(cls, problem: Any, simulate: bool, reports: bool) -> "Ahead | None":
        """Fork the helper (:meth:`synth.forked.Helper.start`: only with a second core to give).

        Parameters
        ----------
        problem : Problem
            The loaded problem (:func:`setup` warms the simulator up on it).
        simulate : bool
            It will simulate the verified designs.
        reports : bool
            It will write the reports.

        Returns
        -------
        Ahead or None
        """
        from synth.forked import Helper

        helper = Helper.start(functools.partial(setup, problem, reports))
        return None if helper is None else cls(helper, simulate, reports)

    def prepare(self, problem: Any, result: Any, extras: dict[str, Any]) -> None:
        """Ask for :func:`prepare` of the search's ``result``.

        Parameters
        ----------
        problem : Problem
        result : DesignResult
        extras : dict
            The keys the CLI adds to ``result.to_json()``.
        """
        self.helper.call(prepare, problem, result, extras, self.simulate, self.scratch)
        self.pending += 1

    def _replies(self) -> list[tuple[bool, Any]]:
        """The pending replies; first the helper is told that this process now only waits
        (:func:`waiting`: it may then fork to draw, :func:`synth.forked.caller_waiting`)."""
        if not self.pending:
            return []
        self.helper.call(waiting)
        out = [self.helper.reply() for _ in range(self.pending + 1)]
        self.pending = 0
        return out[:-1]

    def simulations(self) -> list[Any] | None:
        """The simulations of :meth:`prepare`, or None when the helper did not deliver them.

        Returns
        -------
        list of dict or None
        """
        got = self._replies()
        return got[0][1] if got and got[0][0] else None

    def write_reports(self, result_path: Path) -> bool:
        """The helper writes the three reports of ``result_path`` (:func:`reports`), then is closed.

        Parameters
        ----------
        result_path : Path
            The final result.json.

        Returns
        -------
        bool
            False when it did not write them.
        """
        self._replies()
        self.helper.call(reports, str(result_path))
        ok, _ = self.helper.reply()
        self.close()
        return bool(ok)

    def close(self) -> None:
        """Kill the helper (it writes nothing more) and remove the scratch folder; idempotent."""
        self.helper.close()
        if self.scratch is not None:
            shutil.rmtree(self.scratch, ignore_errors=True)
