"""synth.report.parallel: a forked child draws part of the figures; the outcome is the serial one."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import pytest

import synth.report as report
from synth import forked
from synth.report import content, figures, parallel

PARENT = os.getpid()


def _where(tag: str) -> tuple[str, int]:
    return tag, os.getpid()


def _fail() -> Any:
    raise ValueError("cannot draw this")


def _die_in_child() -> Any:
    if os.getpid() != PARENT:
        os._exit(3)        # the child dies without sending anything
    return "drawn here", os.getpid()


@pytest.mark.parametrize("names, here, child", [
    (["Bode plot", "transparency error", "margins", "scenario a", "scenario b"], [0, 1, 3], [2, 4]),   # 7.5 : 5.5 + 0.5
    (["Bode plot", "transparency error", "margins", "scenario a", "scenario b", "price of robustness"],
     [0, 1, 3], [2, 4, 5]),                                                                           # 7.5 : 6.5 + 0.5
    (["x", "y", "z"], [0, 2], [1]),
])
def test_split_covers_every_job_once_and_balances(names: list[str], here: list[int], child: list[int]) -> None:
    got = parallel.split(names)
    assert got == (here, child)
    assert sorted(got[0] + got[1]) == list(range(len(names)))


def test_a_child_draws_part_and_order_is_kept(forking: None) -> None:
    jobs = [(f"scenario {i}", lambda i=i: _where(f"job {i}")) for i in range(5)]
    out = parallel.draw(jobs)
    assert [o[1][0] for o in out] == [f"job {i}" for i in range(5)]
    assert all(ok for ok, _ in out)
    pids = {o[1][1] for o in out}
    assert PARENT in pids and len(pids) == 2            # two processes drew


def test_failures_are_reported_from_either_side(forking: None) -> None:
    jobs = [("a", _fail), ("b", lambda: _where("b")), ("c", _fail), ("d", lambda: _where("d"))]
    out = parallel.draw(jobs)
    assert out[0] == (False, "ValueError: cannot draw this") and out[2] == (False, "ValueError: cannot draw this")
    assert out[1][1][0] == "b" and out[3][1][0] == "d"


def test_a_dead_child_s_share_is_drawn_here(forking: None) -> None:
    jobs = [(f"scenario {i}", _die_in_child) for i in range(4)]
    out = parallel.draw(jobs)
    assert out == [(True, ("drawn here", PARENT))] * 4


def test_serial_when_switched_off_or_busy(monkeypatch: pytest.MonkeyPatch) -> None:
    jobs = [(f"scenario {i}", lambda: _where("x")) for i in range(4)]
    monkeypatch.setattr(parallel, "PARALLEL", False)
    assert {o[1][1] for o in parallel.draw(jobs)} == {PARENT}
    monkeypatch.setattr(parallel, "PARALLEL", True)
    monkeypatch.setattr(forked, "idle_cpu", lambda: False)
    assert {o[1][1] for o in parallel.draw(jobs)} == {PARENT}
    monkeypatch.setattr(forked, "idle_cpu", lambda: True)
    assert {o[1][1] for o in parallel.draw(jobs[:2])} == {PARENT}     # too few to share


def test_report_figures_are_the_same_bytes_either_way(result: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    report._CACHE.clear()
    joint = content.build(result).joints[0]
    monkeypatch.setattr(parallel, "PARALLEL", False)
    serial = figures.render(joint)
    monkeypatch.setattr(parallel, "PARALLEL", True)
    monkeypatch.setattr(forked, "PARALLEL", True)
    monkeypatch.setattr(forked, "cpus", lambda: 2)
    monkeypatch.setattr(forked, "idle_cpu", lambda: True)
    shared = figures.render(joint)
    assert [f.key for f in shared] == [f.key for f in serial] and len(serial) >= 5
    assert [f.png for f in shared] == [f.png for f in serial]
