"""The continuous side of the exact sampled loop: passive terminations and the terminated arms.

A termination (DESIGN's ``witness`` terminations, docs/problem-format.md) is a passive one-port

.. math::

    z(s) = M s + B + K/s + \\sum_i \\Big(\\frac{1}{M_i s} + \\frac{1}{B_i + K_i/s}\\Big)^{-1}

(mass ``M`` added rigidly to the arm, damper ``B`` and spring ``K`` to ground, branch ``i`` a mass
``M_i`` hung on the arm through a parallel spring ``K_i`` / damper ``B_i``; all ≥ 0).  The arms
driven by held forces are linear ODEs, discretised exactly (zero-order hold) by
:func:`discretize`.  The closed loop with the discrete controller: :mod:`synth.certify.zoh`,
which re-exports these names.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Mapping

import numpy as np
from numpy.typing import ArrayLike, NDArray

Array = NDArray[np.float64]
Complex = NDArray[np.complex128]

__all__ = ["Branch", "Termination", "continuous_arms", "balance", "expm_stack", "expm", "discretize"]


@dataclass(frozen=True)
class Branch:
    """A mass ``mass`` (kg) hung on the arm through a parallel spring ``stiffness`` (N/m) and damper ``damping`` (N·s/m).

    Impedance ``1/(1/(mass·s) + 1/(damping + stiffness/s))``.  A branch with ``mass = 0`` or with
    neither spring nor damper has impedance 0 and is ignored by :func:`continuous_arms`.
    """

    mass: float
    stiffness: float
    damping: float = 0.0

    def z(self, s: ArrayLike) -> Complex:
        """Impedance at ``s`` (any shape).

        Parameters
        ----------
        s : array_like of complex
            Laplace variable, 1/s (``s ≠ 0``); the result has its shape, N·s/m.
        """
        s = np.asarray(s, dtype=complex)
        if not self.active:
            return np.zeros(s.shape, dtype=complex)
        return 1.0 / (1.0 / (self.mass * s) + 1.0 / (self.damping + self.stiffness / s))

    @property
    def active(self) -> bool:
        """True when the branch has a non-zero impedance."""
        return self.mass > 0 and (self.stiffness > 0 or self.damping > 0)

    def to_json(self) -> dict[str, float]:
        """``{"mass", "stiffness", "damping"}``."""
        return {"mass": float(self.mass), "stiffness": float(self.stiffness), "damping": float(self.damping)}


@dataclass(frozen=True)
class Termination:
    """A passive one-port ``mass·s + damping + stiffness/s`` plus ``branches`` (a ``witness`` termination, docs/problem-format.md).

    Attributes
    ----------
    mass, damping, stiffness : float
        kg, N·s/m, N/m; all ≥ 0.
    branches : tuple of Branch
    """

    mass: float = 0.0
    damping: float = 0.0
    stiffness: float = 0.0
    branches: tuple[Branch, ...] = field(default_factory=tuple)

    def __post_init__(self) -> None:
        vals = [self.mass, self.damping, self.stiffness] + [v for b in self.branches
                                                            for v in (b.mass, b.stiffness, b.damping)]
        if not all(math.isfinite(v) and v >= 0 for v in vals):
            raise ValueError(f"termination values must be finite and >= 0, got {vals}")

    def z(self, s: ArrayLike) -> Complex:
        """Impedance at ``s`` (any shape, ``s ≠ 0``).

        Parameters
        ----------
        s : array_like of complex
            Laplace variable, 1/s; the result has its shape, N·s/m.
        """
        s = np.asarray(s, dtype=complex)
        out = self.mass * s + self.damping + self.stiffness / s
        for b in self.branches:
            out = out + b.z(s)
        return out

    def to_json(self) -> dict[str, Any]:
        """``{"mass", "damping", "stiffness", "branches": [{mass, stiffness, damping}, …]}``."""
        out: dict[str, Any] = {"mass": float(self.mass), "damping": float(self.damping),
                               "stiffness": float(self.stiffness)}
        if self.branches:
            out["branches"] = [b.to_json() for b in self.branches]
        return out

    @classmethod
    def from_json(cls, d: "Mapping[str, Any] | Termination | None") -> "Termination":
        """From :meth:`to_json`'s shape (missing keys = 0), a Termination, or None (= nothing attached).

        Parameters
        ----------
        d : mapping, Termination or None
            ``{"mass", "damping", "stiffness", "branches"}`` (SI; the values must be finite and ≥ 0).
        """
        if d is None:
            return cls()
        if isinstance(d, Termination):
            return d
        br = tuple(Branch(float(b.get("mass", 0.0) or 0.0), float(b.get("stiffness", 0.0) or 0.0),
                          float(b.get("damping", 0.0) or 0.0)) for b in d.get("branches", ()) or ())
        return cls(float(d.get("mass", 0.0) or 0.0), float(d.get("damping", 0.0) or 0.0),
                   float(d.get("stiffness", 0.0) or 0.0), br)


def _arm(m: float, b: float, t: Termination) -> tuple[Array, Array]:
    """``(A, B)`` of one terminated arm, states ``[x, v, x_1, v_1, …]`` (branch positions, velocities), input force."""
    br = [x for x in t.branches if x.active]
    n = 2 + 2 * len(br)
    A = np.zeros((n, n))
    B = np.zeros((n, 1))
    mt = m + t.mass
    A[0, 1] = 1.0
    A[1, 0] = -t.stiffness / mt
    A[1, 1] = -(b + t.damping) / mt
    B[1, 0] = 1.0 / mt
    for i, x in enumerate(br):
        r = 2 + 2 * i
        # branch force on the arm: K (x_i - x) + B (v_i - v); its reaction on the branch mass
        A[1, 0] -= x.stiffness / mt
        A[1, 1] -= x.damping / mt
        A[1, r] += x.stiffness / mt
        A[1, r + 1] += x.damping / mt
        A[r, r + 1] = 1.0
        A[r + 1, 0] = x.stiffness / x.mass
        A[r + 1, 1] = x.damping / x.mass
        A[r + 1, r] = -x.stiffness / x.mass
        A[r + 1, r + 1] = -x.damping / x.mass
    return A, B


def continuous_arms(m_m: float, b_m: float, m_s: float, b_s: float, hand: Any, environment: Any
                    ) -> tuple[Array, Array, Array]:
    """Continuous state space of both terminated arms.

    Parameters
    ----------
    m_m, b_m, m_s, b_s : float
        Arm masses (kg) and viscous dampings (N·s/m).
    hand, environment : Termination, its JSON dict, or None
        The terminations of the master and of the slave.

    Returns
    -------
    A : ndarray, shape (n, n)
        States ``[x_m, v_m, (x_i, v_i of the hand branches), x_s, v_s, (environment branches)]``.
    B : ndarray, shape (n, 2)
        Input ``[f_cm, f_cs]`` (N).
    C : ndarray, shape (2, n)
        Output ``[x_m, x_s]`` (m).
    """
    Am, Bm = _arm(m_m, b_m, Termination.from_json(hand))
    As, Bs = _arm(m_s, b_s, Termination.from_json(environment))
    nm, ns = Am.shape[0], As.shape[0]
    A = np.zeros((nm + ns, nm + ns))
    A[:nm, :nm], A[nm:, nm:] = Am, As
    B = np.zeros((nm + ns, 2))
    B[:nm, 0], B[nm:, 1] = Bm[:, 0], Bs[:, 0]
    C = np.zeros((2, nm + ns))
    C[0, 0] = C[1, nm] = 1.0
    return A, B, C


def balance(M: Array, sweeps: int = 8) -> Array:
    """Diagonal scalings ``d`` (powers of two) with ``D⁻¹ M D`` balanced, for a stack ``(g, n, n)``.

    The terminated arms mix ``K/m`` (up to 1e12 1/s²) with 1 in one matrix; balancing brings the
    norm down towards the natural frequencies, so that scaling and squaring needs far fewer
    squarings (each squaring of an unbalanced matrix loses accuracy; measured: spectral radii off
    by 1e-8).  Each sweep rescales every state at once by the power of two nearest to
    ``(row norm / column norm)^{1/4}`` (off-diagonal 1-norms): half of the Parlett–Reinsch step,
    because the neighbours of a state move in the same sweep; a step is kept only where it lowers
    that state's row plus column norm.  Norms measured within 2× of LAPACK's ``gebal``.  The similarity is exact
    in floating point.

    Parameters
    ----------
    M : ndarray, shape (g, n, n)
    sweeps : int
        Parallel passes at most.

    Returns
    -------
    ndarray, shape (g, n)
    """
    n = M.shape[-1]
    A = np.abs(M) * (1.0 - np.eye(n))
    d = np.ones(M.shape[:2])
    for _ in range(sweeps):
        X = A * d[:, None, :] / d[:, :, None]
        c = X.sum(axis=1)
        r = X.sum(axis=2)
        ok = (c > 0) & (r > 0)
        f = np.ones_like(d)
        f[ok] = 2.0 ** np.round(0.25 * np.log2(r[ok] / c[ok]))     # half steps: neighbours move too
        f = np.where(c * f + r / f < 0.95 * (c + r), f, 1.0)
        if np.all(f == 1.0):
            break
        d = d * f
    return d


def expm_stack(M: Array) -> Array:
    """``expm`` of each matrix of a stack ``(g, n, n)``: balancing, then scaling and squaring of a degree-18 Taylor polynomial.

    With ``X = D⁻¹MD / 2^s`` and ``‖X‖₁ ≤ 1/2`` (one ``s`` per matrix) the truncation error is
    below ``0.5^19/19! ≈ 2e-23`` relative; written in numpy because scipy's Padé kernel can be
    500× slower on small matrices when its BLAS spins up threads.

    Parameters
    ----------
    M : ndarray, shape (g, n, n)
        Real matrices.
    """
    d = balance(M)
    Mb = M * d[:, None, :] / d[:, :, None]                               # D⁻¹ M D
    norm = np.max(np.sum(np.abs(Mb), axis=1), axis=1)
    s = np.zeros(norm.shape, dtype=int)
    big = norm > 0.5
    s[big] = np.ceil(np.log2(norm[big] / 0.5)).astype(int)
    X = Mb / (2.0 ** s)[:, None, None]
    eye = np.eye(M.shape[-1])
    E = np.broadcast_to(eye, M.shape).copy()
    for j in range(18, 0, -1):     # Horner: I + X/1 (I + X/2 (I + … ))
        E = eye + (X @ E) / j
    for i in range(int(s.max()) if s.size else 0):
        sel = s > i
        E[sel] = E[sel] @ E[sel]
    return E * d[:, :, None] / d[:, None, :]                            # D E D⁻¹


def expm(M: Array) -> Array:
    """Matrix exponential of one matrix (:func:`expm_stack`).

    Parameters
    ----------
    M : ndarray, shape (n, n)
    """
    return expm_stack(np.asarray(M, dtype=float)[None])[0] if M.size else np.eye(0)


def discretize(A: Array, B: Array, period: float) -> tuple[Array, Array]:
    """Exact ZOH discretisation ``(A_d, B_d)`` from ``expm([[A, B], [0, 0]]·T)``.

    Parameters
    ----------
    A : ndarray, shape (n, n)
        Continuous state matrix.
    B : ndarray, shape (n, m)
        Input matrix of the held inputs.
    period : float
        Hold period ``T``, s.
    """
    n, m = B.shape
    M = np.zeros((n + m, n + m))
    M[:n, :n], M[:n, n:] = A, B
    E = expm(M * period)
    return E[:n, :n], E[:n, n:]
