"""Reading a problem (synth.spec.load) builds only the problem's schemas: the scenario and sweep
modules are imported when first used, and ``synth.spec``'s names still resolve."""

from __future__ import annotations

import subprocess
import sys

import pytest

import synth.spec as spec

from helpers import REPO

__all__: list[str] = []


def test_reading_a_problem_does_not_import_the_sweep_or_scenario_schemas() -> None:
    code = ("import sys; from synth.spec.load import load_problem; load_problem('problems/davinci_psm.yaml');"
            "print('synth.spec.sweep' in sys.modules, 'synth.spec.scenario' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], cwd=REPO, capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["False", "False"]


def test_the_package_names_resolve_to_their_modules() -> None:
    from synth.spec.load import load_problem
    from synth.spec.problem import GAIN_NAMES, Joint, Problem, gain_bounds
    from synth.spec.scenario import ScenarioSpec, parse_scenario
    from synth.spec.sweep import Sweep, load_sweep

    expected = {"GAIN_NAMES": GAIN_NAMES, "Joint": Joint, "Problem": Problem, "gain_bounds": gain_bounds,
                "load_problem": load_problem, "ScenarioSpec": ScenarioSpec, "parse_scenario": parse_scenario,
                "Sweep": Sweep, "load_sweep": load_sweep}
    assert set(spec.__all__) == set(expected)
    for name, value in expected.items():
        assert getattr(spec, name) is value


def test_an_unknown_name_is_an_attribute_error() -> None:
    with pytest.raises(AttributeError, match="no attribute 'nothing'"):
        spec.nothing  # noqa: B018
