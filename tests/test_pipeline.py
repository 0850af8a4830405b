"""check and solve (synth.pipeline) through the Python API: the method, the witness of a verdict."""

from __future__ import annotations


import pytest

from synth.errors import InputError
from synth.pipeline import check_joint
from synth.spec.load import load_problem

from helpers import REPO, assert_passive


EXAMPLE_PATH = REPO / "problems" / "paper_example.yaml"


# ------------------------------------------------------------------------------------------
# 5. messages through the Python API


def test_bad_method_through_the_api_names_method() -> None:
    import synth

    with pytest.raises(InputError, match=r"^method: must be one of optimize, paper-rules, got 'x'$"):
        synth.solve(load_problem(EXAMPLE_PATH), method="x")


def test_check_joint_attaches_witness_only_when_unstable() -> None:
    p = load_problem(REPO / "problems" / "paper_example.yaml", ["controller.gains.m_s_ff=0.66"])
    v = check_joint(p.joints[0])
    assert not v.absolutely_stable and v.witness is not None
    assert_passive(v.witness)
    p = load_problem(REPO / "problems" / "paper_example.yaml", ["controller.gains.m_s_ff=0.64"])
    v = check_joint(p.joints[0])
    assert v.absolutely_stable and v.witness is None
