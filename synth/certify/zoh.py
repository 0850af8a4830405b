"""The exact sampled-data closed loop: ZOH-driven arms, passive terminations, discrete controller.

Plant (one joint, SI units).  Master and slave arms with their terminations,

.. math::

    m_m \\ddot x_m = -b_m \\dot x_m + f_{cm}(t) - F_h, \\qquad
    m_s \\ddot x_s = -b_s \\dot x_s + f_{cs}(t) - F_e,

where ``F_h = z_h V_m`` and ``F_e = z_e V_s`` are the forces of passive terminations (DESIGN §4)

.. math::

    z(s) = M s + B + K/s + \\sum_i \\Big(\\frac{1}{M_i s} + \\frac{1}{B_i + K_i/s}\\Big)^{-1}

(mass ``M`` added rigidly to the arm, damper ``B`` and spring ``K`` to ground, branch ``i`` a mass
``M_i`` hung on the arm through a parallel spring ``K_i`` / damper ``B_i``; all ≥ 0).

The controller samples ``y[n] = [x_m(nT), x_s(nT)]`` and holds ``u[n] = [f_cm, f_cs]`` over
``[nT, (n+1)T)`` (ZOH).  With the continuous arms ``ẋ = A x + B u``, ``y = C x`` the exact
discretisation is

.. math::

    \\exp\\Big(\\begin{bmatrix} A & B \\\\ 0 & 0 \\end{bmatrix} T\\Big)
      = \\begin{bmatrix} A_d & B_d \\\\ 0 & I \\end{bmatrix},

and with the controller ``ξ⁺ = A_c ξ + B_c y``, ``u = C_c ξ + D_c y`` the closed loop is

.. math::

    \\begin{bmatrix} x \\\\ ξ \\end{bmatrix}^+ =
    \\begin{bmatrix} A_d + B_d D_c C & B_d C_c \\\\ B_c C & A_c \\end{bmatrix}
    \\begin{bmatrix} x \\\\ ξ \\end{bmatrix}.

No approximation enters: this is the loop that runs (between samples the arms are linear ODEs
driven by constant forces).  Without ground springs the common mode ``x_m = x_s = const`` is an
equilibrium family, an eigenvalue at exactly ``z = 1`` (its eigenvector is known:
:func:`common_mode`).  Stiff, nearly lossless terminations make that eigenvalue ill-conditioned
(computed up to ``1 + 1e-8``), so :func:`spectral_radius` and :func:`dominant` deflate it exactly
(a Householder reflection onto the eigenvector) and take the other eigenvalues from the rest of
the matrix.  "Unstable" is decided as ``radius > 1 + UNSTABLE_TOL``.
"""

from __future__ import annotations

import math
from functools import lru_cache
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from synth.certify.zoh_plant import Branch, Termination, _arm, continuous_arms, discretize, expm

Array = NDArray[np.float64]
Complex = NDArray[np.complex128]

__all__ = ["Branch", "Termination", "UNSTABLE_TOL", "continuous_arms", "expm", "discretize", "closed_loop_matrix",
           "common_mode", "deflate", "eigenvalues", "spectral_radius", "dominant", "pulse_transfer",
           "alias_sum_transfer"]

UNSTABLE_TOL = 1e-9
"""A sampled loop is unstable when its spectral radius exceeds ``1 + UNSTABLE_TOL``."""


@lru_cache(maxsize=256)
def _controller_ss(ctrl: Any) -> tuple[Array, Array, Array, Array]:
    """``ctrl.state_space()``, cached (controllers are frozen dataclasses)."""
    return ctrl.state_space()


def closed_loop_matrix(ctrl: Any, m_m: float, b_m: float, m_s: float, b_s: float, hand: Any = None,
                       environment: Any = None) -> Array:
    """The exact sampled closed loop ``[x; ξ]⁺ = Φ [x; ξ]`` (module docstring).

    Parameters
    ----------
    ctrl : DiscreteController
        Any object with ``period`` and ``state_space() -> (A_c, B_c, C_c, D_c)`` mapping position
        samples ``[x_m, x_s]`` to held forces ``[f_cm, f_cs]``.
    m_m, b_m, m_s, b_s : float
    hand, environment : Termination, dict or None

    Returns
    -------
    ndarray, shape (n_plant + n_ctrl, n_plant + n_ctrl)
    """
    A, B, C = continuous_arms(m_m, b_m, m_s, b_s, hand, environment)
    Ad, Bd = discretize(A, B, ctrl.period)
    Ac, Bc, Cc, Dc = _controller_ss(ctrl)
    n, nc = Ad.shape[0], Ac.shape[0]
    Phi = np.zeros((n + nc, n + nc))
    Phi[:n, :n] = Ad + Bd @ Dc @ C
    Phi[:n, n:] = Bd @ Cc
    Phi[n:, :n] = Bc @ C
    Phi[n:, n:] = Ac
    return Phi


def common_mode(ctrl: Any, hand: Any, environment: Any) -> Array | None:
    """The eigenvector of the structural eigenvalue ``z = 1`` (both positions shifted), or None.

    Without a ground spring on either side a common shift of every position (arms and branch
    masses; velocities 0) with the controller states at their steady state
    ``ξ = (I - A_c)^{-1} B_c [1, 1]`` is an equilibrium: ``K12(1) = K21(1) = K11(1) = k``.

    Parameters
    ----------
    ctrl : DiscreteController
    hand, environment : Termination, dict or None
    """
    h, e = Termination.from_json(hand), Termination.from_json(environment)
    if h.stiffness > 0 or e.stiffness > 0:
        return None
    Ac, Bc, _, _ = _controller_ss(ctrl)
    nm = 2 + 2 * sum(x.active for x in h.branches)
    ns = 2 + 2 * sum(x.active for x in e.branches)
    v = np.zeros(nm + ns + Ac.shape[0])
    v[0:nm:2] = 1.0
    v[nm:nm + ns:2] = 1.0
    v[nm + ns:] = np.linalg.solve(np.eye(Ac.shape[0]) - Ac, Bc @ np.ones(2))
    return v


def deflate(Phi: Array, v: Array) -> Array:
    """The matrix ``Φ`` restricted (by a Householder similarity) to a complement of its eigenvector ``v``.

    With ``H v ∝ e_1`` (``H = H^T = H^{-1}``), ``H Φ H`` has first column ``λ e_1``; its trailing
    block carries the other eigenvalues.  Stacks ``(..., n, n)`` with ``v`` of shape ``(..., n)``.

    Parameters
    ----------
    Phi : ndarray, shape (..., n, n)
    v : ndarray, shape (..., n)
        Eigenvectors of ``Phi`` (any non-zero scaling).
    """
    q = v / np.linalg.norm(v, axis=-1, keepdims=True)
    w = q.copy()
    w[..., 0] += np.where(q[..., 0] >= 0, 1.0, -1.0)
    w /= np.linalg.norm(w, axis=-1, keepdims=True)
    HP = Phi - 2 * w[..., :, None] * (w[..., None, :] @ Phi)            # H Φ
    HPH = HP - 2 * (HP @ w[..., :, None]) * w[..., None, :]             # H Φ H
    return HPH[..., 1:, 1:]


def eigenvalues(ctrl: Any, m_m: float, b_m: float, m_s: float, b_s: float, hand: Any = None,
                environment: Any = None) -> Complex:
    """Eigenvalues of the exact closed loop, the structural ``z = 1`` (:func:`common_mode`) put in exactly.

    Parameters
    ----------
    ctrl : DiscreteController
    m_m, b_m, m_s, b_s : float
        Arm masses (kg) and viscous dampings (N·s/m).
    hand, environment : Termination, dict or None
    """
    Phi = closed_loop_matrix(ctrl, m_m, b_m, m_s, b_s, hand, environment)
    v = common_mode(ctrl, hand, environment)
    if v is None or not np.all(np.isfinite(Phi)):
        return np.linalg.eigvals(Phi)
    return np.concatenate([[1.0 + 0j], np.linalg.eigvals(deflate(Phi, v))])


def dominant(ctrl: Any, m_m: float, b_m: float, m_s: float, b_s: float, hand: Any = None,
             environment: Any = None) -> dict[str, float]:
    """The dominant closed-loop eigenvalue.

    Parameters
    ----------
    ctrl : DiscreteController
    m_m, b_m, m_s, b_s : float
        Arm masses (kg) and viscous dampings (N·s/m).
    hand, environment : Termination, dict or None
        The passive terminations of master and slave (None: nothing attached).

    Returns
    -------
    dict
        ``radius`` (its modulus), ``growth_rate_1_per_s = ln(radius)·rate_hz``, ``theta`` (its
        angle in ``[0, π]``, rad/sample) and ``frequency_rad_s = theta·rate_hz``.
    """
    ev = eigenvalues(ctrl, m_m, b_m, m_s, b_s, hand, environment)
    if not np.all(np.isfinite(ev)):
        return {"radius": math.inf, "growth_rate_1_per_s": math.inf, "theta": math.nan, "frequency_rad_s": math.nan}
    i = int(np.argmax(np.abs(ev)))
    r = float(abs(ev[i]))
    th = float(abs(np.angle(ev[i])))
    rate = 1.0 / ctrl.period
    return {"radius": r, "growth_rate_1_per_s": math.log(r) * rate if r > 0 else -math.inf,
            "theta": th, "frequency_rad_s": th * rate}


def spectral_radius(ctrl: Any, m_m: float, b_m: float, m_s: float, b_s: float, hand: Any = None,
                    environment: Any = None) -> float:
    """``max |eig Φ|`` of :func:`closed_loop_matrix` (``inf`` if the eigenvalues are not finite).

    Parameters
    ----------
    ctrl : DiscreteController
    m_m, b_m, m_s, b_s : float
        Arm masses (kg) and viscous dampings (N·s/m).
    hand, environment : Termination, dict or None
        The passive terminations of master and slave (None: nothing attached).
    """
    ev = eigenvalues(ctrl, m_m, b_m, m_s, b_s, hand, environment)
    return float(np.max(np.abs(ev))) if np.all(np.isfinite(ev)) else math.inf


def pulse_transfer(m: float, b: float, termination: Any, period: float, theta: ArrayLike) -> Complex:
    """Exact pulse transfer ``G(z) = C (zI - A_d)^{-1} B_d`` of one terminated arm, held force → position sample.

    Parameters
    ----------
    m, b : float
        Arm mass (kg) and damping (N·s/m).
    termination : Termination, dict or None
    period : float
        ``T``, s.
    theta : array_like
        ``z = exp(jθ)``, rad/sample (``θ ≠ 0`` when the arm has no ground spring).

    Returns
    -------
    ndarray of complex, shape of ``theta``, m/N.
    """
    A, B = _arm(m, b, Termination.from_json(termination))
    Ad, Bd = discretize(A, B, period)
    th = np.asarray(theta, dtype=float)
    out = np.empty(th.shape, dtype=complex)
    eye = np.eye(A.shape[0])
    for idx, t in np.ndenumerate(th):
        out[idx] = np.linalg.solve(np.exp(1j * t) * eye - Ad, Bd[:, 0])[0]
    return out


def alias_sum_transfer(m: float, b: float, termination: Any, period: float, theta: float,
                       n_terms: int = 20000) -> complex:
    """The same pulse transfer from the alias sum (for tests and intuition).

    .. math::

        G(e^{jθ}) = -\\frac{1 - e^{-jθ}}{T} \\sum_{n} \\frac{1}{ω_n^2 Z_a(jω_n)},
        \\qquad ω_n = (θ + 2πn)/T, \\quad Z_a = m s + b + z(s),

    truncated to ``|n| ≤ n_terms`` with the tail corrected by its leading term
    ``Σ_{|n|>N} 1/(ω_n² · j ω_n M) `` (``M = m + mass``, the high-frequency mass; odd in n, so the
    pair sum of the tail is ``O(1/N³)``, far below round-off) — the tail of ``1/ω_n²·1/(jω_n M)``
    is summed exactly as ``Σ_{|n|>N} 1/(jM ω_n³)``.

    Parameters
    ----------
    m, b : float
        Arm mass (kg) and damping (N·s/m).
    termination : Termination, dict or None
    period : float
        ``T``, s.
    theta : float
        ``z = exp(jθ)``, rad/sample, ``θ ∈ (0, π]``.
    n_terms : int
        Aliases summed explicitly on each side (``|n| ≤ n_terms``).
    """
    t = Termination.from_json(termination)
    n = np.arange(-n_terms, n_terms + 1)
    w = (theta + 2 * math.pi * n) / period
    za = m * 1j * w + b + t.z(1j * w)
    s = np.sum(1.0 / (w * w * za))
    # tail: leading behaviour 1/(ω² · jωM) with M the total rigid mass; Σ_{|n|>N} 1/ω_n³ via a
    # long explicit sum is enough (the next term is O(1/ω⁴) and contributes O(1/N³))
    mt = m + t.mass
    ext = np.arange(n_terms + 1, 40 * n_terms)
    wt = np.concatenate([(theta + 2 * math.pi * ext) / period, (theta - 2 * math.pi * ext) / period])
    s += np.sum(1.0 / (1j * mt * wt ** 3))
    return complex(-(1 - np.exp(-1j * theta)) / period * s)
