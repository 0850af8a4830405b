"""The symbolic terms of :class:`synth.optimize.nlp.NlpProblem`: one corner's objective over the
band (:func:`corner_terms`, :func:`env_terms`) and the force-noise rows (:func:`noise_rows`).

Complex quantities are ``(real, imaginary)`` pairs of CasADi ``SX`` vectors over frequency
(:mod:`synth.optimize.pairs`); ``ca`` is the ``casadi`` module, passed in so that importing this
module stays cheap.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from synth.optimize.constraints import noise_nodes
from synth.optimize.data import DesignData
from synth.optimize.pairs import add, div, mul, scale

__all__ = ["corner_terms", "env_terms", "noise_rows"]


def corner_terms(ca: Any, data: DesignData, z: tuple[tuple[Any, Any], ...], syms: dict[str, Any]) -> tuple[Any, Any, Any]:
    """One corner's objective terms from its ``(z11, z12, z21, z22)`` on the band: the mean
    weighted metric, the vector ``w_e² err`` (``ne·nb``; the epigraph rows of ``worst_case``)
    and, for a feasible start of the epigraph variables, the worst weighted ``|ln r|``.

    Parameters
    ----------
    ca : module
        ``casadi``.
    data : DesignData
        Fixes the counts and the metric.
    z : tuple of (SX, SX) pairs
        ``(z11, z12, z21, z22)`` over the band (``nb`` points each).
    syms : dict
        The parameter symbols of :class:`~synth.optimize.nlp.NlpProblem` (``band``, ``env``, ``weight``).

    Returns
    -------
    tuple of SX
        ``(total (1,), werr (ne·nb,), worst (1,))``.
    """
    band = syms["band"]
    nb, ne = len(data.band), len(data.env)
    total, worst = 0, 0
    werr = []
    for e in range(ne):
        env = tuple(syms["env"][3 * e + i] for i in range(3))
        err, lerr = env_terms(ca, data, z, env, band)
        w_e = syms["weight"][e]
        werr.append(w_e ** 2 * err)
        total = total + w_e * ca.sum1(err) / (nb * ne)
        worst = ca.fmax(worst, ca.mmax(w_e * ca.sqrt(lerr)))
    return total, ca.vertcat(*werr), worst


def env_terms(ca: Any, data: DesignData, z: tuple[tuple[Any, Any], ...], env: tuple[Any, Any, Any],
               band: Any) -> tuple[Any, Any]:
    """The metric and ``|ln r|²`` at the ``band`` points against one environment ``(m, b, k)``,
    with ``z_t = z11 − z12 z21/(z22 + z_e)``, ``z_e = b + j(mω − k/ω)`` and ``r = z_t/z_e``.

    Parameters
    ----------
    ca : module
    data : DesignData
        Its ``metric`` picks the metric.
    z : tuple of (SX, SX) pairs
        ``(z11, z12, z21, z22)`` at the ``band`` points.
    env : tuple of SX
        The environment's ``(m, b, k)``.
    band : SX
        Band frequencies (``nb``,), rad/s.

    Returns
    -------
    tuple of SX
        ``(metric (nb,), |ln r|² (nb,))``.
    """
    z11, z12, z21, z22 = z
    m_e, b_e, k_e = env
    ze = (b_e + 0 * band, m_e * band - k_e / band)
    zt = add(z11, scale(-1.0, div(mul(z12, z21), add(z22, ze))))
    r = div(zt, ze)
    mag2 = r[0] * r[0] + r[1] * r[1]
    lerr = (0.5 * ca.log(mag2)) ** 2 + ca.atan2(r[1], r[0]) ** 2
    if data.metric in ("log", "worst_case"):
        return lerr, lerr
    if data.metric == "magnitude_db":
        return (10.0 / math.log(10.0) * ca.log(mag2)) ** 2, lerr
    return (r[0] - 1) ** 2 + r[1] ** 2, lerr


def noise_rows(ca: Any, g: dict[str, Any], noise: Any) -> Any:
    """``σ²/limit²`` of the master and slave commands (see :mod:`synth.model.noise`).

    Parameters
    ----------
    ca : module
    g : dict
        Gain name -> its SX expression.
    noise : SX
        ``(q_m, q_s, rate_hz, limit)`` (4,).

    Returns
    -------
    SX
        ``(master, slave)`` (2,).
    """
    q_m, q_s, rate, limit = noise[0], noise[1], noise[2], noise[3]
    theta, wq = noise_nodes()
    t = ca.DM(np.tan(theta / 2.0))
    wq = ca.DM(wq).T
    w0 = g["w0"]
    om = w0 / ca.tan(w0 / (2 * rate)) * t           # s_d = j·om
    den = om * om + w0 * w0
    v = (om * om * w0 / den, om * w0 * w0 / den)     # s_d w0/(s_d + w0)
    acc = mul(v, v)
    cpl = add(scale(g["b_c"], v), (g["k"] + 0 * om, 0 * om))
    var_c = ca.mtimes(wq, cpl[0] ** 2 + cpl[1] ** 2)

    def mean_sq(m_ff: Any, b_ff: Any) -> Any:
        h = add(scale(m_ff, acc), scale(b_ff + g["b_c"], v), (g["k"] + 0 * om, 0 * om))
        return ca.mtimes(wq, h[0] ** 2 + h[1] ** 2)

    master = q_s ** 2 / 12 * mean_sq(g["m_m_ff"], g["b_m_ff"]) + q_m ** 2 / 12 * var_c
    slave = q_m ** 2 / 12 * mean_sq(g["m_s_ff"], g["b_s_ff"]) + q_s ** 2 / 12 * var_c
    return ca.vertcat(master, slave) / limit ** 2
