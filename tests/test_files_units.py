"""One source of truth: synth.files (reading, atomic writing, hashing, JSON) and synth.units."""

from __future__ import annotations

import hashlib
import json
import math
from pathlib import Path

import numpy as np
import pytest

from synth import files, units
from synth.errors import InputError
from synth.spec.load import load_problem
from synth.spec.sweep import load_sweep

ROOT = Path(__file__).resolve().parents[1]
PSM = ROOT / "problems" / "davinci_psm.yaml"


# ------------------------------------------------------------------------------------------
# reading


def test_yaml_reads_1e3_as_a_number() -> None:
    assert files.load_yaml("k: 1e3\nw: -2.5E-2\ns: '1e3'\n") == {"k": 1000.0, "w": -0.025, "s": "1e3"}
    assert files.load_yaml(files.yaml_text(1e-05)) == 1e-05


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


# ------------------------------------------------------------------------------------------
# writing and hashing


def test_atomic_writes_leave_no_temporary_file(tmp_path: Path) -> None:
    path = tmp_path / "sub" / "a.json"
    files.write_json_atomic(path, {"x": 1.5, "y": [1, None]})
    assert json.loads(path.read_text()) == {"x": 1.5, "y": [1, None]}
    assert path.read_text().endswith("\n")
    with pytest.raises(ValueError):
        files.write_json_atomic(path, {"x": math.nan})
    assert json.loads(path.read_text()) == {"x": 1.5, "y": [1, None]}  # the old file is intact
    files.write_bytes_atomic(tmp_path / "b.bin", b"\x00\x01")
    assert (tmp_path / "b.bin").read_bytes() == b"\x00\x01"
    assert sorted(p.name for p in tmp_path.rglob("*") if p.is_file()) == ["a.json", "b.bin"]
    assert (path.stat().st_mode & 0o777) == 0o644


def test_sha256_is_that_of_the_bytes(tmp_path: Path) -> None:
    p = tmp_path / "f"
    p.write_bytes(b"abc" * 1000)
    assert files.sha256(p) == hashlib.sha256(b"abc" * 1000).hexdigest()


def test_versions_names_python_and_packages() -> None:
    v = files.versions(("pydantic", "no-such-package-xyz"))
    assert set(v) == {"python", "platform", "pydantic", "no-such-package-xyz"}
    assert v["no-such-package-xyz"] == "not installed"


def test_jsonable_cleans_numpy_and_non_finite_values() -> None:
    class Rec:
        def to_json(self) -> dict:
            return {"v": np.float64(math.inf)}

    data = {1: np.float32(0.5), "a": np.array([1.0, np.nan]), "b": (np.int64(3), np.bool_(True)),
            "c": Rec(), "d": Path("x/y"), "e": -math.inf, "f": None, "g": "s"}
    out = files.jsonable(data)
    assert out == {"1": 0.5, "a": [1.0, None], "b": [3, True], "c": {"v": None}, "d": "x/y", "e": None,
                   "f": None, "g": "s"}
    assert type(out["b"][0]) is int and type(out["b"][1]) is bool
    json.dumps(out, allow_nan=False)


# ------------------------------------------------------------------------------------------
# display units


def test_display_units() -> None:
    assert units.to_display(1000.0, "stiffness") == (10.0, "N/cm")
    assert units.to_display(2 * math.pi * 12, "frequency") == (pytest.approx(12.0), "Hz")
    assert units.to_display(0.02, "position") == (20.0, "mm")
    assert units.to_display(0.005, "time") == (5.0, "ms")
    assert units.percent_of(0.35, 0.7) == pytest.approx(50.0)
    assert units.label("slave position", "position") == "slave position (mm)"
    np.testing.assert_array_equal(units.mm(np.array([0.001, 0.002])), [1.0, 2.0])
    with pytest.raises(ValueError, match="unknown quantity"):
        units.unit("speed")


def test_simulation_figures_show_positions_in_mm(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    import matplotlib.figure

    from synth.model.twoport import joint_gains
    from synth.sim.figures import experiment_figure, trace_figure
    from synth.sim.run import resolve_scenario, run

    p = load_problem(PSM)
    j = p.joints[0]
    spec = resolve_scenario(p, j, "rubber-band").model_copy(update={"duration_s": 0.05})
    tr = run(j, joint_gains(j), spec)
    saved: list[matplotlib.figure.Figure] = []
    original = matplotlib.figure.Figure.savefig

    def keep(self: matplotlib.figure.Figure, *args: object, **kwargs: object) -> None:
        saved.append(self)
        original(self, *args, **kwargs)

    monkeypatch.setattr(matplotlib.figure.Figure, "savefig", keep)
    experiment_figure("rubber-band", {"compensated": tr, "uncompensated": tr}, tmp_path / "e.png")
    trace_figure(tr, tmp_path / "t.png")
    exp, trace = saved
    assert [ax.get_xlabel() for ax in exp.axes] == ["master position (mm)", "slave position (mm)"]
    np.testing.assert_array_equal(exp.axes[0].lines[0].get_xdata(), units.mm(tr.x_m))
    assert trace.axes[0].get_ylabel() == f"position ({units.unit('position')})" == "position (mm)"
    np.testing.assert_array_equal(trace.axes[0].lines[1].get_ydata(), units.mm(tr.x_m))
