"""synth.console.delay_model_note: solve names the old delay model only where it allows much more."""

from __future__ import annotations

import pytest

from synth.console import MUCH_LESS, delay_model_note


def _cmp(sampled: float, model: float) -> dict[str, object]:
    ratio = model / sampled if sampled > 0 else None
    return {"m_s_ff_sampled_kg": sampled, "m_s_ff_delay_model_kg": model, "ratio": ratio, "message": "the line"}


@pytest.mark.parametrize(("sampled", "model", "printed"), [
    (0.11, 0.11, False),                       # the two models agree: nothing to say
    (0.1, 0.1 * MUCH_LESS * (1 - 1e-6), False),
    (0.1, 0.1 * MUCH_LESS * (1 + 1e-6), True),
    (0.0066, 0.0398, True),                    # the dVRK case: 6× over the exact limit
    (0.0, 0.02, True),                         # the sampled loop allows none
    (0.0, 0.0, False),
])
def test_note_only_where_the_exact_limit_is_much_lower(sampled: float, model: float, printed: bool) -> None:
    assert (delay_model_note(_cmp(sampled, model)) == "the line") is printed
    assert delay_model_note(None) is None
