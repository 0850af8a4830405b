"""Each report figure is drawn once per joint, whatever formats are written (issue #12).

``solve`` writes report.html, report.md and report.json one after the other: the figures of a
joint (Bode, transparency error, margins, one per experiment, the price-of-robustness curve) are
drawn once and both HTML and Markdown embed the same PNG bytes.
"""

from __future__ import annotations

import base64
import json
import re
import shutil
from collections import Counter
from pathlib import Path
from typing import Any

import pytest

import synth.report as report
import synth.report.figures as F
from synth.report import parallel
from synth.report import write_report

CURVE = [{"uncertainty": 0.0, "objective": 0.30, "inertia_cancellation": 0.9},
         {"uncertainty": 0.1, "objective": 0.35, "inertia_cancellation": 0.8},
         {"uncertainty": 0.2, "objective": 0.41, "inertia_cancellation": 0.7},
         {"uncertainty": 0.3, "objective": None, "inertia_cancellation": None}]


@pytest.fixture()
def analysed(result: Path, tmp_path: Path) -> Path:
    """The report fixtures' result.json with a price-of-robustness curve added to its joint."""
    data = json.loads(result.read_text(encoding="utf-8"))
    assert data["joints"][0]["verification"]["absolutely_stable"]   # a verified design: the curve is shown
    data["joints"][0]["robustness_curve"] = CURVE
    path = tmp_path / "result.json"
    path.write_text(json.dumps(data), encoding="utf-8")
    return path


def _count(monkeypatch: pytest.MonkeyPatch) -> Counter[str]:
    calls: Counter[str] = Counter()

    def counted(mod: Any, name: str) -> None:
        f = getattr(mod, name)

        def wrapper(*a: Any, **k: Any) -> Any:
            calls[name] += 1
            return f(*a, **k)
        monkeypatch.setattr(mod, name, wrapper)

    for name in ("bode", "errors", "margins", "experiment"):
        counted(F, name)
    counted(F, "curve_figure")   # figures.render and robustness_blocks both call it through this module
    monkeypatch.setattr(parallel, "PARALLEL", False)   # count the calls in this process (no forked drawer)
    report._CACHE.clear()   # a report of another file may be cached by an earlier test
    return calls


def _embedded(html: str) -> list[bytes]:
    return [base64.b64decode(b) for b in re.findall(r"data:image/png;base64,([A-Za-z0-9+/=]+)", html)]


def test_html_and_md_draw_every_figure_once(analysed: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    calls = _count(monkeypatch)
    out = analysed.parent
    for fmt in ("html", "md", "json"):
        write_report(analysed, fmt, out / f"report.{fmt}")
    scenarios = 2   # the paper's two experiments, rubber band and free space
    assert calls == {"bode": 1, "errors": 1, "margins": 1, "experiment": scenarios, "curve_figure": 1}
    pngs = sorted((out / "report_figures").glob("*.png"))
    assert len(pngs) == 3 + scenarios + 1
    html = _embedded((out / "report.html").read_text(encoding="utf-8"))
    assert sorted(html) == sorted(p.read_bytes() for p in pngs)      # the same bytes in both formats
    md = (out / "report.md").read_text(encoding="utf-8")
    assert md.count("report_figures/") == len(pngs)                  # the curve is linked once, not twice
    assert "robustness-curve" in md


def test_a_second_result_file_draws_again(analysed: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """The cache holds the figures of one report: another result file draws its own."""
    calls = _count(monkeypatch)
    other = tmp_path / "other"
    other.mkdir()
    shutil.copy(analysed, other / "result.json")
    data = json.loads((other / "result.json").read_text(encoding="utf-8"))
    data["joints"][0]["robustness_curve"] = CURVE[:2]
    (other / "result.json").write_text(json.dumps(data), encoding="utf-8")
    for path in (analysed, other / "result.json"):
        for fmt in ("html", "md"):
            write_report(path, fmt, path.parent / f"report.{fmt}")
    assert calls["bode"] == 2 and calls["curve_figure"] == 2


def test_without_a_curve_no_curve_figure(result: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    calls = _count(monkeypatch)
    shutil.copy(result, tmp_path / "result.json")
    for fmt in ("html", "md"):
        write_report(tmp_path / "result.json", fmt, tmp_path / f"report.{fmt}")
    assert calls["curve_figure"] == 0 and calls["bode"] == 1
    assert not list((tmp_path / "report_figures").glob("*robustness*"))
