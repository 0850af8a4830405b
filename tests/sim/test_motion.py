"""The intended motion x_d(t) (synth.sim.motion)."""

from __future__ import annotations


import numpy as np

import synth
from synth.sim.motion import intended_motion
from synth.spec.scenario import parse_scenario


def test_motions(tmp_path) -> None:
    t = np.array([0.0, 0.5, 1.0, 2.0, 3.5])
    ramp = parse_scenario({"name": "r", "operator": {"motion": "ramp", "amplitude": 0.02, "ramp_s": 1.0, "start_s": 0.5}})
    assert np.allclose(intended_motion(ramp.operator, t), [0, 0, 0.01, 0.02, 0.02])
    steps = parse_scenario({"name": "s", "operator": {"motion": "steps", "levels": [0.0, 0.01], "period_s": 1.0,
                                                      "rise_s": 0.0}})
    assert np.allclose(intended_motion(steps.operator, t), [0, 0, 0.01, 0, 0.01])
    csv = tmp_path / "traj.csv"
    csv.write_text("t,x\n0,0\n1,0.01\n2,0\n")
    rec = parse_scenario({"name": "f", "operator": {"motion": "file", "path": "traj.csv"}}, base_dir=tmp_path)
    assert np.allclose(intended_motion(rec.operator, t), [0, 0.005, 0.01, 0, 0])
    hold = parse_scenario({"name": "h", "operator": {"motion": "hold", "offset": 0.003}})
    assert np.allclose(intended_motion(hold.operator, t), 0.003)
