"""Fixtures of the report tests: one solved davinci_psm result and its three reports."""

from __future__ import annotations

from pathlib import Path

import pytest

from helpers import solve_paper_rules
from synth.report import write_report

# the paper rules at k = 10 N/cm hold on the nominal dVRK only (its exact margin is -14 % master
# damping, short of the default -20 %): the report tests render that nominal paper-rules design
NOMINAL = "robot.uncertainty={damping: 0, mass: 0}"


@pytest.fixture(scope="session")
def result(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """result.json of the nominal davinci_psm solved by the paper rules (no simulation, no report)."""
    return solve_paper_rules(tmp_path_factory.mktemp("davinci"), "problems/davinci_psm.yaml", "--set", NOMINAL,
                             "--set", "controller.gains.k=1000")   # the file states 600 N/m (certified over the box)


@pytest.fixture(scope="session")
def reports(result: Path, tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """The HTML, Markdown and JSON reports of :func:`result`: format -> path."""
    out = tmp_path_factory.mktemp("reports")
    paths = {}
    for fmt in ("html", "md", "json"):
        paths[fmt] = out / f"report.{fmt}"
        write_report(result, fmt, paths[fmt])
    return paths
