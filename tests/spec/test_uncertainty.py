"""robot.uncertainty (synth.spec.uncertainty, docs/problem-format.md): the box of corner plants
and the sentence a bad value gets."""

from __future__ import annotations

import subprocess
import sys

import pytest

from synth.errors import InputError
from synth.model.twoport import plants
from synth.spec.load import load_problem

from helpers import REPO


DAVINCI = REPO / "problems" / "davinci_psm.yaml"


def test_box_includes_default_uncertainty():
    joint = load_problem(DAVINCI).joints[0]
    pairs = sorted({(round(p.b_m, 12), round(p.b_s, 12)) for p in plants(joint)})
    assert pairs == [(0.8, 0.96), (0.8, 1.44), (1.2, 0.96), (1.2, 1.44)]
    assert sorted({round(p.m_m, 12) for p in plants(joint)}) == pytest.approx([0.18, 0.22])
    assert joint.robot.nominal() == pytest.approx((0.2, 1.0, 0.71, 1.2))


def test_zero_uncertainty_is_the_nominal_plant():
    j = load_problem(DAVINCI, overrides=["robot.uncertainty={damping: 0, mass: 0}"]).joints[0]
    assert [(p.m_m, p.b_m, p.m_s, p.b_s) for p in plants(j)] == [(0.2, 1.0, 0.71, 1.2)]


def test_explicit_range_stays_as_written():
    j = load_problem(DAVINCI, overrides=["robot.slave.damping=[1.0, 1.4]"]).joints[0]
    assert sorted({p.b_s for p in plants(j)}) == [1.0, 1.4]
    assert sorted({p.b_m for p in plants(j)}) == pytest.approx([0.8, 1.2])


@pytest.mark.parametrize("value, shown", [("1.5", "1.5"), ("-0.1", "-0.1"), (".nan", "nan"), ("'x'", "'x'"),
                                          ("1", "1")])
def test_bad_uncertainty_is_one_sentence(value, shown):
    with pytest.raises(InputError) as e:
        load_problem(DAVINCI, overrides=[f"robot.uncertainty.damping={value}"])
    assert str(e.value) == f"robot.uncertainty.damping: must be >= 0 and < 1, got {shown}"


def test_bad_uncertainty_exits_2():
    r = subprocess.run([sys.executable, "cli.py", "check", str(DAVINCI), "--set", "robot.uncertainty.mass=2"],
                       cwd=REPO, capture_output=True, text=True)
    assert r.returncode == 2
    assert r.stderr.strip().splitlines()[-1] == "robot.uncertainty.mass: must be >= 0 and < 1, got 2"
    assert "Traceback" not in r.stderr
