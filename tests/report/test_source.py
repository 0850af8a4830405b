"""Reading a result (synth.report.source): the problem file it names, damaged results, and the
re-certification of the gains a report prints."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from synth.cli import main as cli_main
from synth.errors import InputError
from synth.report import write_report

from helpers import REPO, cli, solve_paper_rules


PROBLEM = REPO / "problems" / "davinci_psm.yaml"


def test_problem_found_relative_to_result_parents_and_overrides(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """problem_file is relative to the solve cwd; found from the result's parents; --set is replayed."""
    proj = tmp_path / "proj"
    (proj / "problems").mkdir(parents=True)
    shutil.copy(PROBLEM, proj / "problems" / PROBLEM.name)
    res = solve_paper_rules(proj / "results" / "x", str(proj / "problems" / PROBLEM.name), "--set", "controller.rate_hz=2000")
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


def test_report_from_another_directory_keeps_the_loop_rate(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                                           capsys: pytest.CaptureFixture[str]) -> None:
    import json
    import shutil

    from synth.report import write_report

    proj = tmp_path / "proj"
    (proj / "problems").mkdir(parents=True)
    shutil.copy(REPO / "problems/opt_all_gains.yaml", proj / "problems")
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


PAPER = REPO / "problems" / "paper_example.yaml"


def _solve_paper(problem: Path, out: Path, method: str = "paper-rules") -> Path:
    done = cli("solve", str(problem), "--method", method, "--no-simulate", "--no-report", "--out", str(out))
    assert done.returncode == 0, done.stderr
    return out / "result.json"


@pytest.fixture(scope="module")
def paper_result(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return _solve_paper(PAPER, tmp_path_factory.mktemp("paper"))


def _reports(result: Path, out: Path, capsys: pytest.CaptureFixture[str]) -> tuple[list[int], dict[str, str], str]:
    codes, texts = [], {}
    for fmt in ("json", "md", "html"):
        codes.append(cli_main(["report", str(result), "--format", fmt, "--out", str(out / f"r.{fmt}")]))
        texts[fmt] = (out / f"r.{fmt}").read_text(encoding="utf-8")
    return codes, texts, capsys.readouterr().err


def _has_c_code(texts: dict[str, str]) -> bool:
    rep = json.loads(texts["json"])
    return (any(j.get("discrete") for j in rep["joints"]) or "```c" in texts["md"]
            or 'class="language-c"' in texts["html"])


# ------------------------------------------------------------------------------------------
# report re-certifies


def test_unchanged_result_passes_and_gives_c_code(paper_result: Path, tmp_path: Path,
                                                  capsys: pytest.CaptureFixture[str]) -> None:
    codes, texts, err = _reports(paper_result, tmp_path, capsys)
    assert codes == [0, 0, 0], err
    rep = json.loads(texts["json"])
    assert rep["verified"] is True and rep["recheck"]["failed"] is False and rep["recheck"]["problem_changed"] is False
    assert rep["joints"][0]["recheck"]["verified"] is True
    assert _has_c_code(texts) and "```c" in texts["md"] and 'class="language-c"' in texts["html"]
    assert "FAIL" not in texts["md"] and "changed since solve" not in texts["md"]


@pytest.mark.parametrize("gain, value", [("m_s_ff", 1.2), ("k", -1000.0)])
def test_edited_gains_fail_the_recheck(paper_result: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                       gain: str, value: float) -> None:
    data = json.loads(paper_result.read_text())
    assert data["joints"][0]["verification"]["absolutely_stable"] is True   # the stored verdict still says yes
    data["joints"][0]["gains"][gain] = value
    edited = paper_result.with_name(f"edited_{gain}.json")
    edited.write_text(json.dumps(data))
    codes, texts, err = _reports(edited, tmp_path, capsys)
    assert codes == [1, 1, 1]
    assert "fail the certificate" in err and "Traceback" not in err
    rep = json.loads(texts["json"])
    j = rep["joints"][0]
    assert rep["verified"] is False and rep["status"] == "not_verified" and rep["recheck"]["failed"] is True
    assert j["verified"] is False and j["gains"] is None and j["discrete"] is None
    assert j["recheck"]["verified"] is False and j["recheck"]["message"]
    assert not _has_c_code(texts)
    message = j["recheck"]["message"]
    for fmt in ("md", "html"):
        assert "FAIL THE CERTIFICATE" in texts[fmt]
        assert message.split(" ")[0] in texts[fmt]      # the failed condition is named in the banner
    assert [d["key"] for d in j["designs"]].count("chosen") == 0   # the edited gains are not tabulated as a design


def _copied_problem(tmp_path: Path, method: str = "paper-rules") -> tuple[Path, Path]:
    problem = tmp_path / "problem.yaml"
    shutil.copy(PAPER, problem)
    return problem, _solve_paper(problem, tmp_path / "out", method)


def test_problem_changed_since_solve_is_rechecked_and_said(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    problem, result = _copied_problem(tmp_path, "optimize")   # the optimum sits on the 3c boundary of b_s = 25
    text = problem.read_text()
    assert "slave: {mass: 0.7, damping: 25.0}" in text
    problem.write_text(text.replace("slave: {mass: 0.7, damping: 25.0}", "slave: {mass: 0.7, damping: 2.0}"))
    codes, texts, err = _reports(result, tmp_path, capsys)
    assert codes == [1, 1, 1], err
    rep = json.loads(texts["json"])
    assert rep["recheck"]["problem_changed"] is True and rep["verified"] is False
    assert not _has_c_code(texts)
    for fmt in ("md", "html"):
        banner = texts[fmt][: texts[fmt].index("Reproducibility")]   # in the banner, not only the footer
        assert "problem file changed since solve" in banner and "re-checked against it" in banner
        assert "they FAIL" in banner


def test_problem_changed_but_still_passing_says_so_and_exits_0(tmp_path: Path,
                                                               capsys: pytest.CaptureFixture[str]) -> None:
    problem, result = _copied_problem(tmp_path)
    text = problem.read_text()
    problem.write_text(text.replace("slave: {mass: 0.7, damping: 25.0}", "slave: {mass: 0.7, damping: 30.0}"))
    codes, texts, err = _reports(result, tmp_path, capsys)
    assert codes == [0, 0, 0], err
    rep = json.loads(texts["json"])
    assert rep["recheck"]["problem_changed"] is True and rep["verified"] is True
    assert _has_c_code(texts)
    assert "problem file changed since solve" in texts["md"] and "they still pass" in texts["md"]
