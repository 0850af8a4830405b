"""The assembled simulation (synth.sim.assemble): the step budget."""

from __future__ import annotations


import pytest

from synth.errors import InputError
from synth.spec.load import load_problem

from helpers import REPO


EXAMPLE_PATH = REPO / "problems" / "paper_example.yaml"


def test_simulation_step_budget_names_the_scenario_duration() -> None:
    from synth.sim.assemble import MAX_STEPS
    from synth import simulate

    stiff = "[{name: stiff, duration_s: 600, environment: {stiffness: 1.0e+9, damping: 1}}]"
    p = load_problem(EXAMPLE_PATH, ["scenarios=" + stiff])
    with pytest.raises(InputError, match=r"^scenarios\.0\.duration_s: 600 s at a plant step of .* steps, more than "
                                         r"the budget of 2e\+07"):
        simulate(p, None, "stiff")
    assert MAX_STEPS == 20_000_000
