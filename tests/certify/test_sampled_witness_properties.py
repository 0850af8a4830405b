"""Property: on ≥ 500 random sampled designs the exact certificate's verdict is backed by the exact ZOH loop.

Designs are drawn over the ranges of the sampled-certificate issue: arm dampings 0.1–50 N·s/m,
arm masses 0.05–2 kg, k 50–10⁴ N/m, w0 1–100 Hz, feed-forward 0–150 % of the arm's mass and
damping, b_c 0–5 N·s/m, rates 250 Hz–10 kHz, delay 0–3 whole samples.  Each design is classified
by the exact sampled certificate (:func:`synth.certify.sampled.certify_sampled`); designs whose
dense-grid margin lies within ±1e-6 of the boundary are skipped (and counted).  Then

* a stable verdict must survive a random search of passive terminations with branches
  (:func:`synth.certify.sampled_random.random_search_radius`): no spectral radius of the exact
  closed loop above ``1 + 1e-9``;
* an unstable verdict must get a witness (:func:`synth.certify.sampled_witness.find_sampled_witness`)
  whose exact closed loop, rebuilt here from its JSON terminations by
  :func:`synth.certify.zoh.spectral_radius`, has a radius above ``1 + 1e-9``.

Both verdicts must be common (floors below), so neither half can pass vacuously.
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np

from synth.certify.sampled import certify_sampled, dense_theta_min
from synth.certify.sampled_random import random_search_radius
from synth.certify.sampled_witness import find_sampled_witness
from synth.certify.zoh import Termination, spectral_radius
from synth.model.controller import DiscreteController

N_DESIGNS = 520
MIN_STABLE = 150
MIN_UNSTABLE = 150
N_TERMINATIONS = 200
"""Random termination pairs per stable design."""
BAND = 1e-6
TOL = 1e-9


def _design(rng: np.random.Generator) -> tuple[DiscreteController, tuple[float, float, float, float], dict]:
    """One random design over the issue's ranges; ``(ctrl, (m_m, b_m, m_s, b_s), description)``."""

    def lu(lo: float, hi: float) -> float:
        return float(math.exp(rng.uniform(math.log(lo), math.log(hi))))

    rate, b_m, b_s, m_m, m_s = lu(250, 1e4), lu(0.1, 50), lu(0.1, 50), lu(0.05, 2), lu(0.05, 2)
    k_bound = 2 * rate * b_m * b_s / (b_m + b_s)       # the no-feed-forward limit of 3c
    # half the draws near (mostly below) that limit, so that both verdicts are common
    k = lu(50, 1e4) if rng.uniform() < 0.4 else min(max(lu(0.05, 1.5) * k_bound, 50.0), 1e4)
    small = rng.uniform() < 0.5                         # half the feed-forward draws are small
    ff = (lambda: rng.uniform(0, 1.5) * (lu(1e-3, 0.1) if small else lu(1e-3, 1.0)))
    g = dict(k=k, w0=2 * math.pi * lu(1, 100), m_m_ff=m_m * ff(), m_s_ff=m_s * ff(), b_m_ff=b_m * ff(),
             b_s_ff=b_s * ff(), b_c=rng.uniform(0, 5) * (0.1 if small else 1.0))
    delay = int(rng.integers(0, 4))
    ctrl = DiscreteController.build(SimpleNamespace(**g), rate, delay)
    desc = {**g, "rate_hz": rate, "delay_samples": delay, "m_m": m_m, "b_m": b_m, "m_s": m_s, "b_s": b_s}
    return ctrl, (m_m, b_m, m_s, b_s), desc


def test_sampled_verdicts_are_confirmed_by_the_exact_zoh_loop() -> None:
    rng = np.random.default_rng(20261215)
    stable = unstable = skipped = 0
    failures: list[str] = []
    for i in range(N_DESIGNS):
        ctrl, pl, desc = _design(rng)
        v = certify_sampled(ctrl, pl[1], pl[3])
        mu, _, re = dense_theta_min(ctrl, pl[1], pl[3], n=20_000)
        if abs(mu) < BAND or abs(re) < BAND * max(pl[1], pl[3]):
            skipped += 1
            continue
        if v.absolutely_stable != (mu >= 0 and re >= 0):
            failures.append(f"design {i}: verdict {v.absolutely_stable} against the dense grid (μ {mu:.3g}, "
                            f"Re {re:.3g}): {desc}")
            continue
        if v.absolutely_stable:
            stable += 1
            r = random_search_radius(ctrl, *pl, N_TERMINATIONS, np.random.default_rng(i))
            if not r <= 1 + TOL:
                failures.append(f"design {i}: stable verdict but a random passive pair gives radius {r!r}: {desc}")
        else:
            unstable += 1
            w = find_sampled_witness(ctrl, *pl, improve=0)
            if w is None:
                failures.append(f"design {i}: unstable verdict ({v.binding}) without a witness: {desc}")
                continue
            h, e = Termination.from_json(w["hand"]), Termination.from_json(w["environment"])
            r = spectral_radius(ctrl, *pl, h, e)
            if not r > 1 + TOL:
                failures.append(f"design {i}: witness radius {r!r} <= 1 + 1e-9 ({w}): {desc}")
    assert not failures, f"{len(failures)} failures:\n" + "\n".join(failures)
    assert stable >= MIN_STABLE and unstable >= MIN_UNSTABLE, (stable, unstable, skipped)
    assert stable + unstable + skipped == N_DESIGNS
