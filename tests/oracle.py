"""The tests' independent reference: the model and criteria of docs/theory.md, written out again.

What the tests compare synth against.  Everything here is written from the formulas of
docs/theory.md with numpy, scipy and the standard library only:

* :func:`z_entries` — the continuous two-port ``Z(s)`` of the position-exchange pair (§1):
  plant, coupling ``C(s) = k/s + b_c``, the feed-forward through the filters
  ``F1 = w0/(s + w0)``, ``F2 = F1²`` and an optional transport delay ``exp(-sτ)``;
* :func:`quad_form` / :func:`min_quad_form` — Llewellyn's 3c as the quadratic form
  ``Q = a² - 2a Re p - (Im p)²`` (§2), and :func:`worked_example_boundary`, the largest stable
  ``m_s_ff`` of the §3 worked example found by root-finding on its minimum;
* :func:`port_resistances_and_product` — ``(Re z11, Re z22, z12 z21)`` of the same entries, for
  dense grids;
* :func:`exact_entries`, :func:`exact_eta_minus_1`, :func:`rollett_k` — the same entries, η - 1 and
  Rollett's K of the scattering matrix in exact rational arithmetic (:class:`Cx`);
* :func:`char_poly` — the characteristic polynomial of the continuous pair closed by a passive
  hand and environment (mass-damper-springs), whose roots are the closed-loop poles;
* :func:`sampled_reference` / :func:`sampled_margin` — the exact sampled-data criterion of §2b on
  a θ grid, from the discrete controller's ``K(e^{jθ})`` entries: ``Z_ii = b_i - c K11``,
  ``P = c² K12 K21`` with ``c = (T/2)(1 + j cot(θ/2)) = (λ/T)(1 - e^{-jθ})``,
  ``λ = T²/(4 sin²(θ/2))``.

The sampled references take the controller object itself (anything with ``k_entries(theta)`` and
``rate_hz``): its entries are the thing being certified, not part of the criterion.

It must never import synth's model, certify or optimize code (``tests/test_architecture.py``
checks): a bug there must not be able to make its own reference agree with it.  Plants and gains
are taken duck-typed — any object with the attributes ``m_m, b_m, m_s, b_s`` and
``k, w0, m_m_ff, b_m_ff, m_s_ff, b_s_ff, b_c`` — so the tests may pass synth's plain records.
"""

from __future__ import annotations

import math
from fractions import Fraction
from functools import cache
from types import SimpleNamespace
from typing import Any

import numpy as np
from scipy.optimize import brentq, minimize_scalar

__all__ = ["WORKED_PLANT", "WORKED_GAINS", "z_entries", "port_resistances_and_product", "quad_form",
           "min_quad_form", "worked_example_boundary", "Cx", "exact_entries", "exact_eta_minus_1", "rollett_k",
           "char_poly", "sampled_reference", "sampled_margin"]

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


def port_resistances_and_product(plant: Any, gains: Any, s: Any, tau: float = 0.0,
                                 inv_s: Any = None) -> tuple[Any, Any, Any]:
    """``(Re z11, Re z22, z12 z21)`` of :func:`z_entries`, without forming the (pure imaginary) mass
    terms of z11, z22 — cheaper on 10⁶-point grids.

    Parameters
    ----------
    plant : Any
        As for :func:`z_entries`.
    gains : Any
        As for :func:`z_entries`.
    s : array_like
        Complex frequencies ``jω``.
    tau : float
        Transport delay (s); 0 for none.
    inv_s : array_like, optional
        ``1/s``.
    """
    s = np.asarray(s, dtype=complex)
    inv_s = 1.0 / s if inv_s is None else inv_s
    f1 = 1.0 / (1.0 + s * (1.0 / gains.w0))
    sf2 = s * f1 * f1
    c = gains.k * inv_s + gains.b_c
    d = np.exp(-s * tau) if tau > 0 else 1.0
    re_dc = (d * c).real if tau > 0 else np.full(s.shape, gains.b_c)
    prod = (gains.m_m_ff * sf2 + gains.b_m_ff * f1 + c) * (gains.m_s_ff * sf2 + gains.b_s_ff * f1 + c)
    if tau > 0:
        prod *= d * d
    return plant.b_m + re_dc, plant.b_s + re_dc, prod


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


# --------------------------------------------------------------------------------------------
# exact rational arithmetic


class Cx:
    """A complex number with exact rational parts (just what the references below need).

    Parameters
    ----------
    re : Fraction or float
        Real part (taken as exact).
    im : Fraction or float
        Imaginary part (taken as exact).
    """

    __slots__ = ("re", "im")

    def __init__(self, re: Fraction | float, im: Fraction | float = 0) -> None:
        self.re, self.im = Fraction(re), Fraction(im)

    def __add__(self, o: "Cx") -> "Cx":
        return Cx(self.re + o.re, self.im + o.im)

    def __sub__(self, o: "Cx") -> "Cx":
        return Cx(self.re - o.re, self.im - o.im)

    def __mul__(self, o: "Cx") -> "Cx":
        return Cx(self.re * o.re - self.im * o.im, self.re * o.im + self.im * o.re)

    def __truediv__(self, o: "Cx") -> "Cx":
        d = o.abs2()
        return Cx((self.re * o.re + self.im * o.im) / d, (self.im * o.re - self.re * o.im) / d)

    def abs2(self) -> Fraction:
        """``|z|²``, exactly."""
        return self.re * self.re + self.im * self.im


def exact_entries(plant: Any, gains: Any, w: float) -> tuple[Cx, Cx, Cx, Cx]:
    """The continuous controller's entries at ``jω`` in exact arithmetic (inputs taken as exact).

    Parameters
    ----------
    plant : Any
        As for :func:`z_entries`.
    gains : Any
        As for :func:`z_entries` (no delay).
    w : float
        Angular frequency (rad/s).
    """
    p, g = plant, gains
    s, one = Cx(0, w), Cx(1)
    f1 = one / (one + s / Cx(g.w0))
    f2 = f1 * f1
    c = Cx(g.k) / s + Cx(g.b_c)
    z11 = Cx(p.m_m) * s + Cx(p.b_m) + c
    z22 = Cx(p.m_s) * s + Cx(p.b_s) + c
    z12 = Cx(g.m_m_ff) * s * f2 + Cx(g.b_m_ff) * f1 + c
    z21 = Cx(g.m_s_ff) * s * f2 + Cx(g.b_s_ff) * f1 + c
    return z11, z12, z21, z22


def exact_eta_minus_1(plant: Any, gains: Any, w: float) -> float:
    """η - 1 with Q formed exactly; the one square root (|p|) rounded once.

    Parameters
    ----------
    plant : Any
        As for :func:`z_entries`.
    gains : Any
        As for :func:`z_entries` (no delay).
    w : float
        Angular frequency (rad/s).
    """
    z11, z12, z21, z22 = exact_entries(plant, gains, w)
    a = 2 * z11.re * z22.re
    p = z12 * z21
    q = a * a - 2 * a * p.re - p.im * p.im
    ap = math.sqrt(float(p.abs2()))
    return float(q) / (ap * (float(a - p.re) + ap))


def rollett_k(z: tuple[complex, complex, complex, complex], z01: float, z02: float) -> float:
    """Rollett's K of the scattering matrix of ``Z`` with port reference impedances z01, z02.

    ``S = R^{-1/2} (Z - R)(Z + R)^{-1} R^{1/2}``, ``R = diag(z01, z02)``,
    ``K = (1 - |S11|² - |S22|² + |Δ|²) / (2 |S12 S21|)``; all exact but the final square root.

    Parameters
    ----------
    z : tuple of complex
        ``(z11, z12, z21, z22)`` at one frequency.
    z01 : float
        Reference impedance of port 1.
    z02 : float
        Reference impedance of port 2.
    """
    z11, z12, z21, z22 = (Cx(v.real, v.imag) for v in z)
    r1, r2 = Cx(z01), Cx(z02)
    a11, a12, a21, a22 = z11 + r1, z12, z21, z22 + r2          # Z + R
    det = a11 * a22 - a12 * a21
    i11, i12, i21, i22 = a22 / det, Cx(0) - a12 / det, Cx(0) - a21 / det, a11 / det
    b11, b12, b21, b22 = z11 - r1, z12, z21, z22 - r2          # Z - R
    m11 = b11 * i11 + b12 * i21
    m12 = b11 * i12 + b12 * i22
    m21 = b21 * i11 + b22 * i21
    m22 = b21 * i12 + b22 * i22
    # the R^{±1/2} similarity scales S12 by sqrt(z02/z01) and S21 by its inverse: |S12 S21| and
    # the diagonal are unchanged, so K needs only M = (Z - R)(Z + R)^{-1}
    delta = m11 * m22 - m12 * m21
    num = 1 - m11.abs2() - m22.abs2() + delta.abs2()
    return float(num) / (2 * math.sqrt(float((m12 * m21).abs2())))


# --------------------------------------------------------------------------------------------
# the exact sampled-data criterion (docs/theory.md §2b)


def _sampled_terms(ctrl: Any, b_m: float, b_s: float, theta: np.ndarray) -> tuple[Any, Any, Any]:
    """``(Re Z11, Re Z22, P)`` of §2b with ``c = (λ/T)(1 - e^{-jθ})``."""
    T = 1.0 / ctrl.rate_hz
    k11, k12, k21 = ctrl.k_entries(theta)
    lam = T * T / (4.0 * np.sin(theta / 2) ** 2)
    one = -np.expm1(-1j * theta)       # 1 - e^{-jθ} without cancellation at small θ
    re11 = b_m - (lam / T) * (k11 * one).real
    re22 = b_s - (lam / T) * (k11 * one).real
    p = lam ** 2 * k12 * k21 * one ** 2 / T ** 2
    return re11, re22, p


def sampled_reference(ctrl: Any, b_m: float, b_s: float, theta: Any) -> tuple[Any, Any, Any, Any]:
    """``(Re Z11, Re Z22, Q, η - 1)`` straight from §2b: λ = T²/(4 sin²(θ/2)), factor 1 - e^{-jθ}.

    Parameters
    ----------
    ctrl : Any
        The discrete controller: ``k_entries(theta) -> (K11, K12, K21)`` and ``rate_hz``.
    b_m : float
        Master damping (N·s/m).
    b_s : float
        Slave damping (N·s/m).
    theta : array_like
        Normalised frequencies ``θ = ωT`` in (0, π].
    """
    re11, re22, p = _sampled_terms(ctrl, b_m, b_s, np.asarray(theta, dtype=float))
    a = 2 * re11 * re22
    q = a * a - 2 * a * p.real - p.imag ** 2
    eta_m1 = q / (np.abs(p) * (a - p.real + np.abs(p)))
    return re11, re22, q, eta_m1


def sampled_margin(ctrl: Any, b_m: float, b_s: float, theta: Any) -> tuple[float, float]:
    """The §2b criterion as one number on a θ grid: (margin, worst θ); ``margin >= 0`` means stable.

    ``margin = min over θ of min(Re Z11/b_m, Re Z22/b_s, Q/(a² + |P|²))``, ``a = 2 Re Z11 Re Z22``.

    Parameters
    ----------
    ctrl : Any
        As for :func:`sampled_reference`.
    b_m : float
        Master damping (N·s/m).
    b_s : float
        Slave damping (N·s/m).
    theta : array_like
        Normalised frequencies in (0, π].
    """
    theta = np.asarray(theta, dtype=float)
    r11, r22, p = _sampled_terms(ctrl, b_m, b_s, theta)
    a = 2 * r11 * r22
    q = a * a - 2 * a * p.real - p.imag ** 2
    m = np.minimum.reduce([r11 / b_m, r22 / b_s, q / (a * a + np.abs(p) ** 2)])
    i = int(np.argmin(m))
    return float(m[i]), float(theta[i])
