"""The two-port impedance model of a position-exchange teleoperator (docs/theory.md §1).

Plant (after friction and gravity compensation)::

    Z_m(s) = m_m s + b_m,    Z_s(s) = m_s s + b_s

Controller (the paper's eq. 2 with its sign slips corrected): the master is pulled toward the
slave and fed forward with the slave's filtered acceleration and velocity, and vice versa.  The
velocity estimate passes ``F1 = 1/(1 + s/w0)``, the acceleration ``F2 = F1**2``.  A sampled
controller delays every controller force by ``tau`` (``D = exp(-s tau)``).  With the coupling
``C(s) = k/s + b_c``, the impedance matrix of ``[F_h; F_e] = Z [V_m; -V_s]`` is

.. math::

    z_{11} &= m_m s + b_m + D\\,C \\\\
    z_{12} &= D\\,(m_m^{ff} s F_2 + b_m^{ff} F_1 + C) \\\\
    z_{21} &= D\\,(m_s^{ff} s F_2 + b_s^{ff} F_1 + C) \\\\
    z_{22} &= m_s s + b_s + D\\,C

and the impedance felt by the user against an environment ``z_e`` is (eq. 7)

.. math::

    z_t = z_{11} - \\frac{z_{12} z_{21}}{z_{22} + z_e}.

Every function here is vectorised: ``s`` is an array of any shape (frequency first) and the
results have the same shape.  This module is the model only; the stability checker
(:mod:`synth.certify`) and the optimizer build their own expressions from these definitions.
The controller and the transmitted impedance are those of Mahvash & Okamura [1]_.

References
----------
.. [1] M. Mahvash and A. M. Okamura, "Enhancing Transparency of a Position-Exchange
   Teleoperator," Second Joint EuroHaptics Conference and Symposium on Haptic Interfaces for
   Virtual Environment and Teleoperator Systems (World Haptics), 2007.
"""

from __future__ import annotations

from dataclasses import dataclass, fields, replace
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from synth.spec.problem import GAIN_NAMES, Environment, Joint, gain_bounds

__all__ = ["Complex", "Gains", "Plant", "TwoPort", "environment_impedance", "band_omega", "joint_gains",
           "plants", "least_damped", "nominal_plant", "two_port"]

Complex = NDArray[np.complex128]


@dataclass(frozen=True)
class Gains:
    """The seven controller parameters, SI units.

    Attributes
    ----------
    k : float
        Coupling stiffness, N/m.
    w0 : float
        Derivative-filter cut-off, rad/s.
    m_m_ff, m_s_ff : float
        Inertia feed-forward on master / slave, kg.
    b_m_ff, b_s_ff : float
        Damping feed-forward on master / slave, N·s/m.
    b_c : float
        Coupling damper, N·s/m.
    """

    k: float = 0.0
    w0: float = 1.0
    m_m_ff: float = 0.0
    b_m_ff: float = 0.0
    m_s_ff: float = 0.0
    b_s_ff: float = 0.0
    b_c: float = 0.0

    def as_dict(self) -> dict[str, float]:
        """``{name: value}`` in :data:`~synth.spec.problem.GAIN_NAMES` order."""
        return {n: float(getattr(self, n)) for n in GAIN_NAMES}

    def with_(self, **changes: float) -> "Gains":
        """A copy with some gains changed."""
        return replace(self, **{k: float(v) for k, v in changes.items()})

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> "Gains":
        """From a mapping with any subset of the seven names (missing = default).

        Parameters
        ----------
        d : dict

        Returns
        -------
        Gains
        """
        known = {f.name for f in fields(cls)}
        return cls(**{k: float(v) for k, v in d.items() if k in known and v is not None})


@dataclass(frozen=True)
class Plant:
    """Masses (kg) and viscous dampings (N·s/m) of master and slave."""

    m_m: float
    b_m: float
    m_s: float
    b_s: float


@dataclass(frozen=True)
class TwoPort:
    """A controlled teleoperator: plant, gains and loop delay.

    Attributes
    ----------
    plant : Plant
    gains : Gains
    tau : float
        Delay of every controller force, s; 0 is the continuous controller of the paper.
    """

    plant: Plant
    gains: Gains
    tau: float = 0.0

    # -- building blocks -----------------------------------------------------------------

    def filters(self, s: ArrayLike) -> tuple[Complex, Complex]:
        """``(F1, F2)`` at ``s``: ``F1 = 1/(1 + s/w0)``, ``F2 = F1**2``; shape of ``s``.

        Parameters
        ----------
        s : array_like of complex

        Returns
        -------
        F1, F2 : ndarray of complex, shape of ``s`` each
        """
        s = np.asarray(s, dtype=complex)
        f1 = 1.0 / (1.0 + s / self.gains.w0)
        return f1, f1 * f1

    def delay(self, s: ArrayLike) -> Complex:
        """``D = exp(-s tau)``; ones when continuous.  Shape of ``s``.

        Parameters
        ----------
        s : array_like of complex

        Returns
        -------
        ndarray of complex, shape of ``s``
        """
        s = np.asarray(s, dtype=complex)
        return np.exp(-s * self.tau) if self.tau > 0 else np.ones_like(s)

    def z(self, s: ArrayLike) -> tuple[Complex, Complex, Complex, Complex]:
        """The impedance matrix entries ``(z11, z12, z21, z22)`` at ``s``.

        Parameters
        ----------
        s : array_like of complex, shape (n, ...)
            Laplace variable, usually ``1j * omega``.

        Returns
        -------
        z11, z12, z21, z22 : ndarray of complex, shape of ``s``
        """
        s = np.asarray(s, dtype=complex)
        g, p = self.gains, self.plant
        f1, f2 = self.filters(s)
        d = self.delay(s)
        c = g.k / s + g.b_c
        z11 = p.m_m * s + p.b_m + d * c
        z22 = p.m_s * s + p.b_s + d * c
        z12 = d * (g.m_m_ff * s * f2 + g.b_m_ff * f1 + c)
        z21 = d * (g.m_s_ff * s * f2 + g.b_s_ff * f1 + c)
        return z11, z12, z21, z22

    def z_t(self, s: ArrayLike, z_e: ArrayLike) -> Complex:
        """Transmitted impedance ``z_t = z11 - z12 z21 / (z22 + z_e)`` (eq. 7).

        Parameters
        ----------
        s : array_like of complex, shape (n,)
        z_e : array_like of complex, shape (n,) or (n, m)
            Environment impedance at ``s``; a second axis holds several environments.

        Returns
        -------
        ndarray of complex, shape of ``z_e`` broadcast against ``s``
        """
        s = np.asarray(s, dtype=complex)
        z_e = np.asarray(z_e, dtype=complex)
        z11, z12, z21, z22 = self.z(s)
        if z_e.ndim > s.ndim:
            shape = s.shape + (1,) * (z_e.ndim - s.ndim)
            z11, z12, z21, z22 = (a.reshape(shape) for a in (z11, z12, z21, z22))
        return z11 - z12 * z21 / (z22 + z_e)


def environment_impedance(s: ArrayLike, envs: list[Environment]) -> Complex:
    """``z_e = mass·s + damping + stiffness/s`` of each environment.

    Parameters
    ----------
    s : array_like of complex, shape (n,)
    envs : list of Environment, length m

    Returns
    -------
    ndarray of complex, shape (n, m)
    """
    s = np.asarray(s, dtype=complex)[:, None]
    m = np.array([e.mass for e in envs])[None, :]
    b = np.array([e.damping for e in envs])[None, :]
    k = np.array([e.stiffness for e in envs])[None, :]
    return m * s + b + k / s


def band_omega(joint: Joint) -> NDArray[np.float64]:
    """The objective's log-spaced frequencies in rad/s, shape ``(objective.points,)``.

    Parameters
    ----------
    joint : Joint

    Returns
    -------
    ndarray of float, shape (points,)
    """
    lo, hi = joint.objective.band_hz  # type: ignore[union-attr]
    return 2 * np.pi * np.logspace(np.log10(lo), np.log10(hi), joint.objective.points)  # type: ignore[union-attr]


def joint_gains(joint: Joint, start: bool = False, **changes: float) -> Gains:
    """The gains stated in ``joint.controller.gains`` (a missing gain is 0).

    Parameters
    ----------
    joint : Joint
    start : bool
        ``solve``'s starting point: a free gain the problem gives no value starts at the middle
        of its bounds.  Without it a missing ``w0`` (free, so allowed on loading) is an error.
    **changes : float
        Gains to set instead.

    Returns
    -------
    Gains

    Raises
    ------
    InputError
        ``w0`` missing, not ``start`` and not in ``changes``.
    """
    from synth.errors import InputError

    stated = joint.controller.gains
    d = stated.model_dump()
    if start:
        for name, (lo, hi) in gain_bounds(joint).items():
            if not stated.stated(name):
                d[name] = 0.5 * (lo + hi)
    d.update(changes)
    if d.get("w0") is None:
        raise InputError("controller.gains.w0: needs a value here (it is free, so solve chooses it; "
                         "run solve or give w0)")
    return Gains.from_dict(d)


def plants(joint: Joint) -> list[Plant]:
    """Every corner plant of the joint's robot box (one plant when nothing is a range).

    Parameters
    ----------
    joint : Joint

    Returns
    -------
    list of Plant
    """
    return [Plant(*c) for c in joint.robot.corners()]


def nominal_plant(joint: Joint) -> Plant:
    """The plant at the centre of the robot box.

    Parameters
    ----------
    joint : Joint

    Returns
    -------
    Plant
    """
    return Plant(*joint.robot.nominal())


def two_port(joint: Joint, gains: Gains, plant: Plant | None = None) -> TwoPort:
    """The :class:`TwoPort` of ``joint`` with ``gains`` (nominal plant unless given).

    Parameters
    ----------
    joint : Joint
    gains : Gains
    plant : Plant, optional

    Returns
    -------
    TwoPort
    """
    return TwoPort(plant or nominal_plant(joint), gains, joint.controller.tau)


def least_damped(corner_plants: list[Plant]) -> list[Plant]:
    """The one plant that decides absolute stability, the rule limits and the boundary bisections
    for a whole robot box.

    Absolute stability depends on the arms only through their dampings — the mass term of
    ``z11``/``z22`` is imaginary (docs/theory.md §1) and drops out of the sampled criterion
    (§2b) — and every condition only gets easier as ``b_m`` or ``b_s`` grows, so the box is
    certified exactly when its least-damped corner is.  The masses kept are the ones the paper's
    rule limits read (heaviest master, lightest slave).

    Parameters
    ----------
    corner_plants : list of Plant
        The corners of the box (:func:`plants`).

    Returns
    -------
    list of Plant
        One plant: ``(max m_m, min b_m, min m_s, min b_s)``.
    """
    return [Plant(max(p.m_m for p in corner_plants), min(p.b_m for p in corner_plants),
                  min(p.m_s for p in corner_plants), min(p.b_s for p in corner_plants))]
