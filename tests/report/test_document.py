"""The report as neutral blocks (synth.report.document): prominence of a missing design, table of
contents, formats."""

from __future__ import annotations

import html
import json
import re
import shutil
from pathlib import Path

import pytest

from synth.errors import InputError
from synth.report import write_report

from helpers import REPO, solve_paper_rules


PROBLEM = REPO / "problems" / "davinci_psm.yaml"


# the paper rules at k = 10 N/cm hold on the nominal dVRK only (its exact margin is -14 % master
# damping, short of the default -20 %): the report tests render that nominal paper-rules design
NOMINAL = "robot.uncertainty={damping: 0, mass: 0}"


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


def test_unknown_format_is_an_input_error(result: Path, tmp_path: Path) -> None:
    with pytest.raises(InputError, match="--format: must be one of html, md, json"):
        write_report(result, "pdf", tmp_path / "r.pdf")


# --------------------------------------------------------------------------------------------
# several joints, the default method, and the page in a browser


def test_several_joints_get_a_table_of_contents(tmp_path: Path) -> None:
    # nominal insertion joint: there the paper rules fail the default robust box (3c at 500 Hz)
    res = solve_paper_rules(tmp_path, "problems/davinci_psm_3dof.yaml", "--set", "joints.2." + NOMINAL)
    write_report(res, "html", tmp_path / "report.html")
    page = (tmp_path / "report.html").read_text()
    toc = re.search(r'<nav class="toc">(.*?)</nav>', page, flags=re.S)
    assert toc is not None
    anchors = re.findall(r'href="#([^"]+)"', toc.group(1))
    assert anchors[:3] == ["joint-outer-yaw", "joint-outer-pitch", "joint-insertion"]
    for a in anchors:
        assert f'id="{a}"' in page
