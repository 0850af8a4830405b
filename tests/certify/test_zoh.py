"""The exact ZOH closed loop of a terminated pair (synth.certify.zoh)."""

from __future__ import annotations


import numpy as np
import pytest

from synth.certify.zoh import Branch, Termination, alias_sum_transfer, closed_loop_matrix, pulse_transfer, spectral_radius

from helpers import build


RATE = 1000.0
DVRK = (0.2, 1.0, 0.71, 1.2)          # m_m, b_m, m_s, b_s


# ------------------------------------------------------------------------------------------
# the exact loop


@pytest.mark.parametrize("theta", [0.01, 0.7, 2.0, 3.1])
def test_pulse_transfer_matches_alias_sum(theta: float) -> None:
    t = Termination(0.05, 0.3, 2000.0, (Branch(0.1, 5e5, 0.2), Branch(0.02, 3e4, 0.0)))
    for term in (t, Termination()):
        g = complex(pulse_transfer(0.2, 1.0, term, 1 / RATE, theta))
        s = alias_sum_transfer(0.2, 1.0, term, 1 / RATE, theta)
        assert abs(g - s) <= 1e-11 * abs(g)


def test_closed_loop_eigenvalues_are_roots_of_the_pulse_characteristic() -> None:
    c = build(k=800.0, m_s_ff=0.003, b_c=0.1)
    h, e = Termination(0.1, 0.5, 3e4, (Branch(0.05, 2e5),)), Termination(0.0, 2.0, 1e5)
    ev = np.linalg.eigvals(closed_loop_matrix(c, *DVRK, h, e))
    # the dominant complex eigenvalue zeroes (1 + G_m K11)(1 + G_s K11) - G_m G_s K12 K21, z = re^{jθ}
    z = ev[np.argmax(np.abs(ev) * (np.abs(ev.imag) > 1e-6))]
    from synth.certify.zoh import _arm, discretize
    gs = []
    for m, b, t in ((0.2, 1.0, h), (0.71, 1.2, e)):
        a_, b_ = _arm(m, b, t)
        ad, bd = discretize(a_, b_, 1 / RATE)
        gs.append(np.linalg.solve(z * np.eye(ad.shape[0]) - ad, bd[:, 0])[0])
    zi = 1 / z
    v, a, d = (f.at(zi) for f in (c.velocity, c.acceleration, c.damper))
    k11 = c.k + c.b_c * d
    k12 = c.k + c.b_c * d + c.m_m_ff * a + c.b_m_ff * v
    k21 = c.k + c.b_c * d + c.m_s_ff * a + c.b_s_ff * v
    t1 = (1 + gs[0] * k11) * (1 + gs[1] * k11)
    t2 = gs[0] * gs[1] * k12 * k21
    assert abs(t1 - t2) <= 1e-6 * (abs(t1) + abs(t2))    # measured 2e-8 (eigenvalue round-off)


def test_free_common_mode_is_marginal_not_unstable() -> None:
    r = spectral_radius(build(k=500.0), *DVRK)
    assert abs(r - 1) < 1e-9
