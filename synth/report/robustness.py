"""The margins table and the report section "What limits this design" (its figure: :func:`synth.report.figures.curve_figure`).

The table headed :data:`MARGINS_HEADING` comes from result.json's ``margins`` of a joint
(:func:`synth.certify.margins.design_margins`, written by ``solve`` for a verified design); the
section and the figure from its ``sensitivity`` and ``robustness_curve``
(:func:`synth.sensitivity.analyse`, written by ``solve`` unless ``--no-sensitivity``); a joint
without them gets none.
"""

from __future__ import annotations

from typing import Any

from synth import units
from synth.certify.margins import DELAY_CAP, FACTOR_CAP
from synth.report import figures as F
from synth.report.figures import CURVE_KEY, Figure, curve_figure

__all__ = ["CURVE_KEY", "MARGINS_HEADING", "curve_figure", "margins_blocks", "robustness_blocks"]


MARGINS_HEADING = "these gains stay absolutely stable while …"
"""Heading of the margins table (the same words as the margins line of ``solve`` and ``check``)."""

Block = tuple[Any, ...]


def _signed(pct: float) -> str:
    return f"−{abs(pct):.1f}" if pct < 0 else f"+{pct:.1f}"


def margins_blocks(d: dict[str, Any]) -> list[Block]:
    """The table headed :data:`MARGINS_HEADING`: one row per margin of result.json's ``margins``.

    Rows: each arm's lowest certified damping (N·s/m, and percent of the stated nominal), the
    extra whole samples of loop delay (and the same in ms, :func:`synth.units.ms`) for a sampled
    loop, and the largest factor of each nonzero gain.

    Parameters
    ----------
    d : dict
        The joint's report data; ``d["robustness"]["margins"]`` is result.json's
        ``joints[].margins`` (:meth:`synth.certify.margins.Margins.to_json`).

    Returns
    -------
    list of block
        Empty when the joint is not verified or has no certified margins.
    """
    m = (d.get("robustness") or {}).get("margins") or {}
    if not d.get("verified") or not m.get("certified"):
        return []
    rows = []
    for arm in ("master", "slave"):
        lo, pct, nom = m.get(f"{arm}_damping_min"), m.get(f"{arm}_damping_percent"), m.get(f"{arm}_damping_nominal")
        if lo is not None:
            rows.append([f"{arm} damping", f"≥ {units.number(lo)} N·s/m",
                         f"{_signed(pct)} % of nominal ({units.number(nom)} N·s/m)" if pct is not None else "—"])
    n = m.get("extra_delay_samples")
    if n is not None:
        cap = "≥ " if n >= DELAY_CAP else ""
        delay_ms = units.number(units.ms(m.get("extra_delay_s") or 0.0))
        rows.append(["extra delay", f"{cap}{n} sample{'s' if n != 1 else ''} (= {delay_ms} ms)",
                     "beyond controller.delay_s and robot.uncertainty.delay_samples"])
    for name, f in (m.get("gain_factors") or {}).items():
        at_cap = f >= FACTOR_CAP
        rows.append([f"gain {name}", f"up to × {units.number(f)}",
                     "at least: the search stops at this cap" if at_cap else "times its value in the design"])
    return [("h", 3, MARGINS_HEADING, None),
            ("table", ["margin", "stays certified while", "relative to the design"], rows,
             "Each margin by bisection on the same certificate, the other arm at its least-damped value in "
             "the robot box; result.json joints[].margins.")]


def robustness_blocks(d: dict[str, Any], figure: Figure | None = None) -> list[Block]:
    """The joint's margins table and "What limits this design" section: a ranked table and the curve figure.

    Parameters
    ----------
    d : dict
        The joint's report data (:mod:`synth.report.content`); its ``robustness`` entry holds
        ``sensitivity``, ``curve`` and ``damping_uncertainty``.
    figure : Figure, optional
        The curve figure already drawn (:func:`synth.report.figures.render` draws it once per
        joint for every format); drawn here (:func:`synth.report.figures.curve_figure`) when not given.

    Returns
    -------
    list of block
        The margins table (:func:`margins_blocks`), then the section; empty when the joint is not
        verified, and no section when it was not analysed.
    """
    r = d.get("robustness") or {}
    sens, curve = r.get("sensitivity"), r.get("curve")
    out: list[Block] = margins_blocks(d)
    if not d.get("verified") or not (sens or curve):
        return out
    out.append(("h", 3, "What limits this design", None))
    if sens:
        out.append(("p", "Each row re-solves the problem with one change (not a linearisation): more damping on "
                         "an arm, a faster loop, or a bound the design sits on relaxed. Best first; a negative "
                         "change is a better (lower) objective."))
        rows = [[e["parameter"], units.number(e["value"]), units.number(e["objective"]),
                 "—" if e.get("change_percent") is None else f"{e['change_percent']:+.1f} %",
                 "—" if e.get("inertia_cancellation") is None else f"{100 * e['inertia_cancellation']:.0f} %",
                 e.get("note", "")] for e in sens]
        out.append(("table", ["change (problem path)", "new value", "objective", "change", "m_s_ff / m_s", "note"],
                    rows, f"Design objective {units.number(d.get('objective'))}; result.json joints[].sensitivity."))
    if curve:
        try:
            out.append(("figure", figure or F.curve_figure(curve, r.get("damping_uncertainty"), d.get("objective"),
                                                           d.get("metric"))))
        except Exception as exc:  # a figure that cannot be drawn must not sink the report
            out.append(("alert", "note", f"price of robustness: figure not drawn ({type(exc).__name__}: {exc})"))
    return out
