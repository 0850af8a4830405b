"""Force noise that encoder quantization puts into the controller forces.

A loop at ``rate_hz`` reads positions through encoders of resolution ``q``; the quantization
error is modelled as white noise of variance ``q²/12`` per sample, independent between the two
encoders.  It reaches the actuator forces through the coupling and, amplified, through the
discrete estimators of :mod:`synth.model.controller` (velocity ``V(z)`` ≈ ``s·F1``, acceleration
``A(z)`` ≈ ``s²·F2``).  With ``n_m``, ``n_s`` the master / slave position noise, the
controller of docs/theory.md §1 commands

.. math::

    n_{cm} &= \\big(m_m^{ff} A + (b_m^{ff} + b_c) V + k\\big)\\, n_s - (b_c V + k)\\, n_m \\\\
    n_{cs} &= \\big(m_s^{ff} A + (b_s^{ff} + b_c) V + k\\big)\\, n_m - (b_c V + k)\\, n_s

where ``V``, ``A`` and the coupling damper's estimator (here ``V``) are those of the one
:class:`synth.model.controller.DiscreteController` that is certified and exported: in its terms
``n_cm = K12 n_s − K11 n_m`` and ``n_cs = K21 n_m − K11 n_s`` with ``K`` from
:meth:`~synth.model.controller.DiscreteController.k_entries` (the delay ``z^{-d}`` is carried
but does not change a magnitude).  Their RMS values are

.. math::

    \\sigma_{cm}^2 = \\frac{q_s^2}{12}\\,\\overline{|H_{ms}|^2} + \\frac{q_m^2}{12}\\,\\overline{|H_{mm}|^2},
    \\qquad
    \\overline{|H|^2} = \\frac{1}{\\pi}\\int_0^\\pi |H(e^{j\\theta})|^2 \\, d\\theta

(and the same with the roles swapped for ``σ_cs``).  The bounded force is

.. math:: F_{noise} = \\max(\\sigma_{cm}, \\sigma_{cs})\\ \\text{(N RMS)}

— the master actuator's noise acts on the user's hand directly; the slave's is what the slave
feed-forward ``m_s_ff·a_m`` injects (the paper's reason to keep ``w0`` low) and reaches the user
through the coupling and the tissue.  The arms' motion is not fed back (open loop): their
inertia only filters the noise further at the high frequencies where it lives.

``V`` and ``A`` are the responses of :func:`synth.model.controller.velocity_filter` and
:func:`synth.model.controller.acceleration_filter` at ``z = e^{jθ}``; the mean over θ is Gauss–Legendre
in ``ξ = sqrt(θ/π)`` (nodes crowd toward ``θ ≈ w0 T`` where the estimators' gain changes):

.. math:: \\frac{1}{\\pi}\\int_0^\\pi f\\,d\\theta = \\int_0^1 f(\\pi\\xi^2)\\, 2\\xi\\, d\\xi .
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from synth.model.twoport import Gains

__all__ = ["ForceNoise", "quadrature", "estimator_responses", "force_noise"]


@dataclass(frozen=True)
class ForceNoise:
    """RMS force noise (N) in each actuator command and the bounded maximum."""

    master: float
    slave: float

    @property
    def rms(self) -> float:
        """``max(master, slave)``, the force :mod:`synth.optimize` keeps under the limit."""
        return max(self.master, self.slave)


def quadrature(n: int = 200) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Nodes ``θ_j`` in (0, π) and weights summing to 1 for the mean over θ, shape (n,) each.

    Parameters
    ----------
    n : int
        Gauss–Legendre nodes.

    Returns
    -------
    theta, weight : ndarray of float, shape (n,) each
    """
    theta, weight = _quadrature(n)
    return theta.copy(), weight.copy()


@functools.lru_cache(maxsize=8)
def _quadrature(n: int) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """:func:`quadrature`, computed once per ``n`` (the optimizer's screen asks for it per grid row)."""
    x, wt = np.polynomial.legendre.leggauss(n)
    xi = 0.5 * (x + 1.0)
    return math.pi * xi * xi, wt * xi


def estimator_responses(w0: float, rate_hz: float, theta: NDArray[np.float64]) -> tuple[NDArray[np.complex128], NDArray[np.complex128]]:
    """``(V, A)``: the discrete estimators of :mod:`synth.model.controller` at ``z = e^{jθ}``, shape of ``theta``.

    Parameters
    ----------
    w0 : float
        Cut-off, rad/s.
    rate_hz : float
        Loop rate.
    theta : ndarray of float, any shape
        Normalised frequencies in (0, π).

    Returns
    -------
    V, A : ndarray of complex, shape of ``theta`` each
    """
    from synth.model.controller import acceleration_filter, velocity_filter

    omega = np.asarray(theta) * rate_hz
    return velocity_filter(w0, rate_hz).response(omega), acceleration_filter(w0, rate_hz).response(omega)


def force_noise(gains: Gains, q_m: float, q_s: float, rate_hz: float, n: int = 200,
                delay_samples: int = 0) -> ForceNoise:
    """RMS force noise of both actuator commands (formula in the module docstring).

    Parameters
    ----------
    gains : Gains
    q_m, q_s : float
        Encoder resolutions of master and slave, m (0 = noiseless encoder).
    rate_hz : float
        Loop rate.
    n : int
        Quadrature nodes on (0, π).
    delay_samples : int
        Whole samples of output delay of the controller (no effect on the RMS).

    Returns
    -------
    ForceNoise
    """
    from synth.model.controller import DiscreteController

    theta, w = quadrature(n)
    k11, h_ms, h_sm = DiscreteController.build(gains, rate_hz, delay_samples).k_entries(theta)
    var_c = float(w @ np.abs(k11) ** 2)
    master = q_s ** 2 / 12.0 * float(w @ np.abs(h_ms) ** 2) + q_m ** 2 / 12.0 * var_c
    slave = q_m ** 2 / 12.0 * float(w @ np.abs(h_sm) ** 2) + q_s ** 2 / 12.0 * var_c
    return ForceNoise(float(math.sqrt(master)), float(math.sqrt(slave)))
