"""synth.units, the one SI -> display table."""

from __future__ import annotations

import math

import numpy as np
import pytest

from synth import units


# ------------------------------------------------------------------------------------------
# display units


def test_display_units() -> None:
    assert units.to_display(1000.0, "stiffness") == (10.0, "N/cm")
    assert units.to_display(2 * math.pi * 12, "frequency") == (pytest.approx(12.0), "Hz")
    assert units.to_display(0.02, "position") == (20.0, "mm")
    assert units.to_display(0.005, "time") == (5.0, "ms")
    assert units.percent_of(0.35, 0.7) == pytest.approx(50.0)
    assert units.label("slave position", "position") == "slave position (mm)"
    np.testing.assert_array_equal(units.mm(np.array([0.001, 0.002])), [1.0, 2.0])
    with pytest.raises(ValueError, match="unknown quantity"):
        units.unit("speed")


def test_number_rounds_a_range_element_by_element() -> None:
    from synth.units import number

    assert number([0.44999999999999996, 0.6000000000000001], 6) == "[0.45, 0.6]"   # a damping range ×1.5
    assert number(4000.0, 6) == "4000" and number(1234.5678) == "1235"
    assert number(None) == "—" and number("dahl") == "dahl"
