"""Loading problems (synth.spec.load): ``--set`` overrides, file-level errors, digests, and what
`check` and `solve` require of a problem (gains stated, a free list, bounds notes)."""

from __future__ import annotations

import hashlib
from pathlib import Path

import pytest

from synth import files
from synth.errors import InputError
from synth.spec.load import bounds_notes, load_problem, problem_digest, require_free_for_solve, require_gains_for_check

from helpers import FIRST, REPO, cli


EXAMPLE_PATH = REPO / "problems" / "paper_example.yaml"


def test_aliases_are_refused_in_set_values_too() -> None:
    with pytest.raises(InputError, match=r"^--set objective\.band_hz: cannot parse value"):
        load_problem(EXAMPLE_PATH, ["objective.band_hz=[&x 1, *x]"])


def test_check_needs_free_k_and_w0_stated(tmp_path: Path) -> None:
    path = tmp_path / "first.yaml"
    path.write_text(FIRST, encoding="utf-8")
    r = cli("check", str(path))
    assert r.returncode == 2
    assert r.stderr == "controller.gains.k: check needs a value (it is free, so solve chooses it; run solve or give k)\n"
    p = load_problem(path, ["controller.gains.k=500"])
    with pytest.raises(InputError, match=r"^controller\.gains\.w0: check needs a value .*give w0\)$"):
        require_gains_for_check(p)
    require_gains_for_check(load_problem(path, ["controller.gains.k=500", "controller.gains.w0=60"]))


def test_solve_without_free_says_what_to_list() -> None:
    raw = files.load_yaml(FIRST)
    del raw["controller"]["free"]
    raw["controller"]["gains"] = {"k": 500.0, "w0": 60.0}
    p = load_problem(raw)
    with pytest.raises(InputError, match=r"^controller\.free: solve needs the gains to choose, "
                                         r"e\.g\. free: \[k, w0, m_s_ff\]$"):
        require_free_for_solve(p, "optimize")
    require_free_for_solve(p, "paper-rules")       # the rule sets m_s_ff; it needs no free list
    import synth

    with pytest.raises(InputError, match=r"^controller\.free: solve needs"):
        synth.solve(p)


def test_check_takes_gains_outside_the_bounds_with_a_note() -> None:
    p = load_problem(EXAMPLE_PATH, ["controller.gains.k=5000"])
    assert p.joints[0].controller.gains.k == 5000.0
    assert bounds_notes(p) == ["controller.gains.k = 5000 lies outside controller.bounds.k [200, 3000] "
                               "(bounds limit solve only; check takes any gains)"]
    assert bounds_notes(load_problem(EXAMPLE_PATH, ["controller.gains.k=3000"])) == []
    r = cli("check", str(EXAMPLE_PATH), "--set", "controller.gains.k=5000")
    assert r.returncode in (0, 1), r.stderr
    assert "note: controller.gains.k = 5000 lies outside controller.bounds.k [200, 3000]" in r.stdout


EXAMPLE = REPO / "problems" / "paper_example.yaml"


def test_overrides_reach_nested_values_and_lists() -> None:
    p = load_problem(EXAMPLE, ["controller.gains.m_s_ff=0.3", "environments.1.stiffness=450",
                               "controller.rate_hz=1000", "objective.band_hz=[0.5, 2]"])
    j = p.joints[0]
    assert j.controller.gains.m_s_ff == 0.3
    assert j.environments[1].stiffness == 450.0
    assert j.controller.tau == 5e-4
    assert j.objective.band_hz == [0.5, 2.0]


def test_scientific_notation_is_a_number() -> None:
    """``1e3`` is a number in YAML 1.2 (PyYAML alone reads it as a string); quoted stays a string."""
    j = load_problem(EXAMPLE, ["controller.gains.k=1e3", "controller.gains.m_s_ff=9.6e-2"]).joints[0]
    assert (j.controller.gains.k, j.controller.gains.m_s_ff) == (1000.0, 0.096)
    with pytest.raises(InputError, match=r"^controller\.gains\.k: must be a number, got '1e3'$"):
        load_problem(EXAMPLE, ["controller.gains.k='1e3'"])


def test_problem_digest_is_sha256_of_the_bytes() -> None:
    assert problem_digest(EXAMPLE) == hashlib.sha256(EXAMPLE.read_bytes()).hexdigest()


@pytest.mark.parametrize("item, message", [
    ("controller.gains.k", r"^--set controller\.gains\.k: must be dotted\.path=value$"),
    ("=3", r"^--set =3: must be dotted\.path=value$"),
    ("controller.gains.k=[1, 2", r"^--set controller\.gains\.k: cannot parse value '\[1, 2'$"),
    ("environments.9.stiffness=3", r"^--set environments\.9\.stiffness: environments has no item 9$"),
    ("name.x=3", r"^--set name\.x: name is not a mapping$"),
    ("controller.gains.m_s_ff=abc", r"^controller\.gains\.m_s_ff: must be a number, got 'abc'$"),
])
def test_bad_override(item: str, message: str) -> None:
    with pytest.raises(InputError, match=message):
        load_problem(EXAMPLE, [item])


def test_file_level_errors(tmp_path: Path) -> None:
    cases = {"empty.yaml": (b"", "is empty"), "list.yaml": (b"- 1\n", "must be a mapping of keys"),
             "nul.yaml": (b"name: a\x00\n", "not a text file"), "latin1.yaml": (b"name: \xe9\n", "not a text file"),
             "tag.yaml": (b"name: !!python/object/apply:os.getcwd []\n", "not valid YAML at line 1")}
    for name, (content, fragment) in cases.items():
        f = tmp_path / name
        f.write_bytes(content)
        with pytest.raises(InputError, match=f"^{f}: {fragment}"):
            load_problem(f)
    with pytest.raises(InputError, match=f"^{tmp_path / 'none.yaml'}: no such file$"):
        load_problem(tmp_path / "none.yaml")
    with pytest.raises(InputError, match=f"^{tmp_path}: is a directory"):
        load_problem(tmp_path)


# --------------------------------------------------------------------------------------------
# regressions found by the interface audit (each was a traceback or a misleading sentence)

THREE = str(REPO / "problems/davinci_psm_3dof.yaml")


def test_set_list_index_on_single_joint_problem_names_the_right_path() -> None:
    with pytest.raises(InputError) as exc:
        load_problem(EXAMPLE, ["joints.0.robot.slave.mass=1"])
    assert "joints is not in the problem, so it has no item 0" in str(exc.value)
    assert "set robot.slave.mass" in str(exc.value)
    assert load_problem(THREE, ["joints.2.robot.slave.mass=1"]).joints[2].robot.slave.mass == 1.0
    assert load_problem(EXAMPLE, "robot.slave.mass=1.5").joints[0].robot.slave.mass == 1.5  # one bare string


def test_set_single_joint_path_on_several_joint_problem() -> None:
    with pytest.raises(InputError) as exc:
        load_problem(THREE, ["robot.slave.mass=1"])
    assert str(exc.value) == ("--set robot.slave.mass: this problem lists its joints under joints:, "
                              "so set joints.N.robot.slave.mass (N from 0 to 2)")


def test_load_problem_rejects_a_non_path() -> None:
    with pytest.raises(InputError, match="must be a YAML file path or a mapping, got int"):
        load_problem(42)  # type: ignore[arg-type]
