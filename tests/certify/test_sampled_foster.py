"""The alias-tuned Foster realisation (synth.certify.sampled_foster) against the exact pulse transfer."""

from __future__ import annotations

import math

import numpy as np
import pytest

from synth.certify.sampled_effective import alias_weight
from synth.certify.sampled_foster import realise_foster
from synth.certify.zoh import alias_sum_transfer, pulse_transfer

M, B, T = 0.3, 1.0, 1e-3


def z_w(term, theta: float, exact: bool = True) -> complex:
    """``Z_w = λ/S`` from the pulse transfer (or from the independent alias sum)."""
    g = complex(pulse_transfer(M, B, term, T, theta)) if exact else alias_sum_transfer(M, B, term, T, theta)
    lam = T * T / (4 * math.sin(theta / 2) ** 2)
    return lam * (-(1 - np.exp(-1j * theta)) / T) / g


@pytest.mark.parametrize("n_alias", [1, 2, 4])
@pytest.mark.parametrize("theta", [0.05, 1.3, 2.9])
def test_realisation_hits_the_target(n_alias: int, theta: float) -> None:
    floor = B / float(alias_weight(theta, n_alias))
    target = complex(1.4 * floor, 3.0 * floor)
    term = realise_foster(M, B, target, T, theta, n_alias)
    assert term is not None
    assert len(term.branches) <= n_alias - 1
    assert abs(z_w(term, theta) - target) <= 1e-7 * abs(target)
    assert abs(z_w(term, theta, exact=False) - target) <= 1e-6 * abs(target)   # the alias sum agrees


def test_below_the_floor_is_refused() -> None:
    theta = 2.9
    floor = B / float(alias_weight(theta, 2))
    assert realise_foster(M, B, complex(0.9 * floor, floor), T, theta, 2) is None
    assert realise_foster(M, B, complex(1.1 * floor, floor), T, theta, 2) is not None
