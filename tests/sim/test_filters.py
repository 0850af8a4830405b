"""synth.sim.filters: the metrics' zero-phase low-pass equals scipy.signal's sosfiltfilt(butter(4, ...))."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.signal import butter, sosfilt, sosfiltfilt

from synth.sim import filters as F


@pytest.mark.parametrize("fs", [333.3, 1000.0, 4000.0, 20000.0])
@pytest.mark.parametrize("order", [2, 4, 6])
def test_sections_equal_scipy_butter(fs: float, order: int) -> None:
    ours = F.butter_lowpass_sos(order, 20.0, fs)
    ref = butter(order, 20.0, fs=fs, output="sos")
    assert ours.shape == ref.shape
    np.testing.assert_allclose(ours, ref, rtol=1e-12, atol=1e-15)


@pytest.mark.parametrize("n", [16, 17, 40, 5000])
def test_filtfilt_equals_scipy(n: int) -> None:
    rng = np.random.default_rng(n)
    x = np.cumsum(rng.normal(size=n)) + np.sin(np.arange(n) * 0.3)
    ref = sosfiltfilt(butter(4, 20.0, fs=1000.0, output="sos"), x)
    got = F.lowpass_filtfilt(x, 20.0, 1000.0)
    np.testing.assert_allclose(got, ref, rtol=1e-10, atol=1e-12 * np.max(np.abs(ref)))


def test_sosfilt_with_state_equals_scipy() -> None:
    sos = butter(4, 50.0, fs=1000.0, output="sos")
    x = np.random.default_rng(1).normal(size=300)
    zi = np.array([[0.3, -0.1], [0.2, 0.05]])
    y_ref, zf_ref = sosfilt(sos, x, zi=zi)
    y, zf = F.sosfilt(sos, x, zi)
    np.testing.assert_allclose(y, y_ref, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(zf, zf_ref, rtol=1e-12, atol=1e-14)
    assert zi.tolist() == [[0.3, -0.1], [0.2, 0.05]]       # the caller's state is not modified


def test_constant_passes_unchanged_and_ripple_is_removed() -> None:
    t = np.arange(2000) / 1000.0
    np.testing.assert_allclose(F.lowpass_filtfilt(np.full(2000, 2.5), 20.0, 1000.0), 2.5, rtol=1e-12)
    y = F.lowpass_filtfilt(np.sin(2 * np.pi * 200.0 * t), 20.0, 1000.0)
    assert np.max(np.abs(y[100:-100])) < 1e-3                # 200 Hz is 80 dB down after both passes
    y = F.lowpass_filtfilt(np.sin(2 * np.pi * 2.0 * t), 20.0, 1000.0)
    assert np.max(np.abs(y[100:-100] - np.sin(2 * np.pi * 2.0 * t[100:-100]))) < 1e-3   # pass band: no lag


@pytest.mark.parametrize("order, cutoff, fs", [(3, 20.0, 1000.0), (0, 20.0, 1000.0), (4, 500.0, 1000.0), (4, 0.0, 1000.0)])
def test_invalid_design_is_refused(order: int, cutoff: float, fs: float) -> None:
    with pytest.raises(ValueError):
        F.butter_lowpass_sos(order, cutoff, fs)


def test_too_short_signal_is_refused() -> None:
    with pytest.raises(ValueError, match="more than 15 samples"):
        F.lowpass_filtfilt(np.ones(15), 20.0, 1000.0)
