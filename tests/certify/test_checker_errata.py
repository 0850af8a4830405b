"""The checker (synth.certify.checker) on the errata of docs/theory.md §3, as numbers.

Every reference value here is computed independently of synth.certify (tests/oracle.py: the
two-port entries written out again from docs/theory.md §1, extrema found with scipy, the boundary
of the worked example found by root-finding on the minimum of Llewellyn's quadratic form)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from synth.certify.checker import certify, certify_box, eta
from synth.certify.rules import exact_boundary
from synth.model.twoport import Gains, Plant, TwoPort
from synth.spec.problem import Controller

from oracle import min_quad_form, worked_example_boundary


# the worked example of docs/theory.md §3 (masses do not enter absolute stability; these are the
# paper_example problem's)
PLANT = Plant(m_m=0.2, b_m=5.0, m_s=0.7, b_s=25.0)
K = 1000.0
W0 = 2 * math.pi * 12
GAINS = Gains(k=K, w0=W0)


# --------------------------------------------------------------------------------------------
# the worked example: m_s_ff = 0.64 stable, 0.66 unstable, boundary 0.6488 at 53.3 rad/s


def test_worked_example_064_stable_066_unstable() -> None:
    v64 = certify(TwoPort(PLANT, GAINS.with_(m_s_ff=0.64)))
    v66 = certify(TwoPort(PLANT, GAINS.with_(m_s_ff=0.66)))
    assert v64.absolutely_stable and v64.certificate == "exact"
    assert not v66.absolutely_stable and v66.certificate == "exact" and v66.binding == "3c"
    assert v64.min_eta == pytest.approx(1.01322, abs=1e-4)
    assert v66.min_eta == pytest.approx(0.98348, abs=1e-4)
    assert 53.0 < v64.worst_frequency_rad_s < 53.7 and 53.0 < v66.worst_frequency_rad_s < 53.7
    # the reported minimum is η at the reported frequency
    for v, m in ((v64, 0.64), (v66, 0.66)):
        tp = TwoPort(PLANT, GAINS.with_(m_s_ff=m))
        assert eta(tp, np.array([v.worst_frequency_rad_s]))[0] == pytest.approx(v.min_eta, rel=1e-12)


def test_worked_example_boundary_by_bisection() -> None:
    boundary = worked_example_boundary()
    b = exact_boundary([PLANT], GAINS, Controller(), "m_s_ff", hi=2.0, xtol=1e-12)
    assert b == pytest.approx(0.6488, abs=1e-3)
    assert b == pytest.approx(boundary, rel=1e-8)          # the checker's boundary is the true one
    q_min, w_star = min_quad_form(PLANT, GAINS.with_(m_s_ff=boundary))
    assert w_star == pytest.approx(53.3, abs=0.1)
    v = certify(TwoPort(PLANT, GAINS.with_(m_s_ff=b)))
    assert v.absolutely_stable
    assert v.min_eta == pytest.approx(1.0, abs=1e-6)
    assert v.worst_frequency_rad_s == pytest.approx(w_star, rel=1e-4)


@pytest.mark.parametrize("side, stable", [(-1, True), (+1, False)])
def test_worked_example_both_sides_at_1e_6(side: int, stable: bool) -> None:
    boundary = worked_example_boundary()
    m = boundary * (1 + side * 1e-6)
    v = certify(TwoPort(PLANT, GAINS.with_(m_s_ff=m)))
    assert v.absolutely_stable is stable
    assert (min_quad_form(PLANT, GAINS.with_(m_s_ff=m))[0] >= 0) is stable                  # the reference agrees
    assert abs(v.min_eta - 1) < 1e-5                             # right at the edge, either way


# --------------------------------------------------------------------------------------------
# Colgate & Schenkel: with delay tau, 3a needs b_m >= k tau (b > KT/2 for a wall sampled at 1/T)

TAU_1KHZ = 0.5e-3


@pytest.mark.parametrize("b_m, stable, re_min", [(0.4, False, -0.1), (0.6, True, 0.1)])
def test_colgate_schenkel_pair(b_m: float, stable: bool, re_min: float) -> None:
    v = certify(TwoPort(Plant(0.2, b_m, 0.7, 25.0), GAINS, TAU_1KHZ))
    assert v.certificate == "grid"
    assert v.absolutely_stable is stable
    c3a = next(c for c in v.conditions if c.name == "3a")
    assert c3a.holds is stable
    assert c3a.value == pytest.approx(re_min, abs=1e-6)          # inf Re z11 = b_m - k tau
    assert v.binding == ("3c" if stable else "3a")              # stable: 3c has the least margin
    # the same plant without delay is stable either way (3a, 3b are "always satisfied" only then)
    assert certify(TwoPort(Plant(0.2, b_m, 0.7, 25.0), GAINS)).absolutely_stable


@pytest.mark.parametrize("side, holds", [(-1, False), (+1, True)])
def test_colgate_schenkel_boundary_both_sides(side: int, holds: bool) -> None:
    """3a at b_m = k tau (1 ± 1e-6); just above it 3c, not 3a, is what fails (Re z11 ≈ 0 at DC)."""
    b_m = K * TAU_1KHZ * (1 + side * 1e-6)
    v = certify(TwoPort(Plant(0.2, b_m, 0.7, 25.0), GAINS, TAU_1KHZ))
    c3a = next(c for c in v.conditions if c.name == "3a")
    assert c3a.holds is holds
    assert c3a.value == pytest.approx(side * 1e-6 * K * TAU_1KHZ, rel=1e-3)
    assert not v.absolutely_stable
    assert v.binding == ("3c" if holds else "3a")


def test_colgate_schenkel_slave_side_is_3b() -> None:
    v = certify(TwoPort(Plant(0.2, 25.0, 0.7, 0.4), GAINS, TAU_1KHZ))
    assert not v.absolutely_stable and v.binding == "3b"
    assert next(c for c in v.conditions if c.name == "3b").value == pytest.approx(-0.1, abs=1e-6)
    assert certify(TwoPort(Plant(0.2, 25.0, 0.7, 0.6), GAINS, TAU_1KHZ)).absolutely_stable


def test_box_certifies_the_worst_corner() -> None:
    corners = [Plant(0.2, b, 0.7, 25.0) for b in (0.4, 0.6)]
    v = certify_box(corners, GAINS, TAU_1KHZ)
    assert not v.absolutely_stable and v.binding == "3a" and v.corner == {"m_m": 0.2, "b_m": 0.4, "m_s": 0.7, "b_s": 25.0}
