"""Honest report verdicts (synth.report.verdicts): tracking errors named, compensation that made
things worse flagged with its numbers and cause, transparency in words, and all of it said by
`solve` and shown in the report."""

from __future__ import annotations

import json

import pytest

from synth.report import verdicts as V

from helpers import REPO, cli


PAPER = str(REPO / "problems" / "paper_example.yaml")


# 1. tracking errors are labelled as such ------------------------------------------------------------------------

def test_metric_labels_name_the_tracking_errors() -> None:
    assert V.metric_label("position_rms_m") == "position tracking error RMS (x_m − x_s) (mm)"
    assert V.metric_label("force_rms_N") == "force tracking error RMS (f_h − f_e) (N)"
    assert V.metric_label("force_rms_uncompensated_N") == "force tracking error RMS (f_h − f_e), uncompensated (N)"
    assert V.metric_label("hand_force_rms_N") == "hand force rms (N)"  # not a tracking error
    assert V.metric_label("energy_growth_1_per_s") == "energy growth (1/s)"
    assert V.metric_label("energy_growth_1_per_s", summary=True) == "energy growth, largest of all runs (1/s)"
    assert V.metric_label("energy_growth_uncompensated_1_per_s") == "energy growth, largest of the uncompensated runs (1/s)"


# 4. compensation that makes things worse ------------------------------------------------------------------------

GAINS = {"k": 1000.0, "w0": 60.0, "m_s_ff": 0.3, "m_m_ff": 0.0, "b_s_ff": 0.0, "b_m_ff": 0.0, "b_c": 0.0}


def test_worse_force_tracking_is_flagged_with_numbers_and_cause() -> None:
    sim = {"force_rms_N": 1.06, "force_rms_uncompensated_N": 0.87, "friction_compensation_level": 0.0}
    (s,) = V.compensation_findings(sim, GAINS, {"m_s": 0.7})
    assert s.startswith("Compensation made force tracking worse: force tracking error RMS 1.06 N compensated "
                        "against 0.87 N uncompensated (+22 %)")
    assert "filtered at w0 = 9.55 Hz" in s
    friction = V.compensation_findings({**sim, "friction_compensation_level": 1.5}, GAINS, {"m_s": 0.7})
    assert "friction over-compensation (friction_compensation.level = 1.5 > 1" in friction[0]
    over = V.compensation_findings(sim, {**GAINS, "m_s_ff": 0.9}, {"m_s": 0.7})
    assert "m_s_ff = 0.9 kg exceeds the slave's 0.7 kg" in over[0]
    assert V.compensation_findings({**sim, "force_rms_N": 0.5}, GAINS, {"m_s": 0.7}) == []  # it helped
    assert V.compensation_findings({**sim, "force_rms_N": 0.87}, GAINS, {"m_s": 0.7}) == []  # equal is not worse


def test_negative_felt_mass_is_explained() -> None:
    sim = {"apparent_mass_kg": -0.533, "apparent_mass_uncompensated_kg": 0.274, "inertia_cancelled": 1.156}
    (s,) = V.compensation_findings(sim, {**GAINS, "m_s_ff": 0.875}, {"m_s": 0.7})
    assert s.startswith("Inertia cancelled 116 % means over-cancellation: the felt mass is -0.533 kg "
                        "(uncompensated 0.274 kg), negative, i.e. the master pushes the hand")
    assert "m_s_ff = 0.875 kg is more than the 0.274 kg the hand felt without compensation" in s
    assert V.compensation_findings({**sim, "apparent_mass_kg": 0.1, "inertia_cancelled": 0.4}, GAINS, {"m_s": 0.7}) == []


def test_over_compensated_friction_is_flagged() -> None:
    sim = {"coulomb_felt_N": -0.2, "coulomb_felt_uncompensated_N": 0.5, "friction_compensation_level": 1.4}
    (s,) = V.compensation_findings(sim, GAINS, {"m_s": 0.7})
    assert "felt friction negative: -0.2 N compensated against 0.5 N uncompensated" in s
    assert "level 1.4 > 1" in s
    assert V.compensation_findings({**sim, "coulomb_felt_N": 0.1}, GAINS, {"m_s": 0.7}) == []


# 6. transparency verdicts ---------------------------------------------------------------------------------------

def test_transparency_classes_and_thresholds() -> None:
    assert V._class(1.0, 10.0) == 0 and V._class(1.01, 5.0) == 1 and V._class(0.5, 10.5) == 1
    assert V._class(3.0, 30.0) == 1 and V._class(3.1, 1.0) == 2 and V._class(1.0, 30.5) == 2
    assert "≤ 1 dB and ≤ 10°" in V.THRESHOLDS_TEXT and "≤ 3 dB and ≤ 30°" in V.THRESHOLDS_TEXT


def _joint(**robot: object):  # type: ignore[no-untyped-def]
    from synth.spec.load import load_problem

    sets = [f"robot.{k}={v}" for k, v in robot.items()]
    return load_problem(PAPER, sets).joints[0]


def test_transparency_verdict_far_and_transparent() -> None:
    from synth.model.twoport import Gains

    far = V.transparency_verdict(_joint(), Gains.from_dict(GAINS))
    assert far["class"] == "far" and far["environment"] == "soft tissue"
    assert far["text"].startswith("far from transparent")
    assert f"{far['rms_db']:.3g} dB / {far['rms_deg']:.3g}° RMS on soft tissue" in far["text"]
    assert "likely cause:" in far["text"] and far["without_cause"][0] < far["rms_db"]
    light = _joint(**{"master.mass": 0.001, "master.damping": 0.001, "slave.mass": 0.001, "slave.damping": 0.001})
    ok = V.transparency_verdict(light, Gains.from_dict({**GAINS, "k": 1e6, "w0": 1e4, "m_s_ff": 0.0}))
    assert ok["class"] == "transparent", ok
    assert ok["text"].startswith("transparent within 1 dB / 10° over 0.1–5 Hz (worst ")


# end to end: solve prints them, the report shows them ----------------------------------------------------------

@pytest.fixture(scope="module")
def solved(tmp_path_factory: pytest.TempPathFactory):  # type: ignore[no-untyped-def]
    out = tmp_path_factory.mktemp("honest")
    done = cli("solve", PAPER, "--no-sensitivity", "--out", out, "--set", "controller.bounds.k=[200, 900]", timeout=300)
    assert done.returncode == 0, done.stderr
    return out, " ".join(done.stdout.split())


def test_solve_and_report_say_it_in_words(solved) -> None:  # type: ignore[no-untyped-def]
    out, stdout = solved
    result = json.loads((out / "result.json").read_text())
    j = result["joints"][0]
    assert j["gains"]["k"] == pytest.approx(900.0, rel=1e-6)
    assert "k = 900 N/m sits on its upper bound (controller.bounds.k = [200, 900]); relaxing it may help" in stdout
    assert "force tracking error RMS" in stdout and "position tracking error RMS" in stdout
    assert "energy growth (1/s): compensated rubber-band" in stdout
    assert "transparency: far from transparent" in stdout
    rep = json.loads((out / "report.json").read_text())["joints"][0]
    assert rep["on_bound"] == {"k": "upper"}
    assert rep["transparency_verdict"]["text"] in stdout
    md = (out / "report.md").read_text()
    assert "Gain on a bound: k = 900 N/m sits on its upper bound" in md
    assert "900 N/m (on its upper bound)" in md
    assert "Thresholds: transparent: RMS error of z_t/z_e ≤ 1 dB and ≤ 10°" in md
    row = next(line for line in md.split("*Experiment: free-space.*")[1].splitlines() if line.startswith("| hand force rms (N)"))
    table = [float(x) for x in row.strip("|").split("|")[1:3]]
    assert f"compensated {table[0]:.3g} N, uncompensated {table[1]:.3g} N" in md
    sim = j["verification"]["simulation"]
    for s in rep["compensation_findings"]:
        assert s in md and " ".join(s.split()) in stdout
    if sim["apparent_mass_kg"] < 0:
        assert any("over-cancellation" in s for s in rep["compensation_findings"])
