"""Inputs of a simulation (synth.sim.inputs): where the gains come from."""

from __future__ import annotations

import json

import pytest

import synth
from synth.errors import InputError
from synth.model.twoport import Gains, joint_gains
from synth.sim.inputs import resolve_gains
from synth.sim.run import simulate
from synth.spec.load import load_problem

from helpers import REPO


DAVINCI = str(REPO / "problems" / "davinci_psm.yaml")


def test_gains_sources(tmp_path) -> None:
    p = load_problem(DAVINCI)
    j = p.joints[0]
    assert resolve_gains(None, j) == joint_gains(j)
    assert resolve_gains({"m_s_ff": 0.1}, j) == joint_gains(j, m_s_ff=0.1)
    path = tmp_path / "result.json"
    path.write_text(json.dumps({"joints": [{"name": "davinci_psm", "gains": {**joint_gains(j).as_dict(), "k": 500.0}}]}))
    assert resolve_gains(str(path), j).k == 500.0
    with pytest.raises(InputError, match="gains.kk: unknown gain"):
        resolve_gains({"kk": 1.0}, j)
    path.write_text(json.dumps({"joints": [{"name": "davinci_psm", "gains": None}]}))
    with pytest.raises(InputError, match="no verified gains"):
        resolve_gains(path, j)
    with pytest.raises(InputError, match="--scenario: must be one of rubber-band, free-space"):
        simulate(p, None, "nowhere")
    assert resolve_gains(Gains(k=3.0, w0=10.0, m_s_ff=0.2), j) == Gains(k=3.0, w0=10.0, m_s_ff=0.2)
