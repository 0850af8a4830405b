"""Where a report's inputs come from: ``result.json``, the problem file it names, its ``--set``s.

:func:`read_result` loads and checks a result file, :func:`find_problem_file` finds the problem
file it names (relative to the current directory or to the parents of the result's folder,
preferring the one whose SHA-256 matches), and :func:`overrides` recovers the ``--set``
arguments of the recorded command line so the report loads the problem that was solved;
:func:`reproducibility` is the footer that says so, :func:`linked_figures` the PNG files the
result links to.  :func:`recertify` re-checks the gains a report would print against the problem
as it is now (a report never trusts the verdict stored in result.json alone).
"""

from __future__ import annotations

import datetime as _dt
import json
import math
from pathlib import Path
from typing import Any

from synth.errors import InputError
from synth.files import read_text_file, sha256, versions
from synth.spec.problem import GAIN_NAMES

__all__ = ["find_problem_file", "linked_figures", "overrides", "read_result", "recertify", "recheck_alerts",
           "reproducibility"]


def read_result(path: Path) -> dict[str, Any]:
    """Load and sanity-check ``result.json``; every defect is one :class:`InputError` sentence.

    Parameters
    ----------
    path : Path
        The result.json written by ``synth solve``.

    Returns
    -------
    dict
        The parsed result.
    """
    path = Path(path)
    text = read_text_file(path, "the result.json written by synth solve", "no such result file (run synth solve first)")
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise InputError(f"{path}: not valid JSON at line {exc.lineno} column {exc.colno} ({exc.msg})") from None
    if not isinstance(data, dict):
        raise InputError(f"{path}: must be a JSON object with problem, method and joints, got a {type(data).__name__}")
    joints = data.get("joints")
    if not isinstance(joints, list) or not joints:
        raise InputError(f"{path}: joints: must be a non-empty list of joint results, got {_short(joints)}")
    for i, j in enumerate(joints):
        where = f"{path}: joints.{i}"
        if not isinstance(j, dict):
            raise InputError(f"{where}: must be an object, got {_short(j)}")
        if not isinstance(j.get("name"), str):
            raise InputError(f"{where}.name: must be a string, got {_short(j.get('name'))}")
        g = j.get("gains")
        if g is not None:
            if not isinstance(g, dict):
                raise InputError(f"{where}.gains: must be an object of the seven gains or null, got {_short(g)}")
            for k, v in g.items():
                if k in GAIN_NAMES and not (isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)):
                    raise InputError(f"{where}.gains.{k}: must be a finite number, got {_short(v)}")
            if not (isinstance(g.get("w0"), (int, float)) and g["w0"] > 0):
                raise InputError(f"{where}.gains.w0: must be > 0 rad/s, got {_short(g.get('w0'))}")
        for key in ("verification", "baselines", "plant"):
            if j.get(key) is not None and not isinstance(j[key], dict):
                raise InputError(f"{where}.{key}: must be an object, got {_short(j[key])}")
    return data


def find_problem_file(result: dict[str, Any], result_path: Path) -> tuple[Path | None, list[str]]:
    """Where the problem file named in ``result.json`` is now.

    ``problem_file`` is relative to the working directory at solve time: it is tried relative to
    the current directory, then to each parent of the result file's folder; a candidate whose
    SHA-256 matches ``problem_sha256`` wins.

    Parameters
    ----------
    result : dict
        The parsed result.json.
    result_path : Path
        Where it was read.

    Returns
    -------
    tuple
        ``(path or None, notes)``: the problem file found and sentences about what was not.
    """
    name = result.get("problem_file")
    if not isinstance(name, str) or not name:
        return None, ["result.json names no problem_file, so curves, transparency and experiments are not shown"]
    p = Path(name)
    bases = [Path.cwd(), *Path(result_path).resolve().parent.parents] if not p.is_absolute() else [Path("/")]
    seen: list[Path] = []
    resolved = result.get("problem_file_resolved")  # absolute path recorded at solve time, if it is problem_file's
    if isinstance(resolved, str) and Path(resolved).parts[-len(p.parts):] == p.parts and Path(resolved).is_file():
        seen.append(Path(resolved).resolve())
    for base in bases:
        c = (base / p).resolve()
        if c.is_file() and c not in seen:
            seen.append(c)
    if not seen:
        return None, [f"the problem file {name} named in result.json was not found (tried the current directory "
                      "and the parents of the result folder); the curves, transparency and experiments need it"]
    want = result.get("problem_sha256")
    for c in seen:
        if want and sha256(c) == want:
            return c, []
    if want:
        return seen[0], [f"{seen[0]} differs from the problem file solved (SHA-256 {sha256(seen[0])[:12]}… "
                         f"instead of {str(want)[:12]}…): curves are computed from the file as it is now"]
    return seen[0], []


def overrides(command: Any) -> list[str]:
    """The ``--set PATH=VALUE`` arguments of the recorded command line.

    Parameters
    ----------
    command : list of str, or anything else
        ``command`` of result.json (``["synth", "solve", ...]``).

    Returns
    -------
    list of str
        ``PATH=VALUE`` strings, in order (empty for anything but a list).
    """
    out: list[str] = []
    if not isinstance(command, list):
        return out
    args = [str(a) for a in command]
    for i, a in enumerate(args):
        if a == "--set" and i + 1 < len(args):
            out.append(args[i + 1])
        elif a.startswith("--set="):
            out.append(a[len("--set="):])
    return out


def reproducibility(result: dict[str, Any], found: Path | None) -> dict[str, Any]:
    """The reproducibility footer: the problem file solved and found, the command, the versions.

    Parameters
    ----------
    result : dict
        The parsed result.json.
    found : Path or None
        The problem file :func:`find_problem_file` found.

    Returns
    -------
    dict
        ``problem_file, problem_file_found, problem_sha256, problem_sha256_now, command,
        command_line, solve_versions, report_versions, generated_utc``.
    """
    report_versions = versions(("synth", "numpy", "scipy", "matplotlib", "pandas", "numba"))
    cmd = result.get("command")
    return {
        "problem_file": result.get("problem_file"), "problem_file_found": str(found) if found else None,
        "problem_sha256": result.get("problem_sha256"),
        "problem_sha256_now": sha256(found) if found else None,
        "command": cmd, "command_line": " ".join(_quote(str(a)) for a in cmd) if isinstance(cmd, list) else None,
        "solve_versions": result.get("versions") or {}, "report_versions": report_versions,
        "generated_utc": _dt.datetime.now(_dt.timezone.utc).replace(microsecond=0).isoformat(),
    }


def linked_figures(result: dict[str, Any], result_path: Path) -> list[Path]:
    """PNG figures a result links to (``figures`` or ``sweep.figures``), relative to its folder.

    Parameters
    ----------
    result : dict
        The parsed result.json.
    result_path : Path
        Where it was read.

    Returns
    -------
    list of Path
        The linked PNG files that exist.
    """
    items: list[Any] = []
    for src in (result.get("figures"), (result.get("sweep") or {}).get("figures") if isinstance(result.get("sweep"), dict) else None):
        if isinstance(src, list):
            items += src
    out = []
    for it in items:
        if isinstance(it, str):
            p = Path(it) if Path(it).is_absolute() else Path(result_path).parent / it
            if p.is_file() and p.suffix.lower() == ".png":
                out.append(p)
    return out


def recertify(gains: dict[str, Any], joint: Any, witness: bool = True) -> dict[str, Any]:
    """Certify ``gains`` afresh for ``joint`` as loaded now, through the one verdict dispatch.

    :func:`synth.certify.joint.certify_design` over every corner of the joint's robot box: a
    sampled loop gets the exact sampled-data certificate, a continuous one the exact continuous
    certificate.  For gains that fail, the destabilising terminations are searched
    (:func:`synth.pipeline.joint_witness`) when ``witness``.

    Parameters
    ----------
    gains : dict
        The gains printed by the report (result.json's ``joints[].gains``), SI units.
    joint : Joint
        The joint of the problem file as it is now.
    witness : bool
        Search for a witness when the gains fail.

    Returns
    -------
    dict
        ``verified`` (bool), ``message`` (the checker's sentence, naming the failed condition),
        ``binding``, ``min_eta``, ``certificate_class``, ``corner`` and ``witness`` (or None).
    """
    from synth.certify.delays import certify_joint
    from synth.model.twoport import Gains

    try:
        g = Gains.from_dict(gains)
        verdict, at = certify_joint(joint, g)     # and each extra sample of robot.uncertainty.delay_samples
    except (ValueError, TypeError, KeyError) as exc:  # e.g. w0 beyond Nyquist of the loop
        return {"verified": False, "message": f"the gains cannot be certified for this loop ({exc})",
                "binding": None, "min_eta": None, "certificate_class": None, "corner": None, "witness": None}
    found = None
    if witness and not verdict.absolutely_stable:
        try:
            from synth.pipeline import joint_witness

            found = joint_witness(at, g, verdict)
        except (ImportError, ValueError, ArithmeticError):
            found = None
    return {"verified": bool(verdict.absolutely_stable), "message": verdict.message, "binding": verdict.binding,
            "min_eta": verdict.min_eta, "certificate_class": verdict.certificate_class, "corner": verdict.corner,
            "witness": found}


def recheck_alerts(summary: dict[str, Any]) -> list[tuple[str, str, str]]:
    """The banner of the re-check: ``("alert", "bad" | "note", text)`` blocks, first in the report.

    Red when gains fail the certificate now (naming the failed condition and the witness); a
    note when the problem file changed since solve but the gains still pass.

    Parameters
    ----------
    summary : dict
        :attr:`synth.report.content.Report.summary` (its ``recheck`` entry).

    Returns
    -------
    list of tuple
        Zero, one or two alert blocks.
    """
    r = summary.get("recheck") or {}
    joints = r.get("joints") or {}
    fails = {n: x for n, x in joints.items() if not x["verified"]}
    why = "; ".join(f"joint {n}: {x['message']}" + _witness_text(x.get("witness")) for n, x in fails.items())
    out: list[tuple[str, str, str]] = []
    if r.get("problem_changed"):
        head = (f"The problem file changed since solve (SHA-256 {str(r.get('problem_sha256'))[:12]}… at solve, "
                f"{str(r.get('problem_sha256_now'))[:12]}… now); the gains were re-checked against it: ")
        if fails:
            out.append(("alert", "bad", head + f"they FAIL — {why}. Do not run them; no C code is given."))
        elif joints:
            classes = sorted({str(x.get("certificate_class")) for x in joints.values()})
            out.append(("alert", "note", head + f"they still pass ({', '.join(classes)})."))
    elif fails:
        out.append(("alert", "bad", "THE GAINS IN result.json FAIL THE CERTIFICATE for the problem they name "
                                    f"(re-checked now) — {why}. Do not run them; no C code is given."))
    return out


def _witness_text(w: Any) -> str:
    """`` (witness: hand …, environment …, growth …)`` for a witness dict, else empty."""
    if not isinstance(w, dict):
        return ""
    parts = []
    for k in ("hand", "environment"):
        t = w.get(k)
        if isinstance(t, dict):
            units_of = (("mass", "kg"), ("damping", "N·s/m"), ("stiffness", "N/m"))
            parts.append(f"{k} " + ", ".join(f"{q} {float(t[q]):.4g} {u}" for q, u in units_of
                                              if isinstance(t.get(q), (int, float))))
        elif t is not None:
            parts.append(f"{k} {t}")
    g = w.get("growth_rate_1_per_s")
    if isinstance(g, (int, float)):
        parts.append(f"growth {g:.3g} 1/s")
    return f" (witness: {'; '.join(parts)})" if parts else ""


def _quote(a: str) -> str:
    return a if a and all(c.isalnum() or c in "-_./=:,+@%" for c in a) else "'" + a.replace("'", "'\\''") + "'"


def _short(v: Any) -> str:
    t = json.dumps(v) if not isinstance(v, str) else repr(v)
    return t if len(t) <= 40 else t[:37] + "..."
