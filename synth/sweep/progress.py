"""The rich progress bar of ``synth sweep`` on stderr: points done, rate and ETA, failures."""

from __future__ import annotations

import time

__all__ = ["ProgressBar"]


class ProgressBar:
    """A rich progress bar on stderr: points done, rate and ETA of this run, failures.

    Parameters
    ----------
    name : str
        The sweep's name (the bar's label).
    total : int
        Points of the sweep.
    done : int
        Points already saved (kept from an earlier run).
    """

    def __init__(self, name: str, total: int, done: int) -> None:
        from rich.console import Console
        from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

        self.progress = Progress(TextColumn("[bold]{task.description}"), BarColumn(), MofNCompleteColumn(),
                                 TextColumn("{task.fields[rate]}"), TimeElapsedColumn(), TextColumn("{task.fields[eta]}"),
                                 TextColumn("{task.fields[failed]}"), console=Console(stderr=True), transient=False,
                                 refresh_per_second=4)   # the driver shares the cores with the workers
        self.task = self.progress.add_task(name, total=total, completed=done, failed="", rate="– pt/s", eta="ETA –")
        self.base, self.t0 = done, time.perf_counter()

    def start(self) -> None:
        """Show the bar."""
        self.progress.start()

    def stop(self) -> None:
        """Leave the bar as it is."""
        self.progress.stop()

    def update(self, done: int, total: int, failed: int) -> None:
        """Show ``done`` of ``total`` points, ``failed`` of them without a design.

        Parameters
        ----------
        done, total, failed : int
            Points saved, points of the sweep, saved points with a failed row.
        """
        elapsed = time.perf_counter() - self.t0
        rate = (done - self.base) / elapsed if elapsed > 0 and done > self.base else 0.0
        eta = f"ETA {_clock((total - done) / rate)}" if rate > 0 else "ETA –"
        self.progress.update(self.task, completed=done, total=total, rate=f"{rate:.2f} pt/s" if rate else "– pt/s",
                             eta=eta, failed=f"[red]{failed} failed[/]" if failed else "")


def _clock(seconds: float) -> str:
    """``h:mm:ss`` of ``seconds``."""
    s = int(round(seconds))
    return f"{s // 3600}:{s // 60 % 60:02d}:{s % 60:02d}"
