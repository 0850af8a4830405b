"""synth.forked: a forked child runs part of independent jobs; the values are the serial ones.

Every path is checked by what it returns and by which process ran each job (the jobs return
their pid): a child that takes part, a job that fails only in the child or everywhere, a child
that dies before or in the middle of its share, an overdue child, the serial fallbacks, and an
interrupt (in-process, a real SIGINT to a subprocess, and ``solve`` interrupted while a forked
child runs part of its sensitivity re-solves), which must leave no child behind.
"""

from __future__ import annotations

import contextlib
import os
import signal
import subprocess
import sys
import textwrap
import threading
import time
from pathlib import Path
from typing import Any, Iterator

import pytest

from synth import forked
from helpers import REPO, alive, previous_set, reap_session

PARENT = os.getpid()


def _where(tag: Any) -> tuple[Any, int]:
    return tag, os.getpid()


def _mark(path: Path) -> None:
    """Write this process's pid to ``path`` at once (a reader never sees it half-written)."""
    tmp = path.with_suffix(f".{os.getpid()}")
    tmp.write_text(str(os.getpid()))
    os.replace(tmp, path)


# ------------------------------------------------------------------------------------------
# split


@pytest.mark.parametrize("weights, head, here, expected", [
    ([3.0, 2.0, 3.0, 2.5, 2.5], 0.5, (), ([0, 1, 3], [2, 4])),    # 7.5 here : 5.5 + 0.5 there
    ([1.0, 1.0], 0.0, (), ([0], [1])),                            # a tie goes here first
    ([1.0, 1.0], 0.5, (), ([0], [1])),
    ([1.0, 1.0, 1.0], 0.0, (), ([0, 2], [1])),
    ([3.0, 3.0, 3.0, 1.8, 0.5, 0.4], 0.1, (0,), ([0, 2], [1, 3, 4, 5])),   # job 0 stays here
    ([1.0, 5.0], 0.0, (0, 1), ([0, 1], [])),                      # everything pinned here
    ([], 0.0, (), ([], [])),
])
def test_split_covers_every_job_once_and_balances(weights: list[float], head: float, here: tuple[int, ...],
                                                  expected: tuple[list[int], list[int]]) -> None:
    got = forked.split(weights, head, here)
    assert got == expected
    assert sorted(got[0] + got[1]) == list(range(len(weights)))


# ------------------------------------------------------------------------------------------
# the parallel path


def test_a_child_runs_part_and_the_values_are_the_serial_ones(forking: None) -> None:
    jobs = [lambda i=i: _where(i * i) for i in range(6)]
    out = forked.run(jobs)
    assert [v for v, _ in out] == [i * i for i in range(6)]
    pids = [p for _, p in out]
    assert pids.count(PARENT) == 3 and len(set(pids)) == 2       # three here, three in one child
    serial = forked.run(jobs, fork=False)
    assert [v for v, _ in serial] == [v for v, _ in out] and {p for _, p in serial} == {PARENT}


def test_weights_and_pinned_jobs_decide_the_sides(forking: None) -> None:
    jobs = [lambda i=i: _where(i) for i in range(4)]
    out = forked.run(jobs, [5.0, 1.0, 1.0, 1.0], here=[3])
    assert [v for v, _ in out] == [0, 1, 2, 3]
    here = [i for i, (_, p) in enumerate(out) if p == PARENT]
    assert here == [1, 2, 3]                                       # 3 pinned; 5.0 alone balances 1+1+1


def test_large_values_come_back_while_this_side_works(forking: None) -> None:
    """Values far larger than a pipe's buffer: the child is not stalled until this side is done."""
    big = [lambda i=i: (bytes([i]) * 3_000_000, os.getpid()) for i in range(4)]
    out = forked.run(big)
    assert [v for v, _ in out] == [bytes([i]) * 3_000_000 for i in range(4)]
    assert len({p for _, p in out}) == 2


def test_the_setup_hook_runs_in_the_child_only(forking: None) -> None:
    state = {"child": False}

    def setup() -> None:
        state["child"] = True

    jobs = [lambda: (state["child"], os.getpid()), lambda: (state["child"], os.getpid())]
    out = forked.run(jobs, setup=setup)
    assert out[0] == (False, PARENT) and out[1][0] is True and out[1][1] != PARENT
    assert state["child"] is False


def test_a_failing_setup_delivers_nothing_and_its_jobs_run_here(forking: None) -> None:
    def setup() -> None:
        raise RuntimeError("no fonts")

    out = forked.run([lambda: _where("a"), lambda: _where("b")], setup=setup)
    assert out == [("a", PARENT), ("b", PARENT)]


def test_a_job_failing_in_the_child_only_is_run_again_here(forking: None) -> None:
    def flaky() -> tuple[str, int]:
        if os.getpid() != PARENT:
            raise ValueError("only in the child")
        return _where("again here")

    out = forked.run([lambda: _where("a"), flaky, lambda: _where("c"), lambda: _where("d")])
    assert out[1] == ("again here", PARENT)
    assert [v for v, _ in out] == ["a", "again here", "c", "d"]
    assert out[3][1] != PARENT                                    # the child went on after the failure


def test_a_job_failing_everywhere_raises_here_and_leaves_no_child(forking: None, tmp_path: Path) -> None:
    marker = tmp_path / "child.pid"

    def child_pid() -> int:
        _mark(marker)
        return os.getpid()

    def fails() -> None:
        raise ValueError("cannot")

    with pytest.raises(ValueError, match="cannot"):
        forked.run([lambda: 0, child_pid, lambda: 1, fails])     # 0, 2 here; 1, 3 in the child
    pid = int(marker.read_text())
    assert pid != PARENT and not alive(pid)


def test_a_child_that_dies_at_once_delivers_nothing(forking: None) -> None:
    def dies() -> tuple[str, int]:
        if os.getpid() != PARENT:
            os._exit(3)
        return _where("drawn here")

    assert forked.run([dies] * 4) == [("drawn here", PARENT)] * 4


def test_a_child_that_dies_halfway_keeps_what_it_delivered(forking: None) -> None:
    def second_dies() -> tuple[str, int]:
        if os.getpid() != PARENT:
            os._exit(3)
        return _where("done here")

    out = forked.run([lambda: _where("a"), lambda: _where("b"), lambda: _where("c"), second_dies])
    assert out[1][0] == "b" and out[1][1] != PARENT               # delivered before the child died
    assert out[3] == ("done here", PARENT)


def test_an_overdue_child_is_killed_and_its_jobs_run_here(forking: None, monkeypatch: pytest.MonkeyPatch,
                                                         tmp_path: Path) -> None:
    monkeypatch.setattr(forked, "GRACE_S", 0.3)
    marker = tmp_path / "child.pid"

    def stuck() -> tuple[str, int]:
        if os.getpid() != PARENT:
            _mark(marker)
            time.sleep(600)
        return _where("here")

    t0 = time.monotonic()
    out = forked.run([lambda: _where("a"), stuck])
    assert out == [("a", PARENT), ("here", PARENT)]
    assert time.monotonic() - t0 < 30
    assert not marker.exists() or not alive(int(marker.read_text()))   # killed, perhaps before it began


# ------------------------------------------------------------------------------------------
# serial fallbacks


def test_serial_when_switched_off_busy_one_cpu_or_one_job(forking: None, monkeypatch: pytest.MonkeyPatch) -> None:
    jobs = [lambda: _where("x")] * 4
    for name, value in [("PARALLEL", False), ("idle_cpu", lambda: False), ("cpus", lambda: 1)]:
        with monkeypatch.context() as m:
            m.setattr(forked, name, value)
            assert not forked.should_fork(4)
            assert {p for _, p in forked.run(jobs)} == {PARENT}
    assert forked.should_fork(4) and not forked.should_fork(1)
    assert forked.run(jobs[:1]) == [("x", PARENT)]
    assert forked.run([]) == []


@pytest.mark.parametrize("load, others, idle", [
    (0.4, 0, True), (1.49, 0, True),       # a CPU free by the average and right now
    (1.5, 0, False), (3.0, 0, False),      # the average says busy
    (0.4, 1, False), (0.4, 2, False),      # another process is running right now (the average lags it)
    (0.4, None, True),                     # /proc cannot tell: the average decides
])
def test_idle_cpu_by_the_load_average_and_what_runs_now(monkeypatch: pytest.MonkeyPatch, load: float,
                                                       others: int | None, idle: bool) -> None:
    monkeypatch.setattr(forked, "cpus", lambda: 2)
    monkeypatch.setattr(forked.os, "getloadavg", lambda: (load, load, load))
    monkeypatch.setattr(forked, "_running_elsewhere", lambda: others)
    assert forked.idle_cpu() is idle


def test_running_elsewhere_sees_another_busy_process() -> None:
    hog = subprocess.Popen([sys.executable, "-c", "while True: pass"])
    try:
        time.sleep(0.3)                       # started and spinning
        n = forked._running_elsewhere()
    finally:
        hog.kill()
        hog.wait()
    assert n is not None and n >= 1           # the hog (this process's own running thread is not counted)


def test_serial_off_the_main_thread_even_when_asked_to_fork(forking: None) -> None:
    got: list[Any] = []
    t = threading.Thread(target=lambda: got.append((forked.should_fork(4), forked.run([lambda: _where(1)] * 4, fork=True))))
    t.start()
    t.join()
    assert got[0][0] is False and {p for _, p in got[0][1]} == {PARENT}


def test_a_run_inside_a_run_stays_serial(forking: None) -> None:
    def nested() -> tuple[list[int], int]:
        return [p for _, p in forked.run([lambda: _where(0)] * 3)], os.getpid()

    out = forked.run([nested, nested])
    for inner, pid in out:
        assert set(inner) == {pid}                                 # no grandchild, no second child here
    assert {pid for _, pid in out} != {PARENT}                     # the outer run did fork


def test_weights_must_match_the_jobs() -> None:
    with pytest.raises(ValueError, match="2 given for 3 jobs"):
        forked.run([lambda: 0] * 3, [1.0, 1.0])


# ------------------------------------------------------------------------------------------
# interrupts


def test_an_interrupt_here_kills_the_child_first(forking: None, tmp_path: Path) -> None:
    marker = tmp_path / "child.pid"

    def long_in_child() -> None:
        _mark(marker)
        time.sleep(600)

    def interrupted_here() -> None:
        deadline = time.monotonic() + 30
        while not marker.exists() and time.monotonic() < deadline:
            time.sleep(0.01)
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        forked.run([interrupted_here, long_in_child])
    pid = int(marker.read_text())
    assert pid != PARENT and not alive(pid)


SCRIPT = textwrap.dedent("""
    import os, sys, time
    from synth import forked
    forked.idle_cpu = lambda: True
    forked.cpus = lambda: 2
    marker, how = sys.argv[1], sys.argv[2]
    def child():
        open(marker + ".tmp", "w").write(str(os.getpid()))
        os.replace(marker + ".tmp", marker)
        time.sleep(600)
    def here():
        if how == "exit":          # the CLI's watchdog leaves through os._exit: no clean-up runs
            while not os.path.exists(marker):
                time.sleep(0.01)
            os._exit(130)
        time.sleep(600)
    try:
        forked.run([here, child])
    except KeyboardInterrupt:
        sys.exit(130)
""")


@pytest.mark.parametrize("how", ["sigint", "exit"])
def test_no_child_outlives_an_interrupted_or_vanished_parent(tmp_path: Path, how: str) -> None:
    marker = tmp_path / "child.pid"
    p = subprocess.Popen([sys.executable, "-c", SCRIPT, str(marker), how], cwd=REPO, start_new_session=True,
                         env={**os.environ, "PYTHONPATH": str(REPO)})
    with _reaped(p):
        deadline = time.monotonic() + 60
        while not marker.exists() or not marker.read_text():
            assert p.poll() is None or how == "exit", "the script ended before its child started"
            assert time.monotonic() < deadline, "no child within 60 s"
            time.sleep(0.02)
        child = int(marker.read_text())
        if how == "sigint":
            time.sleep(0.1)
            p.send_signal(signal.SIGINT)            # to the parent alone
        assert p.wait(timeout=30) == 130
        deadline = time.monotonic() + 5            # the kernel kills an orphan at once (PR_SET_PDEATHSIG)
        while alive(child) and time.monotonic() < deadline:
            time.sleep(0.02)
        assert not alive(child)


@contextlib.contextmanager
def _reaped(p: subprocess.Popen[bytes]) -> Iterator[None]:
    """Whatever is left of ``p``'s session is killed on the way out."""
    try:
        yield
    finally:
        reap_session(p)


def _children(pid: int) -> list[int]:
    out = []
    for task in Path(f"/proc/{pid}/task").glob("*"):
        try:
            out += [int(x) for x in (task / "children").read_text().split()]
        except OSError:
            pass
    return out


FORCED = ("import sys; import synth.forked as f; f.idle_cpu = lambda: True; f.cpus = lambda: 2; "
          "import synth.cli as c; sys.exit(c.main(sys.argv[1:]))")


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_solve_interrupted_during_the_forked_re_solves_leaves_no_child(tmp_path: Path, sig: int) -> None:
    """Exit 130 within 2 s (docs/problem-format.md), the previous result set kept byte for byte, no
    child left; forking forced in the subprocess, the signal to the synth process alone as soon as
    it has a child (the sensitivity's)."""
    out = tmp_path / "out"
    out.mkdir()
    before = previous_set(out)
    err = tmp_path / "err.txt"
    with open(err, "wb") as f:
        p = subprocess.Popen([sys.executable, "-c", FORCED, "solve", str(REPO / "problems" / "davinci_psm.yaml"),
                              "--out", str(out)], cwd=REPO, stdout=subprocess.DEVNULL, stderr=f,
                             start_new_session=True, env={**os.environ, "PYTHONPATH": str(REPO)})
    with _reaped(p):
        deadline = time.monotonic() + 300
        while not (kids := _children(p.pid)):
            assert p.poll() is None, f"the solve ended (exit {p.returncode}) before it forked: {err.read_text()[-2000:]}"
            assert time.monotonic() < deadline, "no child within 300 s"
            time.sleep(0.005)
        sent = time.monotonic()
        p.send_signal(sig)
        p.wait(timeout=60)
        seconds = time.monotonic() - sent
        deadline = time.monotonic() + 5
        while any(map(alive, kids)) and time.monotonic() < deadline:
            time.sleep(0.05)
        left = [k for k in kids if alive(k)]
    text = err.read_text()
    assert p.returncode == 130, text
    assert text.strip().splitlines()[-1] == "interrupted" and "Traceback" not in text, text
    assert seconds <= 2.0, f"{seconds:.2f} s from the signal to the exit"
    assert not left, f"the child outlived the run: {left}"
    assert {n: (out / n).read_bytes() for n in before} == before
