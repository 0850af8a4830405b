"""The compiled fixed-step loop (synth.sim.kernel): the Python loop agrees, the Dahl update."""

from __future__ import annotations


import numpy as np
import pytest

import synth
from synth.model.twoport import joint_gains
from synth.sim.motion import intended_motion
from synth.spec.load import load_problem

from helpers import paper_plant


def test_python_loop_matches_the_compiled_one() -> None:
    from synth.sim import kernel as K
    from synth.sim.assemble import assemble
    from synth.sim.inputs import resolve_scenario

    if not K.COMPILED:
        pytest.skip("numba not installed: the loop already runs as Python")
    p = load_problem(paper_plant())
    j = p.joints[0]
    spec = resolve_scenario(p, j, "free-space").model_copy(update={"duration_s": 0.05})
    st = assemble(j, joint_gains(j), spec)
    t = np.arange(st.n_steps + 1) * st.h
    xd = intended_motion(spec.operator, t)
    args = (st.ad, st.bd, st.y, st.lo, st.hi, xd, np.diff(xd) / st.h, np.zeros(st.n),
            st.n_sub, st.sampled, st.delay, st.ctrl, st.fr, st.ctl_a, st.ctl_b, st.ctl_c, st.ctl_d, st.xi0)
    a, b = np.zeros((st.n_steps, K.N_COLUMNS)), np.zeros((st.n_steps, K.N_COLUMNS))
    K.loop(*args, a)
    K._loop(*args, b)
    assert np.allclose(a, b, rtol=1e-12, atol=1e-14)
    m = np.random.default_rng(1).normal(size=(9, 9))
    from scipy.linalg import expm

    assert np.allclose(K.expm(m), expm(m), rtol=1e-11, atol=1e-12)


def test_dahl_update_is_exact_and_bounded() -> None:
    from hypothesis import given, settings
    from hypothesis import strategies as st

    from synth.sim import kernel as K

    @settings(max_examples=200, deadline=None)
    @given(f0=st.floats(-1.0, 1.0), a=st.floats(1e-9, 1e-3), b=st.floats(1e-9, 1e-3), sign=st.sampled_from([-1.0, 1.0]))
    def check(f0: float, a: float, b: float, sign: float) -> None:
        fc, sigma = 0.5, 2.0e4
        f0 *= fc
        two = K._dahl(K._dahl(f0, sign * a, fc, sigma), sign * b, fc, sigma)
        one = K._dahl(f0, sign * (a + b), fc, sigma)
        assert two == pytest.approx(one, abs=1e-12)  # the exact solution composes over displacements
        assert abs(one) <= fc + 1e-15
        # presliding: a small displacement from rest is a spring of stiffness sigma
        assert K._dahl(0.0, sign * 1e-9, fc, sigma) == pytest.approx(sign * sigma * 1e-9, rel=1e-4)

    check()
