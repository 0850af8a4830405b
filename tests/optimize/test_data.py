"""The numbers the optimizer backends share (synth.optimize.data): the constraint grid."""

from __future__ import annotations

import math

import numpy as np
import pytest

from synth.optimize.data import constraint_grid, design_data

from helpers import problem_joints


def test_sampled_constraint_grid_spans_theta_up_to_nyquist() -> None:
    j = problem_joints("davinci_psm")[0]
    data = design_data(j)
    assert data.sampled and data.rate_hz == 1000.0 and data.delay_samples == 0
    theta = constraint_grid(data) / 1000.0
    assert theta.max() == pytest.approx(math.pi, rel=1e-15) and theta.min() < 12.566e-3 / 10
    assert np.sum(theta > 0.99 * math.pi) >= 3
    assert not design_data(problem_joints("paper_example")[0]).sampled
