"""Sweep files (synth.spec.sweep): the grid and samples, the base problem, and the one sentence a
bad sweep file gets."""

from __future__ import annotations

import hashlib
from pathlib import Path

import numpy as np
import pytest
import yaml
from hypothesis import given, settings, strategies as st

from synth.errors import InputError
from synth.files import yaml_text as format_value
from synth.spec.load import load_problem
from synth.spec.sweep import load_sweep, point_key

from helpers import REPO, write_sweep


PSM = REPO / "problems" / "davinci_psm.yaml"


def test_sweep_base_and_grid_read_1e3_as_numbers(tmp_path: Path) -> None:
    text = PSM.read_text(encoding="utf-8")
    assert "gains: {k: 600.0," in text
    base = tmp_path / "base.yaml"
    base.write_text(text.replace("gains: {k: 600.0,", "gains: {k: 1e3,"), encoding="utf-8")
    sweep = tmp_path / "sw.yaml"
    sweep.write_text("name: sw\nbase: base.yaml\nmethod: paper-rules\n"
                     "grid:\n  controller.gains.k: [1e3, 1.5e3]\n", encoding="utf-8")
    sw = load_sweep(sweep)
    assert sw.base_raw["controller"]["gains"]["k"] == 1000.0
    assert [p.inputs["controller.gains.k"] for p in sw.points] == [1000.0, 1500.0]
    assert all(isinstance(p.inputs["controller.gains.k"], float) for p in sw.points)
    assert sw.column_kinds() == {"controller.gains.k": "float"}
    p = load_problem(sw.base_raw, sw.overrides(sw.points[1]))
    assert p.joints[0].controller.gains.k == 1500.0
    assert sw.base_sha256 == hashlib.sha256(base.read_bytes()).hexdigest()


def test_sweep_file_errors_are_sentences(tmp_path: Path) -> None:
    with pytest.raises(InputError, match=r"no such sweep file$"):
        load_sweep(tmp_path / "none.yaml")
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: [\n", encoding="utf-8")
    with pytest.raises(InputError, match=r"bad\.yaml: not valid YAML at line"):
        load_sweep(bad)


PSM3 = REPO / "problems" / "davinci_psm_3dof.yaml"


def input_error(tmp_path: Path, body: dict) -> str:
    with pytest.raises(InputError) as exc:
        load_sweep(write_sweep(tmp_path, body))
    return str(exc.value)


# ------------------------------------------------------------------------------------------
# file format


def test_grid_is_the_product_in_file_order(tmp_path):
    sw = load_sweep(write_sweep(tmp_path, {"grid": {"robot.master.damping": [1.0, 2.0, 4.0],
                                                    "robot.slave.damping": [0.6, 1.2]}}))
    assert len(sw.points) == 6
    assert [p.inputs for p in sw.points[:3]] == [{"robot.master.damping": 1.0, "robot.slave.damping": 0.6},
                                                 {"robot.master.damping": 1.0, "robot.slave.damping": 1.2},
                                                 {"robot.master.damping": 2.0, "robot.slave.damping": 0.6}]
    assert len({p.key for p in sw.points}) == 6
    assert sw.joints == ("davinci_psm",)
    assert sw.overrides(sw.points[5]) == ["robot.master.damping=4.0", "robot.slave.damping=1.2"]


def test_point_key_ignores_order_and_separates_values():
    assert point_key({"a.b": 1.0, "c.d": 2.0}) == point_key({"c.d": 2.0, "a.b": 1.0})
    assert point_key({"a.b": 1.0}) != point_key({"a.b": 1.0000001})


def test_base_is_relative_to_the_sweep_file(tmp_path):
    (tmp_path / "sub").mkdir()
    (tmp_path / "sub" / "p.yaml").write_text(PSM.read_text())
    sw = load_sweep(write_sweep(tmp_path, {"base": "sub/p.yaml", "grid": {"robot.slave.mass": [0.5]}}))
    assert sw.base_path == tmp_path / "sub" / "p.yaml"
    msg = input_error(tmp_path, {"base": "nope.yaml", "grid": {"robot.slave.mass": [0.5]}})
    assert msg.startswith("base: no problem file 'nope.yaml'")


@pytest.mark.parametrize("body, start", [
    ({"grid": {"robot.master.damping": [1.0]}, "colour": 1},
     "colour: unknown key in the top level (allowed: name, description, base, method, simulate, set, grid, samples)"),
    ({"samples": {"n": 2, "ranges": {"robot.slave.mass": {"low": 0.1, "high": 1, "log": True}}}},
     "samples.ranges.robot.slave.mass.log: unknown key in samples.ranges.robot.slave.mass (allowed: low, high, scale)"),
    ({"samples": {"n": 2, "seed": 1, "sead": 2, "ranges": {"robot.slave.mass": [0.1, 1]}}},
     "samples.sead: unknown key in samples (allowed: n, method, seed, ranges)"),
    ({}, "give exactly one of grid"),
    ({"grid": {"robot.slave.mass": [1.0]}, "samples": {"n": 2, "ranges": {"robot.slave.mass": [0.1, 1]}}},
     "give exactly one of grid"),
    ({"grid": {"robot slave.mass": [1.0]}}, "grid: 'robot slave.mass' is not a dotted problem path"),
    ({"grid": {"robot.slave.mass": []}}, "grid.robot.slave.mass: must be [lo, hi]"),
    ({"grid": {"robot.slave.mass": 0.5}}, "grid.robot.slave.mass: must be a list, got 0.5"),
    ({"grid": {"robot.master.dampng": [1.0]}}, "grid.robot.master.dampng: the base problem rejects"),
    ({"grid": {"robt.master.damping": [1.0]}}, "grid.robt.master.damping: the base problem rejects robt.master.damping=1.0 (robt: unknown key"),
    ({"grid": {"robot.master.damping": [-1.0, 1.0]}}, "grid.robot.master.damping: the base problem rejects robot.master.damping=-1.0"),
    ({"grid": {"robot.master.damping": ["soft"]}}, "grid.robot.master.damping: the base problem rejects"),
    ({"grid": {"robot.slave.mass": [1.0, 1.0]}}, "grid: point 1 repeats point 0"),
    ({"grid": {"robot.slave.mass": [1.0]}, "set": {"robot.slave.mass": 2.0}}, "set: robot.slave.mass is also swept"),
    ({"grid": {"robot.slave.mass": [1.0]}, "set": {"controller.gains.kk": 2.0}}, "set.controller.gains.kk: the base problem rejects"),
    ({"grid": {"robot.slave.mass": [1.0]}, "method": "magic"}, "method: must be one of"),
    ({"grid": {"objective": [{"band_hz": [0.1, 5.0]}]}}, "grid: objective would clash with the result column"),
    ({"grid": {"robot.slave.mass": [1.0, None]}}, "grid: robot.slave.mass: null is not a value"),
    ({"grid": {"robot.slave.mass": [1.0, float("nan")]}}, "grid: robot.slave.mass: values must be finite, got nan"),
    ({"samples": {"n": 0, "ranges": {"robot.slave.mass": [0.1, 1]}}}, "samples.n: must be >= 1, got 0"),
    ({"samples": {"n": 3, "ranges": {"robot.slave.mass": [1.0, 0.1]}}}, "samples.ranges.robot.slave.mass: must have low < high, got [1, 0.1]"),
    ({"samples": {"n": 3, "ranges": {"robot.slave.mass": {"low": 0, "high": 1, "scale": "log"}}}},
     "samples.ranges.robot.slave.mass: a log-scale range needs low > 0, got 0"),
    ({"samples": {"n": 3, "ranges": {"robot.slave.mass": [0.1, 0.5, 1]}}},
     "samples.ranges: robot.slave.mass must be [low, high], got [0.1, 0.5, 1]"),
])
def test_bad_sweep_files_name_the_field(tmp_path, body, start):
    msg = input_error(tmp_path, body)
    assert msg.startswith(start), msg
    assert "\n" not in msg


def test_dotted_paths_reach_into_joint_lists(tmp_path):
    sw = load_sweep(write_sweep(tmp_path, {"base": str(PSM3), "grid": {"joints.2.robot.slave.damping": [1.2, 2.4]}}))
    assert sw.joints == ("outer_yaw", "outer_pitch", "insertion")
    msg = input_error(tmp_path, {"base": str(PSM3), "grid": {"joints.7.robot.slave.damping": [1.2]}})
    assert msg.startswith("grid.joints.7.robot.slave.damping: the base problem rejects"), msg
    assert "joints has no item 7" in msg


def test_latin_hypercube_is_seeded_stratified_and_log_scaled(tmp_path):
    body = {"samples": {"n": 8, "method": "lhs", "seed": 3, "ranges": {
        "robot.slave.mass": [0.4, 1.2], "robot.slave.damping": {"low": 0.1, "high": 10.0, "scale": "log"}}}}
    a = load_sweep(write_sweep(tmp_path, body))
    b = load_sweep(write_sweep(tmp_path, body, "again.yaml"))
    assert [p.inputs for p in a.points] == [p.inputs for p in b.points]
    mass = np.array([p.inputs["robot.slave.mass"] for p in a.points])
    damp = np.array([p.inputs["robot.slave.damping"] for p in a.points])
    assert mass.min() >= 0.4 and mass.max() <= 1.2 and damp.min() >= 0.1 and damp.max() <= 10.0
    # one draw in each of the 8 equal strata (linear for mass, logarithmic for damping)
    assert sorted(np.floor((mass - 0.4) / 0.8 * 8).astype(int)) == list(range(8))
    assert sorted(np.floor(np.log(damp / 0.1) / np.log(100.0) * 8).astype(int)) == list(range(8))
    body["samples"]["seed"] = 4
    c = load_sweep(write_sweep(tmp_path, body, "other.yaml"))
    assert [p.inputs for p in c.points] != [p.inputs for p in a.points]
    body["samples"]["method"] = "random"
    d = load_sweep(write_sweep(tmp_path, body, "random.yaml"))
    assert len(d.points) == 8 and [p.inputs for p in d.points] != [p.inputs for p in c.points]


@settings(max_examples=60, deadline=None)
@given(st.one_of(st.floats(allow_nan=False, allow_infinity=False), st.integers(-10**9, 10**9), st.booleans(),
                 st.lists(st.floats(min_value=-1e6, max_value=1e6), max_size=3), st.text(max_size=8)))
def test_values_survive_the_override_text(value):
    assert yaml.safe_load(format_value(value)) == value


def test_shipped_example_is_a_five_by_five_damping_grid():
    sw = load_sweep(REPO / "problems" / "sweep_damping.yaml")
    assert sw.spec.method == "optimize" and not sw.spec.simulate
    assert sw.input_columns == ["robot.master.damping", "robot.slave.damping"] and len(sw.points) == 25
    assert {1.0} <= set(sw.spec.grid["robot.master.damping"]) and 1.2 in sw.spec.grid["robot.slave.damping"]
