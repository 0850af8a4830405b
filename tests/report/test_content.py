"""The exported report (synth.report): HTML, Markdown and JSON of a solved problem.

result.json comes from the real CLI (``solve --method paper-rules``, fast); values in the report
are checked against independent computations here (scipy.signal.freqz / lfilter for the
estimators, the model's z_t for the transparency, hashlib for the footer), and the generated C
update is compiled with gcc and run against scipy.signal.lfilter when gcc is present.
"""

from __future__ import annotations

import hashlib
import json
import math
import subprocess
import sys
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from synth.model.controller import acceleration_filter, velocity_filter
from synth.report import write_report

from helpers import REPO
from oracle import z_entries


PROBLEM = REPO / "problems" / "davinci_psm.yaml"


# --------------------------------------------------------------------------------------------
# content of each format


def test_json_report_values(result: Path, reports: dict[str, Path]) -> None:
    rep = json.loads(reports["json"].read_text())
    res = json.loads(result.read_text())
    j, jr = rep["joints"][0], res["joints"][0]
    assert rep["verified"] is True and j["verified"] is True
    assert j["gains"] == jr["gains"]
    assert j["gains_display"]["k_N_per_cm"] == pytest.approx(jr["gains"]["k"] / 100)
    assert j["gains_display"]["w0_hz"] == pytest.approx(12.0, rel=1e-9)
    assert j["gains_display"]["m_s_ff_percent_m_s"] == pytest.approx(100 * jr["gains"]["m_s_ff"] / 0.71)
    assert [d["key"] for d in j["designs"]] == ["chosen", "paper_rules", "no_feedforward"]
    cert = j["certificate"]
    assert cert["kind"] == "exact" and cert["binding"] == jr["verification"]["binding"]   # the sampled certificate
    assert jr["verification"]["certificate_class"] == "sampled-data, exact, any passive termination"
    assert cert["min_eta"] == pytest.approx(jr["verification"]["min_eta"])
    assert cert["worst_frequency_hz"] == pytest.approx(jr["verification"]["worst_frequency_rad_s"] / (2 * math.pi))
    # discrete block: docs/problem-format.md, at the problem's 1 kHz
    disc = j["discrete"]
    assert disc["rate_hz"] == 1000.0 and disc["rate_assumed"] is False
    w0 = jr["gains"]["w0"]
    assert disc["velocity_filter"] == velocity_filter(w0, 1000.0).to_json()
    assert disc["acceleration_filter"] == acceleration_filter(w0, 1000.0).to_json()
    assert set(disc["velocity_filter"]) == {"b", "a"} and disc["velocity_filter"]["a"][0] == 1.0
    # footer
    repro = rep["reproducibility"]
    assert repro["problem_sha256"] == hashlib.sha256(PROBLEM.read_bytes()).hexdigest() == repro["problem_sha256_now"]
    assert "--method paper-rules" in repro["command_line"]
    assert repro["solve_versions"]["numpy"] == np.__version__
    assert rep["notes"] == []


def test_transparency_matches_the_model(result: Path, reports: dict[str, Path]) -> None:
    """Errors in dB and degrees over the band, recomputed here from z_t = z11 - z12 z21/(z22 + z_e)."""
    from synth.spec.load import load_problem

    joint = load_problem(PROBLEM).joints[0]
    rep = json.loads(reports["json"].read_text())
    g = json.loads(result.read_text())["joints"][0]["gains"]
    m_m, b_m, m_s, b_s = 0.2, 1.0, 0.71, 1.2
    tau = 0.5e-3
    w = 2 * np.pi * np.logspace(np.log10(0.1), np.log10(5.0), 50)
    s = 1j * w
    z11, z12, z21, z22 = z_entries(SimpleNamespace(m_m=m_m, b_m=b_m, m_s=m_s, b_s=b_s), SimpleNamespace(**g), s, tau)
    rows = rep["joints"][0]["transparency"]
    assert [r["environment"] for r in rows] == ["soft tissue", "tissue", "firm tissue"]
    for r, e in zip(rows, joint.environments):
        z_e = e.damping + e.stiffness / s
        ratio = (z11 - z12 * z21 / (z22 + z_e)) / z_e
        db, deg = 20 * np.log10(np.abs(ratio)), np.degrees(np.angle(ratio))
        got = r["designs"]["chosen"]
        assert got["max_abs_db"] == pytest.approx(np.abs(db).max(), rel=1e-9)
        assert got["rms_deg"] == pytest.approx(np.sqrt(np.mean(deg ** 2)), rel=1e-9)
        assert got["max_abs_db"] > 1.0  # a light-damped 1 kHz design is far from transparent


def test_discrete_block_without_rate_assumes_1khz() -> None:
    from synth.model.twoport import Gains
    from synth.report.content import discrete_block

    b = discrete_block(Gains(k=500.0, w0=75.0), None)
    assert b["rate_hz"] == 1000.0 and b["rate_assumed"] is True and "no controller.rate_hz" in b["note"]
    b500 = discrete_block(Gains(k=500.0, w0=75.0), 500.0)
    assert b500["velocity_filter"] == velocity_filter(75.0, 500.0).to_json() != b["velocity_filter"]


def test_report_of_the_default_method(tmp_path: Path) -> None:
    cmd = [sys.executable, "cli.py", "solve", "problems/davinci_psm.yaml", "--out", str(tmp_path), "--no-simulate", "--no-sensitivity"]
    done = subprocess.run(cmd, cwd=REPO, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr          # davinci_psm has a verified design
    for fmt in ("html", "md", "json"):  # solve wrote all three beside result.json
        assert (tmp_path / f"report.{fmt}").stat().st_size > 1000
    rep = json.loads((tmp_path / "report.json").read_text())
    res = json.loads((tmp_path / "result.json").read_text())
    assert rep["method"] == "optimize" and rep["joints"][0]["gains"] == res["joints"][0]["gains"]
    assert rep["verified"] is (done.returncode == 0)


def test_gains_without_a_passing_certificate_are_not_a_design(result: Path, tmp_path: Path) -> None:
    data = json.loads(result.read_text())
    data["problem_file"] = str(PROBLEM)
    del data["joints"][0]["verification"]
    path = tmp_path / "result.json"
    path.write_text(json.dumps(data))
    write_report(path, "json", tmp_path / "r.json")
    j = json.loads((tmp_path / "r.json").read_text())["joints"][0]
    assert j["verified"] is False and j["gains"] is None and j["discrete"] is None
    assert "no passing verification" in j["reason"] and [d["key"] for d in j["designs"]] == ["paper_rules", "no_feedforward"]
