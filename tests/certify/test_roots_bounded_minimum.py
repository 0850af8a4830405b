"""``roots.bounded_minimum`` is scipy's bounded Brent method step for step: the same ``(x, f(x))``
bit for bit, so the grid certificate that polishes its minima with it is unchanged."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import minimize_scalar

from synth.certify.checker import margins
from synth.certify.roots import bounded_minimum
from synth.model.twoport import Gains, Plant, TwoPort

__all__: list[str] = []


def _scipy(f, lo: float, hi: float, xatol: float, maxiter: int = 500) -> tuple[float, float]:
    res = minimize_scalar(f, bounds=(lo, hi), method="bounded", options={"xatol": xatol, "maxiter": maxiter})
    return float(res.x), float(res.fun)


FUNCTIONS = {
    "quadratic": lambda x: (x - 0.3) ** 2,
    "quartic": lambda x: (x - 2.0) * x * (x + 2.0) ** 2,
    "cosine": lambda x: math.cos(3.0 * x) + 0.1 * x,
    "abs kink": lambda x: abs(x - 0.7),
    "flat": lambda x: 1.0,
    "step": lambda x: 0.0 if x < 0.4 else 1.0,
    "edge minimum": lambda x: x,
    "inf outside": lambda x: math.inf if x > 0.9 else -x,
}


@pytest.mark.parametrize("name", sorted(FUNCTIONS))
@pytest.mark.parametrize("bounds", [(-3.0, -1.0), (0.0, 1.0), (-5.0, 10.0), (0.5, 0.5 + 1e-9)])
@pytest.mark.parametrize("xatol", [1e-5, 1e-12])
def test_equals_scipy_bit_for_bit(name: str, bounds: tuple[float, float], xatol: float) -> None:
    f = FUNCTIONS[name]
    assert bounded_minimum(f, *bounds, xatol) == _scipy(f, *bounds, xatol)


def test_equals_scipy_on_random_polynomials() -> None:
    rng = np.random.default_rng(7)
    for _ in range(300):
        c = rng.standard_normal(int(rng.integers(2, 7)))
        lo = float(rng.uniform(-3, 1))
        hi = lo + float(rng.uniform(1e-6, 4))
        f = lambda x, c=c: float(np.polyval(c, x))  # noqa: E731
        xatol = float(10 ** rng.uniform(-12, -3))
        assert bounded_minimum(f, lo, hi, xatol) == _scipy(f, lo, hi, xatol)


def test_equals_scipy_on_the_grid_certificates_margins() -> None:
    """The functions the grid certificate polishes: Re z11, Re z22 and η - 1 of a delayed loop,
    between neighbouring points of a grid around its minima."""
    tp = TwoPort(Plant(0.2, 0.8, 0.639, 0.96), Gains(k=872.69, w0=75.4, m_s_ff=0.0314), 5e-4)
    w = np.linspace(10.0, 30000.0, 400)
    for which in range(3):
        arr = margins(tp, w)[which]
        inner = np.flatnonzero((arr[1:-1] <= arr[:-2]) & (arr[1:-1] <= arr[2:])) + 1
        assert inner.size
        for j in inner[:8]:
            f = lambda x, which=which: float(margins(tp, np.array([x]))[which][0])  # noqa: E731
            assert bounded_minimum(f, w[j - 1], w[j + 1], 1e-10 * w[j + 1]) == _scipy(f, w[j - 1], w[j + 1],
                                                                                     1e-10 * w[j + 1])


def test_stops_at_maxiter() -> None:
    calls: list[float] = []
    f = lambda x: calls.append(x) or math.cos(x)  # noqa: E731
    x, fx = bounded_minimum(f, 0.0, 10.0, 1e-14, maxiter=5)
    assert len(calls) == 5 and (x, fx) == _scipy(math.cos, 0.0, 10.0, 1e-14, maxiter=5)


def test_finds_the_minimum() -> None:
    x, fx = bounded_minimum(lambda x: (x - 0.3) ** 2 + 1.0, 0.0, 1.0, 1e-10)
    assert x == pytest.approx(0.3, abs=1e-8) and fx == pytest.approx(1.0, abs=1e-15)
    x, _ = bounded_minimum(lambda x: (x - 0.3) ** 2, 0.5, 1.0, 1e-10)   # minimum outside: the near end
    assert x == pytest.approx(0.5, abs=1e-8)
