"""Random passive terminations: a search oracle for the sampled certificate's tests.

:func:`random_search_radius` draws pairs of passive hand and environment terminations
(:func:`random_termination`, resonances often tuned near the first aliases of the loop rate) and
returns the largest spectral radius of the exact ZOH closed loop, all pairs evaluated together by
stacked eigenvalue calls (:func:`synth.certify.zoh_batch.batch_spectral_radius`, equal to
:func:`synth.certify.zoh.spectral_radius` to round-off).  A design the certificate of docs/theory.md §2b
accepts must never exceed 1 here; the witness construction is :mod:`synth.certify.sampled_witness`.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from synth.certify.zoh import Branch, Termination
from synth.certify.zoh_batch import batch_spectral_radius

__all__ = ["random_termination", "random_pairs", "random_search_radius"]


def _lu(rng: np.random.Generator, lo: float, hi: float) -> float:
    return float(math.exp(rng.uniform(math.log(lo), math.log(hi))))


def random_termination(rng: np.random.Generator, m_arm: float, period: float) -> Termination:
    """A random passive termination: log-uniform ground spring / mass / damper, 0–2 branches.

    Half the resonances (of the ground spring with the arm, and of the branches) are placed within
    ±20 % of the first aliases ``θ/T`` or ``(2π - θ)/T`` of a random ``θ ∈ (0, π)``.

    Parameters
    ----------
    rng : numpy.random.Generator
    m_arm : float
        The arm's mass, kg (tunes the ground-spring resonance).
    period : float
        ``T``, s.
    """
    th = rng.uniform(0.01, math.pi)
    aliases = (th / period, (2 * math.pi - th) / period, (2 * math.pi + th) / period)

    def near() -> float:
        return aliases[int(rng.integers(0, 3))] * rng.uniform(0.8, 1.2)

    mass = _lu(rng, 1e-4, 10.0) if rng.random() < 0.4 else 0.0
    damping = _lu(rng, 1e-3, 1e3) if rng.random() < 0.4 else 0.0
    if rng.random() < 0.4:
        stiffness = (m_arm + mass) * near() ** 2
    elif rng.random() < 0.7:
        stiffness = _lu(rng, 1.0, 1e8)
    else:
        stiffness = 0.0
    br = []
    for _ in range(int(rng.integers(0, 3))):
        mb = _lu(rng, 1e-4, 10.0)
        wr = near() if rng.random() < 0.5 else _lu(rng, 1.0, 10.0 / period)
        br.append(Branch(mb, mb * wr * wr, _lu(rng, 1e-4, 10.0) if rng.random() < 0.3 else 0.0))
    return Termination(mass, damping, stiffness, tuple(br))


def random_pairs(m_m: float, m_s: float, period: float, n: int,
                 rng: np.random.Generator) -> list[tuple[Termination, Termination]]:
    """``n`` random ``(hand, environment)`` pairs of :func:`random_termination`.

    Parameters
    ----------
    m_m, m_s : float
        Arm masses, kg.
    period : float
        ``T``, s.
    n : int
        Pairs drawn.
    rng : numpy.random.Generator
    """
    return [(random_termination(rng, m_m, period), random_termination(rng, m_s, period)) for _ in range(n)]


def random_search_radius(ctrl: Any, m_m: float, b_m: float, m_s: float, b_s: float, n: int,
                         rng: np.random.Generator) -> float:
    """The largest spectral radius of the exact closed loop over ``n`` random passive termination pairs.

    Parameters
    ----------
    ctrl : DiscreteController
    m_m, b_m, m_s, b_s : float
        Arm masses (kg) and viscous dampings (N·s/m).
    n : int
        Pairs drawn (:func:`random_termination`).
    rng : numpy.random.Generator
    """
    if n <= 0:
        return 0.0
    r = batch_spectral_radius(ctrl, m_m, b_m, m_s, b_s, random_pairs(m_m, m_s, ctrl.period, n, rng))
    return float(np.max(r))
