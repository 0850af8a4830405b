"""``robot.uncertainty.delay_samples`` reaches the verdicts of ``check`` and ``solve`` and the
optimizer's design (synth.certify.delays, synth.pipeline)."""

from __future__ import annotations

import subprocess
import sys

import pytest

from synth.certify.delays import certify_joint, delayed, extra_delays
from synth.certify.joint import certify_design
from synth.model.twoport import joint_gains, plants
from synth.pipeline import check_joint, solve
from synth.spec.load import load_problem
from helpers import REPO


DAVINCI = REPO / "problems" / "davinci_psm.yaml"
ONE_EXTRA = ["controller.gains.k=200", "controller.gains.w0=30"]   # certified at +1 sample, not at +2


def _joint(*sets: str):
    return load_problem(DAVINCI, overrides=list(sets)).joints[0]


def test_delayed_joint_runs_later():
    j = _joint("robot.uncertainty.delay_samples=2")
    assert extra_delays(j) == 2 and j.controller.delay_samples == 0
    assert delayed(j).controller.delay_samples == 2
    assert delayed(j, 0) is j
    cont = load_problem(REPO / "problems" / "paper_example.yaml").joints[0]
    assert extra_delays(cont) == 0 and delayed(cont) is cont


def test_certify_joint_covers_every_extra_sample():
    box = plants(_joint())
    g = joint_gains(_joint(*ONE_EXTRA))
    ctrl = _joint().controller
    assert [certify_design(box, g, ctrl, n).absolutely_stable for n in range(3)] == [True, True, False]
    v1, _ = certify_joint(_joint(*ONE_EXTRA, "robot.uncertainty.delay_samples=1"), g)
    v2, at = certify_joint(_joint(*ONE_EXTRA, "robot.uncertainty.delay_samples=2"), g)
    assert v1.absolutely_stable and not v2.absolutely_stable
    assert v2.message.startswith("with 2 extra samples of delay (robot.uncertainty.delay_samples): ")
    assert at.controller.delay_samples == 2
    assert not check_joint(_joint(*ONE_EXTRA, "robot.uncertainty.delay_samples=2"), witness=False).absolutely_stable


@pytest.mark.parametrize("delay, code", [(0, 0), (1, 0), (2, 1)])
def test_check_exit_code_follows_delay_samples(delay, code):
    sets = [a for s in [*ONE_EXTRA, f"robot.uncertainty.delay_samples={delay}"] for a in ("--set", s)]
    r = subprocess.run([sys.executable, "cli.py", "check", str(DAVINCI), *sets, "--no-witness"],
                       cwd=REPO, capture_output=True, text=True)
    assert r.returncode == code, r.stderr
    assert ("with 2 extra samples of delay" in r.stdout) == (code == 1)


def test_solve_designs_against_the_extra_delay():
    sets = ["controller.free=[k]", "controller.bounds.k=[20, 1800]"]
    p2 = load_problem(DAVINCI, overrides=[*sets, "robot.uncertainty.delay_samples=2"])
    r2 = solve(p2, simulate=False).joints[0]
    j = p2.joints[0]
    assert r2.verified
    assert [certify_design(plants(j), r2.gains, j.controller, n).absolutely_stable for n in range(3)] == [True] * 3
    p0 = load_problem(DAVINCI, overrides=sets)
    r0 = solve(p0, simulate=False).joints[0]
    assert r0.verified and not certify_design(plants(j), r0.gains, j.controller, 2).absolutely_stable
    assert r2.gains.k < 0.5 * r0.gains.k           # the delay costs stiffness
