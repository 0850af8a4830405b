"""PNG figures of simulated runs (matplotlib Figures on an Agg canvas, no pyplot); SI inside, display units on the axes.

* :func:`experiment_figure` — a scenario with and without compensation: against an environment
  the force–displacement curves of the hand and of the environment (the paper's Fig. 4); in
  free space the forces on master and slave over time (the paper's Fig. 5).
* :func:`trace_figure` — one run: positions and forces over time.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

from synth import units

if TYPE_CHECKING:
    from synth.sim.trace import Trace

__all__ = ["experiment_figure", "trace_figure"]

_STYLE = {"compensated": ("tab:blue", "-"), "uncompensated": ("tab:red", "--")}


def _figure(**kw: object):  # type: ignore[no-untyped-def]
    """A matplotlib Figure on its own Agg canvas: no pyplot (~50 ms to import, global state)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(**kw)  # type: ignore[arg-type]
    FigureCanvasAgg(fig)
    return fig


def experiment_figure(name: str, pair: dict[str, "Trace"], path: str | Path) -> Path:
    """Fig. 4 / Fig. 5 style comparison of ``pair = {"compensated": Trace, "uncompensated": Trace}``.

    Parameters
    ----------
    name : str
        Scenario name (the title).
    pair : dict
        ``{"compensated": Trace, "uncompensated": Trace}``.
    path : str or Path
        The PNG file.

    Returns
    -------
    Path
        The PNG path.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    first = next(iter(pair.values()))
    free = first.scenario.environment is None
    fig = _figure(figsize=(10, 4), layout="constrained")
    axes = fig.subplots(1, 2)
    for kind, tr in pair.items():
        if kind not in _STYLE:
            continue
        color, ls = _STYLE[kind]
        if free:
            axes[0].plot(tr.t, tr.f_cm, color=color, ls=ls, lw=1, label=f"{kind}")
            axes[1].plot(tr.t, tr.f_cs, color=color, ls=ls, lw=1, label=f"{kind}")
        else:
            axes[0].plot(units.mm(tr.x_m), tr.f_h, color=color, ls=ls, lw=1, label=f"hand, {kind}")
            axes[1].plot(units.mm(tr.x_s), tr.f_e, color=color, ls=ls, lw=1, label=f"environment, {kind}")
    if free:
        axes[0].set(title="controller force on the master", xlabel="time (s)", ylabel="force (N)")
        axes[1].set(title="controller force on the slave", xlabel="time (s)", ylabel="force (N)")
    else:
        axes[0].set(title="hand: f_h against x_m", xlabel=units.label("master position", "position"), ylabel="force (N)")
        axes[1].set(title="environment: f_e against x_s", xlabel=units.label("slave position", "position"), ylabel="force (N)")
        lo = min(min(float(tr.f_h.min()), float(tr.f_e.min())) for tr in pair.values())
        hi = max(max(float(tr.f_h.max()), float(tr.f_e.max())) for tr in pair.values())
        if hi > lo:
            for ax in axes:
                ax.set_ylim(lo - 0.05 * (hi - lo), hi + 0.05 * (hi - lo))
    for ax in axes:
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle(f"{name} ({first.joint})")
    fig.savefig(path, dpi=110)
    return path


def trace_figure(trace: "Trace", path: str | Path, title: str | None = None) -> Path:
    """Positions (mm) and forces (N) of one run over time.

    Parameters
    ----------
    trace : Trace
        One run.
    path : str or Path
        The PNG file.
    title : str, optional
        Figure title (default the scenario name).

    Returns
    -------
    Path
        The PNG path.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig = _figure(figsize=(9, 6), layout="constrained")
    ax0, ax1 = fig.subplots(2, 1, sharex=True)
    ax0.plot(trace.t, units.mm(trace.x_d), color="0.6", lw=1, label="intended x_d")
    ax0.plot(trace.t, units.mm(trace.x_m), color="tab:blue", lw=1, label="master x_m")
    ax0.plot(trace.t, units.mm(trace.x_s), color="tab:orange", lw=1, ls="--", label="slave x_s")
    ax0.set(ylabel=units.label("position", "position"))
    ax1.plot(trace.t, trace.f_h, color="tab:blue", lw=1, label="hand f_h")
    ax1.plot(trace.t, trace.f_e, color="tab:orange", lw=1, ls="--", label="environment f_e")
    ax1.set(xlabel="time (s)", ylabel="force (N)")
    for ax in (ax0, ax1):
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8, loc="upper right")
    fig.suptitle(title or f"{trace.scenario.name} ({trace.joint})")
    fig.savefig(path, dpi=110)
    return path
