"""Warm starts of a sweep (synth.sweep.warm): the nearest finished point seeds the solver."""

from __future__ import annotations


import pytest

from synth.pipeline import solve_joint
from synth.spec.load import load_problem
from synth.spec.sweep import load_sweep
from synth.sweep.run import run_sweep

from helpers import REPO, write_sweep


PSM = REPO / "problems" / "davinci_psm.yaml"


GAINS = ["k", "w0", "m_m_ff", "b_m_ff", "m_s_ff", "b_s_ff", "b_c"]


# ------------------------------------------------------------------------------------------
# speed: warm starts, per-point time, scheduler time-outs, a worker killed mid-sweep


def test_neighbours_pick_the_nearest_verified_point_in_normalised_inputs(tmp_path):
    from synth.sweep.warm import Neighbours

    sw = load_sweep(write_sweep(tmp_path, {"grid": {"robot.master.damping": [0.5, 1.0, 8.0],
                                                    "robot.slave.damping": [1.0, 1.1]}}))
    near = Neighbours(sw)
    assert near.scales["robot.master.damping"][0] and not near.scales["robot.slave.damping"][0]  # 16x: log; 1.1x: linear
    g = dict(zip(GAINS, [1000.0, 75.0, 0.0, 0.0, 0.01, 0.0, 0.0]))
    p = {tuple(pt.inputs.values()): pt for pt in sw.points}
    near.add(p[(0.5, 1.0)], [{"joint": "davinci_psm", "status": "optimal", **g}])
    near.add(p[(8.0, 1.1)], [{"joint": "davinci_psm", "status": "optimal", **{**g, "k": 500.0}}])
    near.add(p[(1.0, 1.1)], [{"joint": "davinci_psm", "status": "not_verified", **{**g, "k": 1.0}}])  # no design: no start
    # (1, 1.0): log distance to 0.5 is 1/4 of the span, to 8 is 3/4; slave damping differs by a whole span
    assert near.starts(p[(1.0, 1.0)], ["davinci_psm"]) == {"davinci_psm": g}
    assert near.starts(p[(1.0, 1.1)], ["davinci_psm"])["davinci_psm"]["k"] == 500.0   # 0.75 against 1.03
    assert near.starts(p[(8.0, 1.0)], ["davinci_psm"])["davinci_psm"]["k"] == 1000.0  # a tie: the lower point index
    assert near.starts(p[(1.0, 1.0)], ["other"]) == {}


def test_warm_starts_reach_the_solver_from_the_nearest_finished_point(tmp_path, monkeypatch):
    """The plumbing with a stand-in solver that takes ``start``: each point after the first gets
    its neighbour's gains, and the row says when the solver used them."""
    import synth.pipeline
    import synth.sweep.worker as worker
    from synth.model.twoport import Gains

    seen = []
    real = synth.pipeline.solve_joint

    def solve_joint_with_start(problem, joint, method, simulate=True, cache=None, start: Gains | None = None, **kw):
        r = real(problem, joint, "paper-rules", simulate, cache=cache, **kw)
        seen.append(start)
        return type(r)(**{**r.__dict__, "solver": {**r.solver, "warm_start": start is not None}})

    monkeypatch.setattr(synth.pipeline, "solve_joint", solve_joint_with_start)
    monkeypatch.setattr(worker._LOCAL, "warm_ok", None, raising=False)
    sw = load_sweep(write_sweep(tmp_path, {"method": "optimize", "grid": {"robot.slave.damping": [2.4, 4.8, 9.6]}}))
    out = run_sweep(sw, tmp_path, workers=0)
    df = out.frame
    assert seen[0] is None and seen[1] is not None and seen[2] is not None
    assert seen[1].m_s_ff == pytest.approx(df["m_s_ff"].iloc[0]) and seen[2].m_s_ff == pytest.approx(df["m_s_ff"].iloc[1])
    assert list(df["warm_start"]) == [False, True, True] and out.warm_share == pytest.approx(2 / 3)
    monkeypatch.setattr(worker._LOCAL, "warm_ok", None, raising=False)


def test_warm_started_rows_equal_cold_solves(tmp_path):
    """Every row of the shipped sweep is its point's cold solve, or better and certified: the
    neighbour's design alone (the earlier warm path) left the (2.0, 0.6) N·s/m row at J = 2.1899
    against the cold 2.1099 (+3.8 %)."""
    from synth.sweep.worker import warm_start_supported

    if not warm_start_supported():
        pytest.skip("synth.pipeline.solve_joint takes no warm start yet (needs the optimizer's hook)")
    sw = load_sweep(REPO / "problems" / "sweep_damping.yaml")
    df = run_sweep(sw, tmp_path, workers=0).frame
    assert len(df) == 25
    for _, row in df.iterrows():
        sets = [f"robot.master.damping={row['robot.master.damping']}", f"robot.slave.damping={row['robot.slave.damping']}"]
        problem = load_problem(PSM, sets)
        ref = solve_joint(problem, problem.joints[0], "optimize", False)
        assert row["status"] == ref.status.value
        if row["status"] in ("optimal", "optimal_inaccurate"):
            assert bool(row["absolutely_stable"])
            assert row["objective"] <= ref.objective * (1 + 1e-6), (sets, row["objective"], ref.objective)
            if not row["warm_start"]:
                assert row["objective"] == pytest.approx(ref.objective, rel=1e-6)
            else:
                assert row["objective"] < ref.objective