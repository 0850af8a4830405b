"""synth.forked.Helper: one forked process serving calls in order (the solve's helper, forked before its search).

Checked by what the calls return and which process ran them: values in order, a call that raises
there (the helper goes on), a helper that dies or is overdue (the caller is told, nothing is left
running), no helper when forking is off or the machine is busy, :func:`synth.forked.run` serial
while a helper lives and forking again after :meth:`~synth.forked.Helper.close`, and no helper
outliving an interrupted parent.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path
from typing import Any

import pytest

from synth import forked
from helpers import REPO, alive, reap_session

PARENT = os.getpid()


def _square(x: int) -> tuple[int, int]:
    return x * x, os.getpid()


def _fail(x: int) -> Any:
    raise ValueError(f"no {x}")


def _die() -> Any:
    os._exit(3)


def _nap(seconds: float) -> int:
    time.sleep(seconds)
    return os.getpid()


_STATE = {"set": False}


def _set() -> None:
    _STATE["set"] = True


def _get() -> bool:
    return _STATE["set"]


def test_calls_are_served_in_order_by_one_other_process(forking: None) -> None:
    h = forked.Helper.start()
    assert h is not None
    try:
        for x in (2, 3):
            h.call(_square, x)
        first, second = h.reply(), h.reply()
        assert first[0] and second[0] and first[1][0] == 4 and second[1][0] == 9
        assert first[1][1] == second[1][1] == h.pid != PARENT
        h.call(bytes, 3_000_000)                       # larger than a pipe's buffer
        assert h.reply() == (True, bytes(3_000_000))
    finally:
        pid = h.pid
        h.close()
    assert not alive(pid) and h.reply() == (False, "the helper is closed")
    h.close()                                          # idempotent


def test_several_calls_in_flight_reply_in_order_whatever_their_sizes(forking: None) -> None:
    """Replies written back to back (one read may hold more than one): each reply is its own."""
    h = forked.Helper.start()
    assert h is not None
    try:
        sizes = [10, 0, 200_000, 3, 70_000, 1]
        for n in sizes:
            h.call(bytes, n)
        time.sleep(0.2)                                # all of them written before the first is read
        assert [h.reply() for _ in sizes] == [(True, bytes(n)) for n in sizes]
    finally:
        h.close()


def _waiting_then(seconds: float) -> bool:
    deadline = time.monotonic() + seconds
    while not forked.caller_waiting() and time.monotonic() < deadline:
        time.sleep(0.01)
    return forked.caller_waiting()


def test_the_helper_sees_when_its_caller_waits_and_may_then_fork(forking: None) -> None:
    assert forked.caller_waiting() is False            # not a helper
    h = forked.Helper.start()
    assert h is not None
    try:
        h.call(_waiting_then, 0.3)
        assert h.reply() == (True, False)              # nothing sent after it: the caller is busy
        h.call(_waiting_then, 30)
        h.call(os.getpid)                              # the caller moves on: it waits now
        assert h.reply() == (True, True) and h.reply() == (True, h.pid)
        h.call(_forks_when_lent)
        h.call(os.getpid)
        ok, (inside, lent) = h.reply()
        assert ok and set(inside) == {h.pid} and len(set(lent)) == 2
        assert h.reply() == (True, h.pid)
    finally:
        h.close()


def _forks_when_lent() -> tuple[list[int], list[int]]:
    """Serial inside the helper; lent (its caller has sent the next call), run forks once."""
    inside = forked.run([os.getpid] * 4, fork=True)
    _waiting_then(30)
    with forked.lent():
        lent = forked.run([os.getpid] * 4, fork=True)
    assert forked.run([os.getpid] * 2, fork=True) == [os.getpid()] * 2     # serial again after it
    return inside, lent


def test_a_call_that_raises_is_reported_and_the_helper_goes_on(forking: None) -> None:
    h = forked.Helper.start()
    assert h is not None
    try:
        h.call(_fail, 7)
        assert h.reply() == (False, "ValueError: no 7")
        h.call(_square, 5)
        assert h.reply()[1][0] == 25
    finally:
        h.close()


def test_the_setup_runs_in_the_helper_only(forking: None) -> None:
    h = forked.Helper.start(_set)
    assert h is not None
    try:
        h.call(_get)
        assert h.reply() == (True, True) and _STATE["set"] is False
    finally:
        h.close()


def test_a_helper_that_dies_or_is_overdue_is_reported_and_gone(forking: None) -> None:
    h = forked.Helper.start()
    assert h is not None
    pid = h.pid
    h.call(_die)
    ok, why = h.reply()
    assert not ok and "died" in why and not alive(pid)
    h = forked.Helper.start()
    assert h is not None
    pid = h.pid
    h.call(_nap, 60)
    t0 = time.monotonic()
    ok, why = h.reply(timeout=0.3)
    assert not ok and "overdue" in why and time.monotonic() - t0 < 5 and not alive(pid)


def test_no_helper_when_forking_is_off_or_the_machine_busy(forking: None, monkeypatch: pytest.MonkeyPatch) -> None:
    for name, value in [("PARALLEL", False), ("idle_cpu", lambda: False), ("cpus", lambda: 1)]:
        with monkeypatch.context() as m:
            m.setattr(forked, name, value)
            assert forked.Helper.start() is None
    assert forked.Helper.start(fork=False) is None


def test_run_stays_serial_while_a_helper_lives_and_forks_after(forking: None) -> None:
    h = forked.Helper.start()
    assert h is not None
    try:
        assert forked.Helper.start() is None                      # one helper at a time
        out = forked.run([lambda: os.getpid()] * 4)
        assert out == [PARENT] * 4
        h.call(forked.run, [os.getpid] * 4)                      # and serial inside it too
        ok, pids = h.reply()
        assert ok and set(pids) == {h.pid}
    finally:
        h.close()
    assert len(set(forked.run([lambda: os.getpid()] * 4))) == 2


SCRIPT = textwrap.dedent("""
    import os, sys, time
    from synth import forked
    forked.idle_cpu = lambda: True
    forked.cpus = lambda: 2
    marker, how = sys.argv[1], sys.argv[2]
    h = forked.Helper.start()
    open(marker + ".tmp", "w").write(str(h.pid))
    os.replace(marker + ".tmp", marker)
    h.call(time.sleep, 600)
    try:
        if how == "exit":          # the CLI's watchdog leaves through os._exit: no clean-up runs
            time.sleep(0.2)
            os._exit(130)
        h.reply()
    except KeyboardInterrupt:
        h.close()
        sys.exit(130)
""")


@pytest.mark.parametrize("how", ["sigint", "exit"])
def test_no_helper_outlives_an_interrupted_or_vanished_parent(tmp_path: Path, how: str) -> None:
    marker = tmp_path / "helper.pid"
    p = subprocess.Popen([sys.executable, "-c", SCRIPT, str(marker), how], cwd=REPO, start_new_session=True,
                         env={**os.environ, "PYTHONPATH": str(REPO)})
    try:
        deadline = time.monotonic() + 60
        while not marker.exists():
            assert time.monotonic() < deadline, "no helper within 60 s"
            time.sleep(0.02)
        helper = int(marker.read_text())
        if how == "sigint":
            time.sleep(0.3)
            p.send_signal(signal.SIGINT)            # to the parent alone
        assert p.wait(timeout=30) == 130
        deadline = time.monotonic() + 5
        while alive(helper) and time.monotonic() < deadline:
            time.sleep(0.02)
        assert not alive(helper)
    finally:
        reap_session(p)
