"""Drawing a report figure into PNG bytes cheaply: the same pixels as ``savefig``, a third less work.

What a report figure costs is mostly matplotlib's bookkeeping, not the drawing: five artists per
tick laid out at every draw (a log axis has ~8 minor ticks a decade), a new mathtext parser (and
so an empty cache of parsed ``$...$`` labels) for each canvas, and the garbage collections the
thousands of new artists trigger in a process holding the numerical stack.  :func:`png` draws a
figure once with the unlabelled minor ticks as one marker line per axis, a shared parser and no
collection; the pixels equal those of ``savefig`` (the test compares them).
"""

from __future__ import annotations

import gc
import io
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

import numpy as np

__all__ = ["flat_minor_ticks", "png", "quiet_gc", "reset_parser"]


def png(fig: Any, dpi: float) -> bytes:
    """The figure drawn once on an Agg canvas at ``dpi``, as PNG bytes (RGB when opaque).

    Minor ticks without labels become one marker line per axis (:func:`flat_minor_ticks`), and
    titles keep their place above the axes (no search for overlapping tick labels); both draw
    the same pixels as matplotlib's own path, at a fraction of its cost.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        The figure (made at ``dpi``: its text is laid out once).
    dpi : float
        Resolution of the PNG, dots per inch.

    Returns
    -------
    bytes
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from PIL import Image

    canvas = FigureCanvasAgg(fig)
    fig.set_dpi(dpi)
    canvas.get_renderer().mathtext_parser = _mathtext_parser()   # parsed once per process, not per figure
    flat_minor_ticks(fig)
    for ax in fig.axes:
        ax._autotitlepos = False   # the titles sit at the top of the axes: nothing is drawn above them
    canvas.draw()
    rgba = np.asarray(canvas.buffer_rgba())
    image = Image.fromarray(rgba[..., :3] if bool((rgba[..., 3] == 255).all()) else rgba)
    buf = io.BytesIO()
    image.save(buf, format="png", dpi=(dpi, dpi))
    return buf.getvalue()


_PARSER: list[Any] = []


def _mathtext_parser() -> Any:
    """One mathtext parser for every figure: its cache of parsed ``$...$`` strings (tick labels
    such as ``$10^{2}$``, legend entries) is kept per parser, and each new Agg renderer makes its own."""
    if not _PARSER:
        from matplotlib.mathtext import MathTextParser

        _PARSER.append(MathTextParser("path"))
    return _PARSER[0]


def reset_parser() -> None:
    """Forget the shared mathtext parser (a forked process makes its own: the parsed labels hold fonts)."""
    _PARSER.clear()


def flat_minor_ticks(fig: Any) -> None:
    """Replace the unlabelled minor ticks of the figure's log and symlog axes by one marker line each.

    Matplotlib builds five artists per tick (two marks, a grid line, two labels) and lays each
    out at every draw; a log axis has ~8 minor ticks a decade.  The marks are drawn with the
    tick's own marker, size, width, colour and transform, outside the axes (ticks pointing out),
    so the pixels are the same.  An axis whose minor ticks carry labels (less than a decade
    shown) or point into the axes (where the drawing order matters) keeps matplotlib's ticks.  Shared
    axes share their locator, so every axis's ticks are found before any locator is replaced.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        The figure, its limits and scales final.
    """
    from matplotlib import rcParams
    from matplotlib.lines import TICKDOWN, TICKLEFT, Line2D
    from matplotlib.ticker import NullLocator

    marks = []
    for ax in fig.axes:
        for name, axis in (("x", ax.xaxis), ("y", ax.yaxis)):
            if axis.get_scale() not in ("log", "symlog") or isinstance(axis.get_minor_locator(), NullLocator):
                continue
            tr = axis.get_transform()
            lo, hi = sorted(tr.transform(np.asarray(axis.get_view_interval(), dtype=float)))
            locs = np.asarray(axis.get_minorticklocs(), dtype=float)
            t = tr.transform(locs)
            eps = 1e-10 * max(abs(hi - lo), 1e-300)   # matplotlib's own tolerance at the view's ends
            locs = locs[np.isfinite(t) & (t >= lo - eps) & (t <= hi + eps)]
            if rcParams[f"{name}tick.direction"] != "out":   # marks inside the axes: matplotlib orders them
                continue
            fmt = axis.get_minor_formatter()
            fmt.set_locs(locs)
            if any(fmt(v, i) for i, v in enumerate(locs)):
                continue
            marks.append((ax, name, axis, locs))
    for ax, name, axis, locs in marks:
        axis.set_minor_locator(NullLocator())
        if not len(locs) or not rcParams["xtick.minor.bottom" if name == "x" else "ytick.minor.left"]:
            continue
        marker = TICKDOWN if name == "x" else TICKLEFT
        colour = rcParams[f"{name}tick.color"]
        zeros = np.zeros(len(locs))
        xy = (locs, zeros) if name == "x" else (zeros, locs)
        transform = ax.get_xaxis_transform(which="tick1") if name == "x" else ax.get_yaxis_transform(which="tick1")
        ax.add_artist(Line2D(*xy, transform=transform, linestyle="none", marker=marker, color=colour,
                             markeredgecolor=colour, markersize=rcParams[f"{name}tick.minor.size"],
                             markeredgewidth=rcParams[f"{name}tick.minor.width"], clip_on=False, zorder=2.0))


@contextmanager
def quiet_gc() -> Iterator[None]:
    """No garbage collection while figures are drawn (it resumes after).

    A figure creates thousands of small artists; in a process that has imported the numerical
    stack (~200 000 tracked objects) the collections they trigger cost ~20 % of the drawing.
    """
    was = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if was:
            gc.enable()
