"""What a sweep row costs (synth.sweep.worker): the solve without result.json's details, and the
row's values those of the full solve."""

from __future__ import annotations

import math

from synth.spec.load import load_problem
from synth.sweep.worker import solve_point, solve_points

from helpers import REPO

PSM = REPO / "problems" / "davinci_psm.yaml"
SETS = [["robot.slave.damping=2.4"], ["robot.master.damping=0.3"]]   # a design, and one without


def test_rows_skip_the_details_and_keep_the_full_solves_values(monkeypatch) -> None:
    import synth.pipeline

    seen: list[dict] = []
    real = synth.pipeline.solve_joint

    def spy(*args, **kw):
        seen.append(kw)
        return real(*args, **kw)

    monkeypatch.setattr(synth.pipeline, "solve_joint", spy)
    tasks = [{"base": str(PSM), "overrides": s, "method": "paper-rules", "simulate": False, "joints": ["x"]}
             for s in SETS]
    rows = [r[0] for r in solve_points(tasks)]
    assert [kw["details"] for kw in seen] == [False, False]
    for s, row in zip(SETS, rows):
        problem = load_problem(PSM, s)
        full = real(problem, problem.joints[0], "paper-rules", False, details=True)
        assert full.baselines and full.rules    # what the row does not record
        assert row["status"] == full.status.value
        assert row["absolutely_stable"] == full.verdict.absolutely_stable
        assert row["min_eta"] == full.verdict.min_eta and row["certificate"] == full.verdict.certificate
        if full.gains is None:
            assert math.isnan(row["objective"]) and math.isnan(row["k"]) and row["error"] == full.reason
        else:
            assert row["objective"] == full.objective and row["m_s_ff"] == full.gains.m_s_ff
    assert rows[0]["status"] == "optimal" and rows[1]["status"] != "optimal"


def _plain(rows: list[dict]) -> list[dict]:
    keys = ["joint", "k", "m_s_ff", "objective", "status", "min_eta"]
    return [{k: (None if isinstance(r[k], float) and math.isnan(r[k]) else r[k]) for k in keys} for r in rows]


def test_solve_points_is_solve_point_of_each_task() -> None:
    tasks = [{"base": str(PSM), "overrides": s, "method": "paper-rules", "simulate": False, "joints": ["x"]}
             for s in SETS]
    chunk = solve_points(tasks)
    assert len(chunk) == 2 and [_plain(rows) for rows in chunk] == [_plain(solve_point(t)) for t in tasks]
    assert solve_points([]) == []
