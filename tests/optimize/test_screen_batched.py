"""The batched screen (synth.optimize.screen) against a per-candidate reference, and the split
metric (synth.model.objective.metric_values_parts) against numpy's complex logarithm.

The reference evaluates the grid one candidate at a time with the per-design pieces: the
optimizer's :func:`~synth.optimize.constraints.terms` with every gain in place (no inner
split), Llewellyn's 3a–3c with margin at the least damped corner, the force-noise variances of
:func:`~synth.optimize.constraints.noise_terms`, and the objective over every corner of the box
with the metric written from ``np.log`` of the complex ratio (the formula the screen used
before it was batched).
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from numpy.typing import NDArray

from helpers import FOUR_GAIN, PROBLEMS
from synth.model.objective import METRICS, metric_values, metric_values_parts, objective
from synth.model.twoport import plants
from synth.optimize.candidates import gains_of
from synth.optimize.constraints import INNER, EvalPoints, noise_terms, terms
from synth.optimize.data import DesignData, constraint_grid, constraint_points, design_data
from synth.optimize.screen import WORK, Screen, axes, screen
from synth.spec.load import load_problem
from synth.spec.problem import GAIN_NAMES, Joint


PROBLEM_FILES = ["davinci_psm", "paper_example", "opt_all_gains", "opt_worst_case", "opt_robust_box",
                 "opt_noise_limit"]

WARM = 5.0e5
"""The work budget of the coarse screen that vets a warm start (synth.optimize.search.WARM_SCREEN)."""

PICKED = 400
"""Best feasible points, in (objective, position) order, that the start selection looks at."""


VARIANTS = {"m_s_ff_alone": ("paper_example", ["controller.free=[m_s_ff]", "controller.gains.m_s_ff=0.0"]),
            "no_feed_forward": ("davinci_psm", ["controller.free=[k, w0]"]),
            "feed_forward_alone": ("opt_robust_box", ["controller.free=[m_s_ff, b_s_ff]"])}
"""Edge cases of the grid's split: no outer gain, no inner gain, inner gains only."""


def _joint(name: str) -> Joint:
    source, overrides = VARIANTS.get(name, (name, []))
    problem = load_problem(FOUR_GAIN if source == "four_gain" else PROBLEMS / f"{source}.yaml", overrides)
    return problem.joints[0]  # type: ignore[index]


def _reference_metric(r: NDArray[np.complex128], metric: str, weights: NDArray[np.float64]) -> NDArray[np.float64]:
    """The metrics of docs/problem-format.md from numpy's complex logarithm."""
    w = weights / weights.mean()
    if metric == "worst_case":
        return np.max(np.abs(np.log(r)) * w, axis=(-2, -1))
    if metric == "log":
        e = np.abs(np.log(r)) ** 2
    elif metric == "magnitude_db":
        e = (20.0 * np.log10(np.abs(r))) ** 2
    else:
        e = np.abs(r - 1.0) ** 2
    return np.mean(e * w, axis=(-2, -1))


def _reference(data: DesignData, omega: NDArray[np.float64], work: float) -> Screen:
    """The screen, one candidate at a time, in the screen's order (outer gains slowest)."""
    ax = axes(data, len(omega), work)
    order = [n for n in data.free if n not in INNER] + [n for n in data.free if n in INNER]
    band = EvalPoints.continuous(data.band, data.tau)
    cons = constraint_points(data, omega)
    s = 1j * data.band[:, None]
    ze = data.env[None, :, 0] * s + data.env[None, :, 1] + data.env[None, :, 2] / s
    c = data.corners
    mu = data.margin
    gains, objs, feas, index = [], [], [], []
    for combo in itertools.product(*[range(len(ax[n])) for n in order]):
        g = data.fixed.copy()
        idx = [0] * len(data.free)
        for n, i in zip(order, combo):
            g[GAIN_NAMES.index(n)] = ax[n][i]
            idx[data.free.index(n)] = i
        t = terms(band, g, np.zeros(4))
        z11 = band.mass[None, :] * c[:, 0, None] + c[:, 1, None] + t.z11[None, :]       # (n_corner, n_band)
        z22 = band.mass[None, :] * c[:, 2, None] + c[:, 3, None] + t.z22[None, :]
        zt = z11[..., None] - (t.z12 * t.z21)[None, :, None] / (z22[..., None] + ze[None])
        vals = _reference_metric(zt / ze[None], data.metric, data.weight)
        ok = True
        for corner in data.stab:
            u = terms(cons, g, corner)
            a = 2 * u.z11.real * u.z22.real
            p = u.z12 * u.z21
            ok = ok and not (np.any(u.z11.real < mu * corner[1]) or np.any(u.z22.real < mu * corner[3])
                             or np.any((1 - mu) * a * a - 2 * a * p.real - p.imag ** 2 < 0))
        if ok and data.noise is not None:
            q_m, q_s, rate, limit = data.noise
            master, slave = noise_terms(g, rate).variances(q_m, q_s, np.zeros((1, 0)))
            ok = master <= limit ** 2 and bool(slave[0] <= limit ** 2)
        gains.append(g)
        objs.append(float(vals.max() if data.robust == "worst" else vals.mean()))
        feas.append(ok)
        index.append(idx)
    return Screen(np.array(gains), np.array(objs), np.array(feas, dtype=bool), np.array(index, dtype=int))


def _picked(scr: Screen) -> NDArray[np.int64]:
    """The points the start selection walks through: the best feasible ones (all points when
    none is), ordered by objective then position."""
    ok = np.flatnonzero(scr.feasible)
    pool = ok if ok.size else np.arange(scr.objective.size)
    return pool[np.lexsort((np.arange(pool.size), scr.objective[pool]))][:PICKED]


CASES = ([(name, WORK) for name in [*PROBLEM_FILES, "four_gain", *VARIANTS]]
         + [("davinci_psm", WARM), ("four_gain", WARM)])


@pytest.mark.parametrize(("name", "work"), CASES, ids=[f"{n}-{w:g}" for n, w in CASES])
def test_batched_screen_is_the_per_candidate_screen(name: str, work: float) -> None:
    """Same grid, same feasible mask, objectives to 1e-12 relative and the same best points in
    the same order (so the same IPOPT starts) as the candidate-by-candidate reference."""
    data = design_data(_joint(name))
    omega = constraint_grid(data)
    new, ref = screen(data, omega, work), _reference(data, omega, work)
    assert new.gains.shape == (ref.objective.size, 7)
    np.testing.assert_array_equal(new.gains, ref.gains)
    np.testing.assert_array_equal(new.index, ref.index)
    np.testing.assert_array_equal(new.feasible, ref.feasible)
    assert 0 < ref.feasible.sum() < ref.feasible.size       # both sides of the stability boundary
    np.testing.assert_allclose(new.objective, ref.objective, rtol=1e-12, atol=0.0)
    np.testing.assert_array_equal(_picked(new), _picked(ref))


@pytest.mark.parametrize("name", ["davinci_psm", "opt_worst_case", "opt_all_gains", "paper_example"])
def test_screen_objective_is_the_design_objective(name: str) -> None:
    """At spread and best points the screen's objective is the reported objective
    (synth.model.objective.objective over the robot box: the model's own z_t)."""
    joint = _joint(name)
    data = design_data(joint)
    scr = screen(data, constraint_grid(data), WARM)
    box = plants(joint)
    chosen = np.unique(np.concatenate([np.linspace(0, scr.objective.size - 1, 12).astype(int), _picked(scr)[:4]]))
    for i in chosen:
        assert scr.objective[i] == pytest.approx(objective(joint, gains_of(scr.gains[i]), box), rel=1e-12)


@pytest.mark.parametrize("metric", METRICS)
def test_split_metric_is_the_complex_log_metric(metric: str) -> None:
    """``metric_values`` (real log and arctan2) equals the complex-log formulas to 1e-12,
    including ratios near 1 (errors of 0.1 %: ``ln |r|`` from ``|r|²`` carries an absolute
    rounding of ~1e-16, so a metric far below 1e-6 agrees to less), across the branch cut of the
    phase (near ±π) and far from 1; the leading axes are independent designs."""
    rng = np.random.default_rng(7)
    r = np.exp(rng.normal(0.0, 0.5, (5, 4, 40, 3)) + 1j * rng.uniform(-np.pi, np.pi, (5, 4, 40, 3)))
    r[0, 0] = 1.0 + 1e-3 * (rng.normal(size=(40, 3)) + 1j * rng.normal(size=(40, 3)))
    r[1, 0] = -2.0 + 1j * rng.choice([-1e-9, 1e-9], (40, 3))
    w = np.array([0.5, 2.0, 1.0])
    got = metric_values(r, metric, w)
    assert got.shape == (5, 4)
    np.testing.assert_allclose(got, _reference_metric(r, metric, w), rtol=1e-12, atol=0.0)
    np.testing.assert_array_equal(metric_values_parts(r.real.copy(), r.imag.copy(), metric, w), got)
    one = metric_values(r[2, 3], metric, w)
    assert one.shape == () and one == pytest.approx(_reference_metric(r[2, 3], metric, w), rel=1e-12)


def test_split_metric_rejects_an_unknown_metric() -> None:
    """An unknown metric name is an error, not a silent default."""
    with pytest.raises(ValueError, match="unknown metric 'mse'"):
        metric_values(np.ones((3, 2), dtype=complex), "mse", np.ones(2))
