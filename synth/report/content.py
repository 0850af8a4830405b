"""Everything a report shows, gathered once for all three formats.

:func:`build` reads ``result.json`` (written by ``solve``) and loads the problem file it names
(both found by :mod:`.source`), and evaluates for each joint

* the gains beside the baselines (``joints[].baselines``), in SI and in display units;
* the certificate (kind, min η, worst frequency, binding condition, margins);
* the transparency per environment: the error of ``z_t/z_e`` over the objective band,

  .. math::

      e_{dB}(\\omega) = 20 \\log_{10} |z_t/z_e|, \\qquad e_{deg}(\\omega) = \\angle (z_t/z_e);

* the curves the figures draw (Bode of ``z_t`` against ``z_e``, η(ω) and Re z11, Re z22);
* the discrete estimators of the loop (:mod:`synth.model.controller`) and the firmware pseudocode;
* the time-domain experiments (run by :mod:`.traces`), when :mod:`synth.sim` is available;
* the plain-words verdicts of :mod:`.verdicts` (transparency, gains on a bound, compensation that
  makes things worse).

Nothing here formats text for a particular output; :mod:`.html` and :mod:`.markdown` do that,
and :meth:`Report.to_json` is the JSON report.  Missing pieces (no problem file, no simulator)
become ``notes`` rather than failures.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from synth import units
from synth.errors import InputError
from synth.files import jsonable
from synth.report.source import find_problem_file, linked_figures, overrides, read_result, recertify, reproducibility
from synth.report.traces import experiment_runs, trace_metrics

__all__ = ["DEFAULT_RATE_HZ", "DESIGN_LABELS", "JointReport", "Report", "build", "discrete_block", "display_gains"]

DEFAULT_RATE_HZ = 1000.0
"""Loop rate assumed for the discrete block when the problem gives no ``controller.rate_hz``."""

DESIGN_LABELS = {"chosen": "chosen", "paper_rules": "paper rules (14)", "no_feedforward": "no feed-forward"}


@dataclass
class JointReport:
    """One joint's report content (JSON-ready ``data`` plus numpy ``curves`` for the figures)."""

    name: str
    data: dict[str, Any]
    curves: dict[str, Any] = field(default_factory=dict)
    traces: dict[str, Any] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)


@dataclass
class Report:
    """The whole report: problem-level facts, joints, reproducibility footer and notes."""

    title: str
    summary: dict[str, Any]
    joints: list[JointReport]
    reproducibility: dict[str, Any]
    notes: list[str] = field(default_factory=list)
    extra_figures: list[Path] = field(default_factory=list)

    def to_json(self) -> dict[str, Any]:
        """The JSON report (``joints[].discrete`` as docs/problem-format.md pins it)."""
        return jsonable({
            "report": "synth", "schema": 1, "title": self.title, **self.summary,
            "joints": [{**j.data, "notes": j.notes} for j in self.joints],
            "reproducibility": self.reproducibility, "notes": self.notes,
            "figures": [str(p) for p in self.extra_figures],
        })


# --------------------------------------------------------------------------------------------
# building


def build(result_path: Path, with_traces: bool = True) -> Report:
    """Gather the report of ``result_path`` (a result.json).

    Parameters
    ----------
    result_path : Path
    with_traces : bool
        Run the time-domain experiments (the slow part; the JSON report skips them).

    Returns
    -------
    Report
    """
    result_path = Path(result_path)
    result = read_result(result_path)
    notes: list[str] = []
    problem = None
    path, more = find_problem_file(result, result_path)
    notes += more
    if path is not None:
        from synth.spec.load import load_problem

        try:
            problem = load_problem(path, overrides(result.get("command")))
        except InputError as exc:
            notes.append(f"the problem file {path} no longer loads ({exc}); curves are not shown")
            problem = None
    by_name = {j.name: j for j in (problem.joints or [])} if problem is not None else {}
    joints = []
    for jr in result["joints"]:
        joint = by_name.get(jr["name"])
        if problem is not None and joint is None:
            notes.append(f"joint {jr['name']} is not in {path}; its curves are not shown")
        joints.append(_joint_report(jr, joint, problem, with_traces))
    verified = all(j.data["verified"] for j in joints)
    repro = reproducibility(result, path)
    rechecks = {j.name: j.data["recheck"] for j in joints if j.data.get("recheck") is not None}
    failed = any(not r["verified"] for r in rechecks.values())
    summary = {
        "problem": result.get("problem"), "method": result.get("method"),
        "status": "verified" if verified else ("not_verified" if failed else "no_design"), "verified": verified,
        "recheck": {"problem_changed": bool(path is not None and result.get("problem_sha256")
                                            and repro["problem_sha256_now"] != result.get("problem_sha256")),
                    "problem_sha256": result.get("problem_sha256"), "problem_sha256_now": repro["problem_sha256_now"],
                    "failed": failed, "joints": rechecks},
        "description": getattr(problem, "description", None),
        "n_joints": len(joints),
    }
    extra = linked_figures(result, result_path)
    title = f"synth report — {result.get('problem', result_path.parent.name)}"
    return Report(title, summary, joints, repro, notes, extra)


def _joint_report(jr: dict[str, Any], joint: Any, problem: Any, with_traces: bool) -> JointReport:
    from synth.model.twoport import Gains

    gains = jr.get("gains")
    verification = jr.get("verification") or {}
    verified = gains is not None and verification.get("absolutely_stable") is True
    plant = _plant(jr.get("plant"), joint)
    notes: list[str] = []
    designs = _designs(jr, plant)
    recheck = recertify(gains, joint) if verified and joint is not None else None  # never trust the stored verdict alone
    if recheck is not None and not recheck["verified"]:
        verified = False
        designs = [d for d in designs if d["key"] != "chosen"]
    data: dict[str, Any] = {
        "name": jr["name"], "verified": verified, "status": jr.get("status"),
        "reason": jr.get("reason") if not verified else None,
        "plant": plant, "gains": gains if verified else None,
        "gains_display": display_gains(gains, plant) if verified and gains else None,
        "objective": jr.get("objective"), "metric": jr.get("metric"),
        "inertia_cancellation": jr.get("inertia_cancellation"),
        "designs": designs, "rules": jr.get("rules") or {},
        "certificate": _certificate(verification, plant), "simulation_metrics": verification.get("simulation"),
        "transparency": None, "band_hz": None, "environments": None, "discrete": None, "recheck": recheck,
        "robustness": {"sensitivity": jr.get("sensitivity"), "curve": jr.get("robustness_curve"), "margins": jr.get("margins"),
                       "damping_uncertainty": joint.robot.uncertainty.damping if joint is not None else None},
    }
    if recheck is not None and not recheck["verified"]:
        data["reason"] = f"the gains in result.json fail the certificate for the problem as it is now: {recheck['message']}"
    elif not verified and gains is not None:
        notes.append("result.json gives gains but no certificate that they are absolutely stable; "
                     "they are not shown as a design")
        if not data["reason"]:
            data["reason"] = "the gains in result.json carry no passing verification"
    rate = joint.controller.rate_hz if joint is not None else None
    data["loop"] = {"rate_hz": rate, "delay_s": joint.controller.delay_s if joint is not None else None,
                    "tau_s": joint.controller.tau if joint is not None else None}
    out = JointReport(jr["name"], data, notes=notes)
    if verified:
        g = Gains.from_dict(gains)
        try:
            data["discrete"] = discrete_block(g, rate, joint)
            if joint is None:  # not "the problem gives no rate_hz": the problem (or this joint) could not be read
                data["discrete"]["note"] = (f"the loop rate is unknown (the problem file or this joint in it was not "
                                            f"found); coefficients are for a {data['discrete']['rate_hz']:g} Hz loop, "
                                            "recompute them for yours")
        except ValueError as exc:
            notes.append(f"no discrete implementation: {exc}")
    if joint is None:
        return out
    data["band_hz"] = list(joint.objective.band_hz)
    data["environments"] = [_env_dict(e, i) for i, e in enumerate(joint.environments)]
    all_gains = {d["key"]: Gains.from_dict(d["gains"]) for d in designs if d["gains"] is not None}
    if all_gains:
        data["transparency"] = _transparency(joint, all_gains)
        out.curves = _curves(joint, all_gains, data["certificate"])
    if verified:
        data.update(_verdicts(joint, gains, plant, data["simulation_metrics"]))
    if verified and with_traces:
        out.traces, more = experiment_runs(problem, joint, Gains.from_dict(gains))
        notes += more
        data["experiments"] = trace_metrics(out.traces)
    return out


def _verdicts(joint: Any, gains: dict[str, float], plant: dict[str, Any], sim: Any) -> dict[str, Any]:
    """Plain-words verdicts of the chosen design (:mod:`.verdicts`): transparency, bounds, compensation."""
    from synth.model.twoport import Gains
    from synth.report.verdicts import bound_findings, compensation_findings, transparency_verdict
    from synth.spec.bounds import gains_on_bound
    from synth.spec.problem import gain_bounds

    bounds = gain_bounds(joint)
    return {"transparency_verdict": transparency_verdict(joint, Gains.from_dict(gains)),
            "on_bound": gains_on_bound(gains, bounds), "bound_findings": bound_findings(gains, bounds),
            "compensation_findings": compensation_findings(sim, gains, plant)}


def _plant(raw: Any, joint: Any) -> dict[str, Any]:
    """Nominal masses and dampings (and ranges as given), from the problem or from result.json."""
    if joint is not None:
        m_m, b_m, m_s, b_s = joint.robot.nominal()
        given = joint.robot.model_dump(include={"master", "slave"})
    else:
        given = raw or {}

        def mid(v: Any) -> float:
            return 0.5 * (v[0] + v[1]) if isinstance(v, list) else float(v) if isinstance(v, (int, float)) else math.nan

        m_m, b_m = mid(given.get("master", {}).get("mass")), mid(given.get("master", {}).get("damping"))
        m_s, b_s = mid(given.get("slave", {}).get("mass")), mid(given.get("slave", {}).get("damping"))
    return {"m_m": m_m, "b_m": b_m, "m_s": m_s, "b_s": b_s, "robust": any(
        isinstance(given.get(a, {}).get(q), list) for a in ("master", "slave") for q in ("mass", "damping")),
        "given": given}


def display_gains(g: dict[str, float], plant: dict[str, Any]) -> dict[str, Any]:
    """Gains in the units people use: k in N/cm, w0 in Hz, inertia feed-forward in % of the arm.

    Parameters
    ----------
    g : dict
        The seven gains, SI units.
    plant : dict
        ``m_m`` and ``m_s`` of the nominal plant, kg.

    Returns
    -------
    dict
        ``k_N_per_cm, w0_hz, m_s_ff_percent_m_s, m_m_ff_percent_m_m, b_m_ff_N_s_per_m,
        b_s_ff_N_s_per_m, b_c_N_s_per_m`` (a percentage is None for a massless arm).
    """
    m_s, m_m = plant.get("m_s"), plant.get("m_m")
    return {"k_N_per_cm": units.n_per_cm(g["k"]), "w0_hz": units.hz(g["w0"]),
            "m_s_ff_percent_m_s": units.percent_of(g["m_s_ff"], m_s) if m_s else None,
            "m_m_ff_percent_m_m": units.percent_of(g.get("m_m_ff", 0.0), m_m) if m_m else None,
            "b_m_ff_N_s_per_m": g.get("b_m_ff", 0.0), "b_s_ff_N_s_per_m": g.get("b_s_ff", 0.0),
            "b_c_N_s_per_m": g.get("b_c", 0.0)}


def _designs(jr: dict[str, Any], plant: dict[str, Any]) -> list[dict[str, Any]]:
    """The chosen design (when verified) and the baselines, one row each."""
    out = []
    v = jr.get("verification") or {}
    if jr.get("gains") is not None and v.get("absolutely_stable") is True:
        out.append({"key": "chosen", "label": DESIGN_LABELS["chosen"], "gains": jr["gains"],
                    "display": display_gains(jr["gains"], plant), "objective": jr.get("objective"),
                    "absolutely_stable": v.get("absolutely_stable"), "min_eta": v.get("min_eta"),
                    "certificate": v.get("certificate"), "message": v.get("message")})
    for key, b in (jr.get("baselines") or {}).items():
        if not isinstance(b, dict) or not isinstance(b.get("gains"), dict):
            continue
        out.append({"key": key, "label": DESIGN_LABELS.get(key, key.replace("_", " ")), "gains": b["gains"],
                    "display": display_gains(b["gains"], plant), "objective": b.get("objective"),
                    "absolutely_stable": b.get("absolutely_stable"), "min_eta": b.get("min_eta"),
                    "certificate": b.get("certificate"), "message": b.get("message")})
    return out


def _certificate(v: dict[str, Any], plant: dict[str, Any]) -> dict[str, Any] | None:
    """Kind, certificate class (what is covered), min η, worst frequency, binding condition and the margin of each condition."""
    if not v:
        return None
    w = v.get("worst_frequency_rad_s")
    conds = []
    for c in v.get("conditions") or []:
        if not isinstance(c, dict):
            continue
        val = c.get("value")
        name = c.get("name")
        margin = None
        if isinstance(val, (int, float)):
            if name == "3c":
                margin = val - 1.0
            elif name in ("3a", "3b"):
                margin = val
        f = c.get("frequency_rad_s")
        conds.append({"name": name, "holds": c.get("holds"), "value": val, "margin": margin,
                      "frequency_rad_s": f, "frequency_hz": units.hz(f) if isinstance(f, (int, float)) else None})
    return {"kind": v.get("certificate"), "certificate_class": v.get("certificate_class"),
            "absolutely_stable": v.get("absolutely_stable"),
            "min_eta": v.get("min_eta"), "eta_margin": (v["min_eta"] - 1.0) if isinstance(v.get("min_eta"), (int, float)) else None,
            "worst_frequency_rad_s": w, "worst_frequency_hz": units.hz(w) if isinstance(w, (int, float)) else None,
            "binding": v.get("binding"), "message": v.get("message"), "dc_margin": v.get("dc_margin"),
            "corner": v.get("corner"), "conditions": conds, "witness": v.get("witness")}


def _env_dict(e: Any, i: int) -> dict[str, Any]:
    name = e.name or f"environment {i + 1}"
    return {"name": name, "stiffness": e.stiffness, "damping": e.damping, "mass": e.mass}


def _transparency(joint: Any, designs: dict[str, Any]) -> list[dict[str, Any]]:
    """Per environment and design: RMS and largest |error| of ``z_t/z_e`` over the band (nominal plant)."""
    from synth.model.twoport import nominal_plant
    from synth.model.objective import errors_db_deg

    plant = nominal_plant(joint)
    rows = []
    per = {k: errors_db_deg(joint, g, plant) for k, g in designs.items()}
    for i, e in enumerate(joint.environments):
        row: dict[str, Any] = {"environment": _env_dict(e, i)["name"], "designs": {}}
        for k, (db, deg) in per.items():
            row["designs"][k] = {"rms_db": float(np.sqrt(np.mean(db[:, i] ** 2))),
                                 "max_abs_db": float(np.max(np.abs(db[:, i]))),
                                 "rms_deg": float(np.sqrt(np.mean(deg[:, i] ** 2))),
                                 "max_abs_deg": float(np.max(np.abs(deg[:, i])))}
        rows.append(row)
    return rows


def _curves(joint: Any, designs: dict[str, Any], cert: dict[str, Any] | None) -> dict[str, Any]:
    """Frequency responses for the figures (nominal plant), frequency first."""
    from synth.certify.checker import margins
    from synth.model.twoport import environment_impedance, nominal_plant, two_port

    lo, hi = joint.objective.band_hz
    f = np.logspace(math.log10(lo) - 1, math.log10(hi) + 1, 400)
    s = 2j * np.pi * f
    z_e = environment_impedance(s, joint.environments)
    z_t = {k: two_port(joint, g).z_t(s, z_e) for k, g in designs.items()}
    rate = joint.controller.rate_hz
    w_star = (cert or {}).get("worst_frequency_rad_s") or 0.0
    f_lo = min(lo / 10, units.hz(w_star) / 3) if w_star > 0 else lo / 10
    if rate:
        f_hi = rate / 2
    else:
        w0_max = max(g.w0 for g in designs.values())
        f_hi = max(100 * hi, 30 * units.hz(w0_max), 3 * units.hz(w_star))
    fm = np.logspace(math.log10(f_lo), math.log10(f_hi), 1500)
    corner = (cert or {}).get("corner")
    plant = None
    if isinstance(corner, dict) and set(corner) == {"m_m", "b_m", "m_s", "b_s"}:
        from synth.model.twoport import Plant

        plant = Plant(**{k: float(v) for k, v in corner.items()})
    marg = {}
    for k, g in designs.items():
        r11, r22, m = margins(two_port(joint, g, plant), 2 * np.pi * fm)
        marg[k] = {"re_z11": r11, "re_z22": r22, "eta_minus_1": m}
    envs = [_env_dict(e, i)["name"] for i, e in enumerate(joint.environments)]
    return {"f_hz": f, "z_e": z_e, "z_t": z_t, "envs": envs, "band_hz": (lo, hi),
            "f_margin_hz": fm, "margins": marg, "margin_plant": corner if plant is not None else None,
            "rate_hz": rate, "robust": joint.robot.is_robust()}


# --------------------------------------------------------------------------------------------
# discrete implementation


def discrete_block(gains: Any, rate_hz: float | None, joint: Any = None,
                   delay_samples: int | None = None) -> dict[str, Any]:
    """The ``discrete`` block of the JSON report for a loop at ``rate_hz`` (1 kHz if None).

    Built from :meth:`synth.model.controller.DiscreteController.to_json` (the controller the
    certificate covers and the simulation runs): coefficients in powers of ``z⁻¹``
    (scipy.signal convention) of the velocity estimator (``s·F1``), the acceleration estimator
    (``s²·F2``) and the coupling damper's estimator, and the whole-sample output delay.  The
    relative error of the first two against their continuous filters is given at 1 Hz and 10 Hz.

    Parameters
    ----------
    gains : Gains
        The verified gains.
    rate_hz : float or None
        The loop rate, Hz (None: :data:`DEFAULT_RATE_HZ`, flagged as assumed).
    joint : Joint, optional
        The joint, for its friction and gravity compensation (unknown without it) and its
        ``controller.delay_samples``.
    delay_samples : int, optional
        Whole samples of output delay (default: the joint's, else 0).

    Returns
    -------
    dict
        ``rate_hz, rate_assumed, period_s, note, velocity_filter, acceleration_filter,
        coupling_damper_filter, delay_samples, response_check, gains, units, compensation,
        pseudocode``.

    Raises
    ------
    ValueError
        ``w0`` cannot be discretised at ``rate_hz``.
    """
    from synth.model.controller import DiscreteController
    from synth.report.firmware import pseudocode

    assumed = rate_hz is None
    rate = float(rate_hz or DEFAULT_RATE_HZ)
    if delay_samples is None:
        delay_samples = joint.controller.delay_samples if joint is not None and not assumed else 0
    ctrl = DiscreteController.build(gains, rate, delay_samples)
    vf, af = ctrl.velocity, ctrl.acceleration
    exported = ctrl.to_json()
    check = {}
    for f in (1.0, 10.0):
        if 2 * math.pi * f >= math.pi * rate:
            continue
        s = 2j * math.pi * f
        f1 = 1 / (1 + s / gains.w0)
        ev = abs(vf.response(np.array([2 * math.pi * f]))[0] / (s * f1) - 1)
        ea = abs(af.response(np.array([2 * math.pi * f]))[0] / (s * s * f1 * f1) - 1)
        check[f"{f:g}_hz"] = {"velocity_rel_error": float(ev), "acceleration_rel_error": float(ea)}
    comp = _compensation(joint)
    return {
        "rate_hz": rate, "rate_assumed": assumed, "period_s": 1.0 / rate,
        "note": (f"the problem gives no controller.rate_hz; coefficients are for a {rate:g} Hz loop" if assumed
                 else f"coefficients for the problem's {rate:g} Hz loop"),
        "velocity_filter": exported["velocity_filter"], "acceleration_filter": exported["acceleration_filter"],
        "coupling_damper_filter": exported["coupling_damper_filter"], "delay_samples": exported["delay_samples"],
        "response_check": check,
        "gains": {"k_N_per_m": gains.k, "b_c_N_s_per_m": gains.b_c, "m_m_ff_kg": gains.m_m_ff,
                  "b_m_ff_N_s_per_m": gains.b_m_ff, "m_s_ff_kg": gains.m_s_ff, "b_s_ff_N_s_per_m": gains.b_s_ff,
                  "w0_rad_s": gains.w0},
        "units": "positions in m, velocity estimates in m/s, acceleration estimates in m/s², forces in N",
        "compensation": comp,
        "pseudocode": pseudocode(ctrl, comp),
    }


def _compensation(joint: Any) -> dict[str, Any]:
    """Friction and gravity compensation the problem states (added to each arm's command)."""
    if joint is None:
        return {"known": False}
    fc = joint.controller.friction_compensation
    arms = {}
    for side in ("master", "slave"):
        a = getattr(joint.robot, side)
        arms[side] = {"coulomb_N": a.coulomb, "dahl_stiffness_N_per_m": a.dahl_stiffness, "gravity_N": a.gravity,
                      "encoder_resolution_m": a.encoder_resolution}
    return {"known": True, "friction_model": fc.model if fc else None, "friction_level": fc.level if fc else None,
            **arms}


