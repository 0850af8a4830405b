"""Shared test fixtures (keep minimal; helpers may add their own here)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path
from typing import Callable

import pytest

ROOT = Path(__file__).resolve().parents[1]
"""The repository root (where ``cli.py`` lives)."""


@pytest.fixture(scope="session")
def repo_root() -> Path:
    """The repository root, the working directory of every CLI run."""
    return ROOT


@pytest.fixture(scope="session")
def run_cli() -> Callable[..., subprocess.CompletedProcess[str]]:
    """Run ``python cli.py ARGS...`` from the repository root; returns the completed process."""

    def run(*args: str, timeout: float = 120.0) -> subprocess.CompletedProcess[str]:
        return subprocess.run([sys.executable, "cli.py", *map(str, args)], cwd=ROOT, capture_output=True,
                              text=True, timeout=timeout)

    return run
