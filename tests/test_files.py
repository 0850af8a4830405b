"""synth.files, the one implementation of each file operation: reading (bounded, regular files
only, YAML 1.2 numbers, no aliases), atomic writing, hashing, JSON."""

from __future__ import annotations

import hashlib
import json
import math
import os
import time
from pathlib import Path

import numpy as np
import pytest

from synth import files
from synth.errors import InputError
from synth.spec.load import load_problem

from helpers import REPO, cli


# ------------------------------------------------------------------------------------------
# reading


def test_yaml_reads_1e3_as_a_number() -> None:
    assert files.load_yaml("k: 1e3\nw: -2.5E-2\ns: '1e3'\n") == {"k": 1000.0, "w": -0.025, "s": "1e3"}
    assert files.load_yaml(files.yaml_text(1e-05)) == 1e-05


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


EXAMPLE_PATH = REPO / "problems" / "paper_example.yaml"


# ------------------------------------------------------------------------------------------
# 2. bounded input


def test_dev_zero_is_refused_before_reading() -> None:
    t0 = time.perf_counter()
    r = cli("check", "/dev/zero", timeout=30)
    assert time.perf_counter() - t0 < 20          # a read of /dev/zero would never end
    assert r.returncode == 2
    assert r.stderr == "/dev/zero: is not a regular file (a device, FIFO or socket), expected a problem YAML file\n"


def test_fifo_is_refused_without_blocking(tmp_path: Path) -> None:
    fifo = tmp_path / "p.yaml"
    os.mkfifo(fifo)                                # opening it for reading would block forever
    with pytest.raises(InputError, match=r"p\.yaml: is not a regular file \(a device, FIFO or socket\)"):
        load_problem(fifo)


def test_files_over_one_mib_are_refused_with_their_size(tmp_path: Path) -> None:
    text = EXAMPLE_PATH.read_text(encoding="utf-8")
    at_cap = tmp_path / "at.yaml"
    at_cap.write_text(text + "#" * (files.MAX_INPUT_BYTES - len(text.encode()) - 1) + "\n", encoding="utf-8")
    assert at_cap.stat().st_size == files.MAX_INPUT_BYTES
    assert load_problem(at_cap).name == "paper_example"
    big = tmp_path / "big.yaml"
    big.write_text(text + "#" * (files.MAX_INPUT_BYTES - len(text.encode())) + "\n", encoding="utf-8")
    with pytest.raises(InputError, match=r"big\.yaml: is 1048577 bytes, more than the 1 MiB \(1048576 bytes\)"):
        load_problem(big)
    result = tmp_path / "result.json"
    result.write_text("[" + "0," * files.MAX_INPUT_BYTES + "0]", encoding="utf-8")
    with pytest.raises(InputError, match=r"result\.json: is \d+ bytes, more than the 1 MiB"):
        files.read_text_file(result, "a result.json")


def _alias_bomb() -> str:
    """``band_hz: [&a0 [1, ×9], &a1 [*a0 ×9], ..., &a8 [*a7 ×9]]``: 9**9 leaves if expanded."""
    levels = ["&a0 [" + ", ".join(["1"] * 9) + "]"]
    for i in range(1, 9):
        levels.append(f"&a{i} [" + ", ".join([f"*a{i - 1}"] * 9) + "]")
    return "objective:\n  band_hz: [" + ", ".join(levels) + "]\n"


def test_alias_bomb_in_band_hz_exits_2_fast(tmp_path: Path) -> None:
    bomb = _alias_bomb()
    assert len(bomb.encode()) < 700            # a few hundred bytes
    raw = EXAMPLE_PATH.read_text(encoding="utf-8")
    assert "objective: {band_hz: [0.1, 5.0], points: 50}\n" in raw
    path = tmp_path / "bomb.yaml"
    path.write_text(raw.replace("objective: {band_hz: [0.1, 5.0], points: 50}\n", bomb), encoding="utf-8")
    r = cli("check", str(path), timeout=60)
    assert r.returncode == 2 and r.stdout == "" and len(r.stderr) < 1024 and r.stderr.count("\n") == 1
    assert "bomb.yaml: not valid YAML at line" in r.stderr and "aliases (*a0) are not accepted" in r.stderr
    t0 = time.perf_counter()
    with pytest.raises(InputError, match=r"aliases \(\*a0\) are not accepted"):
        load_problem(path)
    assert time.perf_counter() - t0 < 2           # expanding it would take minutes and gigabytes
