"""Force noise from encoder quantization through the discrete estimators (synth.model.noise)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from synth.errors import InputError
from synth.model.controller import acceleration_filter, velocity_filter
from synth.model.noise import force_noise, quadrature
from synth.model.twoport import Gains
from synth.optimize.data import design_data
from synth.spec.load import load_problem


RATE = 1000.0


def _reference(g: Gains, q_m: float, q_s: float, n: int = 400_000) -> tuple[float, float]:
    """Midpoint rule on a very fine grid with the discrete filters' own responses."""
    theta = math.pi * (np.arange(n) + 0.5) / n
    v = velocity_filter(g.w0, RATE).response(theta * RATE)
    a = acceleration_filter(g.w0, RATE).response(theta * RATE)
    c = np.mean(np.abs(g.b_c * v + g.k) ** 2)
    hm = np.mean(np.abs(g.m_m_ff * a + (g.b_m_ff + g.b_c) * v + g.k) ** 2)
    hs = np.mean(np.abs(g.m_s_ff * a + (g.b_s_ff + g.b_c) * v + g.k) ** 2)
    return math.sqrt(q_s ** 2 / 12 * hm + q_m ** 2 / 12 * c), math.sqrt(q_m ** 2 / 12 * hs + q_s ** 2 / 12 * c)


@pytest.mark.parametrize("w0", [12.566, 75.4, 377.0, 1500.0])
def test_matches_a_fine_integration_of_the_discrete_filters(w0: float) -> None:
    g = Gains(k=800.0, w0=w0, m_m_ff=0.05, b_m_ff=-0.4, m_s_ff=0.3, b_s_ff=0.7, b_c=1.5)
    fn = force_noise(g, 5e-6, 2e-6, RATE)
    ref_m, ref_s = _reference(g, 5e-6, 2e-6)
    assert fn.master == pytest.approx(ref_m, rel=1e-7)
    assert fn.slave == pytest.approx(ref_s, rel=1e-7)
    assert fn.rms == max(fn.master, fn.slave)


def test_coupling_alone_is_the_exact_white_noise_floor() -> None:
    # no estimator in the loop: each command is k (n_other - n_own), variance k² (q_m² + q_s²)/12
    fn = force_noise(Gains(k=1000.0, w0=75.0), 5e-6, 2e-6, RATE)
    exact = 1000.0 * math.sqrt((5e-6 ** 2 + 2e-6 ** 2) / 12)
    assert fn.master == pytest.approx(exact, rel=1e-12)
    assert fn.slave == pytest.approx(exact, rel=1e-12)


def test_acceleration_feedforward_noise_is_linear_in_the_gain_and_grows_with_w0() -> None:
    one = force_noise(Gains(k=0.0, w0=100.0, m_s_ff=0.1), 1e-5, 0.0, RATE).slave
    two = force_noise(Gains(k=0.0, w0=100.0, m_s_ff=0.2), 1e-5, 0.0, RATE).slave
    assert two == pytest.approx(2 * one, rel=1e-12)
    sig = [force_noise(Gains(k=0.0, w0=w0, m_s_ff=0.1), 1e-5, 0.0, RATE).slave for w0 in (20, 50, 100, 200, 400)]
    assert all(b > a for a, b in zip(sig, sig[1:]))
    # at high frequency |A| -> w0², so sigma cannot exceed m w0² q/√12
    assert sig[2] < 0.1 * 100.0 ** 2 * 1e-5 / math.sqrt(12)
    assert sig[2] > 0.5 * 0.1 * 100.0 ** 2 * 1e-5 / math.sqrt(12)
    # the master command carries only the coupling here
    assert force_noise(Gains(k=0.0, w0=100.0, m_s_ff=0.1), 1e-5, 0.0, RATE).master == 0.0


def test_quadrature_weights_sum_to_one_inside_the_interval() -> None:
    t2, w2 = quadrature(50)
    assert np.all((t2 > 0) & (t2 < math.pi)) and w2.sum() == pytest.approx(1.0, rel=1e-14)


BASE = {
    "name": "noise_input",
    "robot": {"master": {"mass": 0.2, "damping": 2.0}, "slave": {"mass": 0.5, "damping": 5.0}},
    "controller": {"rate_hz": 1000, "gains": {"k": 500.0, "w0": 60.0}},
    "environments": [{"stiffness": 200.0}],
    "constraints": {"force_noise_rms_max": 0.01},
}


def test_limit_needs_a_rate_and_an_encoder() -> None:
    with pytest.raises(InputError, match="encoder_resolution"):
        design_data(load_problem(BASE).joints[0])
    raw = {**BASE, "robot": {"master": {"mass": 0.2, "damping": 2.0, "encoder_resolution": 1e-5},
                             "slave": {"mass": 0.5, "damping": 5.0}}}
    data = design_data(load_problem(raw).joints[0])
    assert data.noise == (1e-5, 0.0, 1000.0, 0.01)
    raw["controller"] = {"gains": {"k": 500.0, "w0": 60.0}}
    with pytest.raises(InputError, match="rate_hz"):
        design_data(load_problem(raw).joints[0])


@pytest.mark.parametrize("d", [0, 2])
def test_noise_is_the_discrete_controllers_and_the_optimizer_agrees(d: int) -> None:
    """force_noise reads the shipped DiscreteController (V, A, damper estimator, delay); the
    optimizer's own noise terms (constraints.noise_terms) give the same variances."""
    from synth.model.controller import DiscreteController
    from synth.optimize.constraints import N_NOISE, noise_terms

    g = Gains(k=800.0, w0=130.0, m_m_ff=0.05, b_m_ff=-0.4, m_s_ff=0.3, b_s_ff=0.7, b_c=1.5)
    q_m, q_s = 5e-6, 2e-6
    theta, w = quadrature(N_NOISE)
    k11, k12, k21 = DiscreteController.build(g, RATE, d).k_entries(theta)
    master = q_s ** 2 / 12 * (w @ np.abs(k12) ** 2) + q_m ** 2 / 12 * (w @ np.abs(k11) ** 2)
    slave = q_m ** 2 / 12 * (w @ np.abs(k21) ** 2) + q_s ** 2 / 12 * (w @ np.abs(k11) ** 2)
    fn = force_noise(g, q_m, q_s, RATE, n=N_NOISE, delay_samples=d)
    assert fn.master == pytest.approx(math.sqrt(master), rel=1e-12)
    assert fn.slave == pytest.approx(math.sqrt(slave), rel=1e-12)
    vec = np.array([g.k, g.w0, g.m_m_ff, g.b_m_ff, g.m_s_ff, g.b_s_ff, g.b_c])
    nt = noise_terms(vec, RATE, ("m_s_ff", "b_s_ff"))
    m2, s2 = nt.variances(q_m, q_s, np.array([[g.m_s_ff, g.b_s_ff]]))
    assert math.sqrt(m2) == pytest.approx(fn.master, rel=1e-10)
    assert math.sqrt(s2[0]) == pytest.approx(fn.slave, rel=1e-10)
