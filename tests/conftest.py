"""Shared test fixtures (helpers that are not fixtures are in ``tests/helpers.py``)."""

from __future__ import annotations

import subprocess
from pathlib import Path
from typing import Callable

import pytest

from helpers import REPO, cli
from synth import forked



@pytest.fixture(scope="session")
def repo_root() -> Path:
    """The repository root, the working directory of every CLI run."""
    return REPO


@pytest.fixture(scope="session")
def run_cli() -> Callable[..., subprocess.CompletedProcess[str]]:
    """Run ``python cli.py ARGS...`` from the repository root; returns the completed process."""
    return cli


@pytest.fixture()
def forking(monkeypatch: pytest.MonkeyPatch) -> None:
    """Fork whatever the machine's load (:mod:`synth.forked`: the tests must see the parallel path)."""
    monkeypatch.setattr(forked, "PARALLEL", True)
    monkeypatch.setattr(forked, "cpus", lambda: 2)
    monkeypatch.setattr(forked, "idle_cpu", lambda: True)
