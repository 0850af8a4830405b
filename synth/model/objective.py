"""Transparency metrics: how far the impedance the user feels is from the environment's.

The default (docs/problem-format.md) is a Bode-plot distance, the complex logarithm of the ratio

.. math::

    J = \\frac{1}{N_e N_\\omega} \\sum_{e} w_e \\sum_{\\omega} \\left| \\ln \\frac{z_t(j\\omega)}{z_e(j\\omega)} \\right|^2

(real part: magnitude error in nepers; imaginary part: phase error in radians), averaged with
the per-environment weights ``w_e`` (normalised to mean 1) over ``objective.points`` log-spaced
frequencies of ``objective.band_hz``.  The other metrics are ``magnitude_db`` (mean squared
error in dB), ``relative`` (mean ``|z_t/z_e - 1|²``, a trap as the objective: see docs/theory.md) and
``worst_case`` (largest ``|ln(z_t/z_e)|`` over band and environments).

These are numpy evaluations used for reporting, by the checkers of a result and by the
optimizer's numpy screen (:func:`metric_values_parts`, the one numpy metric switch); the cvxpy and
CasADi backends build their own symbolic versions.  Transparency as the match of
``z_t`` to ``z_e`` is the criterion of Mahvash & Okamura [1]_ (eq. 7).

References
----------
.. [1] M. Mahvash and A. M. Okamura, "Enhancing Transparency of a Position-Exchange
   Teleoperator," Second Joint EuroHaptics Conference and Symposium on Haptic Interfaces for
   Virtual Environment and Teleoperator Systems (World Haptics), 2007.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from synth.model.twoport import Gains, Plant, TwoPort, band_omega, environment_impedance
from synth.spec.problem import Joint

__all__ = ["METRICS", "ratio", "corner_objectives", "metric_values", "metric_values_parts", "metric_value", "objective", "errors_db_deg"]

METRICS = ("log", "magnitude_db", "relative", "worst_case")


def ratio(joint: Joint, gains: Gains, plant: Plant) -> NDArray[np.complex128]:
    """``z_t / z_e`` over the band for every environment, shape ``(points, n_env)``.

    Parameters
    ----------
    joint : Joint
    gains : Gains
    plant : Plant

    Returns
    -------
    ndarray of complex, shape (points, n_env)
    """
    s, z_e = _band(joint)
    return TwoPort(plant, gains, joint.controller.tau).z_t(s, z_e) / z_e


def _band(joint: Joint) -> tuple[NDArray[np.complex128], NDArray[np.complex128]]:
    """``s = jω`` over the band, shape (points,), and every environment's ``z_e(s)``, shape (points, n_env)."""
    s = 1j * band_omega(joint)
    return s, environment_impedance(s, joint.environments)  # type: ignore[arg-type]


def metric_values(r: NDArray[np.complex128], metric: str, weights: NDArray[np.float64]) -> NDArray[np.float64]:
    """The metric of every leading index of the ratio array ``r`` (:func:`metric_values_parts`).

    Parameters
    ----------
    r : ndarray of complex, shape (..., n_freq, n_env)
        ``z_t / z_e`` over band and environments.
    metric : {"log", "magnitude_db", "relative", "worst_case"}
    weights : ndarray of float, shape (n_env,)
        Environment weights, normalised to mean 1 here.

    Returns
    -------
    ndarray of float, shape ``r.shape[:-2]``
    """
    return metric_values_parts(r.real, r.imag, metric, weights)


def metric_values_parts(re: NDArray[np.float64], im: NDArray[np.float64], metric: str, weights: NDArray[np.float64],
                        scratch: NDArray[np.float64] | None = None) -> NDArray[np.float64]:
    """The metric of every leading index of the ratio ``re + j im`` (the one metric switch).

    ``|ln r|² = (ln |r|)² + (arg r)²`` is evaluated from ``ln(re² + im²) / 2`` and
    ``arctan2(im, re)`` on real arrays: the same two parts numpy's complex logarithm computes,
    several times faster on the optimizer screen's large arrays (agreeing to rounding).

    Parameters
    ----------
    re, im : ndarray of float, shape (..., n_freq, n_env)
        Real and imaginary parts of ``z_t / z_e`` over band and environments.
    metric : {"log", "magnitude_db", "relative", "worst_case"}
    weights : ndarray of float, shape (n_env,)
        Environment weights, normalised to mean 1 here.
    scratch : ndarray of float, optional
        An array of the shape of ``re``.  When given, ``re``, ``im`` and ``scratch`` are the
        evaluation's work space (their values are lost) and no array of their size is allocated.

    Returns
    -------
    ndarray of float, shape ``re.shape[:-2]``
        The mean weighted error over band and environments (``worst_case``: the largest
        weighted ``|ln r|``).
    """
    if metric not in METRICS:
        raise ValueError(f"unknown metric {metric!r}")
    shape = re.shape
    n_freq, n_env = shape[-2:]
    n = n_freq * n_env
    w = np.repeat((weights / weights.mean())[None, :], n_freq, axis=0).reshape(n)   # per (frequency, environment)
    if scratch is None:
        re, im, scratch = np.array(re, dtype=float), np.array(im, dtype=float), np.empty(shape)
    re, im, scratch = (a.reshape(*shape[:-2], n) for a in (re, im, scratch))   # one long axis: fast reductions
    if metric == "relative":
        re -= 1.0                                # |r - 1|²
        re *= re
        im *= im
        re += im
        return (re @ w) / n
    phase = np.arctan2(im, re, out=scratch) if metric in ("log", "worst_case") else None
    re *= re                                     # |r|²
    im *= im
    re += im
    if metric == "magnitude_db":
        np.log10(re, out=re)
        re *= 10.0                               # 20 log10 |r|
        re *= re
        return (re @ w) / n
    assert phase is not None
    np.log(re, out=re)                           # 2 ln |r|
    re *= re
    phase *= phase
    if metric == "worst_case":
        re *= 0.25
        re += phase
        np.sqrt(re, out=re)
        re *= w
        return np.max(re, axis=-1)
    return (0.25 * (re @ w) + phase @ w) / n


def metric_value(r: NDArray[np.complex128], metric: str, weights: NDArray[np.float64]) -> float:
    """One metric from the ratio array ``r`` of shape ``(points, n_env)`` (:func:`metric_values`).

    Parameters
    ----------
    r : ndarray of complex, shape (n_freq, n_env)
    metric : {"log", "magnitude_db", "relative", "worst_case"}
    weights : ndarray of float, shape (n_env,)
        Normalised to mean 1 here.

    Returns
    -------
    float
    """
    return float(metric_values(r, metric, weights))


def objective(joint: Joint, gains: Gains, plants: list[Plant] | None = None, metric: str | None = None) -> float:
    """The joint's objective for ``gains``: its metric, aggregated over the robot box.

    Parameters
    ----------
    joint : Joint
    gains : Gains
    plants : list of Plant, optional
        Corners of the robot box; default the joint's nominal plant.  A robust objective takes
        the ``worst`` corner or the ``mean`` over corners (``objective.robust``).
    metric : str, optional
        Override ``objective.metric``.

    Returns
    -------
    float
    """
    from synth.model.twoport import nominal_plant

    values = corner_objectives(joint, gains, plants or [nominal_plant(joint)], metric)
    return float(max(values) if joint.objective.robust == "worst" else np.mean(values))  # type: ignore[union-attr]


def corner_objectives(joint: Joint, gains: Gains, plants: list[Plant], metric: str | None = None) -> NDArray[np.float64]:
    """The joint's metric for ``gains`` at each plant of ``plants`` (what :func:`objective`
    aggregates), the band and the environments' impedances evaluated once.

    Parameters
    ----------
    joint : Joint
    gains : Gains
    plants : list of Plant
        Corners of the robot box.
    metric : str, optional
        Override ``objective.metric``.

    Returns
    -------
    ndarray of float, shape (len(plants),)
    """
    metric = metric or joint.objective.metric  # type: ignore[union-attr]
    weights = np.array([e.weight for e in joint.environments])  # type: ignore[union-attr]
    s, z_e = _band(joint)
    tau = joint.controller.tau
    return np.array([metric_value(TwoPort(p, gains, tau).z_t(s, z_e) / z_e, metric, weights) for p in plants])


def errors_db_deg(joint: Joint, gains: Gains, plant: Plant) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Magnitude error (dB) and phase error (degrees) of ``z_t/z_e``, each ``(points, n_env)``.

    Parameters
    ----------
    joint : Joint
    gains : Gains
    plant : Plant

    Returns
    -------
    db, deg : ndarray of float, shape (points, n_env) each
    """
    r = ratio(joint, gains, plant)
    return 20.0 * np.log10(np.abs(r)), np.degrees(np.angle(r))
