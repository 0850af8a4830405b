"""certify_design, the one dispatch (synth.certify.joint), on the sampled dampers."""

from __future__ import annotations

import dataclasses
import math

import pytest

from synth.certify.checker import certify_box
from synth.certify.joint import certify_design, controller_of
from synth.certify.sampled import certify_sampled_box
from synth.model.controller import DiscreteFilter
from synth.model.twoport import Gains, Plant
from synth.spec.load import load_problem

from helpers import REPO


DVRK = REPO / "problems" / "davinci_psm.yaml"


PLANT = Plant(m_m=0.2, b_m=1.0, m_s=0.71, b_s=1.2)            # docs/theory.md §3, dVRK-like, 1 kHz


BC_DESIGN = Gains(k=1234.7, w0=87.97, m_s_ff=0.066, b_c=0.479, b_s_ff=-1.636)


def test_b_c_design_filtered_and_backward_difference_dampers() -> None:
    c = load_problem(DVRK).joints[0].controller
    v = certify_design([PLANT], BC_DESIGN, c)
    # with the shipped filtered damper (D = V) the design still fails 3c at Nyquist, min η = -0.226
    assert not v.absolutely_stable and v.binding == "3c"
    assert v.min_eta == pytest.approx(-0.226, abs=2e-3)
    assert v.worst_frequency_rad_s == pytest.approx(math.pi * 1000, rel=1e-9)
    assert next(x for x in v.conditions if x.name == "3a").value == pytest.approx(0.3616, abs=1e-3)
    # the backward-difference damper subtracts b_c at Nyquist: 3a itself fails
    ctrl = controller_of(BC_DESIGN, c)
    rate = ctrl.rate_hz
    bd = dataclasses.replace(ctrl, damper=DiscreteFilter((rate, -rate), (1.0,), rate))
    vb = certify_sampled_box(bd, [(PLANT.b_m, PLANT.b_s)])
    assert not vb.absolutely_stable and vb.binding == "3a"
    c3a = next(x for x in vb.conditions if x.name == "3a")
    assert c3a.value == pytest.approx(PLANT.b_m - K_BC_HALF - BC_DESIGN.b_c, abs=1e-6)
    # under the delay model the (rounded) design sits on the boundary, η ≈ 1; the sampled loop is far off
    assert certify_box([PLANT], BC_DESIGN, c.tau).min_eta == pytest.approx(1.0, abs=1e-4)


K_BC_HALF = 1234.7 * 1e-3 / 2          # kT/2 of the b_c design at 1 kHz


def test_a_continuous_box_is_certified_once_per_damping_pair_to_the_same_verdict() -> None:
    """The arm masses do not enter η, so certify_design certifies a continuous box once per
    (b_m, b_s) pair (and sign of the masses, which conditions 1-2 read): its verdict equals
    certify_box over all the corners, field for field, stable or not, binding corner named."""
    import random

    box = [Plant(m_m=m_m, b_m=b_m, m_s=m_s, b_s=b_s) for m_m in (0.18, 0.22) for b_m in (4.0, 6.0)
           for m_s in (0.9, 1.1) for b_s in (20.0, 30.0)]
    c = load_problem(REPO / "bench" / "four_gain_continuous.yaml").joints[0].controller
    assert c.rate_hz is None
    rng = random.Random(7)
    seen = set()
    for _ in range(200):
        g = Gains(k=rng.uniform(10, 5000), w0=rng.uniform(5, 500), m_s_ff=rng.uniform(0, 1.5),
                  b_s_ff=rng.uniform(-20, 20), b_c=rng.choice([0.0, rng.uniform(0, 3)]))
        for plants in (box, box[:2], [box[0], dataclasses.replace(box[0], m_m=0.3)],
                       [dataclasses.replace(box[0], m_m=-0.1), box[0]]):
            v = certify_design(plants, g, c)
            assert v == certify_box(plants, g, 0.0)
            seen.add(v.absolutely_stable)
    assert seen == {True, False}


def test_certify_corners_is_certify_design_of_each_damping_pair_alone() -> None:
    """One verdict per distinct (b_m, b_s), the first plant having it, equal to certify_design of
    that plant alone — for the sampled davinci_psm box and a continuous one."""
    from synth.certify.joint import certify_corners
    from synth.model.twoport import plants as box_of

    for name, g in (("davinci_psm.yaml", Gains(k=900.0, w0=80.0, m_s_ff=0.02)), ("davinci_psm.yaml", BC_DESIGN)):
        joint = load_problem(REPO / "problems" / name).joints[0]
        box = box_of(joint)
        for c in (joint.controller, joint.controller.model_copy(update={"rate_hz": None, "delay_s": 0.0})):
            got = certify_corners(box, g, c)
            pairs = [(p.b_m, p.b_s) for p, _ in got]
            assert len(box) == 16 and len(pairs) == len(set(pairs)) == 4
            assert [p for p, _ in got] == [next(q for q in box if (q.b_m, q.b_s) == pr) for pr in pairs]
            assert all(v == certify_design([p], g, c) for p, v in got)
