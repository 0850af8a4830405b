"""synth.sensitivity's re-solves through the quick warm path, on davinci_psm (sampled, 16 corners):
each entry is what a fresh `solve --set` gives, and the chained robustness curve rises."""

from __future__ import annotations

import math

import pytest

from synth.pipeline import solve, solve_joint
from synth.sensitivity import CURVE_UNCERTAINTY, curve_chains, timed_analyse
from synth.spec.load import load_problem

from helpers import REPO

DAVINCI = REPO / "problems" / "davinci_psm.yaml"


@pytest.fixture(scope="module")
def analysed():
    """davinci_psm solved (no simulation) and analysed (a few seconds)."""
    problem = load_problem(DAVINCI)
    jr = solve(problem, simulate=False).joints[0]
    assert jr.verified
    return problem, jr, timed_analyse(problem, jr)


def _text(value) -> str:
    return f"[{value[0]!r}, {value[1]!r}]" if isinstance(value, list) else repr(value)


@pytest.mark.parametrize("parameter", ["robot.master.damping", "controller.rate_hz"])
def test_entry_equals_a_fresh_solve(analysed, parameter: str) -> None:
    """A damping entry (same compiled structure) and the loop-rate entry (another constraint
    sample size, so another build): each within 0.5 % of a cold `solve --set`."""
    _, jr, a = analysed
    e = next(x for x in a.sensitivity if x["parameter"] == parameter)
    assert e["objective"] is not None
    fresh = load_problem(DAVINCI, [f"{parameter}={_text(e['value'])}"])
    new = solve_joint(fresh, fresh.joints[0], "optimize", simulate=False, details=False)
    assert new.verified
    assert e["objective"] == pytest.approx(new.objective, rel=5e-3)
    assert e["change_percent"] == pytest.approx(100 * (e["objective"] - jr.objective) / abs(jr.objective))


def test_curve_never_improves_with_a_wider_box(analysed) -> None:
    """The box's worst corner (robust: worst) only gets worse as the box widens, so the curve is
    non-decreasing within 1e-6 relative; and it strictly costs from 0 to 0.40."""
    _, jr, a = analysed
    assert [p["uncertainty"] for p in a.curve] == list(CURVE_UNCERTAINTY)
    obj = [p["objective"] for p in a.curve]
    assert all(j is not None and math.isfinite(j) for j in obj)
    assert all(b >= x * (1 - 1e-6) for x, b in zip(obj, obj[1:])), obj
    assert obj[-1] > obj[0] * 1.05
    u = jr_uncertainty = 0.2                    # davinci_psm's robot.uncertainty.damping
    assert [p["objective"] for p in a.curve if p["uncertainty"] < u][-1] <= jr.objective * (1 + 1e-6)
    assert [p["objective"] for p in a.curve if p["uncertainty"] > u][0] >= jr.objective * (1 - 1e-6)
    assert jr_uncertainty == pytest.approx(float(load_problem(DAVINCI).joints[0].robot.uncertainty.damping))


def test_resolves_take_the_quick_warm_path(analysed, monkeypatch) -> None:
    """Every re-solve is warm (one start from the design or its chain neighbour)."""
    import functools

    import synth.forked as forked
    import synth.sensitivity as sens

    problem, jr, _ = analysed
    seen = []
    real = sens.solve_joint

    @functools.wraps(real)
    def spy(*args, **kw):
        out = real(*args, **kw)
        seen.append((kw.get("quick"), out.solver.get("warm_start"), "warm_quick" in out.solver))
        return out

    monkeypatch.setattr(sens, "solve_joint", spy)
    monkeypatch.setattr(forked, "PARALLEL", False)   # the spy sees this process's re-solves only: all of them here
    a = timed_analyse(problem, jr)
    assert len(seen) == a.solves == len(a.sensitivity) + len(CURVE_UNCERTAINTY)
    assert all(s == (True, True, True) for s in seen), seen


def test_curve_chains_go_outward_from_the_design() -> None:
    assert curve_chains(0.2) == ((0.24, 0.32, 0.40), (0.16, 0.08, 0.0))
    assert curve_chains(0.0) == (CURVE_UNCERTAINTY, ())
    assert curve_chains(0.5) == ((), tuple(reversed(CURVE_UNCERTAINTY)))
    assert curve_chains(0.16) == ((0.16, 0.24, 0.32, 0.40), (0.08, 0.0))
