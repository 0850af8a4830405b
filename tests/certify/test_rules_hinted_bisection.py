"""The exact boundary and the delay-model boundary (synth.certify.rules) are bisections told where
3c is expected to fail first: their answers equal the plain bisection's (the same points, the same
tolerance) on several problems, continuous and sampled, one corner and a whole box, at both
ends of the bracket; a wrong hint costs calls, never the answer."""

from __future__ import annotations

import math
from typing import Callable

import pytest

import synth.certify.rules as rules
from synth.certify.checker import certify_box
from synth.certify.joint import certify_design
from synth.model.twoport import Gains, Plant, least_damped, plants
from synth.spec.load import load_problem
from synth.spec.problem import Controller

from helpers import REPO

__all__: list[str] = []

XTOL = 1e-7


def _plain(ok: Callable[[float], bool], lo: float, hi: float, xtol: float = XTOL) -> float:
    """The bisection as it was before the hint: every midpoint asked."""
    if ok(hi):
        return hi
    if not ok(lo):
        return lo
    while hi - lo > xtol * max(1.0, abs(hi)):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if ok(mid) else (lo, mid)
    return lo


def _above(x: float) -> float:
    """One bisection tolerance above ``x`` (absolute, relative above 1): the boundary lies below."""
    return x + 1.01 * XTOL * max(1.0, x + XTOL)


def _joint(name: str):
    return load_problem(REPO / "problems" / f"{name}.yaml").joints[0]


# (problem, k, w0): the sampled davinci_psm joint at its design point and around it, a continuous one
CASES = [("davinci_psm", 872.69, 75.398), ("davinci_psm", 600.0, 75.398), ("davinci_psm", 840.0, 150.8),
         ("davinci_psm", 180.0, 226.2), ("paper_example", 1000.0, 75.4), ("paper_example", 2000.0, 22.6)]


def _box(joint, whole: bool) -> list[Plant]:
    box = plants(joint)
    return box if whole else least_damped(box)


@pytest.mark.parametrize("problem,k,w0", CASES)
@pytest.mark.parametrize("whole", [False, True])
def test_exact_boundary_is_the_plain_bisections(problem: str, k: float, w0: float, whole: bool) -> None:
    joint = _joint(problem)
    box, c = _box(joint, whole), joint.controller
    g, hi = Gains(k=k, w0=w0), 4 * max(min(p.m_s for p in box), 1e-6)
    plain = _plain(lambda x: certify_design(box, g.with_(m_s_ff=x), c).absolutely_stable, 0.0, hi)
    assert 0.0 < plain < hi
    assert rules.exact_boundary(box, g, c, "m_s_ff", hi=hi) == plain
    # both sides: certified at the answer, not one tolerance above it
    assert certify_design(box, g.with_(m_s_ff=plain), c).absolutely_stable
    assert not certify_design(box, g.with_(m_s_ff=_above(plain)), c).absolutely_stable


@pytest.mark.parametrize("k,w0", [(872.69, 75.398), (600.0, 75.398), (840.0, 150.8), (180.0, 226.2)])
def test_delay_model_boundary_is_the_plain_bisections(k: float, w0: float) -> None:
    joint = _joint("davinci_psm")
    box, tau = least_damped(plants(joint)), joint.controller.tau
    g, hi = Gains(k=k, w0=w0), 4 * box[0].m_s
    plain = _plain(lambda x: certify_box(box, g.with_(m_s_ff=x), tau).absolutely_stable, 0.0, hi)
    assert 0.0 < plain < hi
    assert rules.delay_model_boundary(box, g, tau, "m_s_ff", hi=hi) == plain
    assert certify_box(box, g.with_(m_s_ff=plain), tau).absolutely_stable
    assert not certify_box(box, g.with_(m_s_ff=_above(plain)), tau).absolutely_stable


def test_the_comparison_solve_reports_is_unchanged() -> None:
    """davinci_psm's design point: the numbers result.json held before the hint (0.0314 kg, 1211.9×)."""
    joint = _joint("davinci_psm")
    least, c = least_damped(plants(joint)), joint.controller
    k, w0 = 872.6906657847953, 75.39822368615503
    exact = rules.rule_bounds(least, k, w0, c).exact
    assert exact == 2.5899410247802733e-05
    cmp_ = rules.delay_model_comparison(least, c, k, w0, exact)
    assert cmp_ is not None and cmp_["m_s_ff_delay_model_kg"] == 0.031387952327728286
    assert "1211.9× more" in cmp_["message"]


def test_the_ends_of_the_bracket() -> None:
    """Unstable at 0 (k too large for the dampings): ``lo``; certified up to ``hi``: ``hi``."""
    joint = _joint("davinci_psm")
    box, c = least_damped(plants(joint)), joint.controller
    assert rules.exact_boundary(box, Gains(k=1200.0, w0=22.6), c, "m_s_ff", hi=2.0) == 0.0
    assert rules.delay_model_boundary(box, Gains(k=1e5, w0=75.4), c.tau, "m_s_ff", hi=2.0) == 0.0
    tiny = 1e-6
    assert rules.exact_boundary(box, Gains(k=600.0, w0=75.4), c, "m_s_ff", hi=tiny) == tiny


def test_the_hints_are_close_to_the_boundaries() -> None:
    joint = _joint("davinci_psm")
    box, c = least_damped(plants(joint)), joint.controller
    g = Gains(k=600.0, w0=75.398)
    exact = _plain(lambda x: certify_design(box, g.with_(m_s_ff=x), c).absolutely_stable, 0.0, 2.0, 1e-11)
    model = _plain(lambda x: certify_box(box, g.with_(m_s_ff=x), c.tau).absolutely_stable, 0.0, 2.0, 1e-11)
    assert rules.sampled_hint(box, g, c, 2.0) == pytest.approx(exact, rel=1e-6)
    assert rules.delay_model_hint(box, g, c.tau, 2.0) == pytest.approx(model, rel=1e-6)
    # no limit below hi: no hint
    assert rules.sampled_hint(box, g, c, exact * 0.5) is None
    cont = _joint("paper_example")
    pb = least_damped(plants(cont))
    gc = Gains(k=1000.0, w0=75.4)
    cexact = _plain(lambda x: certify_design(pb, gc.with_(m_s_ff=x), Controller()).absolutely_stable, 0.0, 4.0, 1e-11)
    assert rules.delay_model_hint(pb, gc, 0.0, 4.0) == pytest.approx(cexact, rel=1e-6)


class _Counted:
    """``x <= edge``, counting the calls."""

    def __init__(self, edge: float) -> None:
        self.edge, self.calls = edge, 0

    def __call__(self, x: float) -> bool:
        self.calls += 1
        return x <= self.edge


@pytest.mark.parametrize("edge", [0.0123456789, 0.5, 1.0 - 1e-9, 3e-8])
@pytest.mark.parametrize("offset", [0.0, 1e-9, -1e-9, 0.3, -0.3, None])
def test_bisect_with_any_hint_gives_the_plain_answer(edge: float, offset: float | None) -> None:
    plain_ok = _Counted(edge)
    plain = _plain(plain_ok, 0.0, 1.0)
    ok = _Counted(edge)
    hint = None if offset is None else (lambda: edge + offset)
    assert rules._bisect(ok, 0.0, 1.0, XTOL, hint) == plain
    assert ok.calls <= plain_ok.calls + 2
    if offset is not None and abs(offset) < 0.25 * XTOL:
        assert ok.calls <= 6                      # a good hint: the two ends, two probes, at most two more


def test_bisect_hint_outside_the_bracket_or_none_is_ignored() -> None:
    for guess in (-1.0, 2.0, None, math.nan):
        ok = _Counted(0.3)
        assert rules._bisect(ok, 0.0, 1.0, XTOL, lambda g=guess: g) == _plain(_Counted(0.3), 0.0, 1.0)
