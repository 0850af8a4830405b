"""The report as a list of neutral blocks, rendered alike by :mod:`.html` and :mod:`.markdown`.

A block is a tuple whose first item names its kind:

``("h", level, text, anchor)``, ``("p", text)``, ``("alert", "ok" | "bad" | "note", text)``,
``("kv", [(key, value), ...])``, ``("table", header, rows, caption)``, ``("code", lang, text)``,
``("figure", Figure)``, ``("toc", [(anchor, text), ...])``.

Numbers are formatted here, once, in the units people use beside SI.
"""

from __future__ import annotations

import math
import re
from typing import Any

from synth import units
from synth.report.content import JointReport, Report
from synth.report.figures import Figure
from synth.report.robustness import CURVE_KEY, robustness_blocks
from synth.report.source import recheck_alerts
from synth.report.verdicts import metric_label as _metric_label, verdict_blocks

__all__ = ["CONDITION_TEXT", "GAIN_ROWS", "anchor", "build", "certificate_blocks", "discrete_blocks",
           "footer", "gain_people", "gain_si", "gains_table", "joint_blocks", "metrics_table", "num",
           "plant_table", "transparency_table"]

Block = tuple[Any, ...]
_SUP = str.maketrans("-0123456789", "⁻⁰¹²³⁴⁵⁶⁷⁸⁹")

GAIN_ROWS = (
    ("k", "coupling stiffness k"), ("w0", "filter cut-off w0"), ("m_s_ff", "slave inertia feed-forward m_s_ff"),
    ("m_m_ff", "master inertia feed-forward m_m_ff"), ("b_s_ff", "slave damping feed-forward b_s_ff"),
    ("b_m_ff", "master damping feed-forward b_m_ff"), ("b_c", "coupling damper b_c"),
)
CONDITION_TEXT = {"poles": "poles of z11, z22 (conditions 1–2)", "3a": "Re z11 ≥ 0 (master port passive)",
                  "3b": "Re z22 ≥ 0 (slave port passive)", "3c": "η(ω) ≥ 1 (Llewellyn 3c)"}


def num(x: Any, digits: int = 4, unit: str = "") -> str:
    """``x`` to ``digits`` significant figures with a unit; ``—`` for missing values, ``±∞`` kept.

    Parameters
    ----------
    x : Any
        The value; anything but a finite int or float (None, bool, NaN, text) shows ``—``.
    digits : int
        Significant figures; exponents print as ``×10ⁿ``.
    unit : str
        Appended after a space (nothing when empty).
    """
    if x is None or isinstance(x, bool) or not isinstance(x, (int, float)) or not math.isfinite(x):
        return "—" if not (isinstance(x, float) and math.isinf(x)) else ("∞" if x > 0 else "−∞")
    if x == 0:
        text = "0"
    else:
        text = f"{x:.{digits}g}"
        if "e" in text:
            m, e = text.split("e")
            text = f"{m}×10{str(int(e)).translate(_SUP)}"
    return f"{text} {unit}".strip()


def anchor(name: str) -> str:
    """An HTML id / Markdown anchor for a joint name: ``joint-`` and the name's lowercase slug.

    Parameters
    ----------
    name : str
        The joint name; runs of other characters than ``a-z0-9`` become one ``-``.
    """
    return "joint-" + (re.sub(r"[^a-z0-9]+", "-", name.lower()).strip("-") or "x")


def gain_si(name: str, g: dict[str, float]) -> str:
    """Gain ``name`` of ``g`` in SI (N/m, rad/s, kg or N·s/m), 5 significant figures; 0 when absent.

    Parameters
    ----------
    name : str, a key of :data:`GAIN_ROWS`
    g : dict of str to float, SI
    """
    v = g.get(name, 0.0)
    unit = {"k": "N/m", "w0": "rad/s", "m_s_ff": "kg", "m_m_ff": "kg"}.get(name, "N·s/m")
    return num(v, 5, unit)


def gain_people(name: str, g: dict[str, float], plant: dict[str, Any]) -> str:
    """Gain ``name`` in the unit people use: N/cm, Hz, kg with % of the arm's mass, N·s/m.

    Parameters
    ----------
    name : str, a key of :data:`GAIN_ROWS`
    g : dict of str to float, SI
    plant : dict
        The joint's plant block; its nominal ``m_m``/``m_s``, kg, give the % of mass.
    """
    v = g.get(name, 0.0)
    if name in ("k", "w0"):
        shown, shown_unit = units.to_display(v, "stiffness" if name == "k" else "frequency")
        return num(shown, 4, shown_unit)
    if name in ("m_s_ff", "m_m_ff"):
        m = plant.get("m_s" if name == "m_s_ff" else "m_m")
        pct = f" ({num(units.percent_of(v, m), 3)} % of {'m_s' if name == 'm_s_ff' else 'm_m'})" if m and v else ""
        return num(v, 4, "kg") + pct
    return num(v, 4, "N·s/m")


def build(report: Report, figures: dict[str, list[Figure]], extra: list[Figure]) -> list[Block]:
    """Every block of the report, top to bottom.

    Parameters
    ----------
    report : Report
        The gathered content (:func:`synth.report.content.build`).
    figures : dict of str to list of Figure
        Rendered figures per joint name (:func:`synth.report.figures.render`).
    extra : list of Figure
        Linked external figures, shown in their own section at the end.
    """
    s = report.summary
    blocks: list[Block] = [("h", 1, report.title, "top")]
    if s.get("description"):
        blocks.append(("p", s["description"]))
    n_ok = sum(j.data["verified"] for j in report.joints)
    blocks += recheck_alerts(s)
    if s["verified"]:
        blocks.append(("alert", "ok", f"Verified design for every joint ({n_ok} of {len(report.joints)}): "
                                      "the independent checker certified the gains below as absolutely stable."))
    else:
        bad = [j.name for j in report.joints if not j.data["verified"]]
        blocks.append(("alert", "bad", f"NO VERIFIED DESIGN for {', '.join(bad)} ({n_ok} of {len(report.joints)} "
                                       "joints verified). Do not run gains for those joints; the reasons are below."))
    blocks.append(("kv", [("problem", str(s.get("problem"))), ("method", str(s.get("method"))),
                          ("joints", ", ".join(j.name for j in report.joints)),
                          ("problem file", str(report.reproducibility.get("problem_file"))),
                          ("generated", str(report.reproducibility.get("generated_utc")))]))
    for n in report.notes:
        blocks.append(("alert", "note", n))
    if len(report.joints) > 1:
        blocks.append(("toc", [(anchor(j.name), f"{j.name} — {'verified' if j.data['verified'] else 'NO DESIGN'}")
                               for j in report.joints] + [("reproducibility", "Reproducibility")]))
    for j in report.joints:
        blocks += joint_blocks(j, figures.get(j.name, []))
    if extra:
        blocks.append(("h", 2, "Linked figures", "linked-figures"))
        blocks += [("figure", f) for f in extra]
    blocks += footer(report)
    return blocks


def joint_blocks(j: JointReport, figs: list[Figure]) -> list[Block]:
    """One joint's section: verdict, plant, gains, certificate, transparency, figures, discrete block.

    Parameters
    ----------
    j : JointReport
    figs : list of Figure
        Its figures; keys ``scenario-*`` are the time-domain experiments.
    """
    d = j.data
    plant = d["plant"]
    out: list[Block] = [("h", 2, f"Joint {j.name}", anchor(j.name))]
    cert = d.get("certificate") or {}
    if d["verified"]:
        out.append(("alert", "ok", f"Verified: {cert.get('message') or 'absolutely stable'}."))
    else:
        out.append(("alert", "bad", "NO VERIFIED DESIGN for this joint — no gains are given. Reason: "
                                    + (d.get("reason") or "not stated in result.json") + "."))
    out.append(("h", 3, "Plant and loop", None))
    out.append(plant_table(plant, d.get("loop") or {}))
    out.append(("h", 3, "Gains" if d["verified"] else "Baselines (reference designs, not a verified choice)", None))
    out.append(gains_table(d))
    rules = d.get("rules") or {}
    if rules:
        out.append(("p", "Limits on m_s_ff at this k and w0, with no other feed-forward (the rules' setting): the paper's rule (14) "
                         f"{num(rules.get('paper'), 4, 'kg')}, the corrected rule {num(rules.get('corrected'), 4, 'kg')}, "
                         f"the exact boundary of the checker {num(rules.get('exact'), 4, 'kg')}."))
    if cert:
        out.append(("h", 3, "Certificate" if d["verified"] else "Checker's verdict on the candidate", None))
        out += certificate_blocks(cert)
    if d.get("transparency"):
        out.append(("h", 3, "Transparency", None))
        lo, hi = d["band_hz"]
        out.append(("p", f"Error of z_t/z_e over the objective band {num(lo)}–{num(hi)} Hz, nominal plant: "
                         "RMS / largest magnitude, in dB and in degrees."))
        out.append(transparency_table(d))
    out += verdict_blocks(d)
    curve = next((f for f in figs if f.key == CURVE_KEY), None)
    out += robustness_blocks(d, curve)
    figs = [f for f in figs if f.key != CURVE_KEY]
    frequency = [f for f in figs if not f.key.startswith("scenario-")]
    time = [f for f in figs if f.key.startswith("scenario-")]
    if frequency:
        out.append(("h", 3, "Frequency response" if d["verified"] else "Frequency response of the baselines (not a design)",
                    None))
        out += [("figure", f) for f in frequency]
    if d["verified"]:
        out.append(("h", 3, "Experiments (time domain)", None))
        exps = d.get("experiments") or {}
        for f in time:
            out.append(("figure", f))
            name = f.key.removeprefix("scenario-")
            if exps.get(name):
                out.append(metrics_table(name, exps[name]))
        sim = d.get("simulation_metrics")
        if isinstance(sim, dict) and sim:
            rows = [[_metric_label(k, True), _metric_value(k, v)] for k, v in sim.items() if not isinstance(v, (dict, list))]
            out.append(("table", ["verification metric (recorded by solve)", "value"], rows,
                        "Summary of the time-domain verification in result.json (verification.simulation)."))
        if not time and not sim:
            out.append(("p", "No time-domain traces are available (see the notes)."))
    if d.get("discrete"):
        out += discrete_blocks(d["discrete"])
    for n in j.notes:
        out.append(("alert", "note", n))
    return out


def plant_table(plant: dict[str, Any], loop: dict[str, Any]) -> Block:
    """The arms' mass, damping, Coulomb friction and encoder resolution, captioned with the loop.

    Parameters
    ----------
    plant : dict
        The joint's plant block; ``given`` holds each arm's values as stated (ranges allowed).
    loop : dict
        ``rate_hz`` and ``tau_s`` (both None when the problem file was not found).
    """
    given = plant.get("given") or {}
    rows = []
    for side in ("master", "slave"):
        a = given.get(side) or {}
        enc = a.get("encoder_resolution")
        rows.append([side, _range(a.get("mass"), "kg"), _range(a.get("damping"), "N·s/m"),
                     num(a.get("coulomb"), 3, "N"), num(enc * 1e6, 3, "µm") if isinstance(enc, (int, float)) else "—"])
    rate = loop.get("rate_hz")
    cap = (f"Loop at {num(rate)} Hz: every controller force is delayed by tau = {num(loop.get('tau_s'), 3, 's')} "
           "in the model." if rate else "Continuous controller (no loop rate given; no delay in the model).")
    if loop.get("rate_hz") is None and loop.get("tau_s") is None:
        cap = "Loop rate unknown (problem file not found)."
    return ("table", ["arm", "mass", "viscous damping", "Coulomb friction", "encoder"], rows, cap)


def gains_table(d: dict[str, Any]) -> Block:
    """The chosen gains (SI and people's units) beside the baselines, with J, verdict and min η.

    Parameters
    ----------
    d : dict, one joint's ``data`` (:class:`~synth.report.content.JointReport`)
    """
    designs = d["designs"]
    plant = d["plant"]
    header = ["gain"]
    for x in designs:
        header += [f"{x['label']} (SI)", x["label"]] if x["key"] == "chosen" else [x["label"]]
    rows = []
    for name, label in GAIN_ROWS:
        row = [label]
        for x in designs:
            if x["key"] == "chosen":
                side = (d.get("on_bound") or {}).get(name)
                row += [gain_si(name, x["gains"]) + (f" (on its {side} bound)" if side else ""), gain_people(name, x["gains"], plant)]
            else:
                row.append(gain_people(name, x["gains"], plant))
        rows.append(row)
    extra = [("objective J" + (f" ({d.get('metric')})" if d.get("metric") else ""), lambda x: num(x.get("objective"))),
             ("certified absolutely stable", lambda x: "yes" if x.get("absolutely_stable") else "NO"),
             ("min η", lambda x: num(x.get("min_eta"), 6))]
    for label, fn in extra:
        row = [label]
        for x in designs:
            row += [fn(x), ""] if x["key"] == "chosen" else [fn(x)]
        rows.append(row)
    cap = ("Baselines at the same k and w0: the paper's rule (14) for m_s_ff, and no feed-forward. J is the transparency "
           "objective (lower is better); a chosen gain within 1e-6 (relative) of controller.bounds is marked on its bound.")
    return ("table", header, rows, cap)


def certificate_blocks(c: dict[str, Any]) -> list[Block]:
    """The certificate: a key-value block and, when present, the table of conditions.

    Parameters
    ----------
    c : dict
        The certificate block of result.json (``kind, min_eta, binding, conditions``, …).
    """
    kv = [("certificate", f"{c.get('kind')} ({'polynomial roots: no sampling' if c.get('kind') == 'exact' else 'dense grid with a tail bound'})"),
          ("certificate class", c.get("certificate_class") or "not stated in result.json"),
          ("absolutely stable", "yes" if c.get("absolutely_stable") else "NO"),
          ("min η", num(c.get("min_eta"), 8)),
          ("worst frequency", f"{_at(c.get('worst_frequency_hz'))} ({num(c.get('worst_frequency_rad_s'), 4, 'rad/s')})"),
          ("binding condition", f"{c.get('binding')} — {CONDITION_TEXT.get(c.get('binding'), '')}"),
          ("margin at DC (3c, normalised)", num(c.get("dc_margin"), 3))]
    if c.get("corner"):
        kv.append(("binding corner of the robot box", ", ".join(f"{k} = {num(v)}" for k, v in c["corner"].items())))
    if c.get("witness"):
        w = c["witness"]
        kv.append(("destabilising witness", f"hand {w.get('hand')}, environment {w.get('environment')}, "
                                            f"growth {num(w.get('growth_rate_1_per_s'), 3, '1/s')}"))
    rows = []
    for x in c.get("conditions") or []:
        unit = "N·s/m" if x["name"] in ("3a", "3b") else ""
        value = "" if x["name"] == "poles" else num(x.get("value"), 6, unit)
        margin = "" if x["name"] == "poles" else num(x.get("margin"), 4, unit) + (" (η − 1)" if x["name"] == "3c" else "")
        rows.append([x["name"], CONDITION_TEXT.get(x["name"], ""), "yes" if x.get("holds") else "NO", value, margin,
                     _at(x.get("frequency_hz"))])
    out: list[Block] = [("kv", kv)]
    if rows:
        out.append(("table", ["condition", "meaning", "holds", "worst value", "margin", "at"], rows,
                    "Each condition at its worst frequency; margin is the distance to its boundary."))
    return out


def transparency_table(d: dict[str, Any]) -> Block:
    """Magnitude (dB) and phase (deg) error of ``z_t/z_e``, RMS / largest, per environment and design.

    Parameters
    ----------
    d : dict, one joint's ``data`` (:class:`~synth.report.content.JointReport`)
    """
    envs = {e["name"]: e for e in d.get("environments") or []}
    keys = [x["key"] for x in d["designs"] if x["key"] in d["transparency"][0]["designs"]]
    labels = {x["key"]: x["label"] for x in d["designs"]}
    header = ["environment", "z_e", "design", "magnitude error (dB)", "phase error (deg)"]
    rows = []
    for r in d["transparency"]:
        e = envs.get(r["environment"], {})
        ze = f"{num(units.n_per_cm(e.get('stiffness', 0)), 3, units.unit('stiffness'))}, {num(e.get('damping'), 3, 'N·s/m')}"
        if e.get("mass"):
            ze += f", {num(e['mass'], 3, 'kg')}"
        for i, k in enumerate(keys):
            x = r["designs"][k]
            rows.append([r["environment"] if i == 0 else "", ze if i == 0 else "", labels[k],
                         f"{num(x['rms_db'], 3)} / {num(x['max_abs_db'], 3)}",
                         f"{num(x['rms_deg'], 3)} / {num(x['max_abs_deg'], 3)}"])
    return ("table", header, rows, "RMS / largest |error| over the band; 0 is a perfectly transparent teleoperator.")


def discrete_blocks(x: dict[str, Any]) -> list[Block]:
    """The discrete-time implementation: estimator coefficients, gains and the C update.

    Parameters
    ----------
    x : dict
        The joint's ``discrete`` block (:mod:`synth.report.firmware`).
    """
    out: list[Block] = [("h", 3, "Discrete-time implementation", None)]
    intro = f"{x['note'][0].upper()}{x['note'][1:]} (T = {num(x['period_s'], 4, 's')}); {x['units']}."
    out.append(("alert", "note", intro) if x.get("rate_assumed") else ("p", intro))
    rows = []
    for key, label, cont in (("velocity_filter", "velocity estimator", "s·F1"),
                             ("acceleration_filter", "acceleration estimator", "s²·F2"),
                             ("coupling_damper_filter", "coupling damper estimator", "b_c acts on it")):
        if key not in x:
            continue
        f = x[key]
        if key == "coupling_damper_filter":
            same = f == x["velocity_filter"]
            rows.append([label, "s·F1 (= velocity estimator)" if same else cont,
                         ", ".join(f"{v:.10g}" for v in f["b"]), ", ".join(f"{v:.10g}" for v in f["a"]), ""])
            continue
        errs = [num(units.percent(c[("velocity_rel_error" if key == "velocity_filter" else "acceleration_rel_error")]), 2, "%")
                for c in x.get("response_check", {}).values()]
        rows.append([label, cont, ", ".join(f"{v:.10g}" for v in f["b"]), ", ".join(f"{v:.10g}" for v in f["a"]),
                     " / ".join(errs)])
    freqs = " / ".join(k.replace("_hz", " Hz") for k in x.get("response_check", {}))
    out.append(("table", ["filter", "realises", "b (powers of z⁻¹)", "a (powers of z⁻¹)", f"error at {freqs}"], rows,
                "Difference equations y[n] = Σ b_i x[n−i] − Σ_{i≥1} a_i y[n−i] on position samples x (scipy.signal "
                "convention); the error is the relative deviation from the continuous filter."))
    g = x["gains"]
    out.append(("kv", [("k", num(g["k_N_per_m"], 6, "N/m")), ("b_c", num(g["b_c_N_s_per_m"], 6, "N·s/m")),
                       ("m_m_ff", num(g["m_m_ff_kg"], 6, "kg")), ("b_m_ff", num(g["b_m_ff_N_s_per_m"], 6, "N·s/m")),
                       ("m_s_ff", num(g["m_s_ff_kg"], 6, "kg")), ("b_s_ff", num(g["b_s_ff_N_s_per_m"], 6, "N·s/m")),
                       ("loop period T", num(x["period_s"], 6, "s")),
                       ("output delay", f"{x.get('delay_samples', 0)} whole sample(s) (z^-d on every force)")]))
    out.append(("p", f"The {num(x['rate_hz'])} Hz update, ready to copy (C):"))
    out.append(("code", "c", x["pseudocode"]))
    return out


def footer(report: Report) -> list[Block]:
    """The reproducibility section: problem file and digests, command, package versions.

    Parameters
    ----------
    report : Report, its ``reproducibility`` mapping is shown
    """
    r = report.reproducibility
    out: list[Block] = [("h", 2, "Reproducibility", "reproducibility")]
    sha_now = r.get("problem_sha256_now")
    same = sha_now is not None and sha_now == r.get("problem_sha256")
    out.append(("kv", [
        ("problem file", f"{r.get('problem_file')}" + (f" (read from {r['problem_file_found']})" if r.get("problem_file_found") else " (not found)")),
        ("problem SHA-256 at solve", str(r.get("problem_sha256"))),
        ("problem SHA-256 now", (sha_now or "—") + (" (unchanged)" if same else (" (CHANGED since solve)" if sha_now else ""))),
        ("command", r.get("command_line") or "—"),
        ("report generated", str(r.get("generated_utc"))),
    ]))
    sv, rv = r.get("solve_versions") or {}, r.get("report_versions") or {}
    names = list(dict.fromkeys([*sv, *rv]))
    out.append(("table", ["package", "at solve", "at report"], [[n, str(sv.get(n, "—")), str(rv.get(n, "—"))] for n in names],
                "Versions recorded in result.json and of this report's environment."))
    return out


def _metric_value(key: str, v: Any) -> str:
    """Metric values as recorded, lengths in mm."""
    if key.endswith("_m") and not key.endswith("_per_m") and isinstance(v, (int, float)) and not isinstance(v, bool):
        return num(units.mm(v), 4)
    return _any(v)


def metrics_table(name: str, variants: dict[str, dict[str, Any]]) -> Block:
    """One scenario's trace metrics, a column per variant (compensated / uncompensated).

    Parameters
    ----------
    name : str, the scenario (for the caption)
    variants : dict of str to dict
        Variant name to its metrics (name to value; lengths in m are shown in mm).
    """
    keys = list(dict.fromkeys(k for m in variants.values() for k, v in m.items() if not isinstance(v, (dict, list))))
    rows = [[_metric_label(k), *(_metric_value(k, m.get(k)) for m in variants.values())] for k in keys]
    return ("table", ["metric", *variants], rows, f"Metrics of the {name} runs (after the start-up transient; "
                                             "tracking errors are master minus slave).")


def _at(f_hz: Any) -> str:
    if f_hz is None:
        return "all ω"
    return "ω → 0" if f_hz == 0 else num(f_hz, 4, "Hz")


def _range(v: Any, unit: str) -> str:
    if isinstance(v, list) and len(v) == 2:
        return f"{num(v[0])}–{num(v[1])} {unit}"
    return num(v, 4, unit)


def _any(v: Any) -> str:
    if v is None:
        return "—"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, (int, float)):
        return num(v, 4)
    return str(v)
