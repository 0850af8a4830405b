"""The exported report (synth.report): HTML, Markdown and JSON of a solved problem.

result.json comes from the real CLI (``solve --method paper-rules``, fast); values in the report
are checked against independent computations here (scipy.signal.freqz / lfilter for the
estimators, the model's z_t for the transparency, hashlib for the footer), and the generated C
update is compiled with gcc and run against scipy.signal.lfilter when gcc is present.
"""

from __future__ import annotations

import hashlib
import html
import json
import math
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from synth.cli import main as cli_main
from synth.model.controller import acceleration_filter, velocity_filter
from synth.errors import InputError
from synth.report import write_report

ROOT = Path(__file__).resolve().parents[1]
PROBLEM = ROOT / "problems" / "davinci_psm.yaml"
CHROMIUM = Path("/usr/bin/chromium")


def _solve(out: Path, problem: str = "problems/davinci_psm.yaml", *extra: str) -> Path:
    cmd = [sys.executable, "cli.py", "solve", problem, "--method", "paper-rules", "--out", str(out),
           "--no-simulate", "--no-report", *extra]
    done = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    return out / "result.json"


# the paper rules at k = 10 N/cm hold on the nominal dVRK only (its exact margin is -14 % master
# damping, short of the default -20 %): the report tests render that nominal paper-rules design
NOMINAL = "robot.uncertainty={damping: 0, mass: 0}"


@pytest.fixture(scope="module")
def result(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return _solve(tmp_path_factory.mktemp("davinci"), "problems/davinci_psm.yaml", "--set", NOMINAL,
                  "--set", "controller.gains.k=1000")   # the file states 600 N/m (certified over the box)


@pytest.fixture(scope="module")
def reports(result: Path, tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    out = tmp_path_factory.mktemp("reports")
    paths = {}
    for fmt in ("html", "md", "json"):
        paths[fmt] = out / f"report.{fmt}"
        write_report(result, fmt, paths[fmt])
    return paths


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
    d = np.exp(-s * tau)
    f1 = 1 / (1 + s / g["w0"])
    c = g["k"] / s + g["b_c"]
    z11, z22 = m_m * s + b_m + d * c, m_s * s + b_s + d * c
    z12 = d * (g["m_m_ff"] * s * f1 ** 2 + g["b_m_ff"] * f1 + c)
    z21 = d * (g["m_s_ff"] * s * f1 ** 2 + g["b_s_ff"] * f1 + c)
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


def test_html_report_is_self_contained(reports: dict[str, Path]) -> None:
    page = reports["html"].read_text()
    assert page.startswith("<!DOCTYPE html>")
    assert "http://" not in page and "https://" not in page
    refs = re.findall(r"""(?:src|href)\s*=\s*["']([^"']*)["']""", page, flags=re.I)
    assert refs, "expected embedded figures and anchors"
    for ref in refs:
        assert ref.startswith(("data:image/png;base64,", "#")), ref
    assert not re.search(r"<script|<link|@import|url\(", page, flags=re.I)
    assert page.count("data:image/png;base64,") >= 3      # Bode, errors, margins
    for text in ("10 N/cm", "12 Hz", "0.13 % of m_s", "paper rules (14)", "no feed-forward",
                 "Certificate", "sampled-data, exact, any passive termination", "Discrete-time implementation", "void control_update", "Reproducibility",
                 hashlib.sha256(PROBLEM.read_bytes()).hexdigest()):
        assert text in page, text


def test_markdown_report_links_its_figures(reports: dict[str, Path]) -> None:
    md = reports["md"].read_text()
    links = re.findall(r"!\[[^\]]*\]\(([^)]+)\)", md)
    assert len(links) >= 3
    for link in links:
        assert not link.startswith(("http", "/"))
        png = (reports["md"].parent / link).read_bytes()
        assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 10_000
    assert "| coupling stiffness k | 1000 N/m | 10 N/cm |" in md
    assert "```c\n" in md and "**Verified.**" in md


def test_experiments_or_a_note(reports: dict[str, Path]) -> None:
    """The paper's two experiments are drawn, with and without compensation."""
    rep = json.loads(reports["json"].read_text())
    page = reports["html"].read_text()
    j = rep["joints"][0]
    assert set(j["experiments"]) >= {"rubber-band", "free-space"}
    comp = j["experiments"]["free-space"]["compensated"]
    unc = j["experiments"]["free-space"]["uncompensated"]
    assert comp["hand_force_rms_N"] < unc["hand_force_rms_N"]  # compensation helps in free space
    assert "Experiment: rubber-band" in page and "Experiment: free-space" in page


# --------------------------------------------------------------------------------------------
# discrete estimators


@pytest.mark.parametrize("w0_hz", [2.0, 12.0, 40.0])
def test_discrete_estimators_match_continuous_filters(w0_hz: float) -> None:
    """freqz of the exported coefficients against s·F1 and s²·F2: within 1.5 % at 1 and 10 Hz (1 kHz).

    The prewarped Tustin error grows with w0 (≈ 1.05 % for the acceleration at w0 = 40 Hz)."""
    from scipy.signal import freqz

    w0, rate = 2 * math.pi * w0_hz, 1000.0
    from synth.model.twoport import Gains
    from synth.report.content import discrete_block

    block = discrete_block(Gains(k=500.0, w0=w0), rate)
    for f, tol in ((1.0, 0.015), (10.0, 0.015)):
        s = 2j * math.pi * f
        f1 = 1 / (1 + s / w0)
        for key, want in (("velocity_filter", s * f1), ("acceleration_filter", s * s * f1 * f1)):
            _, h = freqz(block[key]["b"], block[key]["a"], worN=[f], fs=rate)
            assert abs(h[0] / want - 1) < tol, (key, f)
    # and a plain backward difference (no filter) would fail the 1 Hz check for the velocity
    # (by 50 %, 8 % and 2.2 % for w0 = 2, 12, 40 Hz)
    _, h = freqz([rate, -rate], [1.0], worN=[1.0], fs=rate)
    assert abs(h[0] / (2j * math.pi / (1 + 2j * math.pi / w0)) - 1) > 0.015


def test_discrete_block_without_rate_assumes_1khz() -> None:
    from synth.model.twoport import Gains
    from synth.report.content import discrete_block

    b = discrete_block(Gains(k=500.0, w0=75.0), None)
    assert b["rate_hz"] == 1000.0 and b["rate_assumed"] is True and "no controller.rate_hz" in b["note"]
    b500 = discrete_block(Gains(k=500.0, w0=75.0), 500.0)
    assert b500["velocity_filter"] == velocity_filter(75.0, 500.0).to_json() != b["velocity_filter"]


@pytest.mark.skipif(shutil.which("gcc") is None, reason="gcc not installed: the C pseudocode is not compiled")
def test_pseudocode_compiles_and_matches_lfilter(reports: dict[str, Path], tmp_path: Path) -> None:
    """The C update of the report, compiled as is, gives the forces of the same recursions in numpy."""
    from scipy.signal import lfilter

    rep = json.loads(reports["json"].read_text())
    disc = rep["joints"][0]["discrete"]
    n, rate = 400, disc["rate_hz"]
    t = np.arange(n) / rate
    x_m = 0.01 * np.sin(2 * np.pi * 2.0 * t)
    x_s = 0.008 * np.sin(2 * np.pi * 2.0 * t - 0.3)
    harness = disc["pseudocode"] + """
#include <stdio.h>
int main(void) {
    double x_m, x_s, u_m, u_s; int first = 1;
    while (scanf("%lf %lf", &x_m, &x_s) == 2) {
        if (first) { control_init(x_m, x_s); first = 0; }
        control_update(x_m, x_s, &u_m, &u_s);
        printf("%.17g %.17g\\n", u_m, u_s);
    }
    return 0;
}
"""
    src = tmp_path / "update.c"
    src.write_text("#include <math.h>\n" + harness)
    exe = tmp_path / "update"
    build = subprocess.run(["gcc", "-std=c99", "-Wall", "-Werror", "-Wno-unused-function", "-o", str(exe), str(src), "-lm"],
                           capture_output=True, text=True)
    assert build.returncode == 0, build.stderr
    run = subprocess.run([str(exe)], input="\n".join(f"{a:.17g} {b:.17g}" for a, b in zip(x_m, x_s)), capture_output=True,
                         text=True, check=True)
    u = np.array([[float(v) for v in line.split()] for line in run.stdout.splitlines()])
    g = rep["joints"][0]["gains"]
    vf, af = disc["velocity_filter"], disc["acceleration_filter"]

    def est(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        # start at rest on the first sample, as estimator_init does
        xp = np.concatenate([[x[0]] * 2, x])
        return lfilter(vf["b"], vf["a"], xp - x[0])[2:], lfilter(af["b"], af["a"], xp - x[0])[2:]

    (v_m, a_m), (v_s, a_s) = est(x_m), est(x_s)
    f_cm = g["m_m_ff"] * a_s + g["b_m_ff"] * v_s + g["k"] * (x_s - x_m)
    f_cs = g["m_s_ff"] * a_m + g["b_s_ff"] * v_m + g["k"] * (x_m - x_s)
    # the C adds Dahl friction compensation (|f| <= level·f_C) on top of the controller forces
    comp = rep["joints"][0]["discrete"]["compensation"]
    lim_m = comp["friction_level"] * comp["master"]["coulomb_N"]
    lim_s = comp["friction_level"] * comp["slave"]["coulomb_N"]
    assert np.all(np.abs(u[:, 0] - f_cm) <= lim_m + 1e-9) and np.all(np.abs(u[:, 1] - f_cs) <= lim_s + 1e-9)
    assert np.max(np.abs(u[:, 0] - f_cm)) > 0.5 * lim_m  # the compensation is really there
    # without the compensator (f_d = 0) the C is exactly the numpy recursion
    src.write_text("#include <math.h>\n" + harness.replace("static Dahl fc_m = { ", "static Dahl fc_m = { 0.0 * ")
                   .replace("static Dahl fc_s = { ", "static Dahl fc_s = { 0.0 * "))
    subprocess.run(["gcc", "-std=c99", "-o", str(exe), str(src), "-lm"], check=True)
    run = subprocess.run([str(exe)], input="\n".join(f"{a:.17g} {b:.17g}" for a, b in zip(x_m, x_s)), capture_output=True,
                         text=True, check=True)
    u = np.array([[float(v) for v in line.split()] for line in run.stdout.splitlines()])
    np.testing.assert_allclose(u[:, 0], f_cm, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(u[:, 1], f_cs, rtol=1e-9, atol=1e-12)


# --------------------------------------------------------------------------------------------
# robustness: no design, missing problem, bad input


def test_no_verified_design_is_prominent(result: Path, tmp_path: Path) -> None:
    data = json.loads(result.read_text())
    data["status"] = "no_design"
    j = data["joints"][0]
    j["gains"] = None
    j["status"] = "not_verified"
    j["reason"] = "3a fails: master damping must be at least 0.90 N·s/m for k >= 1800 N/m at 1000 Hz"
    j["verification"]["absolutely_stable"] = False
    path = tmp_path / "result.json"
    path.write_text(json.dumps(data))
    (tmp_path / "problems").mkdir()
    shutil.copy(PROBLEM, tmp_path / "problems" / PROBLEM.name)
    for fmt in ("html", "json"):
        write_report(path, fmt, tmp_path / f"report.{fmt}")
    page = (tmp_path / "report.html").read_text()
    rep = json.loads((tmp_path / "report.json").read_text())
    assert rep["verified"] is False and rep["joints"][0]["gains"] is None and rep["joints"][0]["discrete"] is None
    assert page.count("NO VERIFIED DESIGN") >= 2 and html.escape(j["reason"]) in page
    assert "chosen (SI)" not in page and "void control_update" not in page
    assert rep["joints"][0]["reason"] == j["reason"]


def test_problem_found_relative_to_result_parents_and_overrides(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """problem_file is relative to the solve cwd; found from the result's parents; --set is replayed."""
    proj = tmp_path / "proj"
    (proj / "problems").mkdir(parents=True)
    shutil.copy(PROBLEM, proj / "problems" / PROBLEM.name)
    res = _solve(proj / "results" / "x", str(proj / "problems" / PROBLEM.name), "--set", "controller.rate_hz=2000")
    data = json.loads(res.read_text())
    data["problem_file"] = "problems/davinci_psm.yaml"
    res.write_text(json.dumps(data))
    monkeypatch.chdir(tmp_path)  # not the project folder
    write_report(res, "json", proj / "r.json")
    rep = json.loads((proj / "r.json").read_text())
    assert rep["reproducibility"]["problem_file_found"] == str((proj / "problems" / PROBLEM.name).resolve())
    assert rep["notes"] == []
    assert rep["joints"][0]["discrete"]["rate_hz"] == 2000.0
    assert rep["joints"][0]["loop"]["tau_s"] == pytest.approx(0.25e-3)


def test_missing_or_changed_problem_file_degrades_with_a_note(result: Path, tmp_path: Path,
                                                             monkeypatch: pytest.MonkeyPatch) -> None:
    data = json.loads(result.read_text())
    data["problem_file"] = "nowhere/gone.yaml"
    path = tmp_path / "result.json"
    path.write_text(json.dumps(data))
    monkeypatch.chdir(tmp_path)
    write_report(path, "html", tmp_path / "r.html")
    write_report(path, "json", tmp_path / "r.json")
    rep = json.loads((tmp_path / "r.json").read_text())
    assert any("was not found" in n for n in rep["notes"])
    j = rep["joints"][0]
    assert j["gains"] == data["joints"][0]["gains"] and j["transparency"] is None
    assert j["discrete"]["rate_assumed"] is True and j["discrete"]["rate_hz"] == 1000.0
    assert "data:image/png" not in (tmp_path / "r.html").read_text()
    # a problem file edited since solve is used, with a warning naming both digests
    edited = tmp_path / "nowhere"
    edited.mkdir()
    (edited / "gone.yaml").write_text(PROBLEM.read_text().replace("k: [200, 1800]", "k: [200, 1900]"))
    write_report(path, "json", tmp_path / "r2.json")
    notes = json.loads((tmp_path / "r2.json").read_text())["notes"]
    assert len(notes) == 1 and "differs from the problem file solved" in notes[0]


@pytest.mark.parametrize("content, phrase", [
    (None, "no such result file"),
    ("{not json", "not valid JSON at line 1"),
    ("[1, 2]", "must be a JSON object"),
    ('{"problem": "x", "joints": []}', "joints: must be a non-empty list"),
    ('{"joints": [{"name": "j", "gains": {"k": "soft", "w0": 10}}]}', "joints.0.gains.k: must be a finite number"),
])
def test_bad_result_file_is_one_sentence_exit_2(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                                content: str | None, phrase: str) -> None:
    path = tmp_path / "result.json"
    if content is not None:
        path.write_text(content)
    code = cli_main(["report", str(path), "--format", "json"])
    err = capsys.readouterr().err
    assert code == 2 and phrase in err and "Traceback" not in err and err.count("\n") == 1
    with pytest.raises(InputError):
        write_report(path, "md", tmp_path / "r.md")


def test_unknown_format_is_an_input_error(result: Path, tmp_path: Path) -> None:
    with pytest.raises(InputError, match="--format: must be one of html, md, json"):
        write_report(result, "pdf", tmp_path / "r.pdf")


# --------------------------------------------------------------------------------------------
# several joints, the default method, and the page in a browser


def test_several_joints_get_a_table_of_contents(tmp_path: Path) -> None:
    # nominal insertion joint: there the paper rules fail the default robust box (3c at 500 Hz)
    res = _solve(tmp_path, "problems/davinci_psm_3dof.yaml", "--set", "joints.2." + NOMINAL)
    write_report(res, "html", tmp_path / "report.html")
    page = (tmp_path / "report.html").read_text()
    toc = re.search(r'<nav class="toc">(.*?)</nav>', page, flags=re.S)
    assert toc is not None
    anchors = re.findall(r'href="#([^"]+)"', toc.group(1))
    assert anchors[:3] == ["joint-outer-yaw", "joint-outer-pitch", "joint-insertion"]
    for a in anchors:
        assert f'id="{a}"' in page


def test_report_of_the_default_method(tmp_path: Path) -> None:
    cmd = [sys.executable, "cli.py", "solve", "problems/davinci_psm.yaml", "--out", str(tmp_path), "--no-simulate", "--no-sensitivity"]
    done = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr          # davinci_psm has a verified design
    for fmt in ("html", "md", "json"):  # solve wrote all three beside result.json
        assert (tmp_path / f"report.{fmt}").stat().st_size > 1000
    rep = json.loads((tmp_path / "report.json").read_text())
    res = json.loads((tmp_path / "result.json").read_text())
    assert rep["method"] == "optimize" and rep["joints"][0]["gains"] == res["joints"][0]["gains"]
    assert rep["verified"] is (done.returncode == 0)


@pytest.mark.skipif(not CHROMIUM.exists(), reason="/usr/bin/chromium not installed (apt-get install chromium)")
def test_html_renders_in_headless_chromium(reports: dict[str, Path], tmp_path: Path) -> None:
    import matplotlib.image as mpimg

    shot = tmp_path / "shot.png"
    cmd = [str(CHROMIUM), "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
           "--disable-background-networking", "--disable-component-update", "--disable-sync",
           "--disable-dev-shm-usage", f"--user-data-dir={tmp_path / 'profile'}", f"--screenshot={shot}",
           "--window-size=1280,2000", reports["html"].resolve().as_uri()]
    subprocess.run(cmd, capture_output=True, timeout=120)
    assert shot.exists(), "chromium wrote no screenshot"
    img = mpimg.imread(str(shot))[..., :3]
    assert img.shape[:2] == (2000, 1280)
    q = np.round(img * 255).astype(np.uint8).reshape(-1, 3)
    non_white = np.mean(np.any(q < 245, axis=1))
    colours = len(np.unique(q[:, 0].astype(np.int32) << 16 | q[:, 1].astype(np.int32) << 8 | q[:, 2]))
    assert non_white > 0.05 and colours > 500, (non_white, colours)
    # the left margin is white and the text column is not: the page is laid out, not blank or black
    assert np.mean(img[:, :60]) > 0.97 and np.mean(img[:, 200:900]) < 0.97


def test_report_of_a_sweep_table(tmp_path: Path) -> None:
    """``synth report sweep.parquet``: status counts, spread of the verified designs, the points."""
    import pandas as pd

    df = pd.DataFrame({
        "point": [0, 1, 2, 3], "joint": ["j"] * 4,
        "robot.master.damping": [0.5, 1.0, 2.0, 4.0], "robot.slave.damping": [1.2, 1.2, 2.4, 2.4],
        "k": [np.nan, 1000.0, 1200.0, 1500.0], "w0": [np.nan, 75.4, 80.0, 90.0],
        "m_s_ff": [np.nan, 0.01, 0.05, 0.2], "objective": [np.nan, 1.7, 1.5, 1.2],
        "inertia_cancellation": [np.nan, 0.01 / 0.71, 0.05 / 0.71, 0.2 / 0.71],
        "absolutely_stable": [False, True, True, True],
        "status": ["not_verified", "optimal", "optimal", "optimal"],
        "error": ["3c fails at 1948 rad/s (310 Hz), min η = 0.07436", None, None, None],
    })
    path = tmp_path / "s.parquet"
    df.to_parquet(path)
    for fmt in ("html", "json", "md"):
        write_report(path, fmt, tmp_path / f"report.{fmt}")
    rep = json.loads((tmp_path / "report.json").read_text())
    assert rep["by_status"] == {"optimal": 3, "not_verified": 1}
    j = rep["joints"]["j"]
    assert j["verified"] == 3 and j["inertia_cancellation"]["max"] == pytest.approx(0.2 / 0.71)
    assert j["best_inertia_cancellation_at"] == {"robot.master.damping": 4.0, "robot.slave.damping": 2.4}
    assert rep["points"][0]["k"] is None and rep["points"][3]["k"] == 1500.0
    page = (tmp_path / "report.html").read_text()
    assert "3c fails at 1948 rad/s" in page and "https://" not in page
    md = (tmp_path / "report.md").read_text()
    assert "| 4.0 | 2.4 | j | optimal | 15 | 14.32 | 0.2 | 28.17 | 1.2 |  |" in md
    (tmp_path / "bad.parquet").write_text("not parquet")
    assert cli_main(["report", str(tmp_path / "bad.parquet"), "--format", "json"]) == 2


def test_figures_a_result_links_are_embedded(result: Path, tmp_path: Path) -> None:
    """A result may link PNGs (e.g. a sweep's summary plots): they are embedded, bytes unchanged."""
    import base64

    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(2, 1))
    FigureCanvasAgg(fig)
    fig.subplots().plot([0, 1], [1, 0])
    png = tmp_path / "summary.png"
    fig.savefig(png)
    data = json.loads(result.read_text())
    data["figures"] = ["summary.png", "missing.png"]
    data["problem_file"] = str(PROBLEM)
    path = tmp_path / "result.json"
    path.write_text(json.dumps(data))
    write_report(path, "html", tmp_path / "r.html")
    page = (tmp_path / "r.html").read_text()
    assert base64.b64encode(png.read_bytes()).decode() in page and "Linked figures" in page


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

# --------------------------------------------------------------------------------------------
# regressions found by the interface audit (each was a traceback or a misleading sentence)

def test_sweep_report_rows_with_missing_verdict() -> None:
    import pandas as pd

    from synth.report.sweep import rows

    df = pd.DataFrame({"robot.master.damping": [0.05, 1.0], "joint": ["j", "j"],
                       "status": ["infeasible", "optimal"], "k": [math.nan, 1000.0], "w0": [math.nan, 2 * math.pi * 10],
                       "m_s_ff": [math.nan, 0.05], "inertia_cancellation": [math.nan, 0.07],
                       "objective": [math.nan, 1.2], "error": ["3a fails", None],
                       "absolutely_stable": pd.array([pd.NA, True], dtype="boolean")})
    header, table = rows(df)
    assert header[-1] == "why no design"
    assert table[0][-1] == "3a fails" and table[0][header.index("k (N/cm)")] == "—"
    assert table[1][-1] == "" and table[1][header.index("k (N/cm)")] == "10"


def test_report_from_another_directory_keeps_the_loop_rate(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                                           capsys: pytest.CaptureFixture[str]) -> None:
    import json
    import shutil

    from synth.report import write_report

    proj = tmp_path / "proj"
    (proj / "problems").mkdir(parents=True)
    shutil.copy(ROOT / "problems/opt_all_gains.yaml", proj / "problems")
    monkeypatch.chdir(proj)  # solve with a relative problem path, as a user does
    assert cli_main(["solve", "problems/opt_all_gains.yaml", "--method", "paper-rules", "--no-simulate", "--no-report",
                 "--json", "--out", str(tmp_path / "out")]) == 0
    capsys.readouterr()
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    write_report(tmp_path / "out" / "result.json", "json", elsewhere / "r.json")
    d = json.loads((elsewhere / "r.json").read_text())["joints"][0]["discrete"]
    assert d["rate_hz"] == 2000.0 and d["rate_assumed"] is False  # was 1000 Hz, "the problem gives no rate_hz"
