"""The figures' head start (synth.sweep.figures.prepare) and the driver's ``while_waiting`` hook
that ``synth sweep`` starts it from (synth.sweep.run)."""

from __future__ import annotations

from concurrent.futures import Future
from typing import Any

import synth.sweep.figures as figures
import synth.sweep.run as run
from synth.spec.sweep import load_sweep
from synth.sweep.worker import solve_points

from helpers import write_sweep


class Pool:
    """A synchronous pool that logs its submissions into a shared event list."""

    def __init__(self, events: list[str]) -> None:
        self.slots, self.where, self.events = 1, "pool", events

    def submit(self, tasks: list[dict[str, Any]], key: str) -> Future:
        self.events.append("submit")
        f: Future = Future()
        f.set_result(solve_points(tasks))
        return f

    def wait(self, futures: list[Future], timeout: float) -> list[Future]:
        self.events.append("wait")
        return futures

    def broken(self, excs: list[BaseException]) -> bool:
        return False

    def close(self, cancel: bool = False) -> None:
        pass


def test_while_waiting_runs_once_after_the_first_submission(tmp_path, monkeypatch) -> None:
    sw = load_sweep(write_sweep(tmp_path, {"grid": {"robot.slave.damping": [1.2, 2.4, 3.6]}}))
    events: list[str] = []
    monkeypatch.setattr(run, "_Local", lambda workers, method, simulate: Pool(events))
    out = run.run_sweep(sw, tmp_path / "pool", workers=1, while_waiting=lambda: events.append("hook"))
    assert out.computed == 3 and events.count("hook") == 1
    assert events.index("submit") < events.index("hook") < events.index("wait")
    seen: list[str] = []
    here = run.run_sweep(sw, tmp_path / "here", workers=0, while_waiting=lambda: seen.append("hook"))
    assert seen == ["hook"] and here.computed == 3
    assert list(here.frame["objective"]) == list(out.frame["objective"])


def test_prepare_starts_one_thread_and_the_figures_wait_for_it(grid_sweep, tmp_path, monkeypatch) -> None:
    monkeypatch.setattr(figures, "_PREPARING", [])
    figures.prepare()
    figures.prepare()
    assert len(figures._PREPARING) == 1 and figures._PREPARING[0].daemon
    df = run.run_sweep(load_sweep(grid_sweep), tmp_path / "g", workers=0).frame
    paths = figures.summary_figures(df, tmp_path / "figs", name="g")
    assert not figures._PREPARING[0].is_alive()
    assert [p.name for p in paths] == ["g_inertia_cancellation.png", "g_objective.png", "g_gains.png"]
    assert all(p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" for p in paths)
