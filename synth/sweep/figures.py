"""Summary figures of a sweep table: PNG files (matplotlib Agg).

The figures show what a lab wants from a family of robots: how much of the slave's inertia the
certified design can cancel (``m_s_ff / m_s``), and the transparency objective, against the swept
inputs — a heat map over a two-input grid, a line over one input, a scatter for samples — plus the
chosen ``k``, ``w0`` and ``m_s_ff``.  Points without a verified design are grey crosses.
"""

from __future__ import annotations

import math
import threading
from pathlib import Path
from collections.abc import Callable
from dataclasses import replace
from typing import TYPE_CHECKING, Any

from synth import forked, units
from synth.sweep.outcome import OK, SweepOutcome

if TYPE_CHECKING:
    import pandas as pd

__all__ = ["GAINS_WEIGHT", "input_columns", "prepare", "summary_figures", "with_figures"]

_PREPARING: list[threading.Thread] = []


def prepare() -> None:
    """Import matplotlib (Agg) and pyplot and render one text on a background thread, once per process.

    ``synth sweep`` calls this once the first points are sent to the workers
    (``run_sweep(while_waiting=prepare)``): the driver mostly waits for them then, so the ~0.7 s
    of imports and font loading the figures need later overlap the sweep instead of following
    it.  :func:`summary_figures` waits for it to finish.
    """
    if not _PREPARING:
        _PREPARING.append(threading.Thread(target=_warm, daemon=True, name="synth-sweep-figures"))
        _PREPARING[0].start()


def _warm() -> None:
    """What :func:`prepare` runs: the imports, and a text drawn once (loads the font)."""
    try:
        import matplotlib

        matplotlib.use("Agg", force=False)
        import matplotlib.pyplot as plt

        fig = plt.figure(figsize=(1, 1))
        fig.text(0.5, 0.5, "0.5 ×", fontsize=7)
        fig.canvas.draw()
        plt.close(fig)
    except Exception:  # noqa: BLE001 - only a head start: summary_figures imports and reports for itself
        pass


def input_columns(df: "pd.DataFrame") -> list[str]:
    """The swept inputs of a sweep table: its dotted columns that are not ``sim.*`` metrics.

    Parameters
    ----------
    df : pandas.DataFrame
        A sweep table.

    Returns
    -------
    list of str
    """
    return [c for c in df.columns if "." in c and not c.startswith("sim.")]


def summary_figures(df: "pd.DataFrame", out_dir: Path | str, name: str | None = None,
                    inputs: list[str] | None = None) -> list[Path]:
    """Write the summary plots of a sweep table; return their paths.

    Parameters
    ----------
    df : pandas.DataFrame
        Rows as written to ``<name>.parquet`` (one per point and joint).
    out_dir : path
        Folder for ``<name>_inertia_cancellation.png``, ``<name>_objective.png`` and
        ``<name>_gains.png``.
    name : str, optional
        File prefix (default ``sweep``).
    inputs : list of str, optional
        The swept columns (default: :func:`input_columns`); the first two numeric ones are
        the axes.

    Returns
    -------
    list of Path
    """
    for t in _PREPARING:   # matplotlib is not thread-safe: the head start must be over
        t.join()
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt
    import pandas as pd

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    prefix = name or "sweep"
    axes_cols = [c for c in (inputs or input_columns(df)) if c in df and pd.api.types.is_numeric_dtype(df[c])][:2]
    if not axes_cols or not len(df):
        return []
    joints = list(dict.fromkeys(df["joint"])) if "joint" in df else [None]
    # three independent figures: a forked child draws some while this process draws the others
    # (synth.forked: serial on a busy machine; the same files either way)
    jobs = [lambda c=c: _map_figure(plt, df, out, prefix, axes_cols, joints, *c) for c in _MAPS]
    jobs.append(lambda: _gains_figure(plt, df, out, prefix, axes_cols, joints))
    return forked.run(jobs, weights=[1.0] * len(_MAPS) + [GAINS_WEIGHT])


GAINS_WEIGHT = 2.0
"""Drawing cost of the gains figure (three panels per joint) relative to one map figure."""


def _map_figure(plt: Any, df: "pd.DataFrame", out: Path, prefix: str, axes_cols: list[str], joints: list[Any],
                col: str, label: str, scale: Callable[[Any], Any]) -> Path:
    """``<prefix>_<col>.png``: column ``col`` over the swept inputs, one panel per joint."""
    fig, axs = plt.subplots(1, len(joints), figsize=(5.2 * len(joints) + 0.8, 4.4), squeeze=False)
    for ax, j in zip(axs[0], joints):
        sub = df[df["joint"] == j] if j is not None else df
        _panel(fig, ax, sub, axes_cols, col, scale, label)
        ax.set_title(f"{j}" if j is not None and len(joints) > 1 else label, fontsize=10)
    fig.suptitle(f"{prefix}: {label}" if len(joints) > 1 else prefix, fontsize=11)
    fig.tight_layout()
    path = out / f"{prefix}_{col}.png"
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def _gains_figure(plt: Any, df: "pd.DataFrame", out: Path, prefix: str, axes_cols: list[str],
                  joints: list[Any]) -> Path:
    """``<prefix>_gains.png``: the chosen ``k``, ``w0`` and ``m_s_ff`` against the first input, a row per joint."""
    fig, axs = plt.subplots(len(joints), 3, figsize=(13, 3.6 * len(joints)), squeeze=False)
    for row, j in zip(axs, joints):
        sub = df[df["joint"] == j] if j is not None else df
        for ax, (g, lab, sc) in zip(row, (("k", units.label("k", "stiffness"), units.n_per_cm),
                                          ("w0", units.label("w0", "frequency"), units.hz),
                                          ("m_s_ff", "m_s_ff (kg)", _same))):
            _lines(ax, sub, axes_cols, g, sc)
            ax.set_ylabel(lab)
            if j is not None and len(joints) > 1:
                ax.set_title(str(j), fontsize=9)
    fig.suptitle(f"{prefix}: chosen gains of the verified designs", fontsize=11)
    fig.tight_layout()
    path = out / f"{prefix}_gains.png"
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def _same(v: Any) -> Any:
    """The identity: a column shown in its SI unit."""
    return v


_MAPS: tuple[tuple[str, str, Callable[[Any], Any]], ...] = (
    ("inertia_cancellation", "inertia cancellation m_s_ff / m_s (%)", units.percent),
    ("objective", "objective J (lower is more transparent)", _same))
"""The map figures: column, colour-bar label, display scale."""


def _panel(fig: Any, ax: Any, sub: "pd.DataFrame", cols: list[str], col: str, scale: Callable[[Any], Any],
           label: str) -> None:
    """Heat map over a full two-input grid, else a line (one input) or a scatter (samples)."""
    import numpy as np

    ok = sub["status"].isin(OK).to_numpy()
    val = scale(sub[col].to_numpy(dtype=float))
    if len(cols) == 2:
        xs, ys = sorted(sub[cols[0]].unique()), sorted(sub[cols[1]].unique())
        if len(xs) * len(ys) == len(sub) and len(xs) > 1 and len(ys) > 1:
            grid = np.full((len(ys), len(xs)), np.nan)
            xi = {v: i for i, v in enumerate(xs)}
            yi = {v: i for i, v in enumerate(ys)}
            for x, y, v, good in zip(sub[cols[0]], sub[cols[1]], val, ok):
                grid[yi[y], xi[x]] = v if good else np.nan
            im = ax.imshow(grid, origin="lower", cmap="viridis", aspect="auto")
            fig.colorbar(im, ax=ax, label=label, shrink=0.85)
            for (r, c), v in np.ndenumerate(grid):
                ax.text(c, r, "×" if math.isnan(v) else f"{v:.3g}", ha="center", va="center", fontsize=7,
                        color="0.5" if math.isnan(v) else ("white" if v < np.nanmean(grid) else "black"))
            ax.set_xticks(range(len(xs)), [f"{v:g}" for v in xs], fontsize=8)
            ax.set_yticks(range(len(ys)), [f"{v:g}" for v in ys], fontsize=8)
            ax.set_xlabel(cols[0])
            ax.set_ylabel(cols[1])
            return
        _log_axis(ax, sub[cols[0]].to_numpy(dtype=float))
        _log_axis(ax, sub[cols[1]].to_numpy(dtype=float), "y")
        sc = ax.scatter(sub[cols[0]][ok], sub[cols[1]][ok], c=val[ok], cmap="viridis", s=28)
        ax.scatter(sub[cols[0]][~ok], sub[cols[1]][~ok], marker="x", color="0.5", s=24, label="no design")
        fig.colorbar(sc, ax=ax, label=label, shrink=0.85)
        ax.set_xlabel(cols[0])
        ax.set_ylabel(cols[1])
        return
    x = sub[cols[0]].to_numpy(dtype=float)
    _log_axis(ax, x)
    order = np.argsort(x)
    ax.plot(x[order][ok[order]], val[order][ok[order]], "o-", ms=4)
    ax.plot(x[~ok], np.zeros(int((~ok).sum())), "x", color="0.5", label="no design")
    ax.set_xlabel(cols[0])
    ax.set_ylabel(label)
    ax.grid(alpha=0.3)


def _lines(ax: Any, sub: "pd.DataFrame", cols: list[str], g: str, scale: Callable[[Any], Any]) -> None:
    """Gain ``g`` against the first input, one line per value of the second."""
    ok = sub[sub["status"].isin(OK)]
    if len(cols) == 2 and ok[cols[1]].nunique() <= 8:
        for y, grp in ok.groupby(cols[1]):
            grp = grp.sort_values(cols[0])
            ax.plot(grp[cols[0]], scale(grp[g]), "o-", ms=3, label=f"{cols[1].rsplit('.', 2)[-2]} {y:g}")
        if ok[cols[1]].nunique():
            ax.legend(fontsize=7, title=cols[1], title_fontsize=7)
    else:
        ax.plot(ok[cols[0]], scale(ok[g]), "o", ms=3)
    _log_axis(ax, sub[cols[0]].to_numpy(dtype=float))
    ax.set_xlabel(cols[0])
    ax.grid(alpha=0.3)


def _log_axis(ax: Any, values: Any, which: str = "x") -> None:
    """A log axis when the swept values are positive and span a decade or more (a geometric grid)."""
    import numpy as np

    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v)]
    if len(v) and v.min() > 0 and v.max() / v.min() >= 10:
        (ax.set_xscale if which == "x" else ax.set_yscale)("log")


def with_figures(outcome: SweepOutcome, out_dir: Path | str) -> SweepOutcome:
    """``outcome`` with its summary figures drawn into ``out_dir`` (none for an empty table).

    Parameters
    ----------
    outcome : SweepOutcome
        A finished sweep.
    out_dir : path
        Folder of the figures (the sweep's output folder).

    Returns
    -------
    SweepOutcome
        A copy whose ``figures`` lists the PNG files.
    """
    sweep = outcome.sweep
    figures = summary_figures(outcome.frame, out_dir, name=sweep.name, inputs=sweep.input_columns) if len(outcome.frame) else []
    return replace(outcome, figures=figures)
