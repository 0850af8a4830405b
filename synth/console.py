"""Terminal tables (rich) for ``check``, ``solve`` and ``sweep``; SI inside, display units here only."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

from rich.console import Console
from rich.table import Table

from synth.units import mm, number, percent, percent_of, to_display, unit

if TYPE_CHECKING:
    import pandas as pd

    from synth.certify.checker import Verdict
    from synth.spec.problem import Problem
    from synth.result import DesignResult

MUCH_LESS = 1.2
"""The solve output names the old delay model's feed-forward limit when it exceeds the exact
sampled one by this factor or more."""

__all__ = ["MUCH_LESS", "check_table", "console", "delay_model_note", "gains_text", "sensitivity_tables", "solve_tables", "sweep_table"]

_CONSOLE: Console | None = None


def console() -> Console:
    """The shared stdout console (created on first use).

    Returns
    -------
    rich.console.Console
        Without syntax highlighting.
    """
    global _CONSOLE
    if _CONSOLE is None:
        _CONSOLE = Console(highlight=False)
    return _CONSOLE


def gains_text(g: dict[str, float], m_s: float | None = None) -> dict[str, str]:
    """Gains in the units people use (:mod:`synth.units`): N/cm, Hz, kg (with % of m_s), N·s/m.

    Parameters
    ----------
    g : dict
        Gain name → SI value (all seven gains).
    m_s : float, optional
        Nominal slave mass, kg; when given ``m_s_ff`` also shows as a percentage of it.

    Returns
    -------
    dict
        Gain name → display text.
    """
    k, k_unit = to_display(g["k"], "stiffness")
    w0, w0_unit = to_display(g["w0"], "frequency")
    out = {"k": f"{k:.4g} {k_unit}", "w0": f"{w0:.4g} {w0_unit}",
           "m_m_ff": f"{g['m_m_ff']:.4g} kg", "b_m_ff": f"{g['b_m_ff']:.4g} N·s/m",
           "m_s_ff": f"{g['m_s_ff']:.4g} kg" + (f" ({percent_of(g['m_s_ff'], m_s):.1f} %)" if m_s else ""),
           "b_s_ff": f"{g['b_s_ff']:.4g} N·s/m", "b_c": f"{g['b_c']:.4g} N·s/m"}
    return out


def check_table(problem: "Problem", verdicts: dict[str, "Verdict"]) -> None:
    """Print one row per joint and condition, then each joint's verdict (and witness).

    Parameters
    ----------
    problem : Problem
        Its name titles the table.
    verdicts : dict
        Joint name → :class:`~synth.certify.checker.Verdict`.
    """
    t = Table(title=f"Llewellyn absolute stability — {problem.name}")
    for col in ("joint", "condition", "holds", "worst value", "at"):
        t.add_column(col)
    for name, v in verdicts.items():
        for c in v.conditions:
            unit = "" if c.name in ("3c", "poles") else " N·s/m"
            label = "min η" if c.name == "3c" else ("" if c.name == "poles" else f"min Re z{'11' if c.name == '3a' else '22'}")
            at = "all ω" if c.frequency_rad_s is None else f"{c.frequency_rad_s:.4g} rad/s"
            t.add_row(name, c.name, "[green]yes[/]" if c.holds else "[red]no[/]",
                      f"{label} {c.value:.5g}{unit}".strip() if c.name != "poles" else "", at)
    con = console()
    con.print(t)
    for name, v in verdicts.items():
        colour = "green" if v.absolutely_stable else "red"
        con.print(f"[{colour}]{name}: {v.message}[/]")
        con.print(f"  certificate: {v.certificate_class}")
        if v.absolutely_stable:
            from synth.certify.margins import design_margins

            joint = next(j for j in problem.joints if j.name == name)
            con.print(f"  {design_margins(joint).sentence()}")
        if v.corner:
            con.print(_corner_text(v.corner))
        if v.witness:
            w = v.witness
            con.print(f"  witness: hand {_term(w['hand'])}, environment {_term(w['environment'])}: "
                      f"oscillation grows at {w['growth_rate_1_per_s']:.3g} 1/s")


def delay_model_note(comparison: dict[str, Any] | None) -> str | None:
    """The one line ``solve`` prints about the old half-period-delay model, or None.

    Only where the exact sampled criterion allows much less inertia feed-forward than that
    model (by :data:`MUCH_LESS` or more, or none at all): an engineer who tuned with the paper's
    analysis must see that the sampled loop is the limit. result.json keeps the comparison
    either way.

    Parameters
    ----------
    comparison : dict or None
        :func:`synth.certify.rules.delay_model_comparison` of a joint.

    Returns
    -------
    str or None
    """
    if not comparison:
        return None
    ratio = comparison.get("ratio")
    much_less = ratio >= MUCH_LESS if ratio is not None else comparison["m_s_ff_delay_model_kg"] > 0
    return str(comparison["message"]) if much_less else None


def solve_tables(result: "DesignResult", path: Path, problem: "Problem | None" = None) -> None:
    """Print the chosen gains beside the baselines, then the certificate of each joint.

    Parameters
    ----------
    result : DesignResult
        What ``solve`` returned.
    path : Path
        Where result.json was written (named in the last line).
    problem : Problem, optional
        The problem solved: with it, gains on a bound and each joint's transparency verdict
        (:mod:`synth.report.verdicts`) are printed too.
    """
    con = console()
    by_name = {jj.name: jj for jj in (problem.joints or [])} if problem is not None else {}
    for j in result.joints:
        m_s = j.plant["slave"]["mass"]
        m_s = 0.5 * sum(m_s) if isinstance(m_s, list) else m_s
        rows = []
        if j.gains is not None:
            rows.append((result.method, j.gains.as_dict(), j.objective, True))
        for b in j.baselines:
            if b.name.replace("_", "-") != result.method:
                rows.append((b.name.replace("_", "-"), b.gains.as_dict(), b.objective, b.verdict.absolutely_stable))
        t = Table(title=f"{result.problem} / {j.name}")
        t.add_column("")
        for name, *_ in rows:
            t.add_column(name, justify="right")
        texts = [gains_text(g, m_s) for _, g, _, _ in rows]
        for gain in ("k", "w0", "m_s_ff", "m_m_ff", "b_s_ff", "b_m_ff", "b_c"):
            t.add_row(gain, *(txt[gain] for txt in texts))
        t.add_row(f"objective ({j.metric})", *(f"{obj:.4g}" for _, _, obj, _ in rows))
        t.add_row("certified", *("[green]yes[/]" if ok else "[red]no[/]" for *_, ok in rows))
        if j.verdict is not None:
            t.caption = f"certificate: {j.verdict.certificate_class}"
        con.print(t)
        r = j.rules
        if r:
            con.print(f"  m_s_ff limits at this k, w0, no other feed-forward: paper rule (14) {r['paper']:.4g} kg · corrected rule "
                      f"{r['corrected']:.4g} kg · exact boundary {r['exact']:.4g} kg")
        note = delay_model_note(j.delay_model_comparison)
        if note:
            con.print(f"  {note}")
        nlp = j.solver.get("nlp") if isinstance(j.solver, dict) else None
        if nlp:
            grid = j.solver.get("grid", {})
            con.print(f"  search: {grid.get('points', 0)} screen points ({grid.get('feasible', 0)} feasible), "
                      f"{nlp['starts']} IPOPT starts, {nlp['starts_reaching_best']} reached the best; "
                      f"{j.solver.get('exchange_rounds', 0)} checker exchange rounds; "
                      f"{j.timings_s.get('total', 0.0):.2f} s")
        if j.verdict is not None:
            colour = "green" if j.verified else "red"
            con.print(f"  [{colour}]{j.verdict.message}[/]")
            if j.verdict.corner:
                con.print(_corner_text(j.verdict.corner))
        if j.margins is not None and j.margins.certified:
            con.print(f"  {j.margins.sentence()}")
        if j.reason:
            con.print(f"  [red]no verified design:[/] {j.reason}")
        if j.simulation:
            con.print("  simulation: " + _simulation_text(j.simulation))
        for line in _verdict_lines(j, by_name.get(j.name), m_s):
            con.print(line)
    con.print(f"wrote {path}")


def sensitivity_tables(result: "DesignResult") -> None:
    """Print "what limits this design": each joint's re-solves, best first.

    Parameters
    ----------
    result : DesignResult
        Joints without ``sensitivity`` are skipped.
    """
    con = console()
    for j in result.joints:
        if not j.sensitivity:
            continue
        t = Table(title=f"what limits {j.name} (re-solved with one change; objective {j.objective:.4g})")
        for col, just in (("change", "left"), ("new value", "right"), ("objective", "right"),
                          ("Δ objective", "right"), ("m_s_ff / m_s", "right")):
            t.add_column(col, justify=just)  # type: ignore[arg-type]
        for e in j.sensitivity:
            no = e["objective"] is None
            t.add_row(e["parameter"], number(e["value"], 6), "no design" if no else f"{e['objective']:.4g}",
                      "" if no else f"{e['change_percent']:+.1f} %",
                      "" if no else f"{percent(e['inertia_cancellation']):.0f} %")
        con.print(t)
        if j.robustness_curve:
            pts = " · ".join(f"±{100 * p['uncertainty']:.0f} %: "
                             + ("none" if p["objective"] is None else f"{p['objective']:.4g}")
                             for p in j.robustness_curve)
            con.print(f"  price of robustness (objective vs damping uncertainty): {pts}")


def _term(t: dict[str, float]) -> str:
    """A termination ``mass·s + damping + stiffness/s`` in readable units."""
    br = "".join(f" + branch {b['mass']:.3g} kg on {b['stiffness']:.4g} N/m" for b in t.get("branches") or [])
    return f"{t['mass']:.3g} kg, {t['damping']:.3g} N·s/m, {t['stiffness']:.4g} N/m{br}"


def _simulation_text(sim: dict[str, Any]) -> str:
    """The time-domain figures a user looks for first, with and without compensation."""
    def pct(x: object) -> str:
        return f"{percent(x):.0f} %" if isinstance(x, (int, float)) else "n/a"

    def num(x: object, suffix: str = "") -> str:
        return f"{x:.3g}{suffix}" if isinstance(x, (int, float)) else "n/a"

    from synth.report.verdicts import energy_growth_text

    rms = sim.get("position_rms_m")
    growth = energy_growth_text(sim) or f"energy growth, largest of all runs {num(sim.get('energy_growth_1_per_s'), ' 1/s')}"
    parts = [f"inertia cancelled {pct(sim.get('inertia_cancelled'))}",
             f"friction cancelled {pct(sim.get('friction_cancelled'))}",
             f"position tracking error RMS {num(mm(rms) if isinstance(rms, (int, float)) else rms, ' ' + unit('position'))}",
             f"force tracking error RMS {num(sim.get('force_rms_N'), ' N')} "
             f"(uncompensated {num(sim.get('force_rms_uncompensated_N'), ' N')})",
             "diverged" if sim.get("diverged") else growth]
    return ", ".join(parts)


def _verdict_lines(j: Any, joint: Any, m_s: float) -> list[str]:
    """Compensation that made things worse, gains on a bound and the transparency verdict of one joint."""
    from synth.report.verdicts import bound_findings, compensation_findings, transparency_verdict

    if j.gains is None:
        return []
    g = j.gains.as_dict()
    out = [f"  [yellow]{s}[/]" for s in compensation_findings(j.simulation, g, {"m_s": m_s})]
    if joint is not None:
        from synth.spec.problem import gain_bounds

        out += [f"  [yellow]{s}[/]" for s in bound_findings(g, gain_bounds(joint))]
        out.append(f"  transparency: {transparency_verdict(joint, j.gains)['text']}")
    return out


def _corner_text(c: dict[str, float]) -> str:
    """The plant of a robust box's binding corner."""
    return (f"  binding corner of the robot box: master {c['m_m']:.4g} kg, {c['b_m']:.4g} N·s/m; "
            f"slave {c['m_s']:.4g} kg, {c['b_s']:.4g} N·s/m")


def sweep_table(df: "pd.DataFrame", info: dict[str, Any]) -> None:
    """Print the end-of-sweep summary: statuses, then per joint the spread of the results.

    Parameters
    ----------
    df : pandas.DataFrame
        The sweep table (for the failed rows).
    info : dict
        :func:`synth.sweep.summary.summary` of the outcome.
    """
    from synth.sweep.outcome import OK

    con = console()
    t = Table(title=f"sweep {info['sweep']} — {info['points']} points, method {info['method']}")
    t.add_column("joint", no_wrap=True)
    for c in ("rows", "verified", "no design"):
        t.add_column(c, justify="right")
    t.add_column("m_s_ff/m_s % min / med / max", justify="right")
    t.add_column("J min / med / max", justify="right")
    bests = []
    for name, j in info["joints"].items():
        ic, ob = j["inertia_cancellation"], j["objective"]
        t.add_row(str(name), str(j["rows"]), str(j["verified"]), str(j["rows"] - j["verified"]),
                  " / ".join(f"{percent(ic[k]):.3g}" for k in ("min", "median", "max")) if ic else "–",
                  f"{ob['min']:.3g} / {ob['median']:.3g} / {ob['max']:.3g}" if ob else "–")
        best = j.get("best_inertia_cancellation_at")
        if best:
            at = ", ".join(f"{k} = {v:g}" if isinstance(v, (int, float)) else f"{k} = {v}" for k, v in best.items())
            bests.append(f"{name}: most inertia cancellation ({percent(ic['max']):.3g} %) at {at}")
    con.print(t)
    for line in bests:
        con.print(line)
    if info["by_status"]:
        con.print("status: " + ", ".join(f"{k} {v}" for k, v in sorted(info["by_status"].items())))
    failed = df[~df["status"].isin(OK)] if len(df) else df
    for _, r in failed.head(5).iterrows():
        con.print(f"  [red]point {r['point']} ({r['joint']}): {r['status']}[/] — {r['error']}")
    if len(failed) > 5:
        con.print(f"  … and {len(failed) - 5} more failed rows (column 'error' of the parquet file)")
    rate = info["points_per_s"]
    if not info["computed"]:
        con.print(f"nothing left to solve: all {info['reused']} points were saved before")
    else:
        con.print(f"{info['computed']} points solved on {info['where']} in {info['elapsed_s']:.1f} s"
                  + (f" ({rate:.2f} points/s)" if rate else "")
                  + (f", {percent(info['warm_share']):.0f} % of rows by warm start" if info.get("warm_share") else "")
                  + (f", {info['point_time_s']['median']:.2f} s per point (median)" if (info.get("point_time_s") or {}).get("median") else "")
                  + (f", {info['reused']} kept from before" if info["reused"] else ""))
    con.print(f"wrote {info['parquet']}" + "".join(f"\n      {p}" for p in info["figures"]))
