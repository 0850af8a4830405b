"""What the user writes, validated: problem files, scenarios and sweep files.

Stage 1 of the pipeline (see docs/architecture.md; the file format is docs/problem-format.md).
Every failure is one :class:`~synth.errors.InputError` sentence naming the field, the value and
what is allowed.

Modules: :mod:`~synth.spec.fields` (the strict field conventions and error sentences),
:mod:`~synth.spec.problem` (the problem schema), :mod:`~synth.spec.load` (reading a problem),
:mod:`~synth.spec.scenario` (time-domain scenarios), :mod:`~synth.spec.sweep` (sweep files).
The names below are imported from their module on first use, so reading a problem does not
build the scenario and sweep schemas (``solve --no-simulate`` needs neither).
"""

from __future__ import annotations

import importlib
from typing import Any

__all__ = ["GAIN_NAMES", "Joint", "Problem", "gain_bounds", "load_problem", "ScenarioSpec", "parse_scenario",
           "Sweep", "load_sweep"]

_HOME = {"GAIN_NAMES": "problem", "Joint": "problem", "Problem": "problem", "gain_bounds": "problem",
         "load_problem": "load", "ScenarioSpec": "scenario", "parse_scenario": "scenario",
         "Sweep": "sweep", "load_sweep": "sweep"}


def __getattr__(name: str) -> Any:
    """One of :data:`__all__`, imported from its module on first use.

    Parameters
    ----------
    name : str

    Returns
    -------
    Any
    """
    if name not in _HOME:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(f"{__name__}.{_HOME[name]}"), name)
    globals()[name] = value
    return value
