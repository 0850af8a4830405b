"""Why no design exists (synth.diagnosis): the sampled 3a condition kT/2, the delay loss and the ways out
(docs/theory.md §2b, §3)."""

from __future__ import annotations

from synth.diagnosis import diagnose
from synth.pipeline import diagnose as pipeline_diagnose
from synth.spec.load import load_problem

from helpers import REPO

DVRK = REPO / "problems" / "davinci_psm.yaml"
# docs/theory.md §3's dVRK numbers are about the nominal plant: certify it without the default uncertainty box
NOMINAL = "robot.uncertainty={damping: 0, mass: 0}"


def test_pipeline_still_exports_diagnose() -> None:
    assert pipeline_diagnose is diagnose


def test_diagnose_sampled_3a_names_kT_over_2_and_the_ways_out() -> None:
    # §3's errata row (b_m = 0.4 fails, 0.6 passes, bound 0.5) is about the nominal plant
    j = load_problem(DVRK, [NOMINAL, "robot.master.damping=0.4", "controller.bounds.k=[1000,1800]"]).joints[0]
    msg = diagnose(j)
    assert msg.startswith("3a fails at 1000 Hz")
    assert "b >= kT/2 = 0.5 N·s/m at k = 1000 N/m (it is 0.4)" in msg
    # 3c of the undamped-feed-forward loop: k <= (2/T) b_m b_s/(b_m + b_s) = 600 N/m; rate >= 1667 Hz
    assert "lower controller.bounds.k below 600 N/m" in msg and "raise rate_hz to at least 1667 Hz" in msg
    assert "delay_s" not in msg
    # the other side: with b_m = 0.6 the least demanding design at k = 1000 N/m is certified
    ok = load_problem(DVRK, [NOMINAL, "robot.master.damping=0.6", "controller.bounds.k=[200,1000]",
                             "controller.gains.k=200"]).joints[0]
    assert diagnose(ok) is None
    # with the default uncertainty box the least-damped corner binds: b_m = 0.8·0.4, b_s = 0.8·1.2, so
    # 3c allows k <= (2/T)·0.32·0.96/1.28 = 480 N/m and needs rate >= 1000/480 kHz
    robust = diagnose(load_problem(DVRK, ["robot.master.damping=0.4", "controller.bounds.k=[1000,1800]"]).joints[0])
    assert "b >= kT/2 = 0.5 N·s/m at k = 1000 N/m (it is 0.32)" in robust
    assert "lower controller.bounds.k below 480 N/m" in robust and "raise rate_hz to at least 2084 Hz" in robust


def test_diagnose_says_reduce_delay_when_the_delay_is_the_cause() -> None:
    # nominal plant: without the delay the k = 1000 N/m design is certified (3c allows 1091 N/m), so the delay is the cause
    j = load_problem(DVRK, [NOMINAL, "controller.delay_s=0.001", "controller.bounds.k=[1000,1800]"]).joints[0]
    msg = diagnose(j)
    assert msg.startswith("3a fails at 1000 Hz with 1 sample of delay")
    assert "kT/2 + (damper and delay loss) = 0.5 + 1 = 1.5 N·s/m" in msg     # (T/2) k (1 + 2 cos θ) at θ → 0
    assert "reduce delay_s" in msg
    # the default uncertainty box: at the corner (b_m 0.8, b_s 0.96) 3c allows only 873 N/m even without
    # delay, so the delay is not the only cause and removing it is not offered
    robust = diagnose(load_problem(DVRK, ["controller.delay_s=0.001", "controller.bounds.k=[1000,1800]"]).joints[0])
    assert robust.startswith("3a fails at 1000 Hz with 1 sample of delay") and "(it is 0.8)" in robust
    assert "reduce delay_s" not in robust
