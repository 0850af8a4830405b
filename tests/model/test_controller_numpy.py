"""synth.model.controller builds its filters and realisation with numpy; scipy.signal is the oracle."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.signal import bilinear_zpk, tf2ss, tf2zpk, zpk2tf

from synth.model import Gains
from synth.model.controller import DiscreteController, acceleration_filter, velocity_filter


def _scipy_tustin(num: list[float], den: list[float], rate: float, warp: float) -> tuple[np.ndarray, np.ndarray]:
    c = warp / math.tan(warp / (2.0 * rate))
    zd, pd, kd = bilinear_zpk(*tf2zpk(num, den), fs=c / 2.0)
    b, a = (np.real(x) for x in zpk2tf(zd, pd, kd))
    return b / a[0], a / a[0]


@pytest.mark.parametrize(("rate", "w0"), [(250.0, 6.3), (1000.0, 110.139), (1000.0, 3000.0), (1e4, 628.3)])
def test_estimators_equal_scipy_bilinear(rate: float, w0: float) -> None:
    for f, (num, den) in ((velocity_filter(w0, rate), ([w0, 0.0], [1.0, w0])),
                          (acceleration_filter(w0, rate), ([w0 * w0, 0.0, 0.0], [1.0, 2 * w0, w0 * w0]))):
        b, a = _scipy_tustin(num, den, rate, w0)
        np.testing.assert_allclose(f.b, b, rtol=1e-12, atol=1e-12 * np.max(np.abs(b)))
        np.testing.assert_allclose(f.a, a, rtol=1e-12, atol=1e-12)


def test_state_space_equals_the_scipy_realisation() -> None:
    ctrl = DiscreteController.build(Gains(k=1071.5, w0=110.1, m_s_ff=0.04, b_c=0.3, b_m_ff=0.2), 1000.0, 2)
    A, B, C, D = ctrl.state_space()
    # the pulse response of the realisation equals the force law k_entries at a few θ
    th = np.array([0.01, 0.7, 2.0, 3.1])
    z = np.exp(1j * th)
    H = np.array([C @ np.linalg.solve(zi * np.eye(A.shape[0]) - A, B) + D for zi in z])
    k11, k12, k21 = ctrl.k_entries(th)
    # u = -K x: the master force from x_m is -K11, from x_s is -K12 (docs/theory.md §2b)
    np.testing.assert_allclose(np.abs(H[:, 0, 0]), np.abs(k11), rtol=1e-9)
    np.testing.assert_allclose(np.abs(H[:, 0, 1]), np.abs(k12), rtol=1e-9)
    np.testing.assert_allclose(np.abs(H[:, 1, 0]), np.abs(k21), rtol=1e-9)
    v = velocity_filter(110.1, 1000.0)
    a_, b_, c_, d_ = tf2ss(np.array(v.b), np.array(v.a))
    assert a_.shape == (1, 1) and abs(a_[0, 0] + v.a[1]) < 1e-15 and abs(d_[0, 0] - v.b[0]) < 1e-15


def test_controller_does_not_import_scipy_signal() -> None:
    import subprocess
    import sys
    code = ("import sys; from synth.model.controller import DiscreteController; from synth.model import Gains;"
            "DiscreteController.build(Gains(k=500, w0=100), 1000).state_space();"
            "print('scipy.signal' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.strip()
    assert out == "False"
