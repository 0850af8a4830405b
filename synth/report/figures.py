"""Report figures, drawn with matplotlib's Agg canvas (no pyplot state, no display).

Each function takes the curves or traces gathered by :mod:`.content` and returns a
:class:`Figure` record holding PNG bytes, a title and a caption; HTML embeds them as base64
``data:`` URIs, Markdown writes them beside the report.  Frequency axes are in Hz, every axis is
labelled with its unit, the objective band is shaded.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import partial
from typing import Any

import numpy as np

__all__ = ["BOUNDARY", "COLOURS", "DESIGN_STYLE", "DPI", "Figure", "STYLE", "VARIANT_STYLE", "VARIANT_TEXT",
           "CURVE_KEY", "bode", "curve_figure", "errors", "experiment", "external", "margins", "render"]
from synth import units

STYLE = {
    "font.size": 9, "axes.titlesize": 10, "axes.labelsize": 9, "legend.fontsize": 8,
    "xtick.labelsize": 8, "ytick.labelsize": 8, "axes.grid": True, "grid.alpha": 0.3,
    "grid.linewidth": 0.6, "axes.spines.top": False, "axes.spines.right": False,
    "lines.linewidth": 1.6, "savefig.facecolor": "white", "figure.facecolor": "white",
}
COLOURS = ("#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b", "#e377c2", "#17becf")
DESIGN_STYLE = {"chosen": dict(ls="-", lw=1.8), "paper_rules": dict(ls="--", lw=1.1),
                "no_feedforward": dict(ls=":", lw=1.3)}
BOUNDARY = dict(color="#b22222", ls="--", lw=1.0)
DPI = 130
CURVE_KEY = "robustness-curve"
"""Key of the price-of-robustness figure (drawn with a joint's other figures, shown in the section
"What limits this design" of :mod:`synth.report.robustness`)."""


@dataclass(frozen=True)
class Figure:
    """One rendered figure."""

    key: str
    title: str
    caption: str
    png: bytes


def _new(rows: int, height: float, width: float = 8.0, cols: int = 1, top: float = 0.32) -> tuple[Any, Any]:
    """A figure with fixed margins in inches (a layout engine would cost ~0.3 s per figure), at
    :data:`DPI` from the start (text is laid out once, at the resolution it is drawn at)."""
    from matplotlib.figure import Figure as MplFigure

    fig = MplFigure(figsize=(width, height), dpi=DPI)
    fig.subplots_adjust(left=0.8 / width, right=1 - 0.12 / width, bottom=0.48 / height, top=1 - top / height,
                        hspace=0.28 / (height / rows), wspace=0.25)
    axes = fig.subplots(rows, cols, sharex=True, sharey=cols > 1, squeeze=False)
    return fig, (axes[:, 0] if cols == 1 else axes[0])


def _png(fig: Any) -> bytes:
    """The figure as PNG bytes at :data:`DPI` (:func:`synth.report.canvas.png`)."""
    from synth.report.canvas import png

    return png(fig, DPI)


def _band(ax: Any, band: tuple[float, float]) -> None:
    ax.axvspan(band[0], band[1], color="#f2c14e", alpha=0.12, lw=0, zorder=0)


def _design_label(key: str) -> str:
    from synth.report.content import DESIGN_LABELS

    return DESIGN_LABELS.get(key, key.replace("_", " "))


def _design_legend(ax: Any, keys: list[str], loc: str = "lower left") -> None:
    from matplotlib.lines import Line2D

    handles = [Line2D([], [], color="#444444", **DESIGN_STYLE.get(k, {})) for k in keys]
    leg = ax.legend(handles, [_design_label(k) for k in keys], loc=loc, frameon=True, framealpha=0.9,
                    title="design", title_fontsize=8)
    ax.add_artist(leg)


def render(context: Any) -> list[Figure]:
    """Every figure of one joint: Bode, transparency error and margins, one per scenario trace,
    then the price-of-robustness curve of a verified, analysed joint (key ``robustness-curve``).

    Drawn once per joint and kept with the report (:mod:`synth.report`), so HTML and Markdown
    embed the same PNG bytes; on two cores about half are drawn by a forked child
    (:func:`synth.report.parallel.draw`).  A figure that cannot be drawn is skipped with a note appended to
    ``context.notes``.

    Parameters
    ----------
    context : JointReport
        Its ``curves`` (frequency domain), ``traces`` (scenario name to trace) and ``data``.

    Returns
    -------
    list of Figure
        In that order.
    """
    from matplotlib import rc_context

    from synth.report import parallel
    from synth.report.canvas import quiet_gc

    out: list[Figure] = []
    jobs: list[tuple[str, Any]] = []
    c = context.curves
    if c:   # partials: their arguments are the figure's inputs (parallel.draw may keep figures by them)
        jobs += [("Bode plot", partial(bode, c)), ("transparency error", partial(errors, c)),
                 ("margins", partial(margins, c, context.data.get("certificate")))]
    for name, tr in (context.traces or {}).items():
        metrics = ((context.data or {}).get("experiments") or {}).get(name)  # the numbers the table beside it shows
        jobs.append((f"scenario {name}", partial(experiment, name, tr, metrics)))
    d = context.data or {}
    r = d.get("robustness") or {}
    if d.get("verified") and r.get("curve"):   # the figure of "What limits this design" (synth.report.robustness)
        jobs.append(("price of robustness", partial(curve_figure, r["curve"], r.get("damping_uncertainty"),
                                                    d.get("objective"), d.get("metric"))))
    with rc_context(STYLE), quiet_gc():
        outcomes = parallel.draw(jobs)   # two cores: a forked child draws about half of them
    for (what, _), (ok, fig) in zip(jobs, outcomes):
        if ok:
            out.append(fig)
        elif what != "price of robustness":   # that one's section says so itself (synth.report.robustness)
            context.notes.append(f"{what}: figure not drawn ({fig})")   # one figure must not sink the report
    return out


# --------------------------------------------------------------------------------------------
# frequency domain


def bode(c: dict[str, Any]) -> Figure:
    """``|z_t|`` and ``∠z_t`` of the chosen design (solid) against each ``z_e`` (dashed).

    Parameters
    ----------
    c : dict
        The joint's ``curves``: ``f_hz`` (n_f,), ``envs`` (names), ``z_e`` (n_f, n_env) and ``z_t``
        (design key to (n_f, n_env)), complex N·s/m; ``band_hz`` (lo, hi), ``robust``.
    """
    key = "chosen" if "chosen" in c["z_t"] else next(iter(c["z_t"]))
    f, z_e, z_t = c["f_hz"], c["z_e"], c["z_t"][key]
    fig, (am, ap) = _new(2, 5.2)
    for i, name in enumerate(c["envs"]):
        col = COLOURS[i % len(COLOURS)]
        am.loglog(f, np.abs(z_t[:, i]), color=col, label=f"$z_t$, {name}")
        am.loglog(f, np.abs(z_e[:, i]), color=col, ls="--", lw=1.0, label=f"$z_e$, {name}")
        ap.semilogx(f, np.degrees(np.angle(z_t[:, i])), color=col)
        ap.semilogx(f, np.degrees(np.angle(z_e[:, i])), color=col, ls="--", lw=1.0)
    for ax in (am, ap):
        _band(ax, c["band_hz"])
    am.set_ylabel("|z| (N·s/m)")
    am.set_title(f"Transmitted impedance $z_t$ (solid) and environment $z_e$ (dashed) — {_design_label(key)}")
    am.legend(ncol=2, loc="best", framealpha=0.9)
    ap.set_ylabel("phase (deg)")
    ap.set_yticks([-90, -45, 0, 45, 90])
    ap.set_ylim(-100, 100)
    ap.set_xlabel("frequency (Hz)")
    ap.set_xlim(f[0], f[-1])
    lo, hi = c["band_hz"]
    cap = (f"Bode plot of the impedance the hand feels against each environment, nominal plant"
           f"{' (centre of the robot box)' if c.get('robust') else ''}; the shaded band {lo:g}–{hi:g} Hz is the "
           "objective band. Transparency means each solid line lies on its dashed line.")
    return Figure("bode", "Bode plot: z_t against z_e", cap, _png(fig))


def errors(c: dict[str, Any]) -> Figure:
    """Magnitude (dB) and phase (deg) error of ``z_t/z_e`` for every design and environment.

    Parameters
    ----------
    c : dict
        The joint's ``curves``: ``f_hz`` (n_f,), ``envs`` (names), ``z_e`` (n_f, n_env) and ``z_t``
        (design key to (n_f, n_env)), complex N·s/m; ``band_hz`` (lo, hi), ``robust``.
    """
    f, z_e = c["f_hz"], c["z_e"]
    fig, (am, ap) = _new(2, 4.6)
    keys = list(c["z_t"])
    for k in keys:
        r = c["z_t"][k] / z_e
        for i, name in enumerate(c["envs"]):
            col = COLOURS[i % len(COLOURS)]
            am.semilogx(f, 20 * np.log10(np.abs(r[:, i])), color=col, label=name if k == keys[0] else None,
                        **DESIGN_STYLE.get(k, {}))
            ap.semilogx(f, np.degrees(np.angle(r[:, i])), color=col, **DESIGN_STYLE.get(k, {}))
    for ax in (am, ap):
        _band(ax, c["band_hz"])
        ax.axhline(0, color="black", lw=0.7)
    am.set_ylabel("magnitude error (dB)")
    am.set_title("Transparency error $z_t/z_e$ (0 dB and 0° is perfect)")
    am.legend(loc="upper left", title="environment", title_fontsize=8, framealpha=0.9)
    _design_legend(ap, keys)
    ap.set_ylabel("phase error (deg)")
    ap.set_xlabel("frequency (Hz)")
    ap.set_xlim(f[0], f[-1])
    cap = ("Error of the transmitted impedance relative to the environment, 20·log10|z_t/z_e| and ∠(z_t/z_e), "
           "for the chosen design and the baselines at the same k and w0.")
    return Figure("errors", "Transparency error", cap, _png(fig))


def margins(c: dict[str, Any], cert: dict[str, Any] | None) -> Figure:
    """η(ω) − 1 (symlog, boundary 0) and Re z11, Re z22 (boundary 0) for every design.

    Parameters
    ----------
    c : dict
        The joint's ``curves``: ``f_margin_hz`` (n,), ``margins`` (design key to ``eta_minus_1``,
        ``re_z11``, ``re_z22``, each (n,), Re in N·s/m), ``band_hz``, ``rate_hz``, ``margin_plant``.
    cert : dict or None
        The certificate; its ``worst_frequency_hz`` and ``binding`` mark the worst frequency.
    """
    f = c["f_margin_hz"]
    fig, (ae, a1, a2) = _new(3, 6.4)
    keys = list(c["margins"])
    for k in keys:
        m = c["margins"][k]
        st = DESIGN_STYLE.get(k, {})
        eta1 = np.where(np.isfinite(m["eta_minus_1"]), m["eta_minus_1"], np.nan)
        ae.plot(f, eta1, color=COLOURS[0], **st)
        a1.plot(f, m["re_z11"], color=COLOURS[2], **st)
        a2.plot(f, m["re_z22"], color=COLOURS[3], **st)
    chosen = c["margins"].get("chosen") or c["margins"][keys[0]]
    e = chosen["eta_minus_1"]
    finite = e[np.isfinite(e)]
    scale = float(np.nanmax(np.abs(finite))) if finite.size else 1.0
    lin = max(scale * 1e-6, 1e-12)
    for ax in (ae, a1, a2):
        ax.set_xscale("log")
        ax.axhline(0, label="boundary", **BOUNDARY)
        _band(ax, c["band_hz"])
    ae.set_yscale("symlog", linthresh=lin, linscale=0.5)
    fail = np.isfinite(e) & (e < 0)
    top = max(scale, lin * 10)
    bottom = -top if fail.any() else -lin
    d_lo, d_hi = math.ceil(math.log10(lin)), math.ceil(math.log10(top))
    step = max(1, math.ceil((d_hi - d_lo + 1) / 6))
    pos = [10.0 ** d for d in range(d_hi, d_lo - 1, -step)]
    ticks = sorted([0.0, *pos, *([-p for p in pos] if fail.any() else [])])
    ae.set_yticks(ticks, [_pow10(t) for t in ticks])
    ae.set_ylim(bottom * 1.5, top * 3)
    if fail.any():
        ae.fill_between(f, 0, np.where(fail, e, 0), color=BOUNDARY["color"], alpha=0.25, lw=0, label="3c fails")
    if cert and isinstance(cert.get("worst_frequency_hz"), (int, float)) and cert["worst_frequency_hz"] > 0:
        wf = cert["worst_frequency_hz"]
        if f[0] <= wf <= f[-1]:
            for ax in (ae, a1, a2):
                ax.axvline(wf, color="#555555", lw=0.8, ls="-.")
            ae.annotate(f"worst: {wf:.3g} Hz ({cert.get('binding')})", (wf, 0), xytext=(6, 10),
                        textcoords="offset points", fontsize=8, color="#333333")
    ae.set_ylabel("η − 1 (symlog)")
    ae.set_title("Llewellyn margins: 3c η(ω) ≥ 1, 3a Re z11 ≥ 0, 3b Re z22 ≥ 0")
    ae.legend(loc="upper left", framealpha=0.9)
    _design_legend(a1, keys, loc="lower left")
    a1.set_ylabel("Re z11 (N·s/m)")
    a2.set_ylabel("Re z22 (N·s/m)")
    for ax in (a1, a2):
        lo, hi = ax.get_ylim()
        ax.set_ylim(min(lo, -0.05 * abs(hi)), hi)
    a2.set_xlabel("frequency (Hz)")
    a2.set_xlim(f[0], f[-1])
    rate = c.get("rate_hz")
    corner = c.get("margin_plant")
    where = ("the binding corner of the robot box, " + ", ".join(f"{k} = {v:.4g}" for k, v in corner.items())
             if corner else "nominal plant")
    cap = (f"Margins of absolute stability ({where}) with their boundary (dashed red). η is Rollett's factor; "
           "every design has η → 1 as ω → 0, so η − 1 is drawn on a symmetric-log axis. "
           + (f"The axis ends at the Nyquist frequency {rate / 2:g} Hz of the {rate:g} Hz loop." if rate else
              "The controller is continuous (no loop delay)."))
    return Figure("margins", "Stability margins", cap, _png(fig))


def curve_figure(curve: list[dict[str, Any]], design_uncertainty: float | None,
                 design_objective: float | None, metric: str | None = None) -> Figure:
    """The objective against the damping uncertainty, the chosen design's uncertainty marked.

    Parameters
    ----------
    curve : list of dict
        ``{uncertainty, objective, inertia_cancellation}`` points (objective None: no design).
    design_uncertainty : float or None
        ``robot.uncertainty.damping`` of the design (a vertical line and a point).
    design_objective : float or None
        The design's objective (the marked point).
    metric : str, optional
        Name of the objective for the axis label.

    Returns
    -------
    Figure
        Key ``robustness-curve``.
    """
    from matplotlib import rc_context

    from synth.report.canvas import quiet_gc

    with rc_context(STYLE), quiet_gc():
        fig, axes = _new(1, 3.0, width=6.0)
        ax = axes[0]
        pts = [(100 * p["uncertainty"], p["objective"]) for p in curve if p.get("objective") is not None]
        if pts:
            ax.plot([u for u, _ in pts], [j for _, j in pts], "o-", color=COLOURS[0], label="re-solved design")
        missing = [100 * p["uncertainty"] for p in curve if p.get("objective") is None]
        if missing:
            ax.plot(missing, [min((j for _, j in pts), default=0.0)] * len(missing), "x", color=COLOURS[1],
                    label="no design")
        if design_uncertainty is not None:
            ax.axvline(100 * design_uncertainty, color="#666666", ls="--", lw=1.0)
            if design_objective is not None:
                ax.plot([100 * design_uncertainty], [design_objective], "s", color=COLOURS[1], ms=7,
                        label=f"chosen design (±{100 * design_uncertainty:.0f} %)")
        ax.set_xlabel("damping uncertainty robot.uncertainty.damping (± %)")
        ax.set_ylabel(f"objective{f' ({metric})' if metric else ''}")
        ax.legend(loc="upper left", frameon=True, framealpha=0.9)
        png = _png(fig)
    caption = ("Objective of designs re-solved at each damping uncertainty (lower is more transparent); "
               "the dashed line marks the uncertainty the chosen design was certified for.")
    return Figure(CURVE_KEY, "Price of robustness", caption, png)


# --------------------------------------------------------------------------------------------
# time domain


def _arr(tr: Any, name: str) -> np.ndarray | None:
    v = tr.get(name) if isinstance(tr, dict) else getattr(tr, name, None)
    return None if v is None else np.asarray(v, dtype=float)


VARIANT_TEXT = {"compensated": "with friction and inertia compensation", "uncompensated": "without compensation"}
VARIANT_STYLE = {"compensated": dict(lw=1.4, alpha=1.0), "uncompensated": dict(lw=1.0, alpha=0.55),
                 "run": dict(lw=1.4, alpha=1.0)}


def experiment(name: str, tr: Any, metrics: dict[str, dict[str, Any]] | None = None) -> Figure:
    """The paper's experiments: rubber-band (force against displacement, its Fig. 4) or free
    space (controller forces on master and slave against time, its Fig. 5).

    The first is drawn when the environment force is non-zero somewhere and ``name`` lacks "free".

    Parameters
    ----------
    name : str
        The scenario name (titles, figure key ``scenario-<name>``).
    tr : Trace or dict
        One trace (attributes or keys ``t, x_m, x_s, f_h`` and optionally ``f_e, f_cm, f_cs``;
        s, m, N) or ``{"compensated": trace, "uncompensated": trace}``.
    metrics : dict, optional
        ``{variant: metrics}`` the report's table shows (variant ``run`` for a single trace); the
        caption quotes its ``hand_force_rms_N``, else each trace's own ``metrics`` — never a number
        of its own, so caption and table agree.

    Raises
    ------
    ValueError
        A trace lacks ``t``, ``x_m``, ``x_s`` or ``f_h``.
    """
    runs = dict(tr) if isinstance(tr, dict) else {"run": tr}
    arrays = {}
    for k, r in runs.items():
        a = {n: _arr(r, n) for n in ("t", "x_m", "x_s", "f_h", "f_e", "f_cm", "f_cs")}
        if a["t"] is None or a["x_m"] is None or a["x_s"] is None or a["f_h"] is None:
            raise ValueError("trace lacks t, x_m, x_s or f_h")
        arrays[k] = a
    first = next(iter(arrays.values()))
    duration = first["t"][-1] - first["t"][0]
    contact = any(a["f_e"] is not None and np.any(np.abs(a["f_e"]) > 0) for a in arrays.values())
    variants = ", ".join(arrays) if len(arrays) > 1 else ""
    if contact and "free" not in name:
        fig, axes = _new(1, 3.8, cols=len(arrays), top=0.6)
        for ax, (k, a) in zip(axes, arrays.items()):
            ax.plot(units.mm(a["x_m"]), a["f_h"], color=COLOURS[0], lw=1.2, label="hand $f_h$ against master $x_m$")
            if a["f_e"] is not None:
                ax.plot(units.mm(a["x_s"]), a["f_e"], color=COLOURS[1], lw=1.2, ls="--",
                        label="environment $f_e$ against slave $x_s$")
            ax.set_xlabel(units.label("displacement", "position"))
            ax.set_title(VARIANT_TEXT.get(k, k) if k != "run" else name)
        axes[0].set_ylabel("force (N)")
        axes[0].legend(loc="upper left", framealpha=0.9)
        fig.suptitle(f"{name}: force against displacement", fontsize=10, y=1 - 0.08 / 3.8)
        cap = (f"Time-domain run of scenario {name} ({duration:.3g} s"
               + ("; with and without friction and inertia compensation" if variants else "") + "). The hand feels what the "
               "environment exerts when the two loops coincide; the gap between them is the inertia, damping and "
               "friction the controller did not cancel.")
        return Figure(f"scenario-{name}", f"Experiment: {name}", cap, _png(fig))
    fig, (am, as_, ah) = _new(3, 6.0)
    for k, a in arrays.items():
        st = VARIANT_STYLE.get(k, {})
        label = VARIANT_TEXT.get(k, k) if k != "run" else None
        col_m, col_s = (COLOURS[0], COLOURS[1]) if k != "uncompensated" else ("#7f7f7f", "#7f7f7f")
        if a["f_cm"] is not None:
            am.plot(a["t"], a["f_cm"], color=col_m, label=label, **st)
        if a["f_cs"] is not None:
            as_.plot(a["t"], a["f_cs"], color=col_s, label=label, **st)
        ah.plot(a["t"], a["f_h"], color=COLOURS[2] if k != "uncompensated" else "#7f7f7f", label=label, **st)
    am.set_ylabel("on master $f_{cm}$ (N)")
    as_.set_ylabel("on slave $f_{cs}$ (N)")
    ah.set_ylabel("hand $f_h$ (N)")
    am.set_title(f"{name}: controller forces on master and slave, and the force the hand feels")
    if len(arrays) > 1:
        am.legend(loc="upper right", framealpha=0.9)
    ah.set_xlabel("time (s)")
    ah.set_xlim(first["t"][0], first["t"][-1])
    rms = {k: (metrics or {}).get(k, getattr(r, "metrics", None) or {}).get("hand_force_rms_N") for k, r in runs.items()}
    rms = {k: v for k, v in rms.items() if isinstance(v, (int, float)) and math.isfinite(v)}
    rms_text = ", ".join(f"{k} {v:.3g} N" for k, v in rms.items()) if len(rms) > 1 else f"{next(iter(rms.values()), 0):.3g} N"
    cap = (f"Time-domain run of scenario {name} ({duration:.3g} s): moving in free space the hand should feel "
           + (f"nothing; the RMS force it feels after the start-up transient is {rms_text} (the table's hand force "
              "RMS) — the inertia, damping and friction left uncancelled." if rms else "nothing."))
    return Figure(f"scenario-{name}", f"Experiment: {name}", cap, _png(fig))


def external(path: Any) -> Figure:
    """A PNG written by another stage (e.g. a sweep's summary plot), embedded as it is.

    Parameters
    ----------
    path : str or Path
        The PNG file; read whole (``OSError`` when it cannot be).
    """
    from pathlib import Path

    p = Path(path)
    return Figure(f"file-{p.stem}", p.stem.replace("_", " "), f"Figure {p.name} linked from the result.", p.read_bytes())


def _pow10(t: float) -> str:
    if t == 0:
        return "0"
    e = int(round(math.log10(abs(t))))
    return f"{'−' if t < 0 else ''}$10^{{{e}}}$"
