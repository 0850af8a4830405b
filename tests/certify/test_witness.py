"""Instability witnesses (synth.certify.witness): passive terminations that destabilise unstable designs.

The closed-loop poles are recomputed here independently of synth.witness: the characteristic
polynomial is built with numpy.poly1d from the model's definitions (docs/theory.md §1) and solved by
np.roots; with delay, the witness root is checked on the true characteristic function with
exp(-sτ) evaluated directly.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from synth.certify.checker import certify
from synth.certify.witness import Termination, characteristic, closed_loop_poles, find_witness, growth_rate
from synth.model.twoport import Gains, Plant, TwoPort

from helpers import assert_passive
from oracle import char_poly, z_entries


PLANT = Plant(m_m=0.2, b_m=5.0, m_s=0.7, b_s=25.0)
W0 = 2 * math.pi * 12


def gains(m_s_ff: float, **kw: float) -> Gains:
    return Gains(k=1000.0, w0=W0, m_s_ff=m_s_ff, **kw)


def true_delta(plant: Plant, g: Gains, tau: float, hand: dict[str, float], env: dict[str, float],
               s: complex) -> tuple[complex, float]:
    """Δ(s) with exp(-sτ), written out from docs/theory.md §1, and the size of its two terms."""
    z11, z12, z21, z22 = (complex(z) for z in z_entries(plant, g, s, tau))
    zh = hand["mass"] * s + hand["damping"] + hand["stiffness"] / s
    ze = env["mass"] * s + env["damping"] + env["stiffness"] / s
    t1, t2 = (z11 + zh) * (z22 + ze), z12 * z21
    return t1 - t2, abs(t1) + abs(t2)


def confirmed_witness(plant: Plant, g: Gains, tau: float, v: object) -> dict:
    """``find_witness`` for an unstable verdict, checked: passive terminations, growth > 0, and
    ``s = growth + jω`` a root of the true delayed characteristic function."""
    w = find_witness(plant, g, tau, v)
    assert w is not None and w["growth_rate_1_per_s"] > 0
    assert_passive(w)
    s = complex(w["growth_rate_1_per_s"], w["frequency_rad_s"])
    f, size = true_delta(plant, g, tau, w["hand"], w["environment"], s)
    assert abs(f) < 1e-8 * size
    return w


# --------------------------------------------------------------------------------------------
# the worked example (docs/theory.md §3): boundary m_s_ff = 0.6488 kg at ≈ 53.3 rad/s


def test_worked_example_unstable_has_witness_confirmed_by_poles() -> None:
    g = gains(0.66)
    v = certify(TwoPort(PLANT, g, 0.0))
    assert not v.absolutely_stable
    w = find_witness(PLANT, g, 0.0, v)
    assert w is not None
    assert_passive(w)
    roots = np.roots(char_poly(PLANT, g, w["hand"], w["environment"]).coeffs)
    top = roots[np.argmax(roots.real)]
    assert top.real > 0
    assert w["growth_rate_1_per_s"] > 0
    assert w["growth_rate_1_per_s"] == pytest.approx(top.real, rel=1e-6)
    # the instability oscillates near the frequency where 3c fails
    assert abs(top.imag) == pytest.approx(w["frequency_rad_s"], rel=1e-6)
    assert 40 < abs(top.imag) < 70
    # and the module's own pole computation agrees
    poles = closed_loop_poles(PLANT, g, 0.0, w["hand"], w["environment"])
    assert poles[0].real == pytest.approx(top.real, rel=1e-6)


def test_worked_example_stable_side_has_no_witness() -> None:
    for m in (0.64, 0.645):
        g = gains(m)
        v = certify(TwoPort(PLANT, g, 0.0))
        assert v.absolutely_stable
        assert find_witness(PLANT, g, 0.0, v) is None
        # the construction itself (ignoring the verdict) finds no destabilising termination
        assert find_witness(PLANT, g, 0.0, None) is None
    # just across the boundary a witness exists, with a small growth rate
    w = find_witness(PLANT, gains(0.652), 0.0, None)
    assert w is not None and 0 < w["growth_rate_1_per_s"] < find_witness(PLANT, gains(0.66), 0.0)["growth_rate_1_per_s"]


def test_witness_with_delay_is_a_root_of_the_true_delayed_loop() -> None:
    tau = 1 / (2 * 2000.0)
    g = gains(0.66)
    v = certify(TwoPort(PLANT, g, tau))
    assert not v.absolutely_stable
    w = confirmed_witness(PLANT, g, tau, v)
    s = complex(w["growth_rate_1_per_s"], w["frequency_rad_s"])
    # the same terminations without delay give a different loop: s is not its root
    f0, size0 = true_delta(PLANT, g, 0.0, w["hand"], w["environment"], s)
    assert abs(f0) > 1e-4 * size0
    # Padé orders agree on the dominant confirmed root
    r6, r16 = (growth_rate(PLANT, g, tau, w["hand"], w["environment"], n)[0] for n in (6, 16))
    assert r6 == pytest.approx(w["growth_rate_1_per_s"], rel=1e-6)
    assert r16 == pytest.approx(w["growth_rate_1_per_s"], rel=1e-6)


def test_sampled_wall_3a_failure_has_witness() -> None:
    # docs/theory.md §3: at 1 kHz (tau = 0.5 ms) and k = 1000 N/m, 3a needs b_m >= k·tau = 0.5 N·s/m
    tau = 1 / (2 * 1000.0)
    low = Plant(m_m=0.2, b_m=0.4, m_s=0.7, b_s=25.0)
    v = certify(TwoPort(low, gains(0.0), tau))
    assert not v.absolutely_stable and v.binding == "3a"
    w = find_witness(low, gains(0.0), tau, v)
    assert w is not None and w["growth_rate_1_per_s"] > 0
    assert_passive(w)
    s = complex(w["growth_rate_1_per_s"], w["frequency_rad_s"])
    f, size = true_delta(low, gains(0.0), tau, w["hand"], w["environment"], s)
    assert abs(f) < 1e-8 * size
    high = Plant(m_m=0.2, b_m=0.6, m_s=0.7, b_s=25.0)
    assert certify(TwoPort(high, gains(0.0), tau)).absolutely_stable
    assert find_witness(high, gains(0.0), tau, None) is None


def test_slave_port_3b_failure_has_witness() -> None:
    # a lightly damped slave at 250 Hz: Re z22 < 0 somewhere; the mirrored construction applies
    tau = 1 / (2 * 250.0)
    pl = Plant(m_m=0.5, b_m=30.0, m_s=0.5, b_s=0.5)
    g = Gains(k=2000.0, w0=2 * math.pi * 20)
    v = certify(TwoPort(pl, g, tau))
    assert not v.absolutely_stable and not next(c for c in v.conditions if c.name == "3b").holds
    confirmed_witness(pl, g, tau, v)


def test_damping_feedforward_failure_just_above_dc_has_witness() -> None:
    # (b_s_ff)² > 4 b_m b_s makes η < 1 right above DC (dc_margin < 0), with and without delay
    pl = Plant(m_m=0.3, b_m=1.0, m_s=0.5, b_s=1.0)
    g = Gains(k=500.0, w0=2 * math.pi * 20, b_s_ff=3.0)
    for tau in (0.0, 1 / (2 * 1000.0)):
        v = certify(TwoPort(pl, g, tau))
        assert not v.absolutely_stable
        confirmed_witness(pl, g, tau, v)
    # with b_s_ff = 1.9 < 2 the same design is stable and nothing is found
    g_ok = g.with_(b_s_ff=1.9)
    assert certify(TwoPort(pl, g_ok, 0.0)).absolutely_stable
    assert find_witness(pl, g_ok, 0.0, None) is None


# --------------------------------------------------------------------------------------------
# closed-loop poles helper


def test_closed_loop_poles_match_independent_polynomial_and_stable_terminations() -> None:
    g = gains(0.3, m_m_ff=0.1, b_m_ff=1.0, b_s_ff=2.0, b_c=1.0)
    hand = {"mass": 0.1, "damping": 5.0, "stiffness": 500.0}
    env = {"mass": 0.0, "damping": 2.0, "stiffness": 300.0}
    mine = closed_loop_poles(PLANT, g, 0.0, hand, env)
    ref = np.roots(char_poly(PLANT, g, hand, env).coeffs)
    assert len(mine) == len(ref) == 8
    for r in ref:
        assert np.min(np.abs(mine - r)) <= 1e-6 * max(abs(r), 1.0)
    assert np.all(mine.real < 0)          # an absolutely stable design with passive terminations
    assert np.all(np.diff(mine.real) <= 0)
    rate, root = growth_rate(PLANT, g, 0.0, Termination(**hand), env)
    assert rate == pytest.approx(mine[0].real, rel=1e-9) and rate < 0
    assert characteristic(PLANT, g, 0.0, hand, env, np.array([root])).shape == (1,)


def test_termination_from_any() -> None:
    assert Termination.from_any(None) == Termination()
    assert Termination.from_any({"stiffness": 3.0}) == Termination(0.0, 0.0, 3.0)
    t = Termination(1.0, 2.0, 3.0)
    assert Termination.from_any(t) is t and t.as_dict() == {"mass": 1.0, "damping": 2.0, "stiffness": 3.0}
    assert t.z(np.array([1j]))[0] == pytest.approx(2.0 + 1j * (1.0 - 3.0))


# --------------------------------------------------------------------------------------------
# property set: designs spanning real robots


def random_designs(n: int, seed: int) -> list[tuple[Plant, Gains, float]]:
    rng = np.random.default_rng(seed)

    def lu(a: float, b: float) -> float:
        return float(np.exp(rng.uniform(math.log(a), math.log(b))))

    out = []
    for i in range(n):
        pl = Plant(lu(0.05, 5.0), lu(0.1, 50.0), lu(0.05, 5.0), lu(0.1, 50.0))
        g = Gains(k=lu(50.0, 1e4), w0=2 * math.pi * lu(1.0, 100.0),
                  m_m_ff=rng.uniform(0, 1.5) * pl.m_m * (rng.random() < 0.5),
                  m_s_ff=rng.uniform(0, 1.5) * pl.m_s,
                  b_m_ff=rng.uniform(0, 1.5) * pl.b_m * (rng.random() < 0.3),
                  b_s_ff=rng.uniform(0, 1.5) * pl.b_s * (rng.random() < 0.3),
                  b_c=rng.uniform(0, 0.5) * min(pl.b_m, pl.b_s) * (rng.random() < 0.2))
        tau = 0.0 if i % 2 == 0 else 1.0 / (2.0 * lu(250.0, 2000.0))
        out.append((pl, g, tau))
    return out


def test_witness_for_at_least_95_percent_of_unstable_random_designs() -> None:
    found, unstable, stable_checked = 0, 0, 0
    for pl, g, tau in random_designs(320, seed=2026):
        v = certify(TwoPort(pl, g, tau))
        if v.absolutely_stable:
            if stable_checked < 40:       # no destabilising passive termination exists: none is found
                assert find_witness(pl, g, tau, None) is None, (pl, g, tau)
                stable_checked += 1
            continue
        unstable += 1
        w = find_witness(pl, g, tau, v)
        if w is None:
            continue
        found += 1
        assert_passive(w)
        assert w["growth_rate_1_per_s"] > 0
        s = complex(w["growth_rate_1_per_s"], w["frequency_rad_s"])
        if tau == 0:
            roots = np.roots(char_poly(pl, g, w["hand"], w["environment"]).coeffs)
            assert roots.real.max() == pytest.approx(s.real, rel=1e-6, abs=1e-9 * abs(s)), (pl, g)
        else:
            f, size = true_delta(pl, g, tau, w["hand"], w["environment"], s)
            assert abs(f) < 1e-7 * size, (pl, g, tau)
    assert unstable >= 100 and stable_checked >= 20
    assert found >= 0.95 * unstable, f"{found}/{unstable}"
