"""Sampled checker speed: the exact certificate of DESIGN §2b against a 10⁵-point dense θ grid.

Baselines (same process, same designs): :func:`synth.certify.sampled.dense_theta_min` with
10⁵ log-spaced θ from 1e-6·π to π plus Brent refinement — a brute-force sample that proves
nothing between its points — and the exact *continuous* certificate
(:func:`synth.certify.checker.certify`) of the same gains on the same arms (no sampling), the
figure the issue compares against.  Each design is timed best-of-3 (the machine is shared; the
load average is printed); the table gives the median and p90 of those per-design times.  Designs are drawn like the property test:
dampings 0.1-50 N·s/m, k 50-1e4 N/m (half near the no-feed-forward bound), w0 1-100 Hz,
feed-forward up to 150 %, b_c 0-5 N·s/m, rates 250 Hz-10 kHz, delay 0-3 samples.

Witnesses and the random oracle (same designs, plant masses 0.05-2 kg): the time of
:func:`synth.certify.sampled_witness.find_sampled_witness` (``improve=0``, as the property test
calls it) per unstable design against the general search it ran before the near-closed-form
construction (``method="general"``, on the first few unstable designs only: seconds each), and of
:func:`synth.certify.sampled_random.random_search_radius` (200 random passive pairs, stacked
eigenvalues) per stable design against the same pairs one :func:`synth.certify.zoh.spectral_radius`
at a time.

Run from the repository root: ``python bench/bench_sampled.py``; writes ``bench/out/bench_sampled.txt``.
"""

from __future__ import annotations

import math
import time
from pathlib import Path
from types import SimpleNamespace

import numpy as np

from synth.certify.sampled import certify_sampled, dense_theta_min
from synth.certify.sampled_random import random_pairs, random_search_radius
from synth.certify.sampled_witness import find_sampled_witness
from synth.certify.zoh import spectral_radius
from synth.model.controller import DiscreteController

N_DESIGNS = 300
DENSE_POINTS = 100_000
GOAL_MS = 1.0
N_GENERAL = 4
"""Unstable designs timed with the general witness search (the baseline)."""
N_PAIRS = 200
N_LOOP = 10
"""Stable designs timed with the one-at-a-time random search (the baseline)."""
OUT = Path(__file__).resolve().parent / "out" / "bench_sampled.txt"


def designs(n: int, seed: int = 7, masses: bool = False) -> list[tuple]:
    """``n`` random sampled designs ``(ctrl, b_m, b_s)`` (fixed seed), ``+ (m_m, m_s)`` with ``masses``."""
    rng = np.random.default_rng(seed)

    def lu(lo: float, hi: float) -> float:
        return float(np.exp(rng.uniform(math.log(lo), math.log(hi))))

    out = []
    for _ in range(n):
        rate, b_m, b_s, m_m, m_s = lu(250, 1e4), lu(0.1, 50), lu(0.1, 50), lu(0.05, 2), lu(0.05, 2)
        k = lu(50, 1e4) if rng.uniform() < 0.5 else min(max(lu(0.05, 2) * 2 * rate * b_m * b_s / (b_m + b_s), 50), 1e4)
        g = SimpleNamespace(k=k, w0=2 * math.pi * lu(1, 100), m_m_ff=m_m * rng.uniform(0, 1.5) * lu(1e-3, 1),
                            m_s_ff=m_s * rng.uniform(0, 1.5) * lu(1e-3, 1), b_m_ff=b_m * rng.uniform(0, 1.5),
                            b_s_ff=b_s * rng.uniform(0, 1.5), b_c=rng.uniform(0, 5))
        ctrl = DiscreteController.build(g, rate, int(rng.integers(0, 4)))
        out.append((ctrl, b_m, b_s, m_m, m_s) if masses else (ctrl, b_m, b_s))
    return out


def _best(f, repeats: int) -> float:
    best = math.inf
    for _ in range(repeats):
        t = time.perf_counter()
        f()
        best = min(best, time.perf_counter() - t)
    return best


def _continuous(design: tuple) -> object:
    """The continuous two-port of a design's gains on its arms (no sampling, no delay)."""
    from synth.model.twoport import Gains, Plant, TwoPort

    c, b_m, b_s, m_m, m_s = design
    g = Gains(k=c.k, w0=c.w0, m_m_ff=c.m_m_ff, b_m_ff=c.b_m_ff, m_s_ff=c.m_s_ff, b_s_ff=c.b_s_ff, b_c=c.b_c)
    return TwoPort(Plant(m_m, b_m, m_s, b_s), g, 0.0)


def _witness_lines(ds: list[tuple[DiscreteController, float, float, float, float]]) -> list[str]:
    """Witness time per unstable design and random-search time per stable design, with baselines."""
    t_fast, t_general, t_batch, t_loop, found, n_unstable = [], [], [], [], 0, 0
    for c, bm, bs, mm, ms in ds:
        pl = (mm, bm, ms, bs)
        if certify_sampled(c, bm, bs).absolutely_stable:
            t0 = time.perf_counter()
            random_search_radius(c, *pl, N_PAIRS, np.random.default_rng(1))
            t_batch.append(time.perf_counter() - t0)
            if len(t_loop) < N_LOOP:
                pairs = random_pairs(mm, ms, c.period, N_PAIRS, np.random.default_rng(1))
                t0 = time.perf_counter()
                max(spectral_radius(c, *pl, h, e) for h, e in pairs)
                t_loop.append(time.perf_counter() - t0)
            continue
        n_unstable += 1
        t0 = time.perf_counter()
        found += find_sampled_witness(c, *pl, improve=0) is not None
        t_fast.append(time.perf_counter() - t0)
        if len(t_general) < N_GENERAL:
            t0 = time.perf_counter()
            find_sampled_witness(c, *pl, improve=0, method="general")
            t_general.append(time.perf_counter() - t0)
    f, g = np.array(t_fast) * 1e3, np.array(t_general) * 1e3
    b, lp = np.array(t_batch) * 1e3, np.array(t_loop) * 1e3
    return [
        f"witnesses ({n_unstable} unstable designs; found {found}/{n_unstable})",
        f"{'search':<34}{'median ms':>11}{'p90 ms':>10}",
        f"{'find_sampled_witness (improve=0)':<34}{np.median(f):>11.2f}{np.percentile(f, 90):>10.2f}",
        f"{'general search (first ' + str(len(g)) + ')':<34}{np.median(g):>11.1f}{np.percentile(g, 90):>10.1f}",
        f"speed-up (median general / median): {np.median(g) / np.median(f):.0f}x",
        "",
        f"random passive-termination search ({len(b)} stable designs, {N_PAIRS} pairs each)",
        f"{'search':<34}{'median ms':>11}{'p90 ms':>10}",
        f"{'stacked eigenvalues':<34}{np.median(b):>11.2f}{np.percentile(b, 90):>10.2f}",
        f"{'one pair at a time (first ' + str(len(lp)) + ')':<34}{np.median(lp):>11.2f}{np.percentile(lp, 90):>10.2f}",
        f"speed-up (median one-at-a-time / median stacked): {np.median(lp) / np.median(b):.1f}x",
    ]


def main() -> None:
    import os
    import warnings

    from synth.certify.checker import certify

    warnings.simplefilter("ignore", RuntimeWarning)
    full = designs(N_DESIGNS, masses=True)
    ds = [d[:3] for d in full]
    tps = [_continuous(d) for d in full]
    for (c, bm, bs), tp in zip(ds[:10], tps[:10]):
        certify_sampled(c, bm, bs)                     # warm-up (imports, caches of binomial rows)
        certify(tp)
    load0 = os.getloadavg()[0]
    t_exact, t_cont, t_dense, agree, stable, banded = [], [], [], 0, 0, 0
    for (c, bm, bs), tp in zip(ds, tps):
        t_exact.append(_best(lambda: certify_sampled(c, bm, bs), 3))
        t_cont.append(_best(lambda: certify(tp), 3))
        v = certify_sampled(c, bm, bs)
        t0 = time.perf_counter()
        mu, _, re = dense_theta_min(c, bm, bs, n=DENSE_POINTS)
        t_dense.append(time.perf_counter() - t0)
        ref = mu >= 0 and re >= 0
        banded += abs(mu) < 1e-6 or abs(re) < 1e-6 * max(bm, bs)
        agree += v.absolutely_stable == ref
        stable += ref
    load1 = os.getloadavg()[0]
    e, k, d = np.array(t_exact) * 1e3, np.array(t_cont) * 1e3, np.array(t_dense) * 1e3
    me = np.median(e)
    lines = [
        f"sampled certificate bench: {N_DESIGNS} random designs (delay 0-3 samples), best of 3 per design",
        f"load average (1 min) {load0:.2f} at the start, {load1:.2f} at the end, on {os.cpu_count()} CPUs",
        "",
        f"{'checker':<38}{'median ms':>11}{'p90 ms':>10}{'median / exact':>16}",
        f"{'exact sampled (certify_sampled)':<38}{me:>11.3f}{np.percentile(e, 90):>10.3f}{1.0:>16.2f}",
        f"{'exact continuous (same gains, certify)':<38}{np.median(k):>11.3f}{np.percentile(k, 90):>10.3f}"
        f"{np.median(k) / me:>16.2f}",
        f"{'dense 1e5 θ + Brent (reference)':<38}{np.median(d):>11.3f}{np.percentile(d, 90):>10.3f}"
        f"{np.median(d) / me:>16.1f}",
        "",
        f"speed-up (median dense / median exact): {np.median(d) / me:.1f}x; "
        f"exact sampled / exact continuous: {me / np.median(k):.2f}",
        f"goal < {GOAL_MS:g} ms median: {'met' if me < GOAL_MS else 'NOT met'}",
        f"verdict agreement: {agree}/{N_DESIGNS} (reference stable: {stable}; inside the ±1e-6 band: {banded})",
    ]
    lines += ["", *_witness_lines(full)]
    text = "\n".join(lines) + "\n"
    print(text, end="")                 # bench/run.py saves what is printed, to the same file
    OUT.parent.mkdir(parents=True, exist_ok=True)
    OUT.write_text(text)


if __name__ == "__main__":
    main()
