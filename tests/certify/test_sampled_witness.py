"""Instability witnesses of the exact sampled loop (synth.certify.sampled_witness)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from synth.certify.sampled_random import random_search_radius
from synth.certify.sampled_witness import construct_on_circle, find_sampled_witness
from synth.certify.zoh import Termination, closed_loop_matrix, dominant
from synth.model.controller import DiscreteController

from helpers import backward_difference, build
from oracle import sampled_margin


RATE = 1000.0
DVRK = (0.2, 1.0, 0.71, 1.2)          # m_m, b_m, m_s, b_s


def dense_margin(ctrl: DiscreteController, b_m: float, b_s: float, n: int = 20000) -> tuple[float, float]:
    """The §2b criterion on a dense θ grid (tests/oracle.py): (margin, worst θ).

    margin = min over θ of min(Re Z11/b_m, Re Z22/b_s, Q/(a² + |P|²)); ≥ 0 means stable.
    """
    return sampled_margin(ctrl, b_m, b_s, np.linspace(math.pi / n, math.pi, n))


def clearly_stable(ctrl: DiscreteController, b_m: float, b_s: float) -> bool:
    """Stable on the dense grid, with margin > 1e-3 away from θ → 0 (where η → 1 for every design)."""
    base = dense_margin(ctrl, b_m, b_s)[0]
    stiffer = dataclasses.replace(ctrl, k=ctrl.k * 1.001)      # the DC limit: still stable a bit stiffer
    return base >= 0 and dense_margin(stiffer, b_m, b_s)[0] >= 0 and _away(ctrl, b_m, b_s) > 1e-3


def _away(ctrl: DiscreteController, b_m: float, b_s: float) -> float:
    return sampled_margin(ctrl, b_m, b_s, np.linspace(0.05, math.pi, 20000))[0]


# ------------------------------------------------------------------------------------------
# construction and errata


def test_construction_places_eigenvalue_on_the_circle_then_outside() -> None:
    c = backward_difference(build(k=1234.7, w0=87.97, m_s_ff=0.066, b_s_ff=-1.636, b_c=0.479))
    th = 2.6
    assert dense_margin(c, 1.0, 1.2)[0] < 0
    x, res = construct_on_circle(c, *DVRK, th)[0]
    assert res < 1e-9
    from synth.certify.sampled_witness import _push, _term
    h, e = _term(x[:6]), _term(x[6:])
    ev = np.linalg.eigvals(closed_loop_matrix(c, *DVRK, h, e))
    assert np.min(np.abs(ev - np.exp(1j * th))) < 1e-8
    _, r = _push(c, DVRK, x)
    assert r > 1 + 1e-9


def _confirm(ctrl: DiscreteController, w: dict) -> float:
    d = dominant(ctrl, *DVRK, Termination.from_json(w["hand"]), Termination.from_json(w["environment"]))
    assert d["radius"] > 1 + 1e-9
    assert d["growth_rate_1_per_s"] == pytest.approx(w["growth_rate_1_per_s"], rel=1e-6)
    for t in (w["hand"], w["environment"]):
        vals = [t["mass"], t["damping"], t["stiffness"]] + [v for b in t.get("branches", []) for v in b.values()]
        assert min(vals) >= 0
    return d["growth_rate_1_per_s"]


def test_erratum_i_excess_inertia_cancellation_has_a_witness() -> None:
    c = build(k=1071.53, w0=110.139, m_s_ff=0.0398)
    assert dense_margin(c, 1.0, 1.2)[0] < 0
    w = find_sampled_witness(c, *DVRK)
    assert w is not None and _confirm(c, w) > 0


def test_erratum_ii_backward_difference_damper() -> None:
    shipped = build(k=1234.7, w0=87.97, m_s_ff=0.066, b_s_ff=-1.636, b_c=0.479)
    bd = backward_difference(shipped)
    springs = (Termination(stiffness=9.6e5), Termination(stiffness=3.4e6))
    # measured: DESIGN's spring pair does NOT grow in the exact loop (−0.689 1/s backward
    # difference, −0.660 1/s shipped damper; also checked against an ODE simulation)
    assert dominant(bd, *DVRK, *springs)["growth_rate_1_per_s"] == pytest.approx(-0.689, abs=2e-3)
    assert dominant(shipped, *DVRK, *springs)["growth_rate_1_per_s"] == pytest.approx(-0.660, abs=2e-3)
    for c in (bd, shipped):               # both violate §2b; both get confirmed witnesses
        assert dense_margin(c, 1.0, 1.2)[0] < 0
        w = find_sampled_witness(c, *DVRK)
        assert w is not None and _confirm(c, w) > 0


# ------------------------------------------------------------------------------------------
# properties


def _plant(rng: np.random.Generator) -> tuple[float, float, float, float]:
    return (float(rng.uniform(0.1, 1.0)), float(rng.uniform(0.5, 5.0)), float(rng.uniform(0.2, 2.0)),
            float(rng.uniform(0.5, 5.0)))


def _design(rng: np.random.Generator, pl: tuple[float, float, float, float], scale: float) -> DiscreteController:
    kb = 2 * RATE * pl[1] * pl[3] / (pl[1] + pl[3])
    return build(k=float(scale * kb), w0=float(rng.uniform(30, 300)), m_s_ff=float(rng.uniform(0, 0.02) * pl[2]),
                 m_m_ff=float(rng.uniform(0, 0.01) * pl[0]), b_c=float(rng.uniform(0, 0.2) * pl[1]))


def test_stable_designs_resist_random_passive_terminations() -> None:
    rng = np.random.default_rng(7)
    done = 0
    while done < 30:
        pl = _plant(rng)
        c = _design(rng, pl, rng.uniform(0.2, 0.8))
        if not clearly_stable(c, pl[1], pl[3]):
            continue
        assert random_search_radius(c, *pl, 200, rng) <= 1 + 1e-9
        done += 1


N_UNSTABLE = 30
"""Milliseconds per design with the near-closed-form construction (synth.certify.sampled_foster); the
520-design property test over the issue's full ranges is tests/certify/test_sampled_witness_properties.py."""


def test_unstable_designs_get_witnesses() -> None:
    rng = np.random.default_rng(11)
    found = tried = 0
    while tried < N_UNSTABLE:
        pl = _plant(rng)
        c = _design(rng, pl, rng.uniform(1.2, 3.0))
        if dense_margin(c, pl[1], pl[3])[0] >= -1e-2:
            continue
        tried += 1
        w = find_sampled_witness(c, *pl, improve=0)
        if w is not None:
            d = dominant(c, *pl, Termination.from_json(w["hand"]), Termination.from_json(w["environment"]))
            found += d["radius"] > 1 + 1e-9
    assert found == tried


def test_no_feedforward_boundary() -> None:
    pl = (0.3, 1.0, 0.7, 1.2)
    kb = (2 * RATE) * pl[1] * pl[3] / (pl[1] + pl[3])
    above, below = build(k=kb * 1.02), build(k=kb * 0.98)
    assert dense_margin(above, pl[1], pl[3])[0] < 0 < dense_margin(below, pl[1], pl[3])[0]
    w = find_sampled_witness(above, *pl)
    assert w is not None and w["radius"] > 1 + 1e-9
    assert random_search_radius(below, *pl, 400, np.random.default_rng(3)) <= 1 + 1e-9
