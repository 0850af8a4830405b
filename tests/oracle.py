"""The tests' independent reference: the model and criteria of docs/theory.md, written out again.

What the tests compare synth against.  Everything here is written from the formulas of
docs/theory.md with numpy, scipy and the standard library only:

* :func:`z_entries` — the continuous two-port ``Z(s)`` of the position-exchange pair (§1):
  plant, coupling ``C(s) = k/s + b_c``, the feed-forward through the filters
  ``F1 = w0/(s + w0)``, ``F2 = F1²`` and an optional transport delay ``exp(-sτ)``;
* :func:`quad_form` / :func:`min_quad_form` — Llewellyn's 3c as the quadratic form
  ``Q = a² - 2a Re p - (Im p)²`` (§2), and :func:`worked_example_boundary`, the largest stable
  ``m_s_ff`` of the §3 worked example found by root-finding on its minimum;
* :func:`char_poly` — the characteristic polynomial of the continuous pair closed by a passive
  hand and environment (mass-damper-springs), whose roots are the closed-loop poles.

It must never import synth's model, certify or optimize code (``tests/test_architecture.py``
checks): a bug there must not be able to make its own reference agree with it.  Plants and gains
are taken duck-typed — any object with the attributes ``m_m, b_m, m_s, b_s`` and
``k, w0, m_m_ff, b_m_ff, m_s_ff, b_s_ff, b_c`` — so the tests may pass synth's plain records.
"""

from __future__ import annotations

import math
from functools import cache
from types import SimpleNamespace
from typing import Any

import numpy as np
from scipy.optimize import brentq, minimize_scalar

__all__ = ["WORKED_PLANT", "WORKED_GAINS", "z_entries", "quad_form", "min_quad_form", "worked_example_boundary",
           "char_poly"]

WORKED_PLANT = SimpleNamespace(m_m=0.2, b_m=5.0, m_s=0.7, b_s=25.0)
"""The worked example of docs/theory.md §3 (the paper_example problem's plant)."""

WORKED_GAINS = SimpleNamespace(k=1000.0, w0=2 * math.pi * 12, m_m_ff=0.0, b_m_ff=0.0, m_s_ff=0.0, b_s_ff=0.0,
                               b_c=0.0)
"""Its gains before feed-forward: k = 10 N/cm, w0 = 12 Hz."""


def z_entries(plant: Any, gains: Any, s: Any, tau: float = 0.0,
              inv_s: Any = None) -> tuple[Any, Any, Any, Any]:
    """docs/theory.md §1 written out again: ``(z11, z12, z21, z22)`` at ``s`` (e.g. ``jω``).

    Parameters
    ----------
    plant : Any
        ``m_m, b_m, m_s, b_s`` (kg, N·s/m).
    gains : Any
        ``k, w0, m_m_ff, b_m_ff, m_s_ff, b_s_ff, b_c`` (SI).
    s : array_like
        Complex frequencies.
    tau : float
        Transport delay of the controller forces (s); 0 for none.
    inv_s : array_like, optional
        ``1/s`` if the caller has it more accurately (e.g. at very low ω).
    """
    s = np.asarray(s, dtype=complex)
    inv_s = 1.0 / s if inv_s is None else inv_s
    f1 = 1.0 / (1.0 + s * (1.0 / gains.w0))
    sf2 = s * f1 * f1
    c = gains.k * inv_s + gains.b_c
    d = np.exp(-s * tau) if tau > 0 else 1.0
    dc = d * c
    z11 = plant.m_m * s + plant.b_m + dc
    z22 = plant.m_s * s + plant.b_s + dc
    z12 = d * (gains.m_m_ff * sf2 + gains.b_m_ff * f1 + c)
    z21 = d * (gains.m_s_ff * sf2 + gains.b_s_ff * f1 + c)
    return z11, z12, z21, z22


def quad_form(plant: Any, gains: Any, w: Any) -> np.ndarray:
    """``Q = a² - 2a Re p - (Im p)²`` (3c holds where Q >= 0), normalised by ``a²``, at ``s = jω``.

    Parameters
    ----------
    plant : Any
        As for :func:`z_entries`.
    gains : Any
        As for :func:`z_entries`.
    w : array_like
        Angular frequencies (rad/s).
    """
    z11, z12, z21, z22 = z_entries(plant, gains, 1j * np.asarray(w, dtype=float))
    a = 2 * z11.real * z22.real
    p = z12 * z21
    return (a * a - 2 * a * p.real - p.imag ** 2) / (a * a)


def min_quad_form(plant: Any, gains: Any) -> tuple[float, float]:
    """Global minimum over ω of the normalised Q (0.1 to 10⁴ rad/s, then polished), and where.

    Parameters
    ----------
    plant : Any
        As for :func:`z_entries`.
    gains : Any
        As for :func:`z_entries`.
    """
    w = np.logspace(-1, 4, 20_001)
    q = quad_form(plant, gains, w)
    j = min(max(int(np.argmin(q)), 1), w.size - 2)
    res = minimize_scalar(lambda x: float(quad_form(plant, gains, np.array([math.exp(x)]))[0]),
                          bounds=(math.log(w[j - 1]), math.log(w[j + 1])), method="bounded",
                          options={"xatol": 1e-12})
    return float(res.fun), math.exp(res.x)


@cache
def worked_example_boundary() -> float:
    """The worked example's largest stable m_s_ff (≈ 0.6488 kg), found without synth.certify."""
    def q_min(m: float) -> float:
        return min_quad_form(WORKED_PLANT, SimpleNamespace(**{**vars(WORKED_GAINS), "m_s_ff": m}))[0]

    return brentq(q_min, 0.5, 0.8, xtol=1e-14, rtol=1e-14)


def char_poly(plant: Any, g: Any, hand: dict[str, float], env: dict[str, float]) -> np.poly1d:
    """Continuous characteristic polynomial (z11+z_h)(z22+z_e) - z12 z21, times s²(s+w0)⁴.

    Parameters
    ----------
    plant : Any
        As for :func:`z_entries`.
    g : Any
        As for :func:`z_entries` (no delay).
    hand : dict of str to float
        ``mass, damping, stiffness`` of the hand.
    env : dict of str to float
        ``mass, damping, stiffness`` of the environment.
    """
    s = np.poly1d([1.0, 0.0])
    w = np.poly1d([1.0, g.w0])
    c = np.poly1d([g.b_c, g.k])                       # s·C(s) = b_c s + k
    a1 = np.poly1d([plant.m_m + hand["mass"], plant.b_m + hand["damping"], hand["stiffness"]]) + c
    a2 = np.poly1d([plant.m_s + env["mass"], plant.b_s + env["damping"], env["stiffness"]]) + c
    b1 = g.m_m_ff * g.w0 ** 2 * s * s + g.b_m_ff * g.w0 * s * w + c * w * w
    b2 = g.m_s_ff * g.w0 ** 2 * s * s + g.b_s_ff * g.w0 * s * w + c * w * w
    return a1 * a2 * w ** 4 - b1 * b2

