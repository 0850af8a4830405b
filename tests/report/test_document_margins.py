"""The report's margins table (synth.report.robustness.margins_blocks): headed "these gains stay
absolutely stable while …", in HTML and Markdown, with the numbers of result.json's margins."""

from __future__ import annotations

import html
import json
import subprocess
import sys
from pathlib import Path

import pytest

from synth.report import write_report
from synth.report.robustness import MARGINS_HEADING, margins_blocks
from helpers import REPO


@pytest.fixture(scope="module")
def solved(tmp_path_factory: pytest.TempPathFactory) -> tuple[dict, dict[str, str]]:
    out = tmp_path_factory.mktemp("margins_report")
    cmd = [sys.executable, "cli.py", "solve", "problems/davinci_psm.yaml", "--method", "paper-rules", "--out", str(out),
           "--no-simulate", "--no-report", "--no-sensitivity"]
    done = subprocess.run(cmd, cwd=REPO, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    result = json.loads((out / "result.json").read_text(encoding="utf-8"))
    texts = {}
    for fmt in ("md", "html"):
        write_report(out / "result.json", fmt, out / f"report.{fmt}")
        texts[fmt] = (out / f"report.{fmt}").read_text(encoding="utf-8")
    return result["joints"][0]["margins"], texts


def test_heading_in_both_formats(solved):
    _, texts = solved
    assert MARGINS_HEADING == "these gains stay absolutely stable while …"
    assert f"### {MARGINS_HEADING}" in texts["md"]
    assert MARGINS_HEADING in html.unescape(texts["html"])


@pytest.mark.parametrize("fmt", ["md", "html"])
def test_rows_are_result_json_margins(solved, fmt):
    m, texts = solved
    text = html.unescape(texts[fmt])
    assert m["certified"] and m["extra_delay_samples"] == 0
    for arm in ("master", "slave"):
        assert f"≥ {m[arm + '_damping_min']:.4g} N·s/m" in text
        pct = m[arm + "_damping_percent"]
        assert pct < 0 and f"−{abs(pct):.1f} % of nominal ({m[arm + '_damping_nominal']:.4g} N·s/m)" in text
    assert "0 samples (= 0 ms)" in text
    assert set(m["gain_factors"]) == {"k", "m_s_ff"}
    for name, f in m["gain_factors"].items():
        assert f"gain {name}" in text and f"up to × {f:.4g}" in text
    # the stated 600 N/m against the 3c boundary of the default box (873 N/m without feed-forward;
    # a little lower with the paper rule's m_s_ff)
    assert 1.4 < m["gain_factors"]["k"] < 872.7 / 600


def _data(**margins):
    base = {"certified": True, "master_damping_nominal": 1.0, "master_damping_min": 0.5, "master_damping_percent": -50.0,
            "slave_damping_nominal": 2.0, "slave_damping_min": 2.5, "slave_damping_percent": 25.0,
            "extra_delay_samples": 3, "extra_delay_s": 0.0015, "gain_factors": {"k": 2.0, "b_c": 10.0}}
    return {"verified": True, "robustness": {"margins": base | margins}}


def test_block_rows_and_their_units():
    (h, table) = margins_blocks(_data())
    assert h == ("h", 3, MARGINS_HEADING, None)
    rows = table[2]
    assert rows[0] == ["master damping", "≥ 0.5 N·s/m", "−50.0 % of nominal (1 N·s/m)"]
    assert rows[1] == ["slave damping", "≥ 2.5 N·s/m", "+25.0 % of nominal (2 N·s/m)"]
    assert rows[2][:2] == ["extra delay", "3 samples (= 1.5 ms)"]
    assert rows[3][:2] == ["gain k", "up to × 2"] and "times" in rows[3][2]
    assert rows[4][:2] == ["gain b_c", "up to × 10"] and rows[4][2].startswith("at least")


def test_no_table_without_certified_margins():
    assert margins_blocks(_data(certified=False)) == []
    assert margins_blocks({"verified": False, "robustness": _data()["robustness"]}) == []
    assert margins_blocks({"verified": True, "robustness": {"margins": None}}) == []
    (_, table) = margins_blocks(_data(extra_delay_samples=None, extra_delay_s=None, gain_factors={}))
    assert [r[0] for r in table[2]] == ["master damping", "slave damping"]   # continuous: no delay row
