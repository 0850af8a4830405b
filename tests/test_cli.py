"""The command line (synth.cli, `python cli.py ...`): exit codes, one-line errors, JSON output,
what a run writes and how it stops.

Every bad input exits 2 with one sentence on stderr naming the field, the value and what is allowed;
`check` exits 0 or 1 by the verdict and prints exactly one JSON document with ``--json``."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

import synth
from synth import files
from synth.cli import main
from synth.model.twoport import Gains, Plant
from synth.spec.load import load_problem

from helpers import FIRST, REPO, assert_passive, cli, heavy_psm
from oracle import char_poly


BAD = Path("tests/bad_inputs")
EXAMPLE = "problems/paper_example.yaml"

# file -> fragments the single stderr line must contain (field path first)
BAD_INPUTS: dict[str, tuple[str, ...]] = {
    "empty.yaml": ("tests/bad_inputs/empty.yaml: is empty", "expected a mapping"),
    "not_a_mapping.yaml": ("tests/bad_inputs/not_a_mapping.yaml: must be a mapping", "got a list"),
    "scalar.yaml": ("tests/bad_inputs/scalar.yaml: must be a mapping", "got a str"),
    "missing_robot.yaml": ("robot: required", "single-joint"),
    "missing_slave_damping.yaml": ("robot.slave.damping: required",),
    "missing_environments.yaml": ("environments: needs at least one environment", "stiffness"),
    "negative_damping.yaml": ("robot.slave.damping: must be >= 0, got -3",),
    "nan_mass.yaml": ("robot.master.mass: must be a finite number, got nan",),
    "inf_stiffness.yaml": ("controller.gains.k: must be a finite number, got inf",),
    "string_number.yaml": ("robot.slave.mass: must be a number, got '0.7'",),
    "unknown_key.yaml": ("robot.slave.dampnig: unknown key in robot.slave", "allowed: mass, damping"),
    "unknown_top_key.yaml": ("objectiv: unknown key in the top level", "objective"),
    "reversed_bounds.yaml": ("controller.bounds.k: must be [lo, hi] with lo < hi, got [3000, 200]",),
    "implausible_gain.yaml": ("controller.gains.m_s_ff: must lie in [-1e+07, 1e+07] SI units", "got 1e+308"),
    "implausible_mass.yaml": ("robot.slave.mass: must lie in [1e-06, 10000] kg", "got 1e-12"),
    "negative_rate.yaml": ("controller.rate_hz: must be > 0, got -1000",),
    "unknown_free_gain.yaml": ("controller.free.1: must be one of", "'m_s_ff'", "got 'zeta'"),
    "name_path_traversal.yaml": ("name: must be a plain name (letters, digits, '-', '_', ' ')", "got '../../etc'"),
    "w0_missing.yaml": ("controller.gains.w0: required", "controller.free"),
    "negative_environment.yaml": ("environments.0.stiffness: must be >= 0, got -100",),
    "points_not_whole.yaml": ("objective.points: must be a whole number, got 2.5",),
    "reversed_robot_range.yaml": ("robot.slave.mass: range must be [lo, hi] with lo < hi, got [1, 0.5]",),
    "duplicate_joint_names.yaml": ("joints: names must be unique", "'insertion'"),
    "bad_syntax.yaml": ("tests/bad_inputs/bad_syntax.yaml: not valid YAML at line 3",),
    "python_tag.yaml": ("tests/bad_inputs/python_tag.yaml: not valid YAML", "python/object/apply:os.system"),
    "binary_garbage.yaml": ("tests/bad_inputs/binary_garbage.yaml: not a text file", "UTF-8"),
}

# extra command lines that must fail the same way
BAD_COMMANDS: dict[str, tuple[tuple[str, ...], tuple[str, ...]]] = {
    "missing_path": (("check", "tests/bad_inputs/no_such_problem.yaml"),
                     ("tests/bad_inputs/no_such_problem.yaml: no such file",)),
    "directory": (("check", "tests/bad_inputs"), ("tests/bad_inputs: is a directory", "problem YAML file")),
    "set_negative": (("check", EXAMPLE, "--set", "controller.gains.k=-3"), ("controller.gains.k: must be >= 0, got -3",)),
    "set_string": (("check", EXAMPLE, "--set", "robot.slave.damping=abc"), ("robot.slave.damping: must be a number, got 'abc'",)),
    "set_nan": (("check", EXAMPLE, "--set", "robot.slave.damping=.nan"), ("robot.slave.damping: must be a finite number, got nan",)),
    "set_no_equals": (("check", EXAMPLE, "--set", "controller.gains.k"), ("--set controller.gains.k: must be dotted.path=value",)),
    "set_bad_yaml": (("check", EXAMPLE, "--set", "controller.gains.k=[1, 2"), ("--set controller.gains.k: cannot parse value",)),
    "set_unknown": (("check", EXAMPLE, "--set", "controller.gains.kk=3"), ("controller.gains.kk: unknown key in controller.gains", "allowed: k, w0")),
    "set_no_item": (("check", EXAMPLE, "--set", "environments.7.stiffness=3"), ("--set environments.7.stiffness: environments has no item 7",)),
    "solve_bad_input": (("solve", "tests/bad_inputs/negative_damping.yaml", "--method", "paper-rules", "--json"),
                        ("robot.slave.damping: must be >= 0, got -3",)),
    "unknown_method": (("solve", EXAMPLE, "--method", "magic"), ("--method", "invalid choice", "'magic'")),
}


def _start(args: tuple[str, ...]) -> subprocess.Popen[str]:
    return subprocess.Popen([sys.executable, "cli.py", *args], cwd=REPO, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)


@pytest.fixture(scope="module")
def bad_runs() -> dict[str, tuple[int, str, str]]:
    """Every bad input and bad command, run concurrently: name -> (exit code, stdout, stderr)."""
    jobs = {name: ("check", str(BAD / name)) for name in BAD_INPUTS}
    jobs |= {name: args for name, (args, _) in BAD_COMMANDS.items()}
    out: dict[str, tuple[int, str, str]] = {}
    names = list(jobs)
    for i in range(0, len(names), 6):                 # a few at a time on a 2-core machine
        procs = {n: _start(jobs[n]) for n in names[i:i + 6]}
        for n, proc in procs.items():
            stdout, stderr = proc.communicate(timeout=120)
            out[n] = (proc.returncode, stdout, stderr)
    return out


def _assert_one_line_error(run: tuple[int, str, str], fragments: tuple[str, ...]) -> None:
    code, stdout, stderr = run
    assert code == 2, (code, stderr)
    assert stdout == ""
    assert "Traceback" not in stderr
    assert stderr.endswith("\n") and stderr.count("\n") == 1, stderr
    for f in fragments:
        assert f in stderr, (f, stderr)
    assert stderr.startswith(fragments[0]) or fragments[0].startswith("--"), stderr


def test_every_bad_input_has_a_case() -> None:
    assert sorted(p.name for p in (REPO / BAD).iterdir()) == sorted(BAD_INPUTS)


@pytest.mark.parametrize("name", sorted(BAD_INPUTS))
def test_bad_input_exits_2_with_one_sentence(bad_runs: dict[str, tuple[int, str, str]], name: str) -> None:
    _assert_one_line_error(bad_runs[name], BAD_INPUTS[name])


@pytest.mark.parametrize("name", sorted(BAD_COMMANDS))
def test_bad_command_exits_2_with_one_sentence(bad_runs: dict[str, tuple[int, str, str]], name: str) -> None:
    _assert_one_line_error(bad_runs[name], BAD_COMMANDS[name][1])


def test_python_tag_is_not_executed(bad_runs: dict[str, tuple[int, str, str]]) -> None:
    code, stdout, stderr = bad_runs["python_tag.yaml"]
    assert "SYNTH-PWNED" not in stdout + stderr                     # os.system would print it


# --------------------------------------------------------------------------------------------
# good runs


def test_check_exit_codes_and_json() -> None:
    ok = cli("check", EXAMPLE, "--json")
    bad = cli("check", EXAMPLE, "--set", "controller.gains.m_s_ff=0.66", "--json", "--no-witness")
    assert (ok.returncode, bad.returncode) == (0, 1), (ok.stderr, bad.stderr)
    for proc, stable in ((ok, True), (bad, False)):
        data = json.loads(proc.stdout)                              # exactly one JSON document
        assert data["problem"] == "paper_example"
        assert data["absolutely_stable"] is stable
        assert data["certificate"] == "exact"
        assert isinstance(data["min_eta"], float) and isinstance(data["worst_frequency_rad_s"], float)
        assert data["joints"][0]["verification"]["absolutely_stable"] is stable
        assert "Traceback" not in proc.stderr
    assert json.loads(bad.stdout)["min_eta"] == pytest.approx(0.98348, abs=1e-4)
    assert json.loads(bad.stdout)["worst_frequency_rad_s"] == pytest.approx(53.2813, rel=1e-4)


def test_check_table_exit_codes() -> None:
    ok = cli("check", EXAMPLE)
    bad = cli("check", EXAMPLE, "--set", "controller.gains.m_s_ff=0.66")        # with the witness search
    assert (ok.returncode, bad.returncode) == (0, 1), bad.stderr
    assert "absolutely stable" in ok.stdout and "3c fails" in bad.stdout
    assert "Traceback" not in ok.stderr + bad.stderr


def test_check_sampled_1khz_binding_3a() -> None:
    proc = cli("check", EXAMPLE, "--set", "controller.rate_hz=1000", "--set", "robot.master.damping=0.4",
               "--json", "--no-witness")
    assert proc.returncode == 1, proc.stderr
    data = json.loads(proc.stdout)
    # the exact sampled criterion (docs/theory.md §2b): Re Z11 = b_m - kT/2 = 0.4 - 0.5 at every θ
    assert data["certificate"] == "exact" and data["binding"] == "3a" and data["absolutely_stable"] is False
    assert data["certificate_class"] == "sampled-data, exact, any passive termination"
    c3a = next(c for c in data["joints"][0]["verification"]["conditions"] if c["name"] == "3a")
    assert c3a["value"] == pytest.approx(0.4 - 1000.0 * 1e-3 / 2, abs=1e-9)
    assert data["joints"][0]["discrete"]["delay_samples"] == 0


def test_solve_paper_rules_json(tmp_path: Path) -> None:
    proc = cli("solve", EXAMPLE, "--method", "paper-rules", "--json", "--out", tmp_path,
               "--no-simulate", "--no-report")
    assert proc.returncode == 0, proc.stderr
    assert "Traceback" not in proc.stderr
    data = json.loads(proc.stdout)                                  # one object, nothing else on stdout
    assert data["problem"] == "paper_example" and data["method"] == "paper-rules"
    (joint,) = data["joints"]
    assert set(joint["gains"]) == {"k", "w0", "m_m_ff", "b_m_ff", "m_s_ff", "b_s_ff", "b_c"}
    assert joint["gains"]["m_s_ff"] == pytest.approx(5.0 * 25.0 / (1.3 * 1000.0), rel=1e-12)
    assert joint["gains"]["k"] == 1000.0 and joint["gains"]["m_m_ff"] == 0.0
    assert isinstance(joint["objective"], float) and joint["objective"] > 0
    assert joint["inertia_cancellation"] == pytest.approx(joint["gains"]["m_s_ff"] / 0.7, rel=1e-12)
    ver = joint["verification"]
    assert ver["absolutely_stable"] is True and ver["certificate"] == "exact"
    # rule (14) leaves η monotone: it rises from its DC limit 1, so that limit is the minimum
    assert ver["min_eta"] == 1.0 and ver["worst_frequency_rad_s"] == 0.0
    assert ver["margin"] == pytest.approx(0.983063, abs=1e-5)
    assert "simulation" in ver
    assert isinstance(data["versions"], dict) and "numpy" in data["versions"]
    written = json.loads((tmp_path / "result.json").read_text(encoding="utf-8"))
    assert written["joints"][0]["gains"] == joint["gains"]


def test_help_is_instant_and_imports_no_numpy() -> None:
    code = ("import sys, contextlib, io\n"
            "import synth.cli\n"
            "buf = io.StringIO()\n"
            "with contextlib.redirect_stdout(buf):\n"
            "    try:\n"
            "        synth.cli.main(['--help'])\n"
            "    except SystemExit as e:\n"
            "        assert e.code == 0\n"
            "assert 'check' in buf.getvalue() and 'solve' in buf.getvalue()\n"
            "print(sorted(m for m in ('numpy', 'scipy', 'pydantic', 'casadi', 'cvxpy', 'matplotlib') if m in sys.modules))\n")
    proc = subprocess.run([sys.executable, "-c", code], cwd=REPO, capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == "[]"
    shim = subprocess.run([sys.executable, "cli.py", "--help"], cwd=REPO, capture_output=True, text=True, timeout=60)
    assert shim.returncode == 0 and "check" in shim.stdout and shim.stderr == ""


# --------------------------------------------------------------------------------------------
# regressions found by the interface audit (each was a traceback or a misleading sentence)

PAPER_EXAMPLE = str(REPO / "problems/paper_example.yaml")


@pytest.mark.parametrize("verb", ["solve", "report"])
def test_unwritable_out_is_one_sentence_exit_2(tmp_path: Path, capsys: pytest.CaptureFixture[str], verb: str) -> None:
    blocker = tmp_path / "a_file"
    blocker.write_text("x")
    if verb == "solve":
        argv = ["solve", PAPER_EXAMPLE, "--method", "paper-rules", "--no-simulate", "--no-report", "--json",
                "--out", str(blocker / "sub")]
    else:
        result = tmp_path / "res"
        assert main(["solve", PAPER_EXAMPLE, "--method", "paper-rules", "--no-simulate", "--no-report", "--json",
                     "--out", str(result)]) == 0
        capsys.readouterr()
        argv = ["report", str(result / "result.json"), "--format", "md", "--out", str(blocker / "sub" / "r.md")]
    assert main(argv) == 2
    out, err = capsys.readouterr()
    assert out == ""
    assert err.count("\n") == 1 and "Traceback" not in err
    assert str(blocker / "sub") in err and "Not a directory" in err


PSM3 = REPO / "problems" / "davinci_psm_3dof.yaml"
EXAMPLE_PATH = REPO / "problems" / "paper_example.yaml"


def _tree(root: Path) -> list[str]:
    return sorted(str(p.relative_to(root)) for p in root.rglob("*"))


# ------------------------------------------------------------------------------------------
# 1. names are single path components


def test_joint_name_traversal_exits_2_and_writes_nothing(tmp_path: Path) -> None:
    before = _tree(tmp_path)
    r = cli("simulate", str(PSM3), "--set", "joints.0.name=../../evil", "--out", str(tmp_path / "OUT"))
    assert r.returncode == 2
    assert r.stderr == "joints.0.name: must be a plain name (letters, digits, '-', '_', ' '), got '../../evil'\n"
    assert _tree(tmp_path) == before == []
    assert not (REPO.parent / "evil").exists()


def test_problem_name_dotdot_exits_2() -> None:
    r = cli("check", str(EXAMPLE_PATH), "--set", "name=..")
    assert (r.returncode, r.stdout) == (2, "")
    assert r.stderr.startswith("name: must be a plain name") and r.stderr.count("\n") == 1


# ------------------------------------------------------------------------------------------
# 3. plausibility and work budgets


def test_implausible_mass_and_gain_exit_2_with_one_sentence(tmp_path: Path) -> None:
    r = cli("simulate", str(EXAMPLE_PATH), "--set", "robot.slave.mass=1e-12", "--out", str(tmp_path))
    assert r.returncode == 2
    assert r.stderr == "robot.slave.mass: must lie in [1e-06, 10000] kg (a plausible arm mass), got 1e-12\n"
    r = cli("check", str(EXAMPLE_PATH), "--set", "controller.gains.m_s_ff=1e308")
    assert r.returncode == 2
    assert r.stderr == ("controller.gains.m_s_ff: must lie in [-1e+07, 1e+07] SI units (a plausible gain), "
                        "got 1e+308\n")


# ------------------------------------------------------------------------------------------
# 4. the first problem just works; check and solve gain rules


def test_first_problem_validates_and_solves(tmp_path: Path) -> None:
    path = tmp_path / "first.yaml"
    path.write_text(FIRST, encoding="utf-8")
    p = load_problem(path)
    assert p.joints[0].controller.gains.w0 is None and not p.joints[0].controller.gains.stated("k")
    r = cli("solve", str(path), "--out", str(tmp_path / "out"), "--no-simulate", "--no-sensitivity", "--no-report", "--json",
             timeout=600)
    assert r.returncode == 0, r.stderr
    import json

    gains = json.loads(r.stdout)["joints"][0]["gains"]
    assert 200 <= gains["k"] <= 2000 and 12.566 <= gains["w0"] <= 314.16 and 0 < gains["m_s_ff"] <= 0.8


DAVINCI = str(REPO / "problems" / "davinci_psm.yaml")


def test_cli_writes_traces_and_figures(tmp_path, capsys) -> None:
    from synth.cli import main

    out = tmp_path / "sim"
    code = main(["simulate", DAVINCI, "--scenario", "free-space", "--out", str(out), "--json",
                 "--set", "controller.gains.m_s_ff=0.3", "--witness"])
    assert code == 0
    data = json.loads(capsys.readouterr().out)
    assert [r["scenario"] for r in data["runs"]] == ["free-space"]
    for name in ("free-space.npz", "free-space.uncompensated.npz", "free-space.png", "free-space.comparison.png",
                 "witness.npz", "witness.png"):
        assert (out / name).is_file(), name
    with np.load(out / "free-space.npz") as z:
        assert z["f_h"].shape == z["t"].shape
    assert data["witness"][0]["absolutely_stable"] is False
    assert main(["simulate", DAVINCI, "--scenario", "nope", "--out", str(out)]) == 2
    assert "--scenario: must be one of" in capsys.readouterr().err


PAPER = REPO / "problems" / "paper_example.yaml"
PSM = REPO / "problems" / "davinci_psm.yaml"
SET = ("result.json", "report.html", "report.md", "report.json")


# ------------------------------------------------------------------------------------------
# one set of outputs; interrupts


def _snapshot(d: Path) -> dict[str, bytes]:
    files = [d / n for n in SET] + sorted((d / "report_figures").glob("*")) + [d / "trace.npz"]
    return {str(p.relative_to(d)): p.read_bytes() for p in files}


def test_solve_replaces_the_set_and_no_report_removes_stale_reports(tmp_path: Path) -> None:
    done = cli("solve", str(PAPER), "--method", "paper-rules", "--no-simulate", "--out", str(tmp_path))
    assert done.returncode == 0, done.stderr
    assert all((tmp_path / n).is_file() for n in SET) and any((tmp_path / "report_figures").glob("*.png"))
    rep = json.loads((tmp_path / "report.json").read_text())
    assert ".tmp-" not in json.dumps(rep)
    (tmp_path / "trace.npz").write_bytes(b"other file")
    done = cli("solve", str(PAPER), "--method", "paper-rules", "--no-simulate", "--no-report", "--out", str(tmp_path))
    assert done.returncode == 0, done.stderr
    assert (tmp_path / "result.json").is_file() and (tmp_path / "trace.npz").read_bytes() == b"other file"
    assert not any((tmp_path / n).exists() for n in ("report.html", "report.md", "report.json", "report_figures"))
    assert not list(tmp_path.glob(".tmp-*"))


def _first_line(p: subprocess.Popen[str], timeout: float) -> str:
    """The first stdout line of ``p`` ('' at EOF); fails the test if none comes within ``timeout`` s."""
    got: list[str] = []
    reader = threading.Thread(target=lambda: got.append(p.stdout.readline() if p.stdout else ""), daemon=True)
    reader.start()
    reader.join(timeout)
    if not got:
        p.kill()
        pytest.fail(f"no output from the solve within {timeout} s")
    return got[0]


@pytest.mark.parametrize("sig, after_s", [(signal.SIGINT, 0.5), (signal.SIGTERM, 1.5)])
def test_interrupted_solve_exits_130_and_keeps_the_previous_set(tmp_path: Path, sig: int, after_s: float) -> None:
    # davinci_psm with 8 environments and 300 band points: its solve lasts ~10 s after its header
    # (the shipped one ~1.7 s: too close to 1.5 s); k = 800 is certified by the paper rules' run
    (tmp_path / "in").mkdir()
    psm = heavy_psm(tmp_path / "in", 8, 300)
    done = cli("solve", str(psm), "--method", "paper-rules", "--no-simulate", "--set", "controller.gains.k=800",
                "--out", str(tmp_path))
    assert done.returncode == 0, done.stderr
    (tmp_path / "trace.npz").write_bytes(b"simulation trace")
    before = _snapshot(tmp_path)
    p = subprocess.Popen([sys.executable, "cli.py", "solve", str(psm), "--out", str(tmp_path)], cwd=REPO,
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                         env={**os.environ, "PYTHONUNBUFFERED": "1"})
    # the header is printed once the problem is loaded and the handlers are in place; the search follows
    header = _first_line(p, timeout=60)
    assert header.startswith("synth solve davinci_psm"), header
    time.sleep(after_s)
    assert p.poll() is None, "the solve finished before it could be interrupted"
    sent = time.monotonic()
    p.send_signal(sig)
    try:
        _, err = p.communicate(timeout=5)
    except subprocess.TimeoutExpired:
        p.kill()
        pytest.fail("the solve did not stop within 5 s of the signal")
    assert time.monotonic() - sent < 5
    assert p.returncode == 130, err
    assert err.strip().splitlines()[-1] == "interrupted" and "Traceback" not in err
    assert _snapshot(tmp_path) == before
    assert not list(tmp_path.glob(".tmp-*"))


PLANT = Plant(m_m=0.2, b_m=5.0, m_s=0.7, b_s=25.0)


# --------------------------------------------------------------------------------------------
# CLI


def test_cli_check_json_prints_witness_and_exits_1() -> None:
    cmd = [sys.executable, "cli.py", "check", "problems/paper_example.yaml",
           "--set", "controller.gains.m_s_ff=0.66", "--json"]
    out = subprocess.run(cmd, cwd=REPO, capture_output=True, text=True, timeout=120)
    assert out.returncode == 1, out.stderr
    d = json.loads(out.stdout)
    w = d["joints"][0]["verification"]["witness"]
    assert_passive(w)
    assert w["growth_rate_1_per_s"] > 0
    g = Gains(k=1000.0, w0=75.39822368615503, m_s_ff=0.66)
    roots = np.roots(char_poly(PLANT, g, w["hand"], w["environment"]).coeffs)
    assert roots.real.max() == pytest.approx(w["growth_rate_1_per_s"], rel=1e-6)
    out = subprocess.run(cmd[:-2] + ["controller.gains.m_s_ff=0.64", "--json"], cwd=REPO,
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert "witness" not in json.loads(out.stdout)["joints"][0]["verification"]
