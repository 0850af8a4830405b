"""Speed and accuracy of ``synth.simulate`` against scipy's ``solve_ivp`` on the same model.

Model: the dVRK PSM insertion joint of ``problems/davinci_psm.yaml`` in its rubber-band
scenario, every non-ideality on (Dahl friction and its compensator, 2/5 µm encoders, a 1 kHz
sampled controller with the Tustin estimators), stretched to 10 s.

* synth: exact discretisation of the linear part, 4 plant steps per control period, compiled
  loop (numba).  Timed after one warm-up run (compilation is cached on disk).
* baseline: the same sampled controller (same estimator coefficients, quantiser and Dahl
  compensator, in Python) ticking at 1 kHz, with the plant — including the Dahl friction
  ``dF/dt = σ (v − |v| F / f_C)`` as an ODE state — integrated by ``solve_ivp`` (RK45,
  rtol 1e-8) over each control period.  Run on the first 2 s, times scaled to 10 s.

Printed: wall time for 10 s of simulated time, the real-time factor, the speed ratio, and the
largest difference between the two trajectories (master position, hand force).

Then what ``solve`` spends on its simulation phase (``verification_metrics`` on davinci_psm: the
paper's two experiments with and without compensation and the four grip probes, 12 runs), in a
fresh process as the CLI sees it: importing the simulator (numba), the first call (numba's
one-time start-up and loading the cached loop) and a warm call; and the metrics' zero-phase
low-pass (:mod:`synth.sim.filters`) against scipy.signal's ``sosfiltfilt(butter(4))`` it
replaces: the same numbers, without the import of scipy.signal (timed in a fresh process too).
"""

from __future__ import annotations

import math
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]

DURATION_S = 10.0
BASELINE_S = 2.0


def _setup():  # type: ignore[no-untyped-def]
    from synth.spec.load import load_problem
    from synth.sim.inputs import resolve_scenario

    problem = load_problem(ROOT / "problems" / "davinci_psm.yaml")
    joint = problem.joints[0]
    from synth.model.twoport import joint_gains

    gains = joint_gains(joint, m_s_ff=0.05)
    spec = resolve_scenario(problem, joint, "rubber-band").model_copy(update={"duration_s": DURATION_S})
    return joint, gains, spec


def baseline(joint, gains, spec, duration_s: float):  # type: ignore[no-untyped-def]
    """The same sampled model with solve_ivp between controller ticks; returns (t, x_m, f_h)."""
    from scipy.integrate import solve_ivp

    from synth.model.controller import acceleration_filter, velocity_filter

    m_m, b_m, m_s, b_s = joint.robot.nominal()
    am, asl = joint.robot.master, joint.robot.slave
    hand, env = spec.hand, spec.environment
    rate = joint.controller.rate_hz
    T = 1.0 / rate
    level = joint.controller.friction_compensation.level
    vf, af = velocity_filter(gains.w0, rate), acceleration_filter(gains.w0, rate)
    op = spec.operator
    om = 2 * math.pi * op.frequency_hz

    def xd(t: float) -> float:
        return op.amplitude * math.sin(om * t)

    def vd(t: float) -> float:
        return op.amplitude * om * math.cos(om * t)

    def rhs(t, y, fcm, fcs):  # type: ignore[no-untyped-def]
        x1, v1, x2, v2, F1, F2 = y
        fh_sd = hand.stiffness * (xd(t) - x1) + hand.damping * (vd(t) - v1)
        a1 = (fcm + fh_sd - b_m * v1 - F1 - am.gravity) / (m_m + hand.mass)
        fe = env.stiffness * x2 + env.damping * v2
        a2 = (fcs - fe - b_s * v2 - F2 - asl.gravity) / m_s
        dF1 = am.dahl_stiffness * (v1 - abs(v1) * F1 / am.coulomb)
        dF2 = asl.dahl_stiffness * (v2 - abs(v2) * F2 / asl.coulomb)
        return [v1, a1, v2, a2, dF1, dF2]

    def q(x: float, r: float) -> float:
        if not spec.nonideal.quantization:
            return x
        return r * math.floor(x / r + 0.5)

    def dahl(f: float, dx: float, fc: float, sig: float) -> float:
        if dx == 0.0:
            return f
        s = 1.0 if dx > 0 else -1.0
        return s * fc + (f - s * fc) * math.exp(-sig * abs(dx) / fc)

    y = np.zeros(6)
    hm, hs = [0.0] * 3, [0.0] * 3
    vm, vs, amh, ash = [0.0] * 3, [0.0] * 3, [0.0] * 3, [0.0] * 3
    fhm = fhs = 0.0
    ts, xs, fhs_out = [], [], []
    n = int(round(duration_s * rate))
    for i in range(n):
        t0 = i * T
        xmq, xsq = q(y[0], am.encoder_resolution), q(y[2], asl.encoder_resolution)
        fhm = dahl(fhm, xmq - hm[0], level * am.coulomb, am.dahl_stiffness)
        fhs = dahl(fhs, xsq - hs[0], level * asl.coulomb, asl.dahl_stiffness)
        hm = [xmq, hm[0], hm[1]]
        hs = [xsq, hs[0], hs[1]]
        vm = [sum(b * x for b, x in zip(vf.b, hm)) - vf.a[1] * vm[0], vm[0], vm[1]]
        vs = [sum(b * x for b, x in zip(vf.b, hs)) - vf.a[1] * vs[0], vs[0], vs[1]]
        amh = [sum(b * x for b, x in zip(af.b, hm)) - af.a[1] * amh[0] - af.a[2] * amh[1], amh[0], amh[1]]
        ash = [sum(b * x for b, x in zip(af.b, hs)) - af.a[1] * ash[0] - af.a[2] * ash[1], ash[0], ash[1]]
        fcm = gains.k * (xsq - xmq) + gains.m_m_ff * ash[0] + gains.b_m_ff * vs[0] + fhm + am.gravity
        fcs = gains.k * (xmq - xsq) + gains.m_s_ff * amh[0] + gains.b_s_ff * vm[0] + fhs + asl.gravity
        fh = hand.stiffness * (xd(t0) - y[0]) + hand.damping * (vd(t0) - y[1]) \
            - hand.mass * rhs(t0, y, fcm, fcs)[1]
        ts.append(t0)
        xs.append(y[0])
        fhs_out.append(fh)
        sol = solve_ivp(rhs, (t0, t0 + T), y, args=(fcm, fcs), rtol=1e-8, atol=1e-11)
        y = sol.y[:, -1]
    return np.array(ts), np.array(xs), np.array(fhs_out)


def main() -> None:
    from synth.sim.kernel import COMPILED
    from synth.sim.run import run

    joint, gains, spec = _setup()
    t0 = time.perf_counter()
    run(joint, gains, spec)
    first = time.perf_counter() - t0
    times = []
    for _ in range(5):
        t0 = time.perf_counter()
        tr = run(joint, gains, spec)
        times.append(time.perf_counter() - t0)
    best = min(times)
    print(f"synth.simulate: {DURATION_S:g} s of simulated time, all non-idealities, "
          f"{tr.t.size} plant steps ({tr.info['substeps']} per 1 kHz period), compiled={COMPILED}")
    print(f"  first call (loads the compiled loop): {first * 1e3:.1f} ms")
    print(f"  wall time (best of 5, incl. setup and metrics): {best * 1e3:.1f} ms "
          f"-> real-time factor {DURATION_S / best:.0f}x (goal: 200x, i.e. < 50 ms)")

    # the continuous controller (no rate_hz): 9 states, controller filters inside the exact step
    cont = spec.model_copy(update={"nonideal": spec.nonideal.model_copy(update={"sampling": False})})
    run(joint, gains, cont)
    t0 = time.perf_counter()
    trc = run(joint, gains, cont)
    t_cont = time.perf_counter() - t0
    print(f"  continuous controller, friction and quantisation on: {t_cont * 1e3:.1f} ms for {DURATION_S:g} s "
          f"({trc.t.size} steps) -> real-time factor {DURATION_S / t_cont:.0f}x")

    t0 = time.perf_counter()
    tb, xb, fb = baseline(joint, gains, spec, BASELINE_S)
    t_base = (time.perf_counter() - t0) * DURATION_S / BASELINE_S
    print(f"scipy solve_ivp (RK45, rtol 1e-8) per control period, same model: {t_base:.2f} s for "
          f"{DURATION_S:g} s (measured on {BASELINE_S:g} s) -> real-time factor {DURATION_S / t_base:.1f}x")
    print(f"  speed ratio synth / solve_ivp: {t_base / best:.0f}x faster")

    _accuracy(tr, tb, xb, fb, "all non-idealities")
    # without the quantiser (whose rounding amplifies any difference) the integrators compare directly
    smooth = spec.model_copy(update={"nonideal": spec.nonideal.model_copy(update={"quantization": False}),
                                     "duration_s": BASELINE_S})
    _accuracy(run(joint, gains, smooth), *baseline(joint, gains, smooth, BASELINE_S), "without quantisation")
    _solve_phase()


PHASE = r"""
import json, time
t = time.process_time(); w = time.perf_counter()
import synth.pipeline
from synth.spec.load import load_problem
from synth.model.twoport import Gains
laps = {"import synth.pipeline (already paid by solve)": (time.perf_counter() - w, time.process_time() - t)}
t = time.process_time(); w = time.perf_counter()
from synth.sim.experiments import verification_metrics
laps["import synth.sim.experiments (numba)"] = (time.perf_counter() - w, time.process_time() - t)
p = load_problem("problems/davinci_psm.yaml"); j = p.joints[0]
g = Gains(k=1000.0, w0=75.4, m_s_ff=0.3)
for label in ("first call (numba start-up, cached loop loaded)", "second call (warm)"):
    t = time.process_time(); w = time.perf_counter()
    verification_metrics(p, j, g)
    laps[label] = (time.perf_counter() - w, time.process_time() - t)
t = time.process_time(); w = time.perf_counter()
import scipy.signal
laps["import scipy.signal (no longer on this path)"] = (time.perf_counter() - w, time.process_time() - t)
print(json.dumps(laps))
"""


def _solve_phase() -> None:
    """The simulation phase of ``solve`` in a fresh process, and the low-pass against scipy.signal."""
    out = subprocess.run([sys.executable, "-c", PHASE], cwd=ROOT, check=True, capture_output=True, text=True)
    import json

    print("simulation phase of solve (verification_metrics, davinci_psm, 12 runs), fresh process:")
    for k, (w, c) in json.loads(out.stdout).items():
        print(f"  {k:<52} {w:7.3f} s {c:7.3f} s CPU")
    from scipy.signal import butter, sosfiltfilt

    from synth.sim.filters import lowpass_filtfilt

    x = np.cumsum(np.random.default_rng(0).normal(size=16000))
    lowpass_filtfilt(x, 20.0, 4000.0)
    reps = 50
    t0 = time.perf_counter()
    for _ in range(reps):
        ours = lowpass_filtfilt(x, 20.0, 4000.0)
    t_ours = (time.perf_counter() - t0) / reps
    t0 = time.perf_counter()
    for _ in range(reps):
        ref = sosfiltfilt(butter(4, 20.0, fs=4000.0, output="sos"), x)
    t_ref = (time.perf_counter() - t0) / reps
    print(f"  low-pass of one 16000-sample signal: synth.sim.filters {t_ours * 1e3:.2f} ms, scipy.signal "
          f"{t_ref * 1e3:.2f} ms (ratio {t_ref / t_ours:.2f}); largest difference {np.max(np.abs(ours - ref)):.1e} "
          f"(signal scale {np.max(np.abs(ref)):.0f})")


def _accuracy(tr, tb, xb, fb, label: str) -> None:  # type: ignore[no-untyped-def]
    """Largest difference of synth's samples at the control ticks from the baseline."""
    idx = np.searchsorted(tr.t, tb - 1e-12)
    dx = np.max(np.abs(tr.x_m[idx] - xb))
    df = np.max(np.abs(tr.f_h[idx] - fb))
    print(f"  largest difference over {BASELINE_S:g} s, {label}: x_m {dx * 1e6:.2f} µm "
          f"(amplitude {np.max(np.abs(xb)) * 1e3:.1f} mm), f_h {df * 1e3:.2f} mN "
          f"(peak {np.max(np.abs(fb)):.2f} N)")


if __name__ == "__main__":
    main()
