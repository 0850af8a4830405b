"""The discrete controller (synth.model.controller): its state space is its K entries."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest


from helpers import backward_difference, build


@pytest.mark.parametrize("damper", ["shipped", "backward"])
def test_state_space_agrees_with_k_entries(damper: str) -> None:
    c = build(k=1234.7, w0=87.97, m_m_ff=0.01, b_m_ff=0.2, m_s_ff=0.066, b_s_ff=-1.636, b_c=0.479)
    c = backward_difference(c) if damper == "backward" else c
    for d in (0, 2):
        cd = dataclasses.replace(c, delay_samples=d)
        A, B, C, D = cd.state_space()
        for th in (0.05, 1.0, 3.0):
            h = C @ np.linalg.solve(np.exp(1j * th) * np.eye(A.shape[0]) - A, B) + D
            k11, k12, k21 = cd.k_entries(th)
            ref = np.array([[-k11, k12], [k21, -k11]])
            assert np.max(np.abs(h - ref)) <= 1e-12 * np.max(np.abs(ref))
