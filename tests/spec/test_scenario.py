"""Time-domain scenarios (synth.spec.scenario): names and the sentence a bad scenario gets."""

from __future__ import annotations


import pytest

import synth
from synth.errors import InputError
from synth.sim.run import simulate
from synth.spec.load import load_problem
from synth.spec.scenario import parse_scenario

from helpers import REPO


EXAMPLE_PATH = REPO / "problems" / "paper_example.yaml"


def test_problem_scenario_name_is_checked_on_loading() -> None:
    with pytest.raises(InputError, match=r"^scenarios\.0\.name: must be a plain name .*got '\.\./up'$"):
        load_problem(EXAMPLE_PATH, ["scenarios=[{name: ../up}]"])


def test_scenario_unknown_key_names_the_scenario_path() -> None:
    with pytest.raises(InputError, match=r"^scenarios\.0\.hand\.dampnig: unknown key in scenarios\.0\.hand"):
        parse_scenario({"name": "x", "hand": {"dampnig": 3}}, "scenarios.0")
    with pytest.raises(InputError, match=r"^scenarios\.0\.colour: unknown key in scenarios\.0 \(allowed: "):
        parse_scenario({"name": "x", "colour": 3}, "scenarios.0")


DAVINCI = str(REPO / "problems" / "davinci_psm.yaml")


# ------------------------------------------------------------------------------------------
# inputs


@pytest.mark.parametrize("change, message", [
    ({"hand": {"damping": -1}}, "scenarios.0.hand.damping: must be >= 0, got -1"),
    ({"speed": 3}, "scenarios.0.speed: unknown key"),
    ({"operator": {"motion": "zigzag"}}, "scenarios.0.operator.motion: must be one of sine, ramp"),
    ({"operator": {"motion": "sine", "frequency_hz": 0}}, "scenarios.0.operator.frequency_hz: must be > 0, got 0"),
    ({"operator": {"motion": "sine", "levels": [1]}}, "scenarios.0.operator.levels: unknown key"),
    ({"environment": {"type": "wall"}}, "scenarios.0.environment.type: must be one of spring, contact"),
    ({"environment": {"type": "contact", "position": 0.0}}, "scenarios.0.environment.stiffness: required"),
    ({"environment": 5}, "scenarios.0.environment: must be none or a mapping"),
    ({"nonideal": {"sampling": "yes"}}, "scenarios.0.nonideal.sampling:"),
    ({"duration_s": -2.0}, "scenarios.0.duration_s: must be > 0, got -2"),
    ({"operator": {"motion": "file", "path": "nope.csv"}}, "scenarios.0.operator.path: no such trajectory file"),
])
def test_scenario_errors_name_the_field(change: dict, message: str) -> None:
    raw = load_problem(DAVINCI).model_dump(exclude_none=True)
    raw = {k: v for k, v in raw.items() if k not in ("joints", "source")}
    raw.update(robot=load_problem(DAVINCI).joints[0].robot.model_dump(),
               controller=load_problem(DAVINCI).joints[0].controller.model_dump(exclude_none=True))
    raw["scenarios"] = [{"name": "x", **change}]
    p = load_problem(raw)
    with pytest.raises(InputError) as err:
        simulate(p, None, "x")
    assert str(err.value).startswith(message)
    assert "\n" not in str(err.value)


def test_joint_scenario_errors_name_the_joint() -> None:
    raw = {"name": "two", "environments": [{"stiffness": 100.0}],
           "joints": [{"name": "a", "robot": {"master": {"mass": 0.2, "damping": 5.0}, "slave": {"mass": 0.7, "damping": 25.0}},
                       "controller": {"gains": {"k": 500.0, "w0": 60.0}}},
                      {"name": "b", "robot": {"master": {"mass": 0.2, "damping": 5.0}, "slave": {"mass": 0.7, "damping": 25.0}},
                       "controller": {"gains": {"k": 500.0, "w0": 60.0}},
                       "scenarios": [{"name": "x", "hand": {"mass": -0.1}}]}]}
    p = load_problem(raw)
    with pytest.raises(InputError, match=r"^joints\.1\.scenarios\.0\.hand\.mass: must be >= 0, got -0.1"):
        simulate(p, None, "x", joint="b")
    assert simulate(p, None, "free-space", joint="a").joint == "a"
    with pytest.raises(InputError, match="joint: must be one of a, b"):
        simulate(p, None, None, joint="c")
