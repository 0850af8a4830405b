"""The two-port impedances of synth.model.twoport: signs of eqs. 2/4 and the transport delay
(docs/theory.md §1)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from synth.model.twoport import Gains, Plant, TwoPort


# the worked example of docs/theory.md §3 (masses do not enter absolute stability; these are the
# paper_example problem's)
PLANT = Plant(m_m=0.2, b_m=5.0, m_s=0.7, b_s=25.0)
K = 1000.0
W0 = 2 * math.pi * 12
GAINS = Gains(k=K, w0=W0)


# --------------------------------------------------------------------------------------------
# Colgate & Schenkel: with delay tau, 3a needs b_m >= k tau (b > KT/2 for a wall sampled at 1/T)

TAU_1KHZ = 0.5e-3


def test_re_z11_with_delay_is_b_minus_k_sin_over_omega() -> None:
    w = np.logspace(-3, 5, 41)
    plant = Plant(0.2, 0.4, 0.7, 25.0)
    z11 = TwoPort(plant, GAINS, TAU_1KHZ).z(1j * w)[0]
    assert np.allclose(z11.real, 0.4 - K * np.sin(w * TAU_1KHZ) / w, rtol=1e-12, atol=1e-12)


# --------------------------------------------------------------------------------------------
# eq. 2/4 signs: the master is pulled toward the slave, the slave fed the master's signals


def test_coupling_sign_gives_springs_in_series() -> None:
    """Holding a spring k_e through the coupling k, the hand feels k k_e/(k + k_e) at DC."""
    k_e = 300.0
    w = np.array([1e-4])
    z_t = TwoPort(PLANT, GAINS).z_t(1j * w, k_e / (1j * w))
    assert (1j * w * z_t)[0].real == pytest.approx(K * k_e / (K + k_e), rel=1e-6)


def test_slave_feedforward_cancels_the_slave() -> None:
    """m_s_ff = m_s, b_s_ff = b_s and an ideal filter: in free space the hand feels the master only."""
    g = Gains(k=K, w0=1e9, m_s_ff=PLANT.m_s, b_s_ff=PLANT.b_s)
    w = np.logspace(0, 2, 7)
    z_t = TwoPort(PLANT, g).z_t(1j * w, np.zeros_like(w))
    assert np.allclose(z_t, PLANT.m_m * 1j * w + PLANT.b_m, rtol=1e-6)
