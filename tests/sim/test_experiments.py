"""The paper's experiments (synth.sim.experiments): pairs with and without compensation, witness
traces."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

import synth
from synth.certify.checker import certify_box
from synth.model.twoport import joint_gains, nominal_plant, plants, two_port
from synth.sim.experiments import experiment_traces, verification_metrics, witness_trace
from synth.spec.load import load_problem

from helpers import REPO, paper_plant


DAVINCI = str(REPO / "problems" / "davinci_psm.yaml")


# ------------------------------------------------------------------------------------------
# the paper's experiments


def test_free_space_inertia_and_friction_cancellation() -> None:
    # the robust default box (slave mass down to 0.63 kg) does not hold the paper's 75 % feed-forward
    robust = load_problem(paper_plant()).joints[0]
    v = certify_box(plants(robust), joint_gains(robust), robust.controller.tau)
    assert not v.absolutely_stable and v.binding == "3c" and 0.9 < v.min_eta < 1.0  # 0.957
    raw = paper_plant()
    raw["robot"]["uncertainty"] = {"damping": 0.0, "mass": 0.0}  # the paper's gains on its nominal plant
    p = load_problem(raw)
    j = p.joints[0]
    g = joint_gains(j)
    assert certify_box(plants(j), g, j.controller.tau).absolutely_stable
    vm = verification_metrics(p, j, g)
    # about 75 % of the slave inertia cancelled (F2 and the coupling take a few percent)
    assert 0.70 < vm["inertia_cancelled"] < 0.75                                     # 0.724
    s = 2j * math.pi
    expected = (two_port(j, g.with_(m_s_ff=0.0)).z_t(np.array([s]), np.array([0j]))[0]
                - two_port(j, g).z_t(np.array([s]), np.array([0j]))[0]).imag / (2 * math.pi) / 0.7
    assert vm["inertia_cancelled"] == pytest.approx(expected, abs=0.015)              # 0.716
    # uncompensated, the hand feels the master's 0.3 N and most of the slave's 0.6 N (the coupling
    # spring must unwind at each reversal before the slave's friction turns round)
    assert 0.70 < vm["coulomb_felt_uncompensated_N"] < 0.80                         # 0.744
    assert 0.99 <= vm["friction_cancelled"] <= 1.0                                   # 0.998
    assert abs(vm["coulomb_felt_N"]) < 0.01 * vm["coulomb_felt_uncompensated_N"]     # 1.2e-3 N
    assert abs(vm["energy_growth_1_per_s"]) < 1e-3 and vm["diverged"] is False       # 7.5e-6
    json.dumps(vm, allow_nan=False)


def test_friction_compensation_level_scales_the_cancelled_share() -> None:
    half = load_problem(paper_plant(level=0.5))
    vm = verification_metrics(half, half.joints[0], joint_gains(half.joints[0]))
    assert vm["friction_cancelled"] == pytest.approx(0.5, abs=0.01)                  # 0.5002
    assert vm["friction_compensation_level"] == 0.5


def test_experiment_traces_pairs() -> None:
    p = load_problem(DAVINCI)
    out = experiment_traces(p, None, {"m_s_ff": 0.05})
    assert set(out) == {"rubber-band", "free-space"}
    for pair in out.values():
        assert set(pair) == {"compensated", "uncompensated"}
        assert pair["compensated"].info["gains"]["m_s_ff"] == 0.05
        assert pair["uncompensated"].info["gains"]["m_s_ff"] == 0.0
        assert pair["uncompensated"].info["friction_level"] == 0.0
    rb = out["rubber-band"]
    # compensation brings the hand's force closer to the environment's
    assert rb["compensated"].metrics["force_rms_N"] < 0.25 * rb["uncompensated"].metrics["force_rms_N"]  # 0.09 vs 0.58 N


def test_witness_trace_grows_at_the_predicted_rate() -> None:
    from synth.certify.witness import find_witness

    p = load_problem(DAVINCI)
    j = p.joints[0]
    g = joint_gains(j, m_s_ff=0.3)
    verdict = certify_box(plants(j), g, j.controller.tau)
    w = find_witness(nominal_plant(j), g, j.controller.tau, verdict)
    assert w is not None and w["growth_rate_1_per_s"] > 0
    tr = witness_trace(j, g, w)
    assert tr.metrics["energy_growth_1_per_s"] == pytest.approx(w["growth_rate_1_per_s"], rel=0.03)  # 0.3 % off
