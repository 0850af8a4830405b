"""synth.report.parallel.remember and digest: a figure kept by its inputs is not drawn again.

The helper that draws a solve's report ahead keeps every figure it draws; the final report's
figures whose inputs (by :func:`~synth.report.parallel.digest`) equal a kept one's are that PNG,
the others are drawn.  Checked: the digest sees every kind of input change and nothing else, a
kept figure is reused only for equal inputs, failures are not kept, and without ``remember``
nothing is kept.
"""

from __future__ import annotations

import dataclasses
import functools
from typing import Any

import numpy as np
import pytest

from synth.report import parallel
from synth.spec.scenario import ScenarioSpec


@dataclasses.dataclass(frozen=True)
class _Rec:
    a: Any
    b: Any


@pytest.fixture()
def kept(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(parallel, "_DRAWN", None)
    monkeypatch.setattr(parallel, "PARALLEL", False)
    parallel.remember()


BASE = {"f": np.array([1.0, 2.0, 3.0]), "z": np.array([[1 + 2j]]), "n": 3, "x": 0.1, "s": "hz", "none": None,
        "rec": _Rec([1, 2], (3.0,)), "spec": ScenarioSpec(name="free-space")}


@pytest.mark.parametrize("change", [
    lambda d: d["f"].__setitem__(1, 2.0000000000000004),        # one ulp
    lambda d: d.__setitem__("f", d["f"].astype(np.float32)),     # the dtype
    lambda d: d.__setitem__("f", d["f"].reshape(3, 1)),           # the shape
    lambda d: d.__setitem__("n", 3.0),                            # int against float
    lambda d: d.__setitem__("x", float(np.nextafter(0.1, 1.0))),  # the last bit of a float
    lambda d: d.__setitem__("s", "Hz"),
    lambda d: d.__setitem__("none", 0),
    lambda d: d.__setitem__("rec", _Rec([1, 2], [3.0])),          # a tuple against a list
    lambda d: d.__setitem__("spec", ScenarioSpec(name="free-space", duration_s=4.5)),
    lambda d: d.update({"extra": 1}),
    lambda d: d.update({"n": d.pop("n")}),                        # the order of a dict's keys
])
def test_the_digest_sees_every_change(change: Any) -> None:
    import copy

    d = copy.deepcopy(BASE)
    before = parallel.digest(d)
    assert parallel.digest(copy.deepcopy(BASE)) == before        # equal content, other objects: equal digests
    change(d)
    assert parallel.digest(d) != before


def _drawer(calls: list[Any]) -> Any:
    def draw(c: dict[str, Any], what: str = "x") -> tuple[str, float]:
        calls.append(what)
        return what, float(np.sum(c["f"]))
    return draw


def test_a_kept_figure_is_reused_for_equal_inputs_only(kept: None) -> None:
    calls: list[Any] = []
    draw = _drawer(calls)
    c = {"f": np.array([1.0, 2.0])}
    first = parallel.draw([("Bode plot", functools.partial(draw, c))])
    again = parallel.draw([("Bode plot", functools.partial(draw, {"f": np.array([1.0, 2.0])})),
                           ("margins", functools.partial(draw, c, "m")),                  # another name: drawn
                           ("Bode plot", functools.partial(draw, {"f": np.array([1.0, 2.5])}))])   # other inputs
    assert first == [(True, ("x", 3.0))]
    assert again == [(True, ("x", 3.0)), (True, ("m", 3.0)), (True, ("x", 3.5))]
    assert calls == ["x", "m", "x"]


def test_failures_and_plain_callables_are_not_kept(kept: None) -> None:
    calls: list[int] = []

    def bad(c: Any) -> Any:
        calls.append(1)
        raise ValueError("no")

    def plain() -> str:
        calls.append(2)
        return "drawn"

    for _ in range(2):
        out = parallel.draw([("margins", functools.partial(bad, 1)), ("scenario a", plain)])
        assert out == [(False, "ValueError: no"), (True, "drawn")]
    assert calls == [1, 2, 1, 2]


def test_nothing_is_kept_without_remember(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(parallel, "_DRAWN", None)
    monkeypatch.setattr(parallel, "PARALLEL", False)
    calls: list[Any] = []
    job = ("Bode plot", functools.partial(_drawer(calls), {"f": np.array([1.0])}))
    assert parallel.draw([job]) == parallel.draw([job]) == [(True, ("x", 1.0))]
    assert calls == ["x", "x"]
