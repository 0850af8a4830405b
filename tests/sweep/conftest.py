"""Fixtures of the sweep tests: a small grid sweep file and a local Dask cluster on loopback."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from helpers import write_sweep


@pytest.fixture(scope="session")
def grid_sweep(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """3 × 2 paper-rules grid with one point whose problem is invalid and some without a design."""
    d = tmp_path_factory.mktemp("grid")
    return write_sweep(d, {"set": {"controller.gains.k": 1000.0},     # the file states 600 N/m
                           "grid": {"robot.master.damping": [2.0, 0.5, -1.0], "robot.slave.damping": [1.2, 2.4]}})


@pytest.fixture(scope="module")
def cluster() -> Iterator[Any]:
    """A real two-process Dask cluster on 127.0.0.1 for the tests of one module.

    Module scope, not session: the cluster's scheduler runs in this process, and it is shut down
    before the tests of other modules run."""
    import distributed  # a declared test dependency: missing is a failure, not a skip

    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                                  dashboard_address=None, silence_logs=40) as c:
        yield c
