"""How a command stops: SIGTERM raised as KeyboardInterrupt like SIGINT, and a watchdog thread that
exits 130 when a long C++ call holds the main thread past a signal (docs/problem-format.md: every
verb exits 130 when interrupted, "interrupted" on stderr, nothing half-written)."""

from __future__ import annotations

import os
import signal
import sys
import threading
import time
from typing import Any, Callable

__all__ = ["EXIT_INTERRUPTED", "sigterm_as_interrupt", "start_watchdog"]

EXIT_INTERRUPTED = 130
"""The exit code of an interrupted command (SIGINT or SIGTERM)."""


def _raise_interrupt(signum: int, frame: Any) -> None:
    raise KeyboardInterrupt


def sigterm_as_interrupt() -> Any:
    """Make SIGTERM raise KeyboardInterrupt like SIGINT (same clean-up); the previous handler, or None.

    (IPOPT's iterations check signals: CasADi returns ``NonIpopt_Exception_Thrown``, re-raised by synth.optimize.nlp.)
    """
    try:
        return signal.signal(signal.SIGTERM, _raise_interrupt)
    except ValueError:  # not the main thread
        return None


def start_watchdog() -> Callable[[], None]:
    """The last resort behind SIGINT and SIGTERM: exit 130 when the main thread cannot see the signal.

    Python runs handlers only between bytecodes, so a long C++ call that releases the GIL
    (``casadi.nlpsol`` building IPOPT's derivatives: ~13 s for the PSM problem under load) would
    hold Ctrl-C.  The C handler also writes the signal number to a wake-up pipe; a thread reads it
    and watches the main thread's frame: if it moves within 1.2 s, the KeyboardInterrupt clean-up
    runs; if not, ``interrupted`` and ``os._exit(130)``.  Outputs are renamed into place with both
    signals blocked, so at worst a ``.tmp-*`` folder is left.  Returns the function that removes it.
    """
    if threading.current_thread() is not threading.main_thread():
        return lambda: None
    r, w = os.pipe()
    os.set_blocking(w, False)
    previous, main_id = signal.set_wakeup_fd(w, warn_on_full_buffer=False), threading.main_thread().ident

    def where() -> tuple[int, int] | None:
        frame = sys._current_frames().get(main_id)  # type: ignore[arg-type]
        return None if frame is None else (id(frame), frame.f_lasti)

    def watch() -> None:
        while (data := os.read(r, 64)) and 0 not in data:   # a zero byte: stop
            if {int(signal.SIGINT), int(signal.SIGTERM)} & set(data):
                first, deadline = where(), time.monotonic() + 1.2
                while time.monotonic() < deadline and where() == first:  # moved: Python raises KeyboardInterrupt
                    time.sleep(0.05)
                if where() == first:
                    os.write(2, b"interrupted\n")
                    os._exit(EXIT_INTERRUPTED)
        os.close(r)

    def stop() -> None:
        signal.set_wakeup_fd(previous)
        os.write(w, b"\0"), os.close(w)

    threading.Thread(target=watch, daemon=True, name="synth-interrupt-watchdog").start()
    return stop
