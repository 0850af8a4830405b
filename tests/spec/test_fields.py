"""Shared field types (synth.spec.fields): plain names and values quoted in error sentences."""

from __future__ import annotations

from pathlib import Path

import pytest

from synth import files
from synth.errors import InputError
from synth.spec.fields import format_value
from synth.spec.load import load_problem
from synth.spec.scenario import parse_scenario

from helpers import REPO


EXAMPLE_PATH = REPO / "problems" / "paper_example.yaml"


@pytest.mark.parametrize("name, ok", [("../x", False), ("a/b", False), ("a\\b", False), (".", False), ("..", False),
                                      (".x", False), ("", False), (" x", False), ("free-space 2", True),
                                      ("rubber_band", True)])
def test_scenario_and_sweep_names_are_plain(tmp_path: Path, name: str, ok: bool) -> None:
    if ok:
        assert parse_scenario({"name": name}, "scenarios.0").name == name
    else:
        with pytest.raises(InputError, match=r"^scenarios\.0\.name: must be a plain name"):
            parse_scenario({"name": name}, "scenarios.0")
    from synth.spec.sweep import load_sweep

    sweep = tmp_path / "s.yaml"
    sweep.write_text(files.yaml_text({"name": name, "base": str(EXAMPLE_PATH), "method": "paper-rules",
                                      "grid": {"controller.gains.k": [500.0]}}), encoding="utf-8")
    if ok:
        assert load_sweep(sweep).name == name
    else:
        with pytest.raises(InputError, match=r"name: must be a plain name"):
            load_sweep(sweep)


def test_format_value_quotes_at_most_80_characters() -> None:
    assert format_value("x" * 80) == repr("x" * 80)[:79] + "…"
    assert len(format_value("x" * 10**6)) == 80
    assert format_value(list(range(10**6))).endswith("…") and len(format_value(list(range(10**6)))) <= 80
    assert format_value([1.0, 2.0]) == "[1, 2]" and format_value("ab") == "'ab'"
    with pytest.raises(InputError) as info:
        load_problem(EXAMPLE_PATH, ["name=" + "/" * 5000])
    assert len(str(info.value)) < 200
