"""Margins at their boundaries, both sides, for a sampled and a continuous problem, and the
located sampled boundaries (``design_margins(..., locate=True)``) against certificate bisection."""

from __future__ import annotations


import pytest

from synth.certify.joint import certify_design
from synth.certify.margins import DELAY_CAP, FACTOR_CAP, design_margins
from synth.model.twoport import Plant, joint_gains, plants
from synth.spec.load import load_problem
from helpers import REPO


CASES = {
    # sampled at 1 kHz, default uncertainty box; m_s_ff's factor is below the cap, b_c's at it
    "sampled": ("davinci_psm.yaml", {"k": 200.0, "w0": 30.0, "m_s_ff": 0.02, "b_c": 1.0}),
    # continuous, nominal plant (the paper's example)
    "continuous": ("paper_example.yaml", {}),
}


@pytest.fixture(scope="module", params=sorted(CASES))
def case(request):
    name, changes = CASES[request.param]
    joint = load_problem(REPO / "problems" / name).joints[0]
    gains = joint_gains(joint).with_(**changes)
    box = plants(joint)
    low = (min(p.m_m for p in box), min(p.b_m for p in box), min(p.m_s for p in box), min(p.b_s for p in box))
    return request.param, joint, gains, low, design_margins(joint, gains)


def _ok(joint, gains, m_m, b_m, m_s, b_s, extra=0):
    return certify_design([Plant(m_m, b_m, m_s, b_s)], gains, joint.controller, extra).absolutely_stable


def test_master_damping_both_sides(case):
    _, joint, gains, (m_m, b_m, m_s, b_s), m = case
    assert m.certified and 0 < m.master_damping_min < b_m
    assert _ok(joint, gains, m_m, m.master_damping_min * (1 + 1e-3), m_s, b_s)
    assert not _ok(joint, gains, m_m, m.master_damping_min * (1 - 1e-2), m_s, b_s)


def test_slave_damping_both_sides(case):
    _, joint, gains, (m_m, b_m, m_s, b_s), m = case
    assert 0 < m.slave_damping_min < b_s
    assert _ok(joint, gains, m_m, b_m, m_s, m.slave_damping_min * (1 + 1e-3))
    assert not _ok(joint, gains, m_m, b_m, m_s, m.slave_damping_min * (1 - 1e-2))


def test_gain_factors_both_sides(case):
    kind, joint, gains, (m_m, b_m, m_s, b_s), m = case
    expected = {"sampled": {"k", "m_s_ff", "b_c"}, "continuous": {"k", "m_s_ff"}}[kind]
    assert set(m.gain_factors) == expected
    below_cap = [n for n, f in m.gain_factors.items() if f < FACTOR_CAP]
    assert below_cap, "each case has at least one factor below the cap"
    for name, f in m.gain_factors.items():
        v = getattr(gains, name)
        assert 1 <= f <= FACTOR_CAP
        assert _ok(joint, gains.with_(**{name: v * f * (1 - 1e-3)}), m_m, b_m, m_s, b_s)
        if f < FACTOR_CAP:
            assert not _ok(joint, gains.with_(**{name: v * f * (1 + 1e-2)}), m_m, b_m, m_s, b_s)
        else:
            assert _ok(joint, gains.with_(**{name: v * FACTOR_CAP}), m_m, b_m, m_s, b_s)


def test_delay_both_sides(case):
    kind, joint, gains, (m_m, b_m, m_s, b_s), m = case
    if kind == "continuous":
        assert m.extra_delay_samples is None and m.extra_delay_s is None
        return
    n = m.extra_delay_samples
    assert n == 1 and n < DELAY_CAP
    assert m.extra_delay_s == pytest.approx(1e-3)
    assert all(_ok(joint, gains, m_m, b_m, m_s, b_s, extra) for extra in range(n + 1))
    assert not _ok(joint, gains, m_m, b_m, m_s, b_s, n + 1)


@pytest.mark.parametrize("changes", [{"k": 300.0, "w0": 75.4}, {"k": 800.0, "w0": 150.0},
                                     {"k": 200.0, "w0": 30.0, "m_s_ff": 0.02, "b_c": 1.0}])
def test_located_equals_bisection(changes):
    joint = load_problem(REPO / "problems" / "davinci_psm.yaml").joints[0]
    g = joint_gains(joint).with_(**changes)
    fast, ref = design_margins(joint, g), design_margins(joint, g, locate=False)
    assert fast.calls < ref.calls / 2
    assert fast.master_damping_min == pytest.approx(ref.master_damping_min, rel=5e-3)
    assert fast.slave_damping_min == pytest.approx(ref.slave_damping_min, rel=5e-3)
    assert fast.extra_delay_samples == ref.extra_delay_samples
    assert fast.gain_factors.keys() == ref.gain_factors.keys()
    for name, f in fast.gain_factors.items():
        assert f == pytest.approx(ref.gain_factors[name], rel=5e-3)


def test_delay_samples_are_the_base_of_every_margin():
    """With ``robot.uncertainty.delay_samples: 1`` the margins are those of the loop one sample
    later, and the delay margin counts beyond it."""
    path = REPO / "problems" / "davinci_psm.yaml"
    changes = {"k": 200.0, "w0": 30.0}
    j0 = load_problem(path).joints[0]
    j1 = load_problem(path, overrides=["robot.uncertainty.delay_samples=1"]).joints[0]
    m0, m1 = design_margins(j0, joint_gains(j0).with_(**changes)), design_margins(j1, joint_gains(j1).with_(**changes))
    assert m0.extra_delay_samples == 1 and m1.extra_delay_samples == 0
    assert m1.master_damping_min > m0.master_damping_min * 1.01
    g = joint_gains(j1).with_(**changes)
    assert _ok(j1, g, 0.18, m1.master_damping_min * (1 + 1e-3), 0.639, 0.96, 1)
    assert not _ok(j1, g, 0.18, m1.master_damping_min * (1 - 1e-2), 0.639, 0.96, 1)


def test_shipped_davinci_gains_are_certified_with_visible_margins():
    joint = load_problem(REPO / "problems" / "davinci_psm.yaml").joints[0]
    g = joint_gains(joint)
    assert (g.k, g.m_s_ff) == (600.0, 0.0)
    assert certify_design(plants(joint), g, joint.controller).absolutely_stable
    m = design_margins(joint, g)
    assert m.gain_factors["k"] > 1.4 and m.master_damping_percent < -50 and m.slave_damping_percent < -50


def test_design_on_its_boundary_has_the_corner_as_margins():
    """solve's design sits on the 3c boundary of the box's least-damped corner: the margins are
    that corner and factor 1, found with a few certificates, and true on both sides."""
    joint = load_problem(REPO / "problems" / "davinci_psm.yaml").joints[0]
    g = joint_gains(joint).with_(k=872.6906657847953, w0=376.90670818463946)
    m = design_margins(joint, g)
    assert m.certified and m.calls <= 8
    assert (m.master_damping_min, m.slave_damping_min, m.gain_factors) == (0.8, 0.96, {"k": 1.0})
    assert m.master_damping_percent == pytest.approx(-20.0) and m.extra_delay_samples == 0
    assert _ok(joint, g, 0.18, 0.8 * (1 + 1e-3), 0.639, 0.96) and not _ok(joint, g, 0.18, 0.8 * (1 - 1e-2), 0.639, 0.96)
    assert _ok(joint, g, 0.18, 0.8, 0.639, 0.96 * (1 + 1e-3)) and not _ok(joint, g, 0.18, 0.8, 0.639, 0.96 * (1 - 1e-2))
    assert _ok(joint, g.with_(k=g.k * (1 - 1e-3)), 0.18, 0.8, 0.639, 0.96)
    assert not _ok(joint, g.with_(k=g.k * (1 + 1e-2)), 0.18, 0.8, 0.639, 0.96)
