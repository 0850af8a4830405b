"""The stacked exact ZOH loop (synth.certify.zoh_batch) and the balanced exponential behind it (zoh_plant)."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import scipy.linalg

from synth.certify.sampled_random import random_pairs
from synth.certify.zoh import Branch, Termination, closed_loop_matrix, common_mode, continuous_arms, spectral_radius
from synth.certify.zoh_batch import batch_spectral_radius
from synth.certify.zoh_plant import expm
from synth.model.controller import DiscreteController

PLANT = (0.06, 0.44, 0.84, 0.41)        # m_m, b_m, m_s, b_s


def _ctrl(rate: float = 7741.8, delay: int = 3) -> DiscreteController:
    g = SimpleNamespace(k=197.0, w0=132.1, m_m_ff=5.3e-5, b_m_ff=1.6e-3, m_s_ff=5.2e-3, b_s_ff=6.0e-3, b_c=0.204)
    return DiscreteController.build(g, rate, delay)


# a stiff, nearly lossless pair: 8.6 kg on 8.4e9 N/m hung on a 0.06 kg arm (K/m ≈ 1.4e11 1/s²)
STIFF = (Termination(0.0, 0.171, 0.0, (Branch(2.9e-4, 4207.5), Branch(8.557, 8.415e9))),
         Termination(0.0, 0.0434, 1.11e7, (Branch(2.309, 5.23e6),)))


def test_batch_radius_equals_one_at_a_time() -> None:
    c = _ctrl()
    pairs = random_pairs(PLANT[0], PLANT[2], c.period, 60, np.random.default_rng(5)) + [STIFF]
    batch = batch_spectral_radius(c, *PLANT, pairs)
    single = np.array([spectral_radius(c, *PLANT, h, e) for h, e in pairs])
    assert np.all(np.isfinite(batch)) and batch.shape == (61,)
    np.testing.assert_allclose(batch, single, rtol=1e-12, atol=0)


def test_balanced_expm_matches_scipy_on_a_stiff_arm() -> None:
    A, B, _ = continuous_arms(*PLANT, *STIFF)
    n = A.shape[0]
    M = np.zeros((n + 2, n + 2))
    M[:n, :n], M[:n, n:] = A, B
    M *= _ctrl().period
    ref = scipy.linalg.expm(M)
    assert np.max(np.abs(expm(M) - ref)) <= 1e-11 * np.max(np.abs(ref))


def test_stiff_lossless_pair_is_not_reported_unstable() -> None:
    """Measured before balancing: radius 1 + 3.2e-9 from round-off; scipy's expm gives 1 - 1.3e-10."""
    c = _ctrl()
    r = spectral_radius(c, *PLANT, *STIFF)
    assert 1 - 1e-6 < r <= 1 + 1e-12


def test_free_common_mode_is_exactly_one() -> None:
    c = _ctrl()
    h = Termination(0.0, 0.002, 0.0, (Branch(6.47, 6.7e10, 0.005), Branch(1.26e-3, 1.36e5)))
    e = Termination(7.1e-4, 0.0, 0.0, (Branch(2.08e-3, 2.21e7), Branch(1.0e-4, 7.5e5)))
    v = common_mode(c, h, e)
    Phi = closed_loop_matrix(c, *PLANT, h, e)
    assert v is not None and np.max(np.abs(Phi @ v - v)) <= 1e-12 * np.max(np.abs(v))
    assert common_mode(c, Termination(stiffness=1.0), e) is None          # a ground spring pins it
    assert spectral_radius(c, *PLANT, h, e) == 1.0
    assert batch_spectral_radius(c, *PLANT, [(h, e)])[0] == 1.0
    assert math.isclose(max(abs(np.linalg.eigvals(Phi))), 1.0, abs_tol=1e-6)
