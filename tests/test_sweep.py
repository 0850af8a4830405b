"""Sweeps: the file format, local and Dask execution, failing points, kill-and-resume, plots.

Most sweeps use ``method: paper-rules`` (a full solve with its certificate in ~0.1 s); the Dask
tests run a real scheduler and two worker processes on 127.0.0.1.
"""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st

from synth.cli import main as cli_main
from synth.pipeline import solve_joint
from synth.errors import InputError
from synth.spec.load import load_problem
from synth.sweep.figures import summary_figures
from synth.sweep.run import run_sweep
from synth.sweep.worker import solve_point
from synth.files import yaml_text as format_value
from synth.spec.sweep import load_sweep, point_key

ROOT = Path(__file__).resolve().parents[1]
PSM = ROOT / "problems" / "davinci_psm.yaml"
PSM3 = ROOT / "problems" / "davinci_psm_3dof.yaml"
GAINS = ["k", "w0", "m_m_ff", "b_m_ff", "m_s_ff", "b_s_ff", "b_c"]


def write_sweep(tmp_path: Path, body: dict, name: str = "sw.yaml") -> Path:
    data = {"name": "sw", "base": str(PSM), "method": "paper-rules", **body}
    path = tmp_path / name
    path.write_text(yaml.safe_dump(data, sort_keys=False), encoding="utf-8")
    return path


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


# ------------------------------------------------------------------------------------------
# running locally


@pytest.fixture(scope="module")
def grid_sweep(tmp_path_factory):
    """3 × 2 paper-rules grid with one point whose problem is invalid and some without a design."""
    d = tmp_path_factory.mktemp("grid")
    return write_sweep(d, {"set": {"controller.gains.k": 1000.0},     # the file states 600 N/m
                           "grid": {"robot.master.damping": [2.0, 0.5, -1.0], "robot.slave.damping": [1.2, 2.4]}})


def test_local_workers_match_an_in_process_solve_and_keep_failures(grid_sweep, tmp_path):
    sw = load_sweep(grid_sweep)
    out = run_sweep(sw, tmp_path, workers=2)
    df = out.frame
    assert out.computed == 6 and out.reused == 0 and not out.interrupted
    assert list(df["point"]) == list(range(6)) and df["point_key"].is_unique
    assert (tmp_path / "sw.parquet").is_file() and not (tmp_path / "sw.parts").exists()
    on_disk = pd.read_parquet(tmp_path / "sw.parquet")
    assert list(on_disk.columns[:5]) == ["point", "point_key", "joint", "robot.master.damping", "robot.slave.damping"]
    for c in [*GAINS, "objective", "inertia_cancellation", "absolutely_stable", "min_eta", "status", "error",
              "t_point_s", "t_solve_s", "worker", "run_id", "finished_at"]:
        assert c in on_disk.columns, c
    # point 0 (b_m = 2, b_s = 1.2) equals a direct solve of the same overrides
    problem = load_problem(PSM, ["controller.gains.k=1000.0", "robot.master.damping=2.0", "robot.slave.damping=1.2"])
    ref = solve_joint(problem, problem.joints[0], "paper-rules", False)
    row = df.iloc[0]
    assert row["status"] == "optimal" and bool(row["absolutely_stable"])
    for g in GAINS:
        assert row[g] == pytest.approx(getattr(ref.gains, g), rel=1e-12, abs=1e-15)
    assert row["objective"] == pytest.approx(ref.objective, rel=1e-12)
    assert row["inertia_cancellation"] == pytest.approx(ref.gains.m_s_ff / 0.71, rel=1e-12)
    # b_m = 0.5 at 1 kHz: the least-damped corner of the default ±20 % box has b_m = 0.4 < kT/2 = 0.5, so the
    # paper rule's design (k = 1000 N/m) fails 3a and is rejected by the checker
    light = df[df["robot.master.damping"] == 0.5]
    assert set(light["status"]) == {"not_verified"}
    assert light["min_eta"].max() < 1 and light["k"].isna().all()
    assert all(e.startswith("3a fails as ω → 0: Re z11 = -0.1 N·s/m < 0") for e in light["error"])
    bad = df[df["robot.master.damping"] == -1.0]
    assert set(bad["status"]) == {"input_error"}
    assert set(bad["error"]) == {"robot.master.damping: must be >= 0, got -1"}
    # long-lived workers: six points on at most two processes
    assert df["worker"].nunique() <= 2


def test_interrupt_then_resume_recomputes_nothing_finished(grid_sweep, tmp_path):
    sw = load_sweep(grid_sweep)

    def stop_after_three(done, total, failed):
        if done >= 3:
            raise KeyboardInterrupt

    first = run_sweep(sw, tmp_path, workers=0, progress=stop_after_three)
    assert first.interrupted and first.computed == 3 and len(first.frame) == 3
    saved = pd.read_parquet(tmp_path / "sw.parquet")
    assert len(saved) == 3
    second = run_sweep(sw, tmp_path, workers=0, resume=True)
    assert second.computed == 3 and second.reused == 3
    df = second.frame
    assert list(df["point"]) == list(range(6)) and df["point_key"].is_unique
    kept = df[df["point_key"].isin(saved["point_key"])]
    assert set(kept["run_id"]) == set(saved["run_id"])
    assert list(kept["finished_at"]) == list(saved["finished_at"])
    assert (df["run_id"] != saved["run_id"].iloc[0]).sum() == 3
    third = run_sweep(sw, tmp_path, workers=0, resume=True)
    assert third.computed == 0 and third.reused == 6 and len(third.frame) == 6


def test_resume_refuses_results_of_a_different_sweep(grid_sweep, tmp_path):
    run_sweep(load_sweep(grid_sweep), tmp_path, workers=0)
    changed = yaml.safe_load(grid_sweep.read_text())
    changed["set"] = {"controller.gains.k": 900.0}
    other = tmp_path / "changed.yaml"
    other.write_text(yaml.safe_dump(changed))
    with pytest.raises(InputError, match=r"^--resume: the saved results in .* different set"):
        run_sweep(load_sweep(other), tmp_path, workers=0, resume=True)
    # an extended grid resumes: old points kept, new ones solved, points no longer swept dropped
    changed.pop("set")
    changed["grid"]["robot.master.damping"] = [2.0, 4.0]
    other.write_text(yaml.safe_dump(changed))
    out = run_sweep(load_sweep(other), tmp_path, workers=0, resume=True)
    assert (out.reused, out.computed, out.dropped, len(out.frame)) == (2, 2, 4, 4)


def test_one_sweep_at_a_time_writes_a_folder(grid_sweep, tmp_path):
    from synth.sweep.store import Store

    held = Store(tmp_path, "sw", "other-run")
    held.lock()
    try:
        with pytest.raises(InputError, match=r"^--out: another sweep is writing sw in "):
            run_sweep(load_sweep(grid_sweep), tmp_path, workers=0)
    finally:
        held.unlock()
    assert len(run_sweep(load_sweep(grid_sweep), tmp_path, workers=0).frame) == 6


def test_mixed_and_structured_inputs_are_stored_as_yaml_text(tmp_path):
    # k = 800 N/m: the base's k = 1000 N/m fails 3c at the least-damped corner of the default uncertainty box
    # ((2/T)·0.8·0.96/1.76 = 873 N/m), and this test needs designs to score
    sw = load_sweep(write_sweep(tmp_path, {"set": {"controller.gains.k": 800.0},
                                           "grid": {"robot.slave.mass": [0.71, [0.6, 0.8]], "objective.points": [20, 40]}}))
    assert sw.column_kinds() == {"robot.slave.mass": "yaml", "objective.points": "int"}
    df = run_sweep(sw, tmp_path, workers=0).frame
    assert list(df["robot.slave.mass"]) == ["0.71", "0.71", "[0.6, 0.8]", "[0.6, 0.8]"]
    assert list(df["objective.points"]) == [20, 40, 20, 40]
    assert set(df["status"]) == {"optimal"}
    # the box [0.6, 0.8] is scored over its corners, not at the nominal 0.71: another objective
    assert df["objective"].iloc[2] != pytest.approx(df["objective"].iloc[0], rel=1e-6)


def test_multi_joint_base_gives_one_row_per_point_and_joint(tmp_path):
    # insertion at k = 800 N/m: its k = 1000 N/m fails 3c at the least-damped corner of the default box (limit 873 N/m)
    sw = load_sweep(write_sweep(tmp_path, {"base": str(PSM3), "set": {"joints.2.controller.gains.k": 800.0},
                                           "grid": {"joints.0.robot.slave.damping": [2.5, 5.0]}}))
    df = run_sweep(sw, tmp_path, workers=0).frame
    assert len(df) == 6 and set(df["status"]) == {"optimal"}
    assert list(df["joint"]) == ["outer_yaw", "outer_pitch", "insertion"] * 2
    assert list(df["joints.0.robot.slave.damping"]) == [2.5] * 3 + [5.0] * 3
    yaw = df[df["joint"] == "outer_yaw"]["m_s_ff"].to_numpy()
    ins = df[df["joint"] == "insertion"]["m_s_ff"].to_numpy()
    assert yaw[1] == pytest.approx(2 * yaw[0], rel=1e-9)  # rule (14): m_s_ff ∝ b_s for the swept joint
    assert ins[0] == ins[1]                              # the others are untouched


def test_solve_point_turns_exceptions_into_rows(monkeypatch):
    rows = solve_point({"base": {"name": "x"}, "overrides": [], "method": "paper-rules", "simulate": False,
                        "joints": ["x"]})
    assert rows[0]["status"] == "input_error" and rows[0]["error"].startswith("needs robot and controller")
    assert math.isnan(rows[0]["k"]) and rows[0]["absolutely_stable"] is None

    def boom(*args, **kwargs):
        raise ZeroDivisionError("float division by zero")

    import synth.pipeline

    monkeypatch.setattr(synth.pipeline, "solve_joint", boom)
    raw = yaml.safe_load(PSM3.read_text())
    rows = solve_point({"base": raw, "overrides": [], "method": "paper-rules", "simulate": False, "joints": []})
    assert [r["joint"] for r in rows] == ["outer_yaw", "outer_pitch", "insertion"]
    assert {r["status"] for r in rows} == {"error"}
    assert rows[0]["error"] == "ZeroDivisionError: float division by zero"


def test_summary_figures_for_grid_line_and_samples(grid_sweep, tmp_path):
    df = run_sweep(load_sweep(grid_sweep), tmp_path / "g", workers=0).frame
    paths = summary_figures(df, tmp_path / "figs", name="g")
    assert [p.name for p in paths] == ["g_inertia_cancellation.png", "g_objective.png", "g_gains.png"]
    for p in paths:
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and p.stat().st_size > 5000
    one = df[df["robot.slave.damping"] == 1.2].drop(columns="robot.slave.damping")
    assert len(summary_figures(one, tmp_path / "figs", name="one")) == 3
    scattered = df.assign(**{"robot.slave.damping": df["robot.slave.damping"] + np.arange(len(df)) * 0.01})
    assert len(summary_figures(scattered, tmp_path / "figs", name="scatter")) == 3
    assert summary_figures(df[["point", "status"]], tmp_path / "figs") == []


# ------------------------------------------------------------------------------------------
# command line


def test_cli_json_and_exit_codes(grid_sweep, tmp_path, capsys, monkeypatch):
    code = cli_main(["sweep", str(grid_sweep), "--workers", "0", "--out", str(tmp_path), "--json"])
    out = capsys.readouterr()
    assert code == 0
    info = json.loads(out.out)
    assert info["points"] == 6 and info["rows"] == 6 and info["complete"]
    assert info["by_status"] == {"optimal": 2, "not_verified": 2, "input_error": 2}
    assert info["joints"]["davinci_psm"]["verified"] == 2
    assert info["joints"]["davinci_psm"]["best_inertia_cancellation_at"] == {"robot.master.damping": 2.0,
                                                                             "robot.slave.damping": 2.4}
    assert [Path(p).name for p in info["figures"]] == ["sw_inertia_cancellation.png", "sw_objective.png", "sw_gains.png"]
    bad = write_sweep(tmp_path, {"grid": {"robot.slave.dampng": [1.0]}}, "bad.yaml")
    assert cli_main(["sweep", str(bad)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("grid.robot.slave.dampng: ")
    assert cli_main(["sweep", str(PSM)]) == 2
    assert capsys.readouterr().err.startswith("base: required; ")
    assert cli_main(["sweep", str(grid_sweep), "--workers", "2", "--scheduler", "tcp://127.0.0.1:1"]) == 2
    assert capsys.readouterr().err.startswith("--workers: not used with --scheduler")
    t = time.monotonic()
    assert cli_main(["sweep", str(grid_sweep), "--scheduler", "tcp://127.0.0.1:1", "--out", str(tmp_path),
                     "--scheduler-timeout", "2"]) == 2
    assert time.monotonic() - t < 6
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("--scheduler: cannot connect to a Dask scheduler at 'tcp://127.0.0.1:1' within 2 s")
    assert cli_main(["sweep", str(grid_sweep), "--scheduler-timeout", "0"]) == 2
    assert capsys.readouterr().err.startswith("--scheduler-timeout: must be a number of seconds > 0, got 0")
    assert (tmp_path / "sw.parquet").is_file()  # a failed connection leaves earlier results alone


def test_shipped_example_is_a_five_by_five_damping_grid():
    sw = load_sweep(ROOT / "problems" / "sweep_damping.yaml")
    assert sw.spec.method == "optimize" and not sw.spec.simulate
    assert sw.input_columns == ["robot.master.damping", "robot.slave.damping"] and len(sw.points) == 25
    assert {1.0} <= set(sw.spec.grid["robot.master.damping"]) and 1.2 in sw.spec.grid["robot.slave.damping"]


# ------------------------------------------------------------------------------------------
# kill and resume: a real process, SIGKILL


def _big_sweep(tmp_path: Path) -> Path:
    return write_sweep(tmp_path, {"name": "big", "grid": {"robot.master.damping": [1.0 + 0.25 * i for i in range(6)],
                                                          "robot.slave.damping": [1.2, 2.4, 3.6, 4.8]}}, "big.yaml")


def _kill_when_parts(cmd: list[str], parts: Path, n: int, sig: int = signal.SIGKILL, group: bool = True,
                     timeout: float = 40.0) -> tuple[int, str]:
    """Run ``cmd`` in its own process group; once ``n`` part files exist send ``sig`` to the group
    (or to the sweep process alone).

    Returns the exit code and stderr of the sweep process.
    """
    proc = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, start_new_session=True)
    t0 = time.monotonic()
    try:
        while time.monotonic() - t0 < timeout:
            if parts.exists() and len(list(parts.glob("part-*.parquet"))) >= n:
                break
            if proc.poll() is not None:
                pytest.fail(f"sweep ended before it was killed: {proc.stderr.read().decode()[-2000:]}")
            time.sleep(0.01)
        else:
            pytest.fail("no part files appeared")
        (os.killpg if group else os.kill)(proc.pid, sig)
        _, err = proc.communicate(timeout=30)
        return proc.returncode, err.decode()
    finally:
        try:
            os.killpg(proc.pid, signal.SIGKILL)  # whatever is left of the group (workers, forkserver)
        except ProcessLookupError:
            pass
        proc.wait()


def test_ctrl_c_saves_finished_points_and_exits_130(tmp_path):
    sweep_file = _big_sweep(tmp_path)
    out = tmp_path / "out"
    code, err = _kill_when_parts([sys.executable, "cli.py", "sweep", str(sweep_file), "--workers", "2", "--out", str(out)],
                                 out / "big.parts", 2, sig=signal.SIGINT)
    assert code == 130
    assert "run again with --resume to finish" in err and "Traceback" not in err
    saved = pd.read_parquet(out / "big.parquet")  # compacted on the way out
    assert 2 <= len(saved) < 24 and saved["point_key"].is_unique
    assert not list((out / "big.parts").glob("part-*.parquet"))


def _check_resumed(sweep_file: Path, out: Path, outcome, before: pd.DataFrame) -> None:
    df = outcome.frame
    assert len(df) == 24 and df["point_key"].is_unique and list(df["point"]) == list(range(24))
    assert 0 < len(before) < 24
    assert outcome.reused == before["point_key"].nunique() and outcome.computed == 24 - outcome.reused
    kept = df.set_index("point_key").loc[before["point_key"]]
    assert list(kept["run_id"]) == list(before["run_id"]) and list(kept["finished_at"]) == list(before["finished_at"])
    assert (~df["point_key"].isin(before["point_key"]) & df["run_id"].isin(before["run_id"])).sum() == 0
    assert pd.read_parquet(out / "big.parquet")["point_key"].is_unique


def _running(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except (FileNotFoundError, ProcessLookupError):
        return False
    return state not in ("Z", "X")


def test_sigkill_then_resume_local(tmp_path):
    sweep_file = _big_sweep(tmp_path)
    out = tmp_path / "out"
    # kill -9 of the sweep process alone, as a user or a batch system would
    code, _ = _kill_when_parts([sys.executable, "cli.py", "sweep", str(sweep_file), "--workers", "2", "--out", str(out)],
                               out / "big.parts", 3, group=False)
    assert code == -signal.SIGKILL
    assert not (out / "big.parquet").exists()  # nothing compacted: the kill left only part files
    before = pd.concat([pd.read_parquet(p) for p in sorted((out / "big.parts").glob("part-*.parquet"))])
    workers = {int(w.rsplit(":", 1)[1]) for w in before["worker"]}
    deadline = time.monotonic() + 10
    while any(_running(pid) for pid in workers) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not any(_running(pid) for pid in workers), "worker processes outlived the killed sweep"
    outcome = run_sweep(load_sweep(sweep_file), out, workers=2, resume=True)
    _check_resumed(sweep_file, out, outcome, before)


# ------------------------------------------------------------------------------------------
# a real Dask cluster on loopback


@pytest.fixture(scope="module")
def cluster():
    import distributed  # a declared test dependency: missing is a failure, not a skip

    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                                  dashboard_address=None, silence_logs=40) as c:
        yield c


def test_dask_gives_the_local_results_and_failure_rows(cluster, grid_sweep, tmp_path):
    sw = load_sweep(grid_sweep)
    local = run_sweep(sw, tmp_path / "local", workers=0).frame
    out = run_sweep(sw, tmp_path / "dask", scheduler=cluster.scheduler_address)
    df = out.frame
    assert out.where.startswith("Dask scheduler tcp://127.0.0.1:") and out.computed == 6
    cols = ["point", "point_key", "joint", "robot.master.damping", "robot.slave.damping", *GAINS, "objective",
            "inertia_cancellation", "absolutely_stable", "min_eta", "status", "error"]
    pd.testing.assert_frame_equal(df[cols], local[cols])
    assert set(df["status"]) == {"optimal", "not_verified", "input_error"}
    pids = set(df["worker"])
    assert 1 <= len(pids) <= 2 and os.getpid() not in {int(w.rsplit(":", 1)[1]) for w in pids}


def test_dask_sigkill_then_resume(cluster, tmp_path):
    sweep_file = _big_sweep(tmp_path)
    out = tmp_path / "out"
    _kill_when_parts([sys.executable, "cli.py", "sweep", str(sweep_file), "--scheduler", cluster.scheduler_address,
                      "--out", str(out)], out / "big.parts", 3)
    before = pd.concat([pd.read_parquet(p) for p in sorted((out / "big.parts").glob("part-*.parquet"))])
    code = cli_main(["sweep", str(sweep_file), "--scheduler", cluster.scheduler_address, "--out", str(out),
                     "--resume", "--json"])
    assert code == 0
    df = pd.read_parquet(out / "big.parquet")
    assert len(df) == 24 and df["point_key"].is_unique
    kept = df.set_index("point_key").loc[before["point_key"]]
    assert list(kept["run_id"]) == list(before["run_id"])
    assert df["run_id"].nunique() == 2


# ------------------------------------------------------------------------------------------
# the optimizer, once it exists


def test_small_optimize_sweep(tmp_path):
    sw = load_sweep(write_sweep(tmp_path, {"method": "optimize", "grid": {"robot.slave.damping": [1.2, 4.8]}}))
    df = run_sweep(sw, tmp_path, workers=0).frame
    assert list(df["status"]) == ["optimal", "optimal"] and df["absolutely_stable"].all()
    # each row is what the optimizer gives for that point (objectives 1.9899 and 1.4785 under the exact
    # sampled criterion at every corner of the default uncertainty box; nominal, it allowed 1.6579 and 1.2116,
    # and the half-period-delay model 1.6328 and 1.2044)
    refs = []
    for i, b_s in enumerate((1.2, 4.8)):
        problem = load_problem(PSM, [f"robot.slave.damping={b_s}"])
        ref = solve_joint(problem, problem.joints[0], "optimize", False)
        refs.append(ref)
        if df["warm_start"].iloc[i]:
            # a warm-started row (synth.optimize.search: the neighbour's design and the best coarse-screen point,
            # refined on the full search's shared sample) equals the cold solve of its point within 1e-6, or is
            # better and certified (above); before that refinement the 4.8 N·s/m row, warm from the 1.2 N·s/m
            # design, measured 1.4798 against the cold 1.4785
            assert (df["objective"].iloc[i] == pytest.approx(ref.objective, rel=1e-6)
                    or df["objective"].iloc[i] < ref.objective)
            continue
        assert df["objective"].iloc[i] == pytest.approx(ref.objective, rel=1e-9)
        assert df["m_s_ff"].iloc[i] == pytest.approx(ref.gains.m_s_ff, rel=1e-6)
    assert not df["warm_start"].iloc[0] and df["warm_start"].iloc[1]   # the 4.8 row is answered warm, within 1e-6
    assert refs[0].objective == pytest.approx(1.9899, rel=1e-3)
    assert refs[1].objective == pytest.approx(1.4785, rel=1e-3)
    # more slave damping admits more inertia cancellation: none at 1.2 N·s/m (the sampled loop's
    # k <= (2/T) b_m b_s/(b_m + b_s) at the least-damped corner, 0.8 and 0.96 N·s/m, is 873 N/m and the
    # optimizer sits on it, leaving no room), 8.6 % of m_s at 4.8 N·s/m
    assert df["k"].iloc[0] == pytest.approx(2000 * 0.8 * 0.96 / 1.76, rel=1e-3)
    assert df["inertia_cancellation"].iloc[0] == pytest.approx(0.0, abs=1e-6)
    assert 0.08 < df["inertia_cancellation"].iloc[1] < 0.092
    assert df["t_point_s"].iloc[0] > 0

# --------------------------------------------------------------------------------------------
# regressions found by the interface audit (each was a traceback or a misleading sentence)

@pytest.mark.parametrize("address", ["notanaddress", "tcp://localhost", "foo://bar:1"])
def test_malformed_scheduler_address_is_refused_at_once(address: str) -> None:
    from synth.sweep.executors import _Dask

    with pytest.raises(InputError, match=r"--scheduler: not a Dask scheduler address"):
        _Dask(address)

# ------------------------------------------------------------------------------------------
# speed: warm starts, per-point time, scheduler time-outs, a worker killed mid-sweep


def test_neighbours_pick_the_nearest_verified_point_in_normalised_inputs(tmp_path):
    from synth.sweep.warm import Neighbours

    sw = load_sweep(write_sweep(tmp_path, {"grid": {"robot.master.damping": [0.5, 1.0, 8.0],
                                                    "robot.slave.damping": [1.0, 1.1]}}))
    near = Neighbours(sw)
    assert near.scales["robot.master.damping"][0] and not near.scales["robot.slave.damping"][0]  # 16x: log; 1.1x: linear
    g = dict(zip(GAINS, [1000.0, 75.0, 0.0, 0.0, 0.01, 0.0, 0.0]))
    p = {tuple(pt.inputs.values()): pt for pt in sw.points}
    near.add(p[(0.5, 1.0)], [{"joint": "davinci_psm", "status": "optimal", **g}])
    near.add(p[(8.0, 1.1)], [{"joint": "davinci_psm", "status": "optimal", **{**g, "k": 500.0}}])
    near.add(p[(1.0, 1.1)], [{"joint": "davinci_psm", "status": "not_verified", **{**g, "k": 1.0}}])  # no design: no start
    # (1, 1.0): log distance to 0.5 is 1/4 of the span, to 8 is 3/4; slave damping differs by a whole span
    assert near.starts(p[(1.0, 1.0)], ["davinci_psm"]) == {"davinci_psm": g}
    assert near.starts(p[(1.0, 1.1)], ["davinci_psm"])["davinci_psm"]["k"] == 500.0   # 0.75 against 1.03
    assert near.starts(p[(8.0, 1.0)], ["davinci_psm"])["davinci_psm"]["k"] == 1000.0  # a tie: the lower point index
    assert near.starts(p[(1.0, 1.0)], ["other"]) == {}


def test_rows_carry_time_and_warm_start_and_the_summary_its_share(grid_sweep, tmp_path, capsys):
    code = cli_main(["sweep", str(grid_sweep), "--workers", "0", "--out", str(tmp_path), "--json"])
    assert code == 0
    info = json.loads(capsys.readouterr().out)
    df = pd.read_parquet(tmp_path / "sw.parquet")
    assert df["warm_start"].dtype == bool and not df["warm_start"].any()   # paper-rules: never warm
    assert (df["time_s"] > 0).all() and (df["time_s"] >= df["t_point_s"] - 1e-9).all()
    assert info["warm_share"] == 0.0 and info["points_per_s"] > 0


def test_warm_starts_reach_the_solver_from_the_nearest_finished_point(tmp_path, monkeypatch):
    """The plumbing with a stand-in solver that takes ``start``: each point after the first gets
    its neighbour's gains, and the row says when the solver used them."""
    import synth.pipeline
    import synth.sweep.worker as worker
    from synth.model.twoport import Gains

    seen = []
    real = synth.pipeline.solve_joint

    def solve_joint_with_start(problem, joint, method, simulate=True, cache=None, start: Gains | None = None):
        r = real(problem, joint, "paper-rules", simulate, cache=cache)
        seen.append(start)
        return type(r)(**{**r.__dict__, "solver": {**r.solver, "warm_start": start is not None}})

    monkeypatch.setattr(synth.pipeline, "solve_joint", solve_joint_with_start)
    monkeypatch.setattr(worker._LOCAL, "warm_ok", None, raising=False)
    sw = load_sweep(write_sweep(tmp_path, {"method": "optimize", "grid": {"robot.slave.damping": [2.4, 4.8, 9.6]}}))
    out = run_sweep(sw, tmp_path, workers=0)
    df = out.frame
    assert seen[0] is None and seen[1] is not None and seen[2] is not None
    assert seen[1].m_s_ff == pytest.approx(df["m_s_ff"].iloc[0]) and seen[2].m_s_ff == pytest.approx(df["m_s_ff"].iloc[1])
    assert list(df["warm_start"]) == [False, True, True] and out.warm_share == pytest.approx(2 / 3)
    monkeypatch.setattr(worker._LOCAL, "warm_ok", None, raising=False)


def test_warm_started_rows_equal_cold_solves(tmp_path):
    from synth.sweep.worker import warm_start_supported

    if not warm_start_supported():
        pytest.skip("synth.pipeline.solve_joint takes no warm start yet (needs the optimizer's hook)")
    sw = load_sweep(write_sweep(tmp_path, {"method": "optimize", "grid": {"robot.slave.damping": [1.2, 1.5, 2.4]}}))
    df = run_sweep(sw, tmp_path, workers=0).frame
    assert df["warm_start"].any()
    for i, b_s in enumerate((1.2, 1.5, 2.4)):
        problem = load_problem(PSM, [f"robot.slave.damping={b_s}"])
        ref = solve_joint(problem, problem.joints[0], "optimize", False)
        row = df.iloc[i]
        assert row["status"] == ref.status.value
        if row["status"] in ("optimal", "optimal_inaccurate"):
            assert bool(row["absolutely_stable"])
            assert row["objective"] <= ref.objective * (1 + 1e-6)
            if not row["warm_start"]:
                assert row["objective"] == pytest.approx(ref.objective, rel=1e-6)


def test_unreachable_scheduler_fails_within_its_timeout(grid_sweep, tmp_path):
    t = time.monotonic()
    r = subprocess.run([sys.executable, "cli.py", "sweep", str(grid_sweep), "--scheduler", "tcp://127.0.0.1:1",
                        "--scheduler-timeout", "2", "--out", str(tmp_path)], cwd=ROOT, capture_output=True, text=True,
                       timeout=60)
    assert r.returncode == 2 and time.monotonic() - t < 5 + 5   # ~2 s plus the interpreter's start
    err = r.stderr.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("--scheduler: cannot connect to a Dask scheduler at 'tcp://127.0.0.1:1'")


def test_scheduler_without_workers_fails_within_its_timeout(grid_sweep, tmp_path, capsys):
    import distributed

    with distributed.LocalCluster(n_workers=0, processes=True, host="127.0.0.1", dashboard_address=None,
                                  silence_logs=40) as c:
        t = time.monotonic()
        code = cli_main(["sweep", str(grid_sweep), "--scheduler", c.scheduler_address, "--scheduler-timeout", "2",
                         "--out", str(tmp_path)])
        took = time.monotonic() - t
    assert code == 2 and 2 <= took < 2 + 4
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"--scheduler: the Dask scheduler at '{c.scheduler_address}' has no workers after 2 s "
                   "(start some with `dask worker ADDRESS`, or raise --scheduler-timeout)"]
    assert not (tmp_path / "sw.parquet").exists()


def test_dask_worker_killed_mid_sweep_loses_no_finished_point(tmp_path):
    import distributed

    sweep_file = write_sweep(tmp_path, {"name": "big", "grid": {
        "robot.master.damping": [1.0 + 0.1 * i for i in range(12)], "robot.slave.damping": [1.2, 2.4, 3.6, 4.8, 6.0]}},
        "big.yaml")
    out = tmp_path / "out"
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                                  dashboard_address=None, silence_logs=50) as c:
        proc = subprocess.Popen([sys.executable, "cli.py", "sweep", str(sweep_file), "--scheduler", c.scheduler_address,
                                 "--out", str(out), "--json"], cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
        parts, t0, before = out / "big.parts", time.monotonic(), None
        # generous hang guards: under the default uncertainty box a point costs seconds, not 0.1 s, and the
        # machine may be loaded; the kill itself still waits for the third finished part file
        while time.monotonic() - t0 < 300 and proc.poll() is None:
            files = sorted(parts.glob("part-*.parquet")) if parts.exists() else []
            if len(files) >= 3:
                before = pd.concat([pd.read_parquet(p) for p in files])
                break
            time.sleep(0.01)
        assert before is not None, "no part files appeared before the sweep ended"
        victim = int(before["worker"].iloc[-1].rsplit(":", 1)[1])
        os.kill(victim, signal.SIGKILL)   # a Dask worker process (its nanny starts another)
        proc.communicate(timeout=900)
        assert proc.returncode in (0, 1), proc.returncode
        code = cli_main(["sweep", str(sweep_file), "--scheduler", c.scheduler_address, "--out", str(out),
                         "--resume", "--json"])
    assert code == 0
    df = pd.read_parquet(out / "big.parquet")
    assert len(df) == 60 and df["point_key"].is_unique and not (df["status"] == "lost").any()
    kept = df.set_index("point_key").loc[before["point_key"]]
    assert list(kept["run_id"]) == list(before["run_id"]) and list(kept["finished_at"]) == list(before["finished_at"])
    assert list(kept["m_s_ff"].fillna(-1)) == list(before["m_s_ff"].fillna(-1))
