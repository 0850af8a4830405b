"""One sweep point solved (synth.sweep.worker): rows, failures as rows, gains on a bound."""

from __future__ import annotations

import math

import pytest
import yaml

from synth.sweep.worker import solve_point

from helpers import REPO


PAPER = str(REPO / "problems" / "paper_example.yaml")


def test_sweep_rows_name_the_gains_on_a_bound() -> None:
    from synth.sweep.worker import RESULT_COLUMNS, solve_point

    assert "on_bound" in RESULT_COLUMNS
    task = {"base": PAPER, "overrides": ["controller.gains.k=900", "controller.free=[m_s_ff]",
                                         "controller.bounds.m_s_ff=[0.0, 0.05]"],
            "method": "optimize", "simulate": False, "joints": ["paper_example"]}
    (row,) = solve_point(task)
    assert row["status"] in ("optimal", "verified", "ok") or row["absolutely_stable"], row
    assert row["m_s_ff"] == pytest.approx(0.05, rel=1e-5)
    assert row["on_bound"] == "m_s_ff"
    loose = solve_point({**task, "overrides": task["overrides"][:2] + ["controller.bounds.m_s_ff=[0.0, 2.0]"]})[0]
    assert loose["on_bound"] == ""  # the exact boundary (< 1 kg) binds, not the bound


PSM3 = REPO / "problems" / "davinci_psm_3dof.yaml"


def test_solve_point_turns_exceptions_into_rows(monkeypatch):
    rows = solve_point({"base": {"name": "x"}, "overrides": [], "method": "paper-rules", "simulate": False,
                        "joints": ["x"]})
    assert rows[0]["status"] == "input_error" and rows[0]["error"].startswith("needs robot and controller")
    assert math.isnan(rows[0]["k"]) and rows[0]["absolutely_stable"] is None

    def boom(*args, **kwargs):
        raise ZeroDivisionError("float division by zero")

    import synth.pipeline

    monkeypatch.setattr(synth.pipeline, "solve_joint", boom)
    raw = yaml.safe_load(PSM3.read_text())
    rows = solve_point({"base": raw, "overrides": [], "method": "paper-rules", "simulate": False, "joints": []})
    assert [r["joint"] for r in rows] == ["outer_yaw", "outer_pitch", "insertion"]
    assert {r["status"] for r in rows} == {"error"}
    assert rows[0]["error"] == "ZeroDivisionError: float division by zero"
