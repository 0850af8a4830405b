"""The effective discrete two-port of a sampled design and Llewellyn's worst case on it (docs/theory.md §2b).

An arm of impedance ``Z_a = m s + b + z(s)`` driven by held forces has the exact pulse transfer
(force → position sample)

.. math::

    G(e^{jθ}) = -\\frac{1 - e^{-jθ}}{T}\\,S, \\qquad S = \\sum_n \\frac{w_n}{Z_a(jω_n)},\\quad
    w_n = ω_n^{-2},\\; ω_n = (θ + 2πn)/T .

For passive ``z``, ``S/λ`` (``λ = Σ w_n = T²/(4\\sin^2(θ/2))``) is a convex combination, with the
weights ``p_n = w_n/λ``, of points of the disc with diameter ``[0, 1/b]``, so ``S = λ/Z_w`` with
``Re Z_w ≥ b``.  Writing ``G = -c/Z_w``, ``c = λ(1 - e^{-jθ})/T = (T/2)(1 + j/t)``,
``t = \\tan(θ/2)``, the characteristic function of the loop on ``|z| = 1`` becomes

.. math::

    Δ(θ) = (1 + G_m K_{11})(1 + G_s K_{11}) - G_m G_s K_{12}K_{21}
         ∝ (Z_{w,m} - cK_{11})(Z_{w,s} - cK_{11}) - c^2 K_{12}K_{21},

a two-port ``Z11 = b_m - cK11``, ``Z22 = b_s - cK11``, ``P = c² K12 K21`` closed by the
"effective terminations" ``z_eff = Z_w - b`` (``Re ≥ 0``).  Llewellyn's worst case at a violating
``θ*`` (:func:`effective_targets`) gives target ``Z_w`` for both arms.  Terminations tuned on the
``N`` aliases of smallest ``|ω_n|`` reach ``Re Z_w`` down to ``b/P_N(θ)`` (:func:`alias_weight`),
so the violations they can realise are those of the two-port with the dampings ``b/P_N``
(:func:`violations` with ``n_alias``).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]

__all__ = ["effective_two_port", "alias_orders", "alias_weight", "two_alias_weight", "violations",
           "effective_targets"]


def alias_orders(n_alias: int) -> list[int]:
    """The alias indices ``n`` of the ``n_alias`` smallest ``|θ + 2πn|`` for ``θ ∈ (0, π)``: 0, -1, 1, -2, ….

    Parameters
    ----------
    n_alias : int
        How many, ≥ 1.
    """
    return [(i + 1) // 2 * (1 if i % 2 == 0 else -1) for i in range(n_alias)]


def alias_weight(theta: Any, n_alias: int) -> Any:
    """``P_N(θ) = 4\\sin^2(θ/2) Σ_n (θ + 2πn)^{-2}`` over :func:`alias_orders` (the share those aliases carry).

    Parameters
    ----------
    theta : array_like of float
        rad/sample, in ``(0, π]``.
    n_alias : int
        ``N``, the number of aliases.
    """
    th = np.asarray(theta, dtype=float)
    return 4 * np.sin(th / 2) ** 2 * sum((th + 2 * math.pi * n) ** -2.0 for n in alias_orders(n_alias))


def effective_two_port(ctrl: Any, b_m: float, b_s: float, theta: Any) -> tuple[Any, Any, Any, Any]:
    """``(Z11, Z22, P, c)`` of the effective discrete two-port at ``z = e^{jθ}`` (shape of ``theta``).

    ``c = (T/2)(1 + j/\\tan(θ/2))``, ``Z11 = b_m - cK11``, ``Z22 = b_s - cK11``, ``P = c² K12 K21``.

    Parameters
    ----------
    ctrl : DiscreteController
    b_m, b_s : float
        Arm viscous dampings, N·s/m.
    theta : array_like of float
        rad/sample, in ``(0, π]``.
    """
    th = np.asarray(theta, dtype=float)
    k11, k12, k21 = ctrl.k_entries(th)
    c = 0.5 * ctrl.period * (1 + 1j / np.tan(th / 2))
    return b_m - c * k11, b_s - c * k11, c * c * k12 * k21, c


def two_alias_weight(theta: Any) -> Any:
    """``p'(θ) = (w_0 + w_{-1})/λ = 4\\sin^2(θ/2)(θ^{-2} + (2π - θ)^{-2})``, the share of the first two aliases.

    A lossless termination whose reactance is ``Y`` at ``θ/T`` and ``-Y`` at ``(2π - θ)/T`` (and
    large at the other aliases) gives ``Z_w ≈ (b + jY)/p'``: the floor ``Re Z_w = b`` of the exact
    bound becomes ``b/p'`` for what two tuned aliases can reach.

    Parameters
    ----------
    theta : array_like of float
        rad/sample, in ``(0, π]``.
    """
    return alias_weight(theta, 2)


def violations(ctrl: Any, b_m: float, b_s: float, n: int = 4000, floor: bool = False,
               n_alias: int = 2) -> tuple[Array, Array]:
    """Normalised violation of 3a/3b/3c on a θ grid (positive = violated), sorted worst first.

    Returns ``(theta, score)``, ``score = max(-Re Z11/b_m, -Re Z22/b_s, -Q/(a² + |P|²))`` with
    ``a = 2 Re Z11 Re Z22``, ``Q = a² - 2a Re P - (Im P)²``; only violating points are returned.
    With ``floor`` the dampings are replaced by ``b/P_N(θ)`` (:func:`alias_weight`, ``N = n_alias``):
    the violations that terminations tuned to ``N`` aliases can realise.

    Parameters
    ----------
    ctrl : DiscreteController
    b_m, b_s : float
        Arm viscous dampings, N·s/m.
    n : int
        Linear grid points on ``[0.3, π)`` (plus ``n/4`` log-spaced below 0.3).
    floor : bool
        Use the floor ``b/P_N(θ)``.
    n_alias : int
        ``N`` of the floor (2: :func:`two_alias_weight`).
    """
    th = np.concatenate([np.geomspace(1e-4, 0.3, n // 4), np.linspace(0.3, math.pi * (1 - 1e-4), n)])
    f = 1.0 / alias_weight(th, n_alias) if floor else 1.0
    z11, z22, p, _ = effective_two_port(ctrl, b_m * f, b_s * f, th)
    a = 2 * z11.real * z22.real
    q = a * a - 2 * a * p.real - p.imag ** 2
    score = np.maximum.reduce([-z11.real / b_m, -z22.real / b_s,
                               np.where((z11.real > 0) & (z22.real > 0), -q / (a * a + np.abs(p) ** 2), 1.0)])
    keep = score > 1e-12
    order = np.argsort(-score[keep])
    return th[keep][order], score[keep][order]


def effective_targets(ctrl: Any, b_m: float, b_s: float, theta: float,
                      floor: bool = True) -> list[tuple[complex, complex]]:
    """Target effective arm impedances ``(Z_w,m, Z_w,s)`` with ``Δ(θ) = 0`` and ``Re Z_w > b``.

    Llewellyn's worst case: port ``B`` gets ``Z_BB + z_B = (g + r)(1 + j\\tan(\\arg P/2))``
    (``g = Re Z_BB``, a few margins ``r > 0``), port ``A`` the passive ``z_A = -z_in``,
    ``z_in = Z_AA - P/(Z_BB + z_B)``, kept when ``Re z_A > 0``.  Both orientations.  With
    ``floor`` the dampings are ``b/p'(θ)`` (targets two tuned aliases can reach), and the
    targets without the floor follow.

    Parameters
    ----------
    ctrl : DiscreteController
    b_m, b_s : float
        Arm viscous dampings, N·s/m.
    theta : float
        ``z = e^{jθ}``, rad/sample, in ``(0, π)``.
    floor : bool
        Also the targets at the two-alias floor (listed first).
    """
    if floor:
        f = 1.0 / float(two_alias_weight(theta))
        return (effective_targets(ctrl, b_m * f, b_s * f, theta, False)
                + effective_targets(ctrl, b_m, b_s, theta, False))
    z11, z22, p, _ = effective_two_port(ctrl, b_m, b_s, np.array([theta]))
    z11, z22, p = complex(z11[0]), complex(z22[0]), complex(p[0])
    tp = math.tan(np.angle(p) / 2) if abs(np.angle(p)) < math.pi * (1 - 1e-9) else 1e8
    out = []
    for orient in (0, 1):
        zaa, zbb, b_a, b_b = (z11, z22, b_m, b_s) if orient == 0 else (z22, z11, b_s, b_m)
        g = zbb.real
        q = 0.5 * (p.real + abs(p)) if p.real >= 0 else 0.5 * p.imag ** 2 / (abs(p) - p.real)
        # Re z_in = Re Z_AA - q/(g + r) < 0 needs g + r < q/Re Z_AA: take fractions of that room
        room = q / zaa.real if zaa.real > 0 else math.inf
        if math.isfinite(room):
            ggs = [x for x in (g + 0.1 * (room - g), g + 0.5 * (room - g)) if x > 0 and room > g]
        else:
            ggs = [abs(g) * f + 1e-3 * b_b for f in (0.3, 3.0)]
        for gg in ggs:
            zb = gg * (1 + 1j * tp) - zbb
            zin = zaa - p / (zbb + zb)
            if zb.real >= 0 and zin.real < 0:
                za = -zin
                wa, wb = b_a + za, b_b + zb
                out.append((wa, wb) if orient == 0 else (wb, wa))
    return out
