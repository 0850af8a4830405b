"""The time-domain experiments a report shows (synth.report.traces)."""

from __future__ import annotations

import json
from pathlib import Path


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
