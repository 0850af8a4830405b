"""The numbers the solver backends of :mod:`synth.optimize` share, and the candidates.

Two backends solve the same design problem (docs/theory.md §2 and docs/problem-format.md):

* :mod:`synth.optimize.convex` — cvxpy + Clarabel.  With ``k``, ``w0``, ``b_c`` and the master
  feed-forward fixed, the slave feed-forward ``x = (m_s_ff, b_s_ff)`` enters ``z21`` affinely,
  so ``p = z12 z21`` is affine in ``x`` and Llewellyn's 3c at a sample frequency is a
  second-order cone; the log metric is reached by reweighted relative error.
* :mod:`synth.optimize.nlp` — CasADi + IPOPT over every free gain (real and imaginary parts
  carried explicitly), warm-started from the best convex solutions.
* :mod:`synth.optimize.screen` — a dense, vectorised numpy evaluation of a grid over the free
  gains (objective and sampled constraints) that seeds more NLP starts.

All take a :class:`DesignData` — plain arrays extracted once from a validated joint — and a
constraint-frequency sample that :mod:`synth.optimize.search` grows by exchange.  The numpy
backends share one implementation of the two-port terms (:mod:`synth.optimize.constraints`);
the CasADi one builds the same expressions symbolically; none imports the checker.  Compiled
objects are keyed by :meth:`DesignData.structure` so a sweep can reuse them.  The scored grid
and screen points that may start IPOPT are the records of :mod:`synth.optimize.candidates`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from synth.model.twoport import band_omega, joint_gains, plants
from synth.optimize.constraints import EvalPoints
from synth.spec.problem import GAIN_NAMES, Joint, gain_bounds

__all__ = ["LOG_SCALED", "SAFETY", "EXTRA_SLOTS", "FIRST_SLOTS", "DesignData", "design_data", "constraint_grid", "constraint_points",
           "normaliser",
           "padded", "unpadded"]

LOG_SCALED = ("k", "w0")
"""Free gains searched on a log scale (positive, bounds spanning decades)."""

SAFETY = 1e-5
"""Strict-interior offset of every sampled constraint (normalised), so that round-off of the
solvers never leaves a design a hair outside the checker's tolerance."""

EXTRA_SLOTS = 64
"""Constraint-frequency slots a compiled problem holds beyond its initial grid, for the
exchange rounds (unused slots repeat the highest frequency)."""

FIRST_SLOTS = 16
"""Slots beyond the initial grid of the first solver a compiled problem builds; a sample that
outgrows it moves to one with all the grid + :data:`EXTRA_SLOTS` slots
(:class:`synth.optimize.nlp.NlpProblem`)."""


@dataclass(frozen=True)
class DesignData:
    """Numeric description of one joint's design problem.

    Attributes
    ----------
    free : tuple of str
        Free gains, in :data:`~synth.spec.problem.GAIN_NAMES` order.
    lo, hi : ndarray, shape (n_free,)
        Their bounds.
    fixed : ndarray, shape (7,)
        Every gain's stated value (free ones: a feasible default), GAIN_NAMES order.
    corners : ndarray, shape (n_corner, 4)
        ``(m_m, b_m, m_s, b_s)`` of the corners of the robot box the objective is taken over:
        every corner, or the active set an NLP is solved on (:mod:`synth.optimize.corners`).
    stab : ndarray, shape (1, 4)
        The corner that decides stability for the whole box: least dampings (see
        :func:`design_data`).
    masses : ndarray, shape (2,)
        The least and the largest mass of the whole box (the constraint grid's span).
    env : ndarray, shape (n_env, 3)
        ``(mass, damping, stiffness)`` of each environment.
    weight : ndarray, shape (n_env,)
        Environment weights normalised to mean 1.
    band : ndarray, shape (n_band,)
        Objective frequencies, rad/s.
    tau : float
        Loop delay, s.
    metric, robust : str
    margin : float
        Required normalised 3c form ``Q / a² ≥ margin`` and ``Re z ≥ margin·b``.
    noise : tuple or None
        ``(q_m, q_s, rate_hz, limit)`` when a force-noise limit is asked.
    rate_hz : float
        Loop rate of a sampled controller (``controller.rate_hz``); 0 for the continuous one.
        When > 0 the constraints are the exact sampled-data criterion (docs/theory.md §2b) at
        ``θ = ω/rate_hz`` (:func:`constraint_points`), and ``tau`` serves the objective only.
    delay_samples : int
        Whole samples of output delay ``d`` of the sampled controller.
    """

    free: tuple[str, ...]
    lo: NDArray[np.float64]
    hi: NDArray[np.float64]
    fixed: NDArray[np.float64]
    corners: NDArray[np.float64]
    stab: NDArray[np.float64]
    masses: NDArray[np.float64]
    env: NDArray[np.float64]
    weight: NDArray[np.float64]
    band: NDArray[np.float64]
    tau: float
    metric: str
    robust: str
    margin: float
    noise: tuple[float, float, float, float] | None
    rate_hz: float = 0.0
    delay_samples: int = 0

    @property
    def sampled(self) -> bool:
        """True for a sampled controller (constraints of docs/theory.md §2b)."""
        return self.rate_hz > 0

    def structure(self, n_omega: int) -> tuple[object, ...]:
        """Key of everything a compiled problem's shape depends on.

        Parameters
        ----------
        n_omega : int
            Constraint-frequency slots.

        Returns
        -------
        tuple
        """
        return (self.free, len(self.corners), len(self.env), len(self.band), self.tau > 0, self.metric,
                self.robust, self.noise is not None, n_omega, self.sampled)

    def gains_vector(self, values: NDArray[np.float64]) -> NDArray[np.float64]:
        """All seven gains with the free ones set to ``values`` (shape (n_free,)).

        Parameters
        ----------
        values : ndarray of float, shape (n_free,)

        Returns
        -------
        ndarray of float, shape (7,)
        """
        g = self.fixed.copy()
        for name, v in zip(self.free, values):
            g[GAIN_NAMES.index(name)] = v
        return g

    def to_unit(self, values: NDArray[np.float64]) -> NDArray[np.float64]:
        """Free gains -> the solver's unit box (log scale for k and w0).

        Parameters
        ----------
        values : ndarray of float, shape (n_free,)

        Returns
        -------
        ndarray of float, shape (n_free,)
        """
        out = np.empty(len(self.free))
        for i, name in enumerate(self.free):
            lo, hi, v = self.lo[i], self.hi[i], min(max(values[i], self.lo[i]), self.hi[i])
            if name in LOG_SCALED and lo > 0:
                out[i] = math.log(v / lo) / math.log(hi / lo)
            else:
                out[i] = (v - lo) / (hi - lo)
        return out

    def from_unit(self, y: NDArray[np.float64]) -> NDArray[np.float64]:
        """Inverse of :meth:`to_unit`.

        Parameters
        ----------
        y : ndarray of float, shape (n_free,)

        Returns
        -------
        ndarray of float, shape (n_free,)
        """
        out = np.empty(len(self.free))
        for i, name in enumerate(self.free):
            lo, hi, u = self.lo[i], self.hi[i], min(max(float(y[i]), 0.0), 1.0)
            out[i] = lo * (hi / lo) ** u if name in LOG_SCALED and lo > 0 else lo + (hi - lo) * u
        return out

    def log_scaled(self, name: str) -> bool:
        """True when ``name`` is searched on a log scale.

        Parameters
        ----------
        name : str
            A free gain.

        Returns
        -------
        bool
        """
        i = self.free.index(name)
        return name in LOG_SCALED and self.lo[i] > 0


def design_data(joint: Joint) -> DesignData:
    """Extract the arrays of :class:`DesignData` from a validated joint.

    Stability over a box of plants is decided by one corner, the least damped.  The masses do
    not enter 3a–3c at all (``Re z11 = b_m + Re(D C)``, ``Re z22 = b_s + Re(D C)``, and
    ``z12``, ``z21`` are the controller's alone), and with ``p = z12 z21`` fixed the form

    .. math:: Q(a) = (1-\\mu) a^2 - 2a\\operatorname{Re}p - (\\operatorname{Im}p)^2

    increases with ``a = 2 Re z11 Re z22`` wherever it is non-negative (``a ≥ Re p + |p|``),
    while ``a`` and ``Re z/b`` increase with the dampings.  So the constraints are imposed at
    ``(min b_m, min b_s)`` only; the checker still certifies every corner.

    Raises
    ------
    InputError
        A force-noise limit without ``controller.rate_hz`` or without any encoder resolution.

    Parameters
    ----------
    joint : Joint
        A validated joint.

    Returns
    -------
    DesignData
    """
    from synth.errors import InputError

    bounds = gain_bounds(joint)
    free = tuple(n for n in GAIN_NAMES if n in bounds)
    lo = np.array([bounds[n][0] for n in free], dtype=float)
    hi = np.array([bounds[n][1] for n in free], dtype=float)
    g = joint_gains(joint, start=True).as_dict()
    fixed = np.array([g[n] for n in GAIN_NAMES], dtype=float)
    for i, n in enumerate(free):   # a free gain's default: its stated value clipped into bounds
        j = GAIN_NAMES.index(n)
        fixed[j] = min(max(fixed[j], lo[i]), hi[i])
    corners = np.array([[p.m_m, p.b_m, p.m_s, p.b_s] for p in plants(joint)], dtype=float)
    stab = np.array([[corners[:, 0].max(), corners[:, 1].min(), corners[:, 2].max(), corners[:, 3].min()]])
    envs = joint.environments or []
    env = np.array([[e.mass, e.damping, e.stiffness] for e in envs], dtype=float)
    w = np.array([e.weight for e in envs], dtype=float)
    obj, con = joint.objective, joint.constraints
    noise = None
    if con is not None and con.force_noise_rms_max is not None:
        c = joint.controller
        if c.rate_hz is None:
            raise InputError("constraints.force_noise_rms_max: needs controller.rate_hz (the estimators are "
                             f"discrete), got rate_hz = null and a limit of {con.force_noise_rms_max:g} N")
        q_m, q_s = joint.robot.master.encoder_resolution, joint.robot.slave.encoder_resolution
        if q_m is None and q_s is None:
            raise InputError("constraints.force_noise_rms_max: needs robot.master.encoder_resolution or "
                             "robot.slave.encoder_resolution (m), got neither")
        noise = (float(q_m or 0.0), float(q_s or 0.0), float(c.rate_hz), float(con.force_noise_rms_max))
    masses = np.array([corners[:, [0, 2]].min(), corners[:, [0, 2]].max()])
    return DesignData(free=free, lo=lo, hi=hi, fixed=fixed, corners=corners, stab=stab, masses=masses, env=env,
                      weight=w / w.mean(),
                      band=band_omega(joint), tau=float(joint.controller.tau), metric=obj.metric,  # type: ignore[union-attr]
                      robust=obj.robust, margin=float(con.margin if con else 0.0), noise=noise,  # type: ignore[union-attr]
                      rate_hz=float(joint.controller.rate_hz or 0.0), delay_samples=int(joint.controller.delay_samples))


def constraint_grid(data: DesignData, per_decade: int = 16) -> NDArray[np.float64]:
    """Initial constraint frequencies (rad/s), log-spaced over every scale that matters.

    Continuous: from ``1e-2`` of the slowest scale (lowest ``w0``, lowest ``sqrt(k/m)``) to 30×
    the fastest (highest ``w0``, ``1/tau``), ``per_decade`` points per decade; shape ``(n,)``.

    Sampled (``data.rate_hz > 0``): normalised frequencies ``θ = ωT`` log-spaced from
    ``min(1e-2·slow·T, w0_lo·T/10)`` up to π, merged with a linear grid over ``[0.5, π]`` and
    points crowding toward Nyquist (``θ = π(1 − 10^{-m})``); returned as ``ω = θ·rate_hz``
    (rad/s, ≤ π·rate_hz).

    Parameters
    ----------
    data : DesignData
    per_decade : int

    Returns
    -------
    ndarray of float, shape (n,)
    """
    w0_lo, w0_hi = _range(data, "w0")
    k_lo, k_hi = _range(data, "k")
    m_max = float(data.masses[1])
    slow = min(w0_lo, math.sqrt(max(k_lo, 1e-9) / max(m_max, 1e-9)), 1.0)
    if data.sampled:
        period = 1.0 / data.rate_hz
        th_lo = min(1e-2 * slow * period, 0.1 * w0_lo * period)
        lo, hi = math.log10(th_lo), math.log10(math.pi)
        theta = np.logspace(lo, hi, int(math.ceil(per_decade * (hi - lo))) + 1)
        near = math.pi * (1.0 - np.array([1e-1, 3e-2, 1e-2, 3e-3, 1e-3]))
        theta = np.union1d(np.union1d(theta, np.linspace(0.5, math.pi, 16)), near)
        return np.minimum(theta, math.pi) * data.rate_hz
    fast = max(w0_hi, math.sqrt(max(k_hi, 1.0) / max(float(data.masses[0]), 1e-6)))
    if data.tau > 0:
        fast = max(fast, 3.0 / data.tau)
    lo, hi = math.log10(1e-2 * slow), math.log10(30.0 * fast)
    return np.logspace(lo, hi, int(math.ceil(per_decade * (hi - lo))) + 1)


def constraint_points(data: DesignData, omega: NDArray[np.float64]) -> EvalPoints:
    """The evaluation points of the stability constraints at ``omega`` (rad/s).

    Continuous controller: ``s = jω`` with the delay ``exp(−jωτ)``.  Sampled controller: the
    exact criterion of docs/theory.md §2b at ``θ = ω/rate_hz`` (clipped to π), with the
    controller's ``z^{-d}``.

    Parameters
    ----------
    data : DesignData
    omega : ndarray of float, shape (n,)
        Frequencies, rad/s.

    Returns
    -------
    EvalPoints
    """
    w = np.asarray(omega, dtype=float)
    if data.sampled:
        return EvalPoints.sampled(np.minimum(w / data.rate_hz, math.pi), data.rate_hz, data.delay_samples)
    return EvalPoints.continuous(w, data.tau)


def normaliser(data: DesignData, omega: NDArray[np.float64]) -> NDArray[np.float64]:
    """Fixed per-frequency scale of the 3c form ``Q = a² − 2a Re p − (Im p)²``, shape of ``omega``.

    .. math:: N(\\omega) = a_0 \\left(a_0 + 2 k_{ref}^2/\\omega^2\\right), \\quad a_0 = 2 b_m b_s

    with the smallest corner dampings and the geometric middle of the ``k`` range: ``Q/N`` is
    of order one both near DC (``Q ≈ 2a k²/ω²``) and at high frequency (``Q → a²``).

    Parameters
    ----------
    data : DesignData
    omega : ndarray of float
        Frequencies, rad/s.

    Returns
    -------
    ndarray of float, shape of ``omega``
    """
    a0 = 2.0 * float(data.stab[0, 1] * data.stab[0, 3])
    k_lo, k_hi = _range(data, "k")
    k_ref = math.sqrt(max(k_lo, 1e-9) * max(k_hi, 1e-9))
    return a0 * (a0 + 2.0 * k_ref ** 2 / np.asarray(omega) ** 2)


def padded(omega: NDArray[np.float64], size: int) -> NDArray[np.float64]:
    """``omega`` sorted and padded to ``size`` by repeating its last value.

    Parameters
    ----------
    omega : ndarray of float, shape (n,)
    size : int
        Compiled number of slots (>= n).

    Returns
    -------
    ndarray of float, shape (size,)
    """
    w = np.sort(np.asarray(omega, dtype=float))
    if len(w) > size:
        raise ValueError(f"{len(w)} constraint frequencies exceed the compiled size {size}")
    return np.concatenate([w, np.full(size - len(w), w[-1])])


def unpadded(omega: NDArray[np.float64]) -> NDArray[np.float64]:
    """A :func:`padded` sample without its padding: its repeats of the highest frequency dropped.

    Parameters
    ----------
    omega : ndarray of float, shape (size,)
        Sorted, as :func:`padded` returns it.

    Returns
    -------
    ndarray of float, shape (n,)
    """
    w = np.asarray(omega, dtype=float)
    return w[: len(w) - int(np.count_nonzero(w == w[-1])) + 1]


def _range(data: DesignData, name: str) -> tuple[float, float]:
    if name in data.free:
        i = data.free.index(name)
        return float(data.lo[i]), float(data.hi[i])
    v = float(data.fixed[GAIN_NAMES.index(name)])
    return v, v
