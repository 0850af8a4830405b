"""design_details reuses the design's own objective and verdict for a baseline with the same gains
(no feed-forward when the design has none) — the same numbers it would compute — and computes
every baseline whose gains differ."""

from __future__ import annotations

import pytest

import synth.design_details as dd
from synth.certify.delays import certify_joint
from synth.model.objective import objective
from synth.model.twoport import Gains, plants
from synth.spec.load import load_problem

from helpers import REPO

__all__: list[str] = []


@pytest.fixture(scope="module")
def joint():
    return load_problem(REPO / "problems" / "davinci_psm.yaml").joints[0]


def _count(monkeypatch: pytest.MonkeyPatch) -> dict[str, int]:
    calls = {"objective": 0, "certify": 0}
    obj, cert = dd.objective, dd.certify_joint

    def counted_obj(*a, **k):
        calls["objective"] += 1
        return obj(*a, **k)

    def counted_cert(*a, **k):
        calls["certify"] += 1
        return cert(*a, **k)

    monkeypatch.setattr(dd, "objective", counted_obj)
    monkeypatch.setattr(dd, "certify_joint", counted_cert)
    return calls


def test_a_design_without_feedforward_is_its_own_baseline(joint, monkeypatch: pytest.MonkeyPatch) -> None:
    box = plants(joint)
    g = Gains(k=872.6906657847953, w0=75.39822368615503)
    known = (objective(joint, g, box), certify_joint(joint, g, box)[0])
    fresh = dd.baseline_designs(joint, box, g)
    calls = _count(monkeypatch)
    reused = dd.baseline_designs(joint, box, g, known)
    assert reused == fresh                                     # the same numbers
    assert calls == {"objective": 1, "certify": 1}              # only paper_rules computed
    nff = dict((b.name, b) for b in reused)["no_feedforward"]
    assert nff.objective == known[0] and nff.verdict is known[1]


def test_a_design_with_feedforward_computes_both_baselines(joint, monkeypatch: pytest.MonkeyPatch) -> None:
    box = plants(joint)
    g = Gains(k=600.0, w0=75.4, m_s_ff=0.01)
    known = (objective(joint, g, box), certify_joint(joint, g, box)[0])
    calls = _count(monkeypatch)
    out = dd.baseline_designs(joint, box, g, known)
    assert calls == {"objective": 2, "certify": 2}
    assert all(b.gains != g for b in out)


def test_design_details_with_known_equals_without(joint) -> None:
    box = plants(joint)
    g = Gains(k=872.6906657847953, w0=75.39822368615503)
    known = (objective(joint, g, box), certify_joint(joint, g, box)[0])
    assert dd.design_details(joint, box, g, True, known) == dd.design_details(joint, box, g, True)
