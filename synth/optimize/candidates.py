"""Candidates of the search and the gain vectors the backends exchange.

The coarse grid (with the convex inner problem) and the dense screen score points of the
design space; each becomes a frozen :class:`Candidate`, from which :mod:`synth.optimize.search`
picks the IPOPT starts.  Gains travel between the backends as vectors of shape (7,) in
:data:`~synth.spec.problem.GAIN_NAMES` order (:func:`gains_of`, :func:`vector_of`,
:func:`free_values`); :func:`sampled_ok` and :func:`noise_ok` are the quick screens of a point.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from synth.certify.joint import certify_corners
from synth.certify.verdict import Verdict
from synth.files import jsonable
from synth.model.twoport import Gains, Plant
from synth.optimize.constraints import terms
from synth.optimize.data import DesignData, constraint_points
from synth.spec.problem import GAIN_NAMES, Controller

__all__ = ["Candidate", "candidate", "gains_of", "vector_of", "free_values", "noise_ok", "sampled_ok", "quietest",
           "in_bounds", "binding_corner"]


@dataclass(frozen=True)
class Candidate:
    """A scored point of the coarse grid or of the dense screen: a possible IPOPT start.

    Attributes
    ----------
    index : tuple of int
        Grid index along each searched gain (ties are broken by it: deterministic).
    gains : ndarray of float, shape (7,)
        All gains, :data:`~synth.spec.problem.GAIN_NAMES` order.
    objective : float
        The objective at ``gains`` (the screen's own evaluation for screen points).
    feasible : bool
        The sampled constraints (and the noise limit) hold.
    unit : ndarray of float, shape (n_free,)
        The free gains in the solver's unit box (:meth:`DesignData.to_unit`).
    source : str
        ``"grid"`` (coarse grid with the convex inner problem) or ``"screen"``.
    """

    index: tuple[int, ...]
    gains: NDArray[np.float64]
    objective: float
    feasible: bool
    unit: NDArray[np.float64]
    source: str

    @property
    def design(self) -> Gains:
        """The gains as a :class:`~synth.model.twoport.Gains`."""
        return gains_of(self.gains)


def candidate(data: DesignData, index: tuple[int, ...], gains: NDArray[np.float64], objective: float,
              feasible: bool, source: str) -> Candidate:
    """A :class:`Candidate` with its unit-box position computed.

    Parameters
    ----------
    data : DesignData
    index : tuple of int
    gains : ndarray of float, shape (7,)
    objective : float
    feasible : bool
    source : {"grid", "screen"}

    Returns
    -------
    Candidate
    """
    return Candidate(index, gains, float(objective), bool(feasible), data.to_unit(free_values(data, gains)), source)


def gains_of(g7: NDArray[np.float64]) -> Gains:
    """A gains vector (shape (7,), GAIN_NAMES order) as :class:`~synth.model.twoport.Gains`.

    Parameters
    ----------
    g7 : ndarray of float, shape (7,)

    Returns
    -------
    Gains
    """
    return Gains(**{n: float(v) for n, v in zip(GAIN_NAMES, g7)})


def vector_of(g: Gains) -> NDArray[np.float64]:
    """Inverse of :func:`gains_of`.

    Parameters
    ----------
    g : Gains

    Returns
    -------
    ndarray of float, shape (7,)
    """
    return np.array([getattr(g, n) for n in GAIN_NAMES], dtype=float)


def free_values(data: DesignData, g7: NDArray[np.float64]) -> NDArray[np.float64]:
    """The free gains of a gains vector, ``data.free`` order.

    Parameters
    ----------
    data : DesignData
    g7 : ndarray of float, shape (7,)

    Returns
    -------
    ndarray of float, shape (n_free,)
    """
    return np.array([g7[GAIN_NAMES.index(n)] for n in data.free], dtype=float)


def noise_ok(data: DesignData, g: Gains) -> bool:
    """The force-noise limit holds for ``g`` (:func:`synth.model.noise.force_noise`; True
    without a limit).

    Parameters
    ----------
    data : DesignData
    g : Gains

    Returns
    -------
    bool
    """
    if data.noise is None:
        return True
    from synth.model.noise import force_noise

    q_m, q_s, rate, limit = data.noise
    return force_noise(g, q_m, q_s, rate, delay_samples=data.delay_samples).rms <= limit * (1 + 1e-9)


def sampled_ok(data: DesignData, g7: NDArray[np.float64], omega: NDArray[np.float64]) -> bool:
    """3a–3c (with margin) at the sample frequencies and the noise limit (a screen, not a proof).

    Parameters
    ----------
    data : DesignData
    g7 : ndarray of float, shape (7,)
    omega : ndarray of float, shape (n_omega,)
        Constraint frequencies, rad/s.

    Returns
    -------
    bool
    """
    points = constraint_points(data, omega)
    for c in data.stab:
        t = terms(points, g7, c)
        a = 2 * t.z11.real * t.z22.real
        p = t.z12 * t.z21
        q = a * a - 2 * a * p.real - p.imag ** 2 - data.margin * a * a
        if np.any(t.z11.real < data.margin * c[1]) or np.any(t.z22.real < data.margin * c[3]) or np.any(q < 0):
            return False
    return noise_ok(data, gains_of(g7))


def quietest(data: DesignData) -> NDArray[np.float64]:
    """All gains with the free ones at the least noisy value of their bounds (lowest k and
    w0, feed-forward and b_c nearest zero).

    Parameters
    ----------
    data : DesignData

    Returns
    -------
    ndarray of float, shape (7,)
    """
    g = data.fixed.copy()
    for i, name in enumerate(data.free):
        lo, hi = data.lo[i], data.hi[i]
        g[GAIN_NAMES.index(name)] = lo if name in ("k", "w0") else min(max(0.0, lo), hi)
    return g


def in_bounds(data: DesignData, g: Gains) -> bool:
    """Every free gain of ``g`` within its bounds and every other at its stated value.

    Parameters
    ----------
    data : DesignData
    g : Gains

    Returns
    -------
    bool
    """
    v = vector_of(g)
    free = free_values(data, v)
    fixed_ok = np.array_equal(data.gains_vector(free), v)
    return fixed_ok and bool(np.all(free >= data.lo) and np.all(free <= data.hi))


def binding_corner(box: list[Plant], g: Gains, ctrl: Controller) -> dict[str, float | None]:
    """The corner whose η comes closest to 1 away from DC (where every design has η → 1), by
    the checker run on each corner (once per distinct pair of dampings).

    Parameters
    ----------
    box : list of Plant
        Corners of the robot box.
    g : Gains
    ctrl : Controller
        The problem's ``controller`` block.

    Returns
    -------
    dict
        ``{m_m, b_m, m_s, b_s, min_eta, frequency_rad_s}``.
    """
    best: tuple[float, Plant, Verdict] | None = None
    for p, v in certify_corners(box, g, ctrl):   # the arm masses do not enter η (docs/theory.md §1, §2b)
        score = v.min_eta if v.worst_frequency_rad_s > 0 and math.isfinite(v.min_eta) else math.inf
        if best is None or score < best[0]:
            best = (score, p, v)
    assert best is not None
    _, p, v = best
    return {"m_m": p.m_m, "b_m": p.b_m, "m_s": p.m_s, "b_s": p.b_s, "min_eta": jsonable(v.min_eta),
            "frequency_rad_s": float(v.worst_frequency_rad_s)}
