"""Margins of certified gains (synth.certify.margins)."""

from __future__ import annotations


import pytest

from synth.certify.joint import certify_design
from synth.certify.margins import DELAY_CAP, FACTOR_CAP, design_margins
from synth.model.twoport import Plant, joint_gains
from synth.spec.load import load_problem

from helpers import REPO


DAVINCI = REPO / "problems" / "davinci_psm.yaml"


@pytest.fixture(scope="module")
def joint():
    return load_problem(DAVINCI).joints[0]


@pytest.fixture(scope="module")
def gains(joint):
    return joint_gains(joint).with_(k=300.0, w0=75.4)


@pytest.fixture(scope="module")
def margins(joint, gains):
    return design_margins(joint, gains)


def _ok(joint, gains, b_m, b_s, extra=0):
    return certify_design([Plant(0.18, b_m, 0.639, b_s)], gains, joint.controller, extra).absolutely_stable


def test_damping_margins_at_their_boundaries(joint, gains, margins):
    assert margins.certified
    bm, bs = margins.master_damping_min, margins.slave_damping_min
    assert 0 < bm < 0.8 and 0 < bs < 0.96
    assert _ok(joint, gains, bm * (1 + 1e-3), 0.96)
    assert not _ok(joint, gains, bm * (1 - 1e-2), 0.96)
    assert _ok(joint, gains, 0.8, bs * (1 + 1e-3))
    assert not _ok(joint, gains, 0.8, bs * (1 - 1e-2))
    assert margins.master_damping_percent == pytest.approx(100 * (bm / 1.0 - 1))
    assert margins.slave_damping_percent == pytest.approx(100 * (bs / 1.2 - 1))


def test_gain_factors_at_their_boundaries(joint, gains, margins):
    assert set(margins.gain_factors) == {"k"}          # the only nonzero gain of MARGIN_GAINS
    for name, f in margins.gain_factors.items():
        assert 1 <= f <= FACTOR_CAP
        assert _ok(joint, gains.with_(**{name: getattr(gains, name) * f * (1 - 1e-3)}), 0.8, 0.96)
        if f < FACTOR_CAP:
            assert not _ok(joint, gains.with_(**{name: getattr(gains, name) * f * (1 + 1e-2)}), 0.8, 0.96)


def test_delay_margin_at_its_boundary(joint, gains, margins):
    n = margins.extra_delay_samples
    assert n is not None and 0 <= n < DELAY_CAP
    assert margins.extra_delay_s == pytest.approx(n / 1000.0)
    assert all(_ok(joint, gains, 0.8, 0.96, extra) for extra in range(n + 1))
    assert not _ok(joint, gains, 0.8, 0.96, n + 1)


def test_margins_of_uncertified_gains(joint):
    m = design_margins(joint, joint_gains(joint).with_(k=1000.0, m_s_ff=0.3))
    assert not m.certified and m.gain_factors == {}
    assert m.sentence() == "these gains are not certified: no margins"


def test_sentence_names_units(margins):
    s = margins.sentence()
    assert s.startswith("these gains stay absolutely stable while master damping ≥ ")
    assert "N·s/m (−" in s and "samples of delay" in s and "k × " in s


def test_sentence_marks_a_capped_factor() -> None:
    from synth.certify.margins import FACTOR_CAP, Margins

    m = Margins(certified=True, master_damping_min=0.5, master_damping_percent=-50.0, slave_damping_min=0.6,
                slave_damping_percent=-50.0, gain_factors={"k": FACTOR_CAP, "m_s_ff": 1.3})
    assert m.sentence().endswith(f"k × {FACTOR_CAP:.3g} or more, m_s_ff × 1.3")
