"""The discrete controller that runs at ``rate_hz``: one object for certificate, simulation and export.

At sample ``n`` the controller reads the position samples ``x_m[n]``, ``x_s[n]``, runs its
estimators and holds the forces (zero-order hold) until ``n + 1``.  With ``d`` whole samples of
output delay,

.. math::

    f_{cm} = K_{12}(z)\\,x_s - K_{11}(z)\\,x_m, \\qquad
    f_{cs} = K_{21}(z)\\,x_m - K_{11}(z)\\,x_s,

    K_{11} = z^{-d}\\,(k + b_c D(z)), \\quad
    K_{12} = z^{-d}\\,(k + m_m^{ff} A(z) + b_m^{ff} V(z) + b_c D(z)), \\quad
    K_{21} = z^{-d}\\,(k + m_s^{ff} A(z) + b_s^{ff} V(z) + b_c D(z)),

where ``V`` and ``A`` are the Tustin images (pre-warped at ``w0``) of ``s·F1`` and ``s²·F2`` and
``D`` is the coupling damper's estimator.

Why the damper uses the filtered velocity ``D = V`` and not a backward difference
``(1 - z⁻¹)/T``: in the sampled criterion the damper enters ``Re Z11`` as
``-(T/2) Re[(1 + j/t) b_c D]`` with ``t = tan(θ/2)``.  A backward difference gives
``+b_c cos θ``, which *subtracts* ``b_c`` at Nyquist (Colgate & Schenkel's ``b > KT/2 + |B|``);
the undamped Tustin differentiator adds ``b_c`` everywhere but has a pole on the unit circle at
``z = -1``; the filtered Tustin velocity adds ``≈ b_c`` below ``w0`` and subtracts only
``b_c·w0·T/2`` at Nyquist, with its pole strictly inside the unit circle.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

Complex = NDArray[np.complex128]

__all__ = ["DiscreteFilter", "DiscreteController", "velocity_filter", "acceleration_filter"]


def _horner(c: tuple[float, ...], x: Complex) -> Complex:
    """``Σ c_i x^i`` by Horner's rule (``c`` ascending and short: no polyval overhead on a hot path)."""
    out = np.full(x.shape, c[-1], dtype=complex)
    for ci in c[-2::-1]:
        out *= x
        out += ci
    return out


@dataclass(frozen=True)
class DiscreteFilter:
    """A rational filter in ``z⁻¹``: ``y[n] = Σ b_i x[n-i] - Σ_{i≥1} a_i y[n-i]`` (``a[0] = 1``).

    Attributes
    ----------
    b, a : tuple of float
        Numerator and denominator coefficients in powers of ``z⁻¹`` (scipy.signal convention).
    rate_hz : float
    """

    b: tuple[float, ...]
    a: tuple[float, ...]
    rate_hz: float

    def to_json(self) -> dict[str, list[float]]:
        """``{"b": [...], "a": [...]}`` as the report's ``discrete`` block gives it."""
        return {"b": list(self.b), "a": list(self.a)}

    def at(self, zinv: ArrayLike) -> Complex:
        """Value of the filter at ``z⁻¹`` (any shape).

        Parameters
        ----------
        zinv : array_like of complex
            Points ``z⁻¹``; on the unit circle ``exp(-jθ)`` for the frequency response.

        Returns
        -------
        ndarray of complex
            ``B(z⁻¹) / A(z⁻¹)``, the shape of ``zinv``.
        """
        zinv = np.asarray(zinv, dtype=complex)
        return _horner(self.b, zinv) / _horner(self.a, zinv)

    def response(self, omega: ArrayLike) -> Complex:
        """Frequency response at ``omega`` rad/s (``z = exp(jωT)``, ``T = 1/rate_hz``).

        Parameters
        ----------
        omega : array_like of float
            Angular frequencies, rad/s (any shape; meaningful up to Nyquist ``π·rate_hz``).

        Returns
        -------
        ndarray of complex
            The filter's value at ``z⁻¹ = exp(-jωT)``, the shape of ``omega``.
        """
        return self.at(np.exp(-1j * np.asarray(omega, dtype=float) / self.rate_hz))


def _tustin(num: list[float], den: list[float], rate_hz: float, warp_rad_s: float) -> DiscreteFilter:
    """Bilinear image of ``num(s)/den(s)`` (descending powers of s), pre-warped at ``warp_rad_s``.

    With ``s = c (1 − z⁻¹)/(1 + z⁻¹)`` and ``n`` the larger degree, multiplying through by
    ``(1 + z⁻¹)ⁿ`` gives ``Σ_i p_i cⁱ (1 − z⁻¹)ⁱ (1 + z⁻¹)ⁿ⁻ⁱ`` for each polynomial ``Σ_i p_i sⁱ``,
    in ascending powers of ``z⁻¹`` (numpy only: scipy.signal costs a process ~0.8 s to import).
    """
    c = warp_rad_s / math.tan(warp_rad_s / (2.0 * rate_hz))
    n = max(len(num), len(den)) - 1
    P = np.polynomial.polynomial

    def image(coeffs: list[float]) -> NDArray[np.float64]:
        out = np.zeros(n + 1)
        for i, p_i in enumerate(reversed(coeffs)):            # p_i multiplies s^i
            if p_i:
                term = P.polymul(P.polypow([1.0, -1.0], i), P.polypow([1.0, 1.0], n - i))
                out[:term.size] += p_i * c ** i * term
        return out

    b, a = image(num), image(den)
    return DiscreteFilter(tuple(float(x) for x in b / a[0]), tuple(float(x) for x in a / a[0]), rate_hz)


def _canonical_ss(b: NDArray[np.float64], a: NDArray[np.float64]) -> tuple[NDArray[np.float64], ...]:
    """Controller canonical form ``(A, B, C, D)`` of ``b(z⁻¹)/a(z⁻¹)`` (equal lengths, ``a[0] ≠ 0``).

    The realisation scipy.signal.tf2ss gives: ``A`` has ``−a[1:]/a[0]`` on its first row and ones
    on its subdiagonal, ``B = e₁``, ``C = b[1:] − b[0] a[1:]`` (normalised), ``D = b[0]``.
    """
    b, a = b / a[0], a / a[0]
    n = a.size - 1
    A = np.zeros((n, n))
    if n:
        A[0] = -a[1:]
        A[1:, :-1] = np.eye(n - 1)
    B = np.zeros((n, 1))
    if n:
        B[0, 0] = 1.0
    C = (b[1:] - b[0] * a[1:]).reshape(1, n)
    return A, B, C, np.array([[b[0]]])


def _check(w0: float, rate_hz: float) -> None:
    if not (w0 > 0 and rate_hz > 0):
        raise ValueError(f"w0 and rate_hz must be > 0, got {w0}, {rate_hz}")
    if w0 >= math.pi * rate_hz:
        raise ValueError(f"w0 = {w0:g} rad/s must lie below the Nyquist frequency {math.pi * rate_hz:g} rad/s")


def velocity_filter(w0: float, rate_hz: float) -> DiscreteFilter:
    """Estimator of ``s·F1 = s / (1 + s/w0)`` from position samples (Tustin, pre-warped at w0).

    Parameters
    ----------
    w0 : float
        Estimator cut-off, rad/s; ``0 < w0 < π·rate_hz``.
    rate_hz : float
        Controller sample rate, Hz (> 0).

    Returns
    -------
    DiscreteFilter
        ``V(z)``, first order: velocity (m/s) from position samples (m).

    Raises
    ------
    ValueError
        ``w0`` or ``rate_hz`` not > 0, or ``w0`` at or above Nyquist.
    """
    _check(w0, rate_hz)
    return _tustin([w0, 0.0], [1.0, w0], rate_hz, w0)


def acceleration_filter(w0: float, rate_hz: float) -> DiscreteFilter:
    """Estimator of ``s²·F2 = s² / (1 + s/w0)²`` from position samples (Tustin, pre-warped at w0).

    Parameters
    ----------
    w0 : float
        Estimator cut-off (the double pole of ``F2``), rad/s; ``0 < w0 < π·rate_hz``.
    rate_hz : float
        Controller sample rate, Hz (> 0).

    Returns
    -------
    DiscreteFilter
        ``A(z)``, second order: acceleration (m/s²) from position samples (m).

    Raises
    ------
    ValueError
        ``w0`` or ``rate_hz`` not > 0, or ``w0`` at or above Nyquist.
    """
    _check(w0, rate_hz)
    return _tustin([w0 * w0, 0.0, 0.0], [1.0, 2.0 * w0, w0 * w0], rate_hz, w0)


GAIN_ORDER = ("k", "w0", "m_m_ff", "b_m_ff", "m_s_ff", "b_s_ff", "b_c")


@dataclass(frozen=True)
class DiscreteController:
    """The exported sampled controller: gains, estimators, rate and whole-sample delay.

    Build it with :meth:`build`; every consumer (certificate, optimizer data, witness search,
    simulation kernel, firmware export) reads the same coefficients from it.

    Attributes
    ----------
    k, m_m_ff, b_m_ff, m_s_ff, b_s_ff, b_c : float
        Gains, SI units (N/m, kg, N·s/m).
    w0 : float
        Estimator cut-off, rad/s.
    rate_hz : float
        Loop rate; ``T = 1/rate_hz``.
    delay_samples : int
        Whole samples of output delay ``d`` (``z^-d`` on every force).
    velocity, acceleration, damper : DiscreteFilter
        ``V(z)``, ``A(z)`` and the coupling damper's estimator ``D(z)`` (here ``D = V``).
    """

    k: float
    w0: float
    m_m_ff: float
    b_m_ff: float
    m_s_ff: float
    b_s_ff: float
    b_c: float
    rate_hz: float
    delay_samples: int
    velocity: DiscreteFilter
    acceleration: DiscreteFilter
    damper: DiscreteFilter

    @classmethod
    def build(cls, gains: object, rate_hz: float, delay_samples: int = 0) -> "DiscreteController":
        """The controller of ``gains`` sampled at ``rate_hz`` with ``delay_samples`` of output delay.

        Parameters
        ----------
        gains : object
            Anything with the seven float attributes ``k, w0, m_m_ff, b_m_ff, m_s_ff, b_s_ff, b_c``
            (SI: N/m, rad/s, kg, N·s/m, kg, N·s/m, N·s/m), e.g. :class:`synth.model.twoport.Gains`.
        rate_hz : float
            Loop rate, Hz; the estimators are Tustin images pre-warped at ``w0``.
        delay_samples : int
            Whole samples ``d >= 0`` of output delay (``z^-d`` on every force).

        Returns
        -------
        DiscreteController
            With ``velocity = V(z)``, ``acceleration = A(z)`` and ``damper = V(z)`` (one filter object).

        Raises
        ------
        ValueError
            ``w0`` not in ``(0, π·rate_hz)``, or a negative or fractional delay.
        """
        if int(delay_samples) != delay_samples or delay_samples < 0:
            raise ValueError(f"delay_samples must be a whole number >= 0, got {delay_samples}")
        g = {n: float(getattr(gains, n)) for n in GAIN_ORDER}
        v = velocity_filter(g["w0"], rate_hz)
        return cls(**g, rate_hz=float(rate_hz), delay_samples=int(delay_samples), velocity=v,
                   acceleration=acceleration_filter(g["w0"], rate_hz), damper=v)

    @property
    def period(self) -> float:
        """Sample period ``T = 1/rate_hz``, s."""
        return 1.0 / self.rate_hz

    # -- transfer functions ------------------------------------------------------------------

    def _terms(self, zinv: Complex) -> tuple[Complex, Complex, Complex, Complex]:
        """``(V, A, D, z^-d)`` at ``z⁻¹`` (``D`` evaluated once when it is ``V``; ``z^-d`` = 1 without delay)."""
        v = self.velocity.at(zinv)
        d = v if self.damper == self.velocity else self.damper.at(zinv)
        return v, self.acceleration.at(zinv), d, zinv ** self.delay_samples if self.delay_samples else 1.0

    def k_entries(self, theta: ArrayLike) -> tuple[Complex, Complex, Complex]:
        """``(K11, K12, K21)`` at ``z = exp(jθ)`` (module docstring: the force laws).

        Parameters
        ----------
        theta : array_like of float
            Normalised frequencies ``θ = ωT``, rad/sample (any shape; ``[0, π]`` covers the band).

        Returns
        -------
        K11, K12, K21 : ndarray of complex
            Each the shape of ``theta``, N/m: ``z^-d (k + b_c D)``, ``z^-d (k + m_m_ff A + b_m_ff V + b_c D)``
            and ``z^-d (k + m_s_ff A + b_s_ff V + b_c D)``.
        """
        zinv = np.exp(-1j * np.asarray(theta, dtype=float))
        v, a, d, dl = self._terms(zinv)
        base = self.k + self.b_c * d
        return dl * base, dl * (base + self.m_m_ff * a + self.b_m_ff * v), dl * (base + self.m_s_ff * a + self.b_s_ff * v)

    def state_space(self) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """A discrete realisation ``ξ⁺ = A ξ + B y``, ``u = C ξ + D y``.

        Input ``y = [x_m, x_s]`` (position samples, m), output ``u = [f_cm, f_cs]`` (forces held
        over the next period, N).  The states are the estimators' (controller canonical form of
        ``V``, ``A`` and, unless ``D = V`` shares the velocity states, ``D`` of each arm) followed
        by ``2·d`` delay registers.

        Returns
        -------
        A : ndarray, shape (n, n)
        B : ndarray, shape (n, 2)
        C : ndarray, shape (2, n)
        D : ndarray, shape (2, 2)
        """
        shared = self.damper == self.velocity        # D = V: the damper reads the velocity states
        filters = (self.velocity, self.acceleration) if shared else (self.velocity, self.acceleration, self.damper)
        blocks = []   # (A, B, C, D) of each filter, SISO; b and a padded to one length (powers of z⁻¹)
        for f in filters:
            n = max(len(f.b), len(f.a))
            blocks.append(_canonical_ss(np.pad(np.array(f.b, float), (0, n - len(f.b))),
                                np.pad(np.array(f.a, float), (0, n - len(f.a)))))
        nf = len(blocks)
        # estimator outputs e = [v_m, a_m, (d_m), v_s, a_s, (d_s)] from inputs [x_m, x_s]
        n_est = 2 * sum(b[0].shape[0] for b in blocks)
        Ae = np.zeros((n_est, n_est))
        Be = np.zeros((n_est, 2))
        Ce = np.zeros((2 * nf, n_est))
        De = np.zeros((2 * nf, 2))
        off = 0
        for arm in range(2):
            for j, (a_, b_, c_, d_) in enumerate(blocks):
                n = a_.shape[0]
                Ae[off:off + n, off:off + n] = a_
                Be[off:off + n, arm] = b_[:, 0]
                Ce[nf * arm + j, off:off + n] = c_[0]
                De[nf * arm + j, arm] = d_[0, 0]
                off += n
        # undelayed forces w = G [x_m, x_s, e]; the damper term b_c (d_s - d_m) on the master
        k, bc = self.k, self.b_c
        im, jm = (0, nf) if shared else (2, nf + 2)   # rows of e holding d_m, d_s
        G = np.zeros((2, 2 + 2 * nf))
        G[:, :2] = [[-k, k], [k, -k]]
        G[0, 2 + nf + 0] += self.b_m_ff      # v_s
        G[0, 2 + nf + 1] += self.m_m_ff      # a_s
        G[1, 2 + 0] += self.b_s_ff           # v_m
        G[1, 2 + 1] += self.m_s_ff           # a_m
        G[0, 2 + im] -= bc
        G[0, 2 + jm] += bc
        G[1, 2 + im] += bc
        G[1, 2 + jm] -= bc
        Cw = G[:, 2:] @ Ce
        Dw = G[:, :2] + G[:, 2:] @ De
        d = self.delay_samples
        if d == 0:
            return Ae, Be, Cw, Dw
        n = n_est + 2 * d
        A = np.zeros((n, n))
        B = np.zeros((n, 2))
        C = np.zeros((2, n))
        A[:n_est, :n_est] = Ae
        B[:n_est] = Be
        # register 1 holds w[n-1], register d holds w[n-d]
        A[n_est:n_est + 2, :n_est] = Cw
        B[n_est:n_est + 2] = Dw
        for i in range(1, d):
            r = n_est + 2 * i
            A[r:r + 2, r - 2:r] = np.eye(2)
        C[:, n - 2:] = np.eye(2)
        return A, B, C, np.zeros((2, 2))

    def to_json(self) -> dict[str, object]:
        """The report's ``discrete`` block: estimators, damper estimator and delay."""
        return {"rate_hz": self.rate_hz, "velocity_filter": self.velocity.to_json(),
                "acceleration_filter": self.acceleration.to_json(),
                "coupling_damper_filter": self.damper.to_json(), "delay_samples": self.delay_samples}
