"""Running a sweep (synth.sweep.run): local workers against in-process solves, failing points,
interrupt, kill and resume (locally and on a Dask cluster).

Most sweeps use ``method: paper-rules`` (a full solve with its certificate in ~0.1 s); the Dask
tests run a real scheduler and two worker processes on 127.0.0.1."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest
import yaml

from synth.cli import main as cli_main
from synth.errors import InputError
from synth.pipeline import solve_joint
from synth.spec.load import load_problem
from synth.spec.sweep import load_sweep
from synth.sweep.run import run_sweep

from helpers import REPO, write_sweep


PSM = REPO / "problems" / "davinci_psm.yaml"
PSM3 = REPO / "problems" / "davinci_psm_3dof.yaml"
GAINS = ["k", "w0", "m_m_ff", "b_m_ff", "m_s_ff", "b_s_ff", "b_c"]


# ------------------------------------------------------------------------------------------
# running locally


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
    same_set = changed["set"]
    changed["set"] = {"controller.gains.k": 900.0}
    other = tmp_path / "changed.yaml"
    other.write_text(yaml.safe_dump(changed))
    with pytest.raises(InputError, match=r"^--resume: the saved results in .* different set"):
        run_sweep(load_sweep(other), tmp_path, workers=0, resume=True)
    # an extended grid resumes: old points kept, new ones solved, points no longer swept dropped
    changed["set"] = same_set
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
    assert time.monotonic() - t < 25     # --scheduler-timeout 2 was honoured: the default 30 s was not waited for (no hang)
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("--scheduler: cannot connect to a Dask scheduler at 'tcp://127.0.0.1:1' within 2 s")
    assert cli_main(["sweep", str(grid_sweep), "--scheduler-timeout", "0"]) == 2
    assert capsys.readouterr().err.startswith("--scheduler-timeout: must be a number of seconds > 0, got 0")
    assert (tmp_path / "sw.parquet").is_file()  # a failed connection leaves earlier results alone


# ------------------------------------------------------------------------------------------
# kill and resume: a real process, SIGKILL


def _big_sweep(tmp_path: Path) -> Path:
    # with the simulation (~0.3 s a point): paper-rules points alone (a few ms) finish before the kill
    return write_sweep(tmp_path, {"name": "big", "simulate": True,
                                  "grid": {"robot.master.damping": [1.0 + 0.25 * i for i in range(6)],
                                           "robot.slave.damping": [1.2, 2.4, 3.6, 4.8]}}, "big.yaml")


def _kill_when_parts(cmd: list[str], parts: Path, n: int, sig: int = signal.SIGKILL, group: bool = True,
                     timeout: float = 40.0) -> tuple[int, str]:
    """Run ``cmd`` in its own process group; once ``n`` part files exist send ``sig`` to the group
    (or to the sweep process alone).

    Returns the exit code and stderr of the sweep process.
    """
    proc = subprocess.Popen(cmd, cwd=REPO, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, start_new_session=True)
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
            # a warm-started row (synth.optimize.warm.beat_with: the neighbour's design refined after the cold
            # search) is better than the cold solve of its point, and certified (above)
            assert df["objective"].iloc[i] < ref.objective
            continue
        assert df["objective"].iloc[i] == pytest.approx(ref.objective, rel=1e-9)
        assert df["m_s_ff"].iloc[i] == pytest.approx(ref.gains.m_s_ff, rel=1e-6)
    # the 1.2 row's design scores worse than the cold answer at 4.8 N·s/m: the cold answer is the row
    assert not df["warm_start"].iloc[0] and not df["warm_start"].iloc[1]
    assert refs[0].objective == pytest.approx(1.9899, rel=1e-3)
    assert refs[1].objective == pytest.approx(1.4785, rel=1e-3)
    # more slave damping admits more inertia cancellation: none at 1.2 N·s/m (the sampled loop's
    # k <= (2/T) b_m b_s/(b_m + b_s) at the least-damped corner, 0.8 and 0.96 N·s/m, is 873 N/m and the
    # optimizer sits on it, leaving no room), 8.6 % of m_s at 4.8 N·s/m
    assert df["k"].iloc[0] == pytest.approx(2000 * 0.8 * 0.96 / 1.76, rel=1e-3)
    assert df["inertia_cancellation"].iloc[0] == pytest.approx(0.0, abs=1e-6)
    assert 0.08 < df["inertia_cancellation"].iloc[1] < 0.092
    assert df["t_point_s"].iloc[0] > 0


def test_dask_worker_killed_mid_sweep_loses_no_finished_point(tmp_path):
    import distributed

    sweep_file = write_sweep(tmp_path, {"name": "big", "simulate": True, "grid": {   # ~0.3 s a point, see _big_sweep
        "robot.master.damping": [1.0 + 0.1 * i for i in range(12)], "robot.slave.damping": [1.2, 2.4, 3.6, 4.8, 6.0]}},
        "big.yaml")
    out = tmp_path / "out"
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                                  dashboard_address=None, silence_logs=50) as c:
        proc = subprocess.Popen([sys.executable, "cli.py", "sweep", str(sweep_file), "--scheduler", c.scheduler_address,
                                 "--out", str(out), "--json"], cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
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


def test_sweep_in_process_honours_sigterm_and_keeps_finished_rows(tmp_path: Path) -> None:
    values = [round(1.0 + 0.05 * i, 3) for i in range(40)]
    sw = write_sweep(tmp_path, {"simulate": False, "grid": {"robot.master.damping": values, "robot.slave.damping": [1.2, 2.4]}})
    out = tmp_path / "out"
    p = subprocess.Popen([sys.executable, "cli.py", "sweep", str(sw), "--workers", "0", "--out", str(out)], cwd=REPO,
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and p.poll() is None and len(list((out / "sw.parts").glob("part-*.parquet"))) < 2:
        time.sleep(0.05)
    assert p.poll() is None, "the sweep finished before it could be interrupted"
    sent = time.monotonic()
    p.send_signal(signal.SIGTERM)
    try:
        _, err = p.communicate(timeout=5)
    except subprocess.TimeoutExpired:
        p.kill()
        pytest.fail("the sweep did not stop within 5 s of SIGTERM")
    assert time.monotonic() - sent < 5
    assert p.returncode == 130, err
    assert "Traceback" not in err and err.strip().splitlines()[-1] == "interrupted"
    saved = pd.read_parquet(out / "sw.parquet")
    assert 2 <= saved["point_key"].nunique() < 80
    assert set(saved["status"]) <= {"optimal", "not_verified", "optimal_inaccurate"}
