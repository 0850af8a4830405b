"""Problem files (synth.spec.problem): what a valid file becomes, and the one sentence a bad one gets."""

from __future__ import annotations

import copy
import math
from pathlib import Path
from typing import Any

import pytest
import yaml

from synth import files
from synth.errors import InputError
from synth.model.twoport import joint_gains, nominal_plant, plants
from synth.spec.load import load_problem
from synth.spec.problem import GAIN_NAMES, default_bounds, gain_bounds

from helpers import FIRST, REPO


# --------------------------------------------------------------------------------------------
# Colgate & Schenkel: with delay tau, 3a needs b_m >= k tau (b > KT/2 for a wall sampled at 1/T)

TAU_1KHZ = 0.5e-3


def test_delay_of_a_1khz_loop_is_half_a_period() -> None:
    p = load_problem(REPO / "problems" / "paper_example.yaml", ["controller.rate_hz=1000"]).joints[0]
    assert p.controller.tau == pytest.approx(TAU_1KHZ, rel=1e-15)
    p = load_problem(REPO / "problems" / "paper_example.yaml", ["controller.rate_hz=1000", "controller.delay_s=0.002"]).joints[0]
    assert p.controller.tau == pytest.approx(0.0025, rel=1e-15)
    assert load_problem(REPO / "problems" / "paper_example.yaml").joints[0].controller.tau == 0.0


def test_w0_not_free_is_required_and_never_invented() -> None:
    raw = files.load_yaml(FIRST)
    raw["controller"]["free"] = ["k", "m_s_ff"]
    with pytest.raises(InputError, match=r"^controller\.gains\.w0: required unless w0 is in controller\.free$"):
        load_problem(raw)


EXAMPLE = REPO / "problems" / "paper_example.yaml"


@pytest.fixture()
def raw() -> dict[str, Any]:
    return yaml.safe_load(EXAMPLE.read_text(encoding="utf-8"))


def _set(d: dict[str, Any], path: str, value: Any) -> dict[str, Any]:
    node: Any = d
    keys = path.split(".")
    for k in keys[:-1]:
        node = node[int(k)] if isinstance(node, list) else node.setdefault(k, {})
    if value is _DELETE:
        del node[keys[-1]]
    else:
        node[keys[-1]] = value
    return d


_DELETE = object()


# --------------------------------------------------------------------------------------------
# valid problems


SHIPPED = sorted(p for p in (REPO / "problems").glob("*.yaml")
                 if "base:" not in p.read_text(encoding="utf-8"))      # sweep files name a base problem


@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: p.name)
def test_shipped_problems_load(path: Path) -> None:
    p = load_problem(path)
    assert p.joints and all(j.environments for j in p.joints)
    assert p.source == str(path)


def test_single_joint_becomes_one_named_joint() -> None:
    p = load_problem(EXAMPLE)
    (j,) = p.joints
    assert j.name == p.name == "paper_example"
    assert not hasattr(p, "robot") and not hasattr(p, "controller")  # moved into the joint
    assert (j.robot.master.mass, j.robot.master.damping, j.robot.slave.mass, j.robot.slave.damping) == (0.2, 5.0, 0.7, 25.0)
    g = joint_gains(j)
    assert g.as_dict() == {"k": 1000.0, "w0": pytest.approx(2 * math.pi * 12), "m_m_ff": 0.0, "b_m_ff": 0.0,
                           "m_s_ff": 0.096, "b_s_ff": 0.0, "b_c": 0.0}  # missing gains are 0
    assert tuple(g.as_dict()) == GAIN_NAMES
    assert [e.stiffness for e in j.environments] == [100.0, 300.0, 1000.0]
    assert j.objective.band_hz == [0.1, 5.0] and j.objective.points == 50
    assert j.controller.tau == 0.0


def test_rate_sets_the_half_period_delay(raw: dict[str, Any]) -> None:
    _set(raw, "controller.rate_hz", 500)
    _set(raw, "controller.delay_s", 2e-3)   # one whole sample at 500 Hz
    assert load_problem(raw).joints[0].controller.tau == pytest.approx(1e-3 + 2e-3, rel=1e-15)


def test_missing_free_w0_is_never_invented(raw: dict[str, Any]) -> None:
    del raw["controller"]["gains"]["w0"]
    j = load_problem(raw).joints[0]            # free, so loading accepts it ...
    with pytest.raises(InputError, match=r"^controller\.gains\.w0: needs a value"):
        joint_gains(j)                         # ... but no stated w0 exists
    assert joint_gains(j, start=True).w0 == pytest.approx(0.5 * (12.566 * 314.16 / 12.566 + 12.566), rel=1e-12)


def test_default_bounds_and_given_bounds(raw: dict[str, Any]) -> None:
    del raw["controller"]["bounds"]
    raw["controller"]["free"] = ["k", "m_s_ff", "b_s_ff", "b_c"]
    j = load_problem(raw).joints[0]
    b = gain_bounds(j)
    assert b == {"k": (10.0, 1e4), "m_s_ff": (0.0, 1.5 * 0.7), "b_s_ff": (-25.0, 25.0), "b_c": (0.0, 50.0)}
    assert default_bounds("w0", j.robot) == pytest.approx((2 * math.pi, 2 * math.pi * 100))
    j2 = load_problem(EXAMPLE).joints[0]
    assert gain_bounds(j2)["k"] == (200.0, 3000.0)


def test_robust_ranges_give_corner_plants(raw: dict[str, Any]) -> None:
    _set(raw, "robot.slave.damping", [20.0, 30.0])
    _set(raw, "robot.master.mass", [0.1, 0.3])
    _set(raw, "robot.uncertainty", {"damping": 0.0, "mass": 0.0})   # only the explicit ranges
    j = load_problem(raw).joints[0]
    assert j.robot.is_robust()
    corners = plants(j)
    assert len(corners) == 4
    assert {(c.m_m, c.b_s) for c in corners} == {(0.1, 20.0), (0.1, 30.0), (0.3, 20.0), (0.3, 30.0)}
    nom = nominal_plant(j)
    assert (nom.m_m, nom.b_m, nom.m_s, nom.b_s) == pytest.approx((0.2, 5.0, 0.7, 25.0))


def test_multi_joint_inherits_shared_sections(raw: dict[str, Any]) -> None:
    robot, controller = raw.pop("robot"), raw.pop("controller")
    raw["joints"] = [{"name": "a", "robot": robot, "controller": controller},
                     {"name": "b", "robot": robot, "controller": controller,
                      "environments": [{"stiffness": 50.0}]}]
    p = load_problem(raw)
    assert [j.name for j in p.joints] == ["a", "b"]
    assert len(p.joints[0].environments) == 3 and p.joints[1].environments[0].stiffness == 50.0
    assert p.joints[0].objective == p.joints[1].objective == p.objective


def test_load_does_not_modify_the_given_mapping(raw: dict[str, Any]) -> None:
    before = copy.deepcopy(raw)
    load_problem(raw, ["controller.gains.k=500"])
    assert raw == before


# --------------------------------------------------------------------------------------------
# bad problems: one sentence naming the field, the value and what is allowed

BAD: list[tuple[str, Any, str]] = [
    ("robot.slave.damping", -3, r"^robot\.slave\.damping: must be >= 0, got -3$"),
    ("robot.master.mass", -0.5, r"^robot\.master\.mass: must be >= 0, got -0\.5$"),
    ("robot.slave.damping", float("nan"), r"^robot\.slave\.damping: must be a finite number, got nan$"),
    ("controller.gains.k", float("inf"), r"^controller\.gains\.k: must be a finite number, got inf$"),
    ("controller.gains.k", "1000", r"^controller\.gains\.k: must be a number, got '1000'$"),
    ("controller.gains.k", True, r"^controller\.gains\.k: must be a number, got True$"),
    ("controller.gains.w0", -5.0, r"^controller\.gains\.w0: must be > 0, got -5$"),
    ("controller.gains.k", 2e7, r"^controller\.gains\.k: must lie in \[-1e\+07, 1e\+07\] SI units \(a plausible gain\), got 20000000$"),
    ("controller.gains.m_s_ff", 1e308, r"^controller\.gains\.m_s_ff: must lie in \[-1e\+07, 1e\+07\] SI units .*got 1e\+308$"),
    ("controller.gains.w0", 2e7, r"^controller\.gains\.w0: must lie in \[0, 1e\+07\] rad/s .*got 20000000$"),
    ("controller.bounds.k", [0, 1e8], r"^controller\.bounds\.k\.1: must lie in \[-1e\+07, 1e\+07\] SI units"),
    ("robot.slave.mass", 1e-12, r"^robot\.slave\.mass: must lie in \[1e-06, 10000\] kg \(a plausible arm mass\), got 1e-12$"),
    ("robot.slave.mass", 1e-6, None),
    ("robot.slave.mass", 1e4, None),
    ("robot.slave.mass", 2e4, r"^robot\.slave\.mass: must lie in \[1e-06, 10000\] kg"),
    ("robot.slave.mass", [1e-12, 1.0], r"^robot\.slave\.mass: must lie in \[1e-06, 10000\] kg .*got 1e-12$"),
    ("robot.slave.damping", 1e6, None),
    ("robot.slave.damping", 2e6, r"^robot\.slave\.damping: must lie in \[0, 1e\+06\] N·s/m"),
    ("robot.slave.dahl_stiffness", 2e9, r"^robot\.slave\.dahl_stiffness: must lie in \[0, 1e\+09\] N/m"),
    ("robot.slave.encoder_resolution", 1.0, None),
    ("robot.slave.encoder_resolution", 2.0, r"^robot\.slave\.encoder_resolution: must lie in \[0, 1\] m"),
    ("environments", [{"stiffness": 1e9}], None),
    ("environments", [{"stiffness": 2e9}], r"^environments\.0\.stiffness: must lie in \[0, 1e\+09\] N/m"),
    ("environments", [{"stiffness": 1.0, "mass": 2e4}], r"^environments\.0\.mass: must lie in \[0, 10000\] kg"),
    ("controller.rate_hz", 10, None),
    ("controller.rate_hz", 5, r"^controller\.rate_hz: must lie in \[10, 100000\] Hz \(a plausible loop rate\), got 5$"),
    ("controller.rate_hz", 2e5, r"^controller\.rate_hz: must lie in \[10, 100000\] Hz"),
    ("controller.delay_s", 2.0, r"^controller\.delay_s: must lie in \[0, 1\] s"),
    ("environments", [{"stiffness": 100.0}] * 20, None),
    ("environments", [{"stiffness": 100.0}] * 21, r"^environments: 21 environments × objective\.points 10000 = 210000 "
                                                   r"frequency points, more than the budget of 200000"),
    ("controller.bounds.k", [3000, 200], r"^controller\.bounds\.k: must be \[lo, hi\] with lo < hi, got \[3000, 200\]$"),
    ("controller.bounds.k", [3000], r"^controller\.bounds\.k: must be \[lo, hi\], got \[3000\]$"),
    ("controller.rate_hz", 0, r"^controller\.rate_hz: must be > 0, got 0$"),
    ("controller.delay_s", -1e-3, r"^controller\.delay_s: must be >= 0, got -0\.001$"),
    ("controller.free", ["k", "k"], r"^controller\.free: lists a gain twice"),
    ("controller.free", ["k", "zeta"], r"^controller\.free\.1: must be one of .*'b_c', got 'zeta'$"),
    ("controller.gains", [1, 2], r"^controller\.gains: must be a mapping, got \[1, 2\]$"),
    ("robot.slave", 5, r"^robot\.slave: must be a mapping, got 5$"),
    ("robot.slave.mass", [1.0, 0.5], r"^robot\.slave\.mass: range must be \[lo, hi\] with lo < hi, got \[1, 0\.5\]$"),
    ("robot.slave.mass", [0.1, 0.5, 1.0], r"^robot\.slave\.mass: must be \[lo, hi\], got \[0\.1, 0\.5, 1\]$"),
    ("robot.slave.mass", ["a", 1.0], r"^robot\.slave\.mass\.0: must be a number, got 'a'$"),
    ("robot.slave.dampnig", 3, r"^robot\.slave\.dampnig: unknown key in robot\.slave \(allowed: mass, damping, coulomb"),
    ("colour", "red", r"^colour: unknown key in the top level \(allowed: name, description, robot"),
    ("environments", [{"stiffness": -100}], r"^environments\.0\.stiffness: must be >= 0, got -100$"),
    ("environments", [{"stiffness": 0}], r"^environments\.0: an environment needs a stiffness, damping or mass > 0"),
    ("environments", [], r"^environments: needs at least one environment"),
    ("environments", {"stiffness": 100}, r"^environments: must be a list, got a mapping$"),
    ("objective.band_hz", [5, 1], r"^objective\.band_hz: must be \[lo, hi\] in Hz with 0 < lo < hi, got \[5, 1\]$"),
    ("objective.points", 1, r"^objective\.points: must be >= 2, got 1$"),
    ("objective.metric", "l2", r"^objective\.metric: must be one of .*got 'l2'$"),
    ("constraints.margin", 1.5, r"^constraints\.margin: must be < 1, got 1\.5$"),
    ("name", "../etc", r"^name: must be a plain name \(letters, digits, '-', '_', ' '\), got '\.\./etc'$"),
    ("name", "..", r"^name: must be a plain name .*got '\.\.'$"),
    ("name", ".hidden", r"^name: must be a plain name .*got '\.hidden'$"),
    ("name", "a\\b", r"^name: must be a plain name .*got 'a\\\\b'$"),
    ("name", "", r"^name: must be a plain name .*got ''$"),
    ("name", "x" * 101, r"^name: must be a plain name of at most 100 characters, got 101 characters$"),
    ("name", "x" * 100, None),
    ("name", "my problem-2_b", None),
    ("name", _DELETE, r"^name: required$"),
    ("robot.slave.damping", _DELETE, r"^robot\.slave\.damping: required$"),
    ("robot", _DELETE, r"^robot: required for a single-joint problem$"),
]


@pytest.mark.parametrize("path, value, message", BAD, ids=[f"{p}={v!r}"[:60] for p, v, _ in BAD])
def test_bad_value_is_one_sentence(raw: dict[str, Any], path: str, value: Any, message: str | None) -> None:
    if path == "environments" and isinstance(value, list) and len(value) >= 20:
        raw["objective"]["points"] = 10000
    if message is None:                     # the inside of a boundary: accepted
        load_problem(_set(raw, path, value))
        return
    with pytest.raises(InputError, match=message) as info:
        load_problem(_set(raw, path, value))
    assert "\n" not in str(info.value)


def test_typo_reports_the_unknown_key_not_the_missing_one(raw: dict[str, Any]) -> None:
    raw["robot"]["slave"] = {"mass": 0.7, "dampnig": 25.0}
    with pytest.raises(InputError, match=r"^robot\.slave\.dampnig: unknown key in robot\.slave \(allowed: .*damping"):
        load_problem(raw)


def test_w0_required_unless_free(raw: dict[str, Any]) -> None:
    del raw["controller"]["gains"]["w0"]
    raw["controller"]["free"] = ["k"]
    with pytest.raises(InputError, match=r"^controller\.gains\.w0: required unless w0 is in controller\.free$"):
        load_problem(raw)


def test_joints_and_robot_together(raw: dict[str, Any]) -> None:
    raw["joints"] = [{"name": "a", "robot": raw["robot"], "controller": raw["controller"]}]
    with pytest.raises(InputError, match="either robot/controller .* or joints:, not both"):
        load_problem(raw)


def test_duplicate_joint_names(raw: dict[str, Any]) -> None:
    robot, controller = raw.pop("robot"), raw.pop("controller")
    raw["joints"] = [{"name": "a", "robot": robot, "controller": controller}] * 2
    with pytest.raises(InputError, match=r"^joints: names must be unique, got \['a', 'a'\]$"):
        load_problem(raw)


def test_bad_joint_value_names_the_joint(raw: dict[str, Any]) -> None:
    robot, controller = raw.pop("robot"), raw.pop("controller")
    controller = {**controller, "gains": {**controller["gains"], "k": 9e7}}
    raw["joints"] = [{"name": "a", "robot": robot, "controller": controller}]
    with pytest.raises(InputError, match=r"^joints\.0\.controller\.gains\.k: must lie in \[-1e\+07, 1e\+07\]"):
        load_problem(raw)


def test_continuous_controller_has_no_delay_and_rejects_a_transport_delay(raw: dict[str, Any]) -> None:
    assert load_problem(raw).joints[0].controller.tau == 0.0          # docs/theory.md §1: D = 1 without rate_hz
    _set(raw, "controller.delay_s", 1e-3)
    with pytest.raises(InputError, match=r"^controller\.delay_s: needs controller\.rate_hz .*got 0\.001$"):
        load_problem(raw)
