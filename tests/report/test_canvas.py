"""synth.report.canvas: the cheap PNG path draws the same pixels as matplotlib's savefig."""

from __future__ import annotations

import gc
import io
from typing import Any, Callable

import numpy as np
import pytest
from matplotlib import rc_context
from matplotlib.figure import Figure
from PIL import Image

from synth.report.canvas import flat_minor_ticks, png, quiet_gc
from synth.report.figures import STYLE

DPI = 100


def _savefig(fig: Any) -> np.ndarray:
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    FigureCanvasAgg(fig)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=DPI)
    return np.asarray(Image.open(buf).convert("RGBA"))


def _ours(fig: Any) -> tuple[np.ndarray, str]:
    im = Image.open(io.BytesIO(png(fig, DPI)))
    return np.asarray(im.convert("RGBA")), im.mode


def _loglog(fig: Any) -> None:
    am, ap = fig.subplots(2, 1, sharex=True)
    f = np.logspace(-2, 1.7, 200)
    am.loglog(f, 1e3 / f, label="$z_t$")
    ap.semilogx(f, np.degrees(np.arctan(f)))
    am.set_title("shared log axes, $z_t$")
    am.legend()


def _symlog(fig: Any) -> None:
    ax = fig.subplots()
    f = np.logspace(-2, 2.7, 200)
    ax.plot(f, 1e-4 * f ** 2)
    ax.set_xscale("log")
    ax.set_yscale("symlog", linthresh=1e-6, linscale=0.5)
    ax.set_title("symlog")


def _short_decade(fig: Any) -> None:   # less than a decade: matplotlib labels the minor ticks
    ax = fig.subplots()
    ax.semilogx([2.0, 3.0, 5.0], [1.0, 2.0, 3.0])
    ax.set_xlim(2.0, 6.0)


def _linear(fig: Any) -> None:
    ax = fig.subplots()
    ax.plot([0, 1, 2], [3, 1, 2])
    ax.set_title("linear")


@pytest.mark.parametrize("draw", [_loglog, _symlog, _short_decade, _linear], ids=lambda f: f.__name__)
@pytest.mark.parametrize("direction", ["out", "in", "inout"])
def test_same_pixels_as_savefig(draw: Callable[[Any], None], direction: str) -> None:
    with rc_context({**STYLE, "xtick.direction": direction, "ytick.direction": direction}):
        ref = Figure(figsize=(5, 4), dpi=DPI)
        draw(ref)
        expected = _savefig(ref)
        fig = Figure(figsize=(5, 4), dpi=DPI)
        draw(fig)
        got, mode = _ours(fig)
    assert got.shape == expected.shape
    diff = np.abs(got.astype(int) - expected.astype(int)).max(axis=2)
    assert int((diff > 0).sum()) == 0, f"{int((diff > 0).sum())} pixels differ at {np.argwhere(diff)[:5].tolist()}"
    assert mode == "RGB"   # an opaque figure is stored without its alpha channel


def test_minor_ticks_become_one_line_each_and_labelled_ones_stay() -> None:
    with rc_context(STYLE):
        fig = Figure(figsize=(5, 4), dpi=DPI)
        _loglog(fig)
        short = Figure(figsize=(5, 4), dpi=DPI)
        _short_decade(short)
        flat_minor_ticks(fig)
        flat_minor_ticks(short)
    am, ap = fig.axes
    assert len(am.xaxis.get_minorticklocs()) == 0 and len(am.yaxis.get_minorticklocs()) == 0
    marks = [a for ax in fig.axes for a in ax.lines if a.get_linestyle() == "None"]
    assert len(marks) == 3            # x of both shared axes, and y of the log one
    assert len(short.axes[0].xaxis.get_minorticklocs()) > 0
    assert all(a.get_linestyle() != "None" for a in short.axes[0].lines)


def test_transparent_figure_keeps_its_alpha() -> None:
    fig = Figure(figsize=(2, 2), dpi=DPI)
    fig.patch.set_alpha(0.0)
    fig.subplots().plot([0, 1], [0, 1])
    got, mode = _ours(fig)
    assert mode == "RGBA" and int(got[..., 3].min()) == 0


def test_quiet_gc_restores_the_collector() -> None:
    assert gc.isenabled()
    with quiet_gc():
        assert not gc.isenabled()
    assert gc.isenabled()
    gc.disable()
    try:
        with quiet_gc():
            pass
        assert not gc.isenabled()       # it was off before: it stays off
    finally:
        gc.enable()
    with pytest.raises(RuntimeError), quiet_gc():
        raise RuntimeError("a figure that cannot be drawn")
    assert gc.isenabled()
