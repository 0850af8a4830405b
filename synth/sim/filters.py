"""The zero-phase low-pass the metrics smooth a trace with, without importing scipy.signal.

``lowpass_filtfilt(x, cutoff_hz, fs)`` is ``scipy.signal.sosfiltfilt(scipy.signal.butter(4,
cutoff_hz, fs=fs, output="sos"), x)``, rebuilt from the same steps (analogue Butterworth poles,
pre-warped bilinear transform, one second-order section per conjugate pole pair, odd extension of
15 samples at each end, each pass started from the section's steady state): importing
scipy.signal costs a process ~0.5–0.8 s, which was most of a ``solve``'s simulation phase.
The recursion of each section is scipy's (direct form II transposed), compiled by numba when it
is installed (``cache=True``), so the result agrees with scipy's to rounding (the test compares
them).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

__all__ = ["COMPILED", "butter_lowpass_sos", "lowpass_filtfilt", "sosfilt"]

Array = NDArray[np.float64]


def butter_lowpass_sos(order: int, cutoff_hz: float, fs: float) -> Array:
    """Second-order sections of the digital Butterworth low-pass (``scipy.signal.butter(..., output="sos")``).

    Parameters
    ----------
    order : int
        Filter order (even: every section holds a conjugate pole pair).
    cutoff_hz : float
        The -3 dB frequency, Hz (``0 < cutoff_hz < fs / 2``).
    fs : float
        Sampling rate, Hz.

    Returns
    -------
    numpy.ndarray, shape (order // 2, 6)
        Rows ``[b0, b1, b2, 1, a1, a2]``; the gain is in the first row, the pole pair closest to
        the unit circle in the last (scipy's ordering).

    Raises
    ------
    ValueError
        An odd order, or a cutoff outside ``(0, fs/2)``.
    """
    if order < 2 or order % 2:
        raise ValueError(f"order: must be even and >= 2, got {order}")
    wn = 2.0 * cutoff_hz / fs
    if not 0.0 < wn < 1.0:
        raise ValueError(f"cutoff_hz: must lie in (0, fs/2) = (0, {fs / 2:g}), got {cutoff_hz:g}")
    m = np.arange(-order + 1, order, 2)
    p = -np.exp(1j * np.pi * m / (2 * order))            # analogue prototype (scipy.signal.buttap)
    warped = 2.0 * 2.0 * math.tan(math.pi * wn / 2.0)    # pre-warp at fs = 2 (scipy.signal.iirfilter)
    p = warped * p
    k = warped ** order
    fs2 = 4.0                                           # bilinear transform at fs = 2
    pz = (fs2 + p) / (fs2 - p)
    kz = k * float(np.real(1.0 / np.prod(fs2 - p)))
    upper = pz[np.imag(pz) > 0]                          # one pole of each conjugate pair
    upper = upper[np.argsort(np.abs(1.0 - np.abs(upper)))[::-1]]   # closest to the unit circle last
    sos = np.zeros((order // 2, 6))
    for i, q in enumerate(upper):
        sos[i] = (1.0, 2.0, 1.0, 1.0, -2.0 * q.real, q.real * q.real + q.imag * q.imag)
    sos[0, :3] *= kz
    return sos


def _sosfilt(sos: Array, x: Array, zi: Array) -> Array:
    """Cascade of second-order sections over ``x``, direct form II transposed, from state ``zi``
    (shape (n_sections, 2), updated in place); scipy.signal.sosfilt's recursion."""
    n_sec = sos.shape[0]
    y = np.empty_like(x)
    for n in range(x.shape[0]):
        cur = x[n]
        for s in range(n_sec):
            new = sos[s, 0] * cur + zi[s, 0]
            zi[s, 0] = sos[s, 1] * cur - sos[s, 4] * new + zi[s, 1]
            zi[s, 1] = sos[s, 2] * cur - sos[s, 5] * new
            cur = new
        y[n] = cur
    return y


try:  # numba compiles the recursion; without it the same code runs as Python
    import numba

    _sosfilt_c = numba.njit(cache=True, nogil=True)(_sosfilt)
    COMPILED = True
except ImportError:  # pragma: no cover - numba is a declared dependency
    _sosfilt_c = _sosfilt
    COMPILED = False


def sosfilt(sos: Array, x: Array, zi: Array | None = None) -> tuple[Array, Array]:
    """Filter ``x`` through the sections ``sos`` (``scipy.signal.sosfilt`` of a 1-D signal).

    Parameters
    ----------
    sos : numpy.ndarray, shape (n_sections, 6)
        Rows ``[b0, b1, b2, 1, a1, a2]`` (``a0 = 1``).
    x : numpy.ndarray, shape (n,)
        The signal.
    zi : numpy.ndarray, shape (n_sections, 2), optional
        Initial state of each section (default zeros); not modified.

    Returns
    -------
    y : numpy.ndarray, shape (n,)
    zf : numpy.ndarray, shape (n_sections, 2)
        The final state.
    """
    sos = np.ascontiguousarray(sos, dtype=float)
    state = np.zeros((sos.shape[0], 2)) if zi is None else np.array(zi, dtype=float)
    y = _sosfilt_c(sos, np.ascontiguousarray(x, dtype=float), state)
    return y, state


def _sos_zi(sos: Array) -> Array:
    """Steady-state initial conditions of each section for a unit step (``scipy.signal.sosfilt_zi``)."""
    zi = np.empty((sos.shape[0], 2))
    scale = 1.0
    for s in range(sos.shape[0]):
        b, a = sos[s, :3], sos[s, 3:]
        minus_a = np.array([[1.0 + a[1], -1.0], [a[2], 1.0]])       # I − companion(a)ᵀ (scipy.signal.lfilter_zi)
        zi[s] = scale * np.linalg.solve(minus_a, b[1:] - a[1:] * b[0])
        scale *= b.sum() / a.sum()
    return zi


def lowpass_filtfilt(x: Array, cutoff_hz: float, fs: float, order: int = 4) -> Array:
    """Zero-phase Butterworth low-pass of ``x``: ``sosfiltfilt(butter(order, cutoff_hz, fs=fs, output="sos"), x)``.

    Parameters
    ----------
    x : numpy.ndarray, shape (n,)
        The signal; ``n`` must exceed the padding ``3 (order + 1)`` samples.
    cutoff_hz : float
        The -3 dB frequency of one pass, Hz.
    fs : float
        Sampling rate, Hz.
    order : int
        Filter order of one pass (even).

    Returns
    -------
    numpy.ndarray, shape (n,)

    Raises
    ------
    ValueError
        ``x`` too short for the padding, or an invalid order or cutoff.
    """
    sos = butter_lowpass_sos(order, cutoff_hz, fs)
    x = np.asarray(x, dtype=float)
    edge = 3 * (2 * sos.shape[0] + 1)                    # scipy's default padlen for these sections
    if x.ndim != 1 or x.shape[0] <= edge:
        raise ValueError(f"x: must be 1-D with more than {edge} samples, got shape {x.shape}")
    ext = np.concatenate((2 * x[0] - x[edge:0:-1], x, 2 * x[-1] - x[-2:-(edge + 2):-1]))   # odd extension
    zi = _sos_zi(sos)
    y, _ = sosfilt(sos, ext, zi * ext[0])
    y, _ = sosfilt(sos, y[::-1], zi * y[-1])
    return y[::-1][edge:-edge].copy()
