"""A free w0 that nothing uses (every feed-forward gain and b_c zero) is reported at its stated
value: the force laws, the certificate and the objective do not depend on it."""

from __future__ import annotations

import numpy as np
import pytest

import synth.optimize.nlp as nlpmod
from synth.optimize.data import design_data
from synth.certify.joint import certify_design
from synth.model.objective import objective
from synth.model.twoport import plants
from synth.optimize.candidates import free_values, vector_of
from synth.optimize.search import W0_USERS, optimize_joint
from helpers import problem_joints


def test_an_inert_w0_keeps_its_stated_value_and_nothing_else_changes() -> None:
    joint = problem_joints("davinci_psm")[0]
    cache: dict = {}
    out = optimize_joint(joint, cache=cache)
    g = out.gains
    assert all(getattr(g, n) == 0.0 for n in W0_USERS)            # the sampled loop leaves no feed-forward
    assert out.info["inert"] == ["w0"] and g.w0 == joint.controller.gains.w0
    box = plants(joint)
    for w0 in (joint.controller.bounds.w0[0], 200.0, joint.controller.bounds.w0[1]):
        other = g.with_(w0=w0)
        assert objective(joint, other, box) == pytest.approx(out.objective, rel=1e-12)
        a, b = certify_design(box, g, joint.controller), certify_design(box, other, joint.controller)
        assert a.absolutely_stable and b.absolutely_stable and a.min_eta == pytest.approx(b.min_eta, rel=1e-12)
        assert a.margin == pytest.approx(b.margin, rel=1e-9)
    (nlp,) = [v for v in cache.values() if isinstance(v, nlpmod.NlpProblem)]
    known = nlp.recall(vector_of(g))
    assert known is not None                                       # warm re-solves still start from its IPOPT point,
    data = design_data(joint)                                      # moved to the design's own (stated) w0, off its bound
    i = data.free.index("w0")
    assert known.primal[i] == pytest.approx(data.to_unit(free_values(data, vector_of(g)))[i], abs=1e-12)
    assert 0.0 < known.primal[i] < 1.0 and known.lam_x[i] == 0.0


def test_a_w0_that_shapes_the_feed_forward_is_the_optimizer_s() -> None:
    joint = problem_joints("paper_example")[0]
    out = optimize_joint(joint, cache={})
    assert out.gains.m_s_ff > 0 and "inert" not in out.info
    assert not np.isclose(out.gains.w0, joint.controller.gains.w0)
