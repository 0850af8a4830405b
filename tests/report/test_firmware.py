"""The loop update as C-like pseudocode (synth.report.firmware): it compiles and computes what
the certified controller computes."""

from __future__ import annotations

import json
import math
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from synth.model.controller import DiscreteController
from synth.model.twoport import Gains
from synth.sim.run import run


# --------------------------------------------------------------------------------------------
# discrete estimators


@pytest.mark.parametrize("w0_hz", [2.0, 12.0, 40.0])
def test_discrete_estimators_match_continuous_filters(w0_hz: float) -> None:
    """freqz of the exported coefficients against s·F1 and s²·F2: within 1.5 % at 1 and 10 Hz (1 kHz).

    The prewarped Tustin error grows with w0 (≈ 1.05 % for the acceleration at w0 = 40 Hz)."""
    from scipy.signal import freqz

    w0, rate = 2 * math.pi * w0_hz, 1000.0
    from synth.model.twoport import Gains
    from synth.report.content import discrete_block

    block = discrete_block(Gains(k=500.0, w0=w0), rate)
    for f, tol in ((1.0, 0.015), (10.0, 0.015)):
        s = 2j * math.pi * f
        f1 = 1 / (1 + s / w0)
        for key, want in (("velocity_filter", s * f1), ("acceleration_filter", s * s * f1 * f1)):
            _, h = freqz(block[key]["b"], block[key]["a"], worN=[f], fs=rate)
            assert abs(h[0] / want - 1) < tol, (key, f)
    # and a plain backward difference (no filter) would fail the 1 Hz check for the velocity
    # (by 50 %, 8 % and 2.2 % for w0 = 2, 12, 40 Hz)
    _, h = freqz([rate, -rate], [1.0], worN=[1.0], fs=rate)
    assert abs(h[0] / (2j * math.pi / (1 + 2j * math.pi / w0)) - 1) > 0.015


@pytest.mark.skipif(shutil.which("gcc") is None, reason="gcc not installed: the C pseudocode is not compiled")
def test_pseudocode_compiles_and_matches_lfilter(reports: dict[str, Path], tmp_path: Path) -> None:
    """The C update of the report, compiled as is, gives the forces of the same recursions in numpy."""
    from scipy.signal import lfilter

    rep = json.loads(reports["json"].read_text())
    disc = rep["joints"][0]["discrete"]
    n, rate = 400, disc["rate_hz"]
    t = np.arange(n) / rate
    x_m = 0.01 * np.sin(2 * np.pi * 2.0 * t)
    x_s = 0.008 * np.sin(2 * np.pi * 2.0 * t - 0.3)
    harness = disc["pseudocode"] + """
#include <stdio.h>
int main(void) {
    double x_m, x_s, u_m, u_s; int first = 1;
    while (scanf("%lf %lf", &x_m, &x_s) == 2) {
        if (first) { control_init(x_m, x_s); first = 0; }
        control_update(x_m, x_s, &u_m, &u_s);
        printf("%.17g %.17g\\n", u_m, u_s);
    }
    return 0;
}
"""
    src = tmp_path / "update.c"
    src.write_text("#include <math.h>\n" + harness)
    exe = tmp_path / "update"
    build = subprocess.run(["gcc", "-std=c99", "-Wall", "-Werror", "-Wno-unused-function", "-o", str(exe), str(src), "-lm"],
                           capture_output=True, text=True)
    assert build.returncode == 0, build.stderr
    run = subprocess.run([str(exe)], input="\n".join(f"{a:.17g} {b:.17g}" for a, b in zip(x_m, x_s)), capture_output=True,
                         text=True, check=True)
    u = np.array([[float(v) for v in line.split()] for line in run.stdout.splitlines()])
    g = rep["joints"][0]["gains"]
    vf, af = disc["velocity_filter"], disc["acceleration_filter"]

    def est(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        # start at rest on the first sample, as estimator_init does
        xp = np.concatenate([[x[0]] * 2, x])
        return lfilter(vf["b"], vf["a"], xp - x[0])[2:], lfilter(af["b"], af["a"], xp - x[0])[2:]

    (v_m, a_m), (v_s, a_s) = est(x_m), est(x_s)
    f_cm = g["m_m_ff"] * a_s + g["b_m_ff"] * v_s + g["k"] * (x_s - x_m)
    f_cs = g["m_s_ff"] * a_m + g["b_s_ff"] * v_m + g["k"] * (x_m - x_s)
    # the C adds Dahl friction compensation (|f| <= level·f_C) on top of the controller forces
    comp = rep["joints"][0]["discrete"]["compensation"]
    lim_m = comp["friction_level"] * comp["master"]["coulomb_N"]
    lim_s = comp["friction_level"] * comp["slave"]["coulomb_N"]
    assert np.all(np.abs(u[:, 0] - f_cm) <= lim_m + 1e-9) and np.all(np.abs(u[:, 1] - f_cs) <= lim_s + 1e-9)
    assert np.max(np.abs(u[:, 0] - f_cm)) > 0.5 * lim_m  # the compensation is really there
    # without the compensator (f_d = 0) the C is exactly the numpy recursion
    src.write_text("#include <math.h>\n" + harness.replace("static Dahl fc_m = { ", "static Dahl fc_m = { 0.0 * ")
                   .replace("static Dahl fc_s = { ", "static Dahl fc_s = { 0.0 * "))
    subprocess.run(["gcc", "-std=c99", "-o", str(exe), str(src), "-lm"], check=True)
    run = subprocess.run([str(exe)], input="\n".join(f"{a:.17g} {b:.17g}" for a, b in zip(x_m, x_s)), capture_output=True,
                         text=True, check=True)
    u = np.array([[float(v) for v in line.split()] for line in run.stdout.splitlines()])
    np.testing.assert_allclose(u[:, 0], f_cm, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(u[:, 1], f_cs, rtol=1e-9, atol=1e-12)


@pytest.mark.skipif(shutil.which("gcc") is None, reason="gcc not installed: the C update is not compiled")
@pytest.mark.parametrize("b_c, d", [(0.0, 0), (0.8, 2)])
def test_c_update_is_the_state_space(b_c: float, d: int, tmp_path: Path) -> None:
    from synth.report.content import discrete_block

    g = Gains(k=1071.53, w0=110.139, m_m_ff=0.01, b_m_ff=0.2, m_s_ff=0.0398, b_s_ff=-0.3, b_c=b_c)
    disc = discrete_block(g, 1000.0, None, delay_samples=d)
    ctrl = DiscreteController.build(g, 1000.0, d)
    assert {k: disc[k] for k in ctrl.to_json()} == ctrl.to_json()
    assert disc["delay_samples"] == d and disc["coupling_damper_filter"] == ctrl.damper.to_json()
    rng = np.random.default_rng(3)
    n = 600
    t = np.arange(n) / 1000.0
    x_m = 0.004 + 0.01 * np.sin(2 * np.pi * 3.0 * t) + 1e-4 * rng.normal(size=n)
    x_s = -0.002 + 0.008 * np.sin(2 * np.pi * 3.0 * t - 0.3) + 1e-4 * rng.normal(size=n)
    harness = disc["pseudocode"] + """
#include <stdio.h>
int main(void) {
    double x_m, x_s, u_m, u_s; int first = 1;
    while (scanf("%lf %lf", &x_m, &x_s) == 2) {
        if (first) { control_init(x_m, x_s); first = 0; }
        control_update(x_m, x_s, &u_m, &u_s);
        printf("%.17g %.17g\\n", u_m, u_s);
    }
    return 0;
}
"""
    src, exe = tmp_path / "update.c", tmp_path / "update"
    src.write_text("#include <math.h>\n" + harness)
    build = subprocess.run(["gcc", "-std=c99", "-Wall", "-Werror", "-Wno-unused-function", "-o", str(exe), str(src),
                            "-lm"], capture_output=True, text=True)
    assert build.returncode == 0, build.stderr
    out = subprocess.run([str(exe)], input="\n".join(f"{a:.17g} {b:.17g}" for a, b in zip(x_m, x_s)),
                         capture_output=True, text=True, check=True)
    u = np.array([[float(v) for v in line.split()] for line in out.stdout.splitlines()])
    A, B, C, D = ctrl.state_space()
    xi = np.linalg.solve(np.eye(A.shape[0]) - A, B @ np.array([x_m[0], x_s[0]]))   # at rest on the first samples
    ref = np.empty((n, 2))
    for i in range(n):
        y = np.array([x_m[i], x_s[i]])
        ref[i] = C @ xi + D @ y
        xi = A @ xi + B @ y
    assert np.max(np.abs(u - ref)) < 1e-9
    assert np.max(np.abs(ref)) > 1.0                                            # forces of a few N
    if d:   # the delay is there: shifting the output by d samples changes it
        assert np.max(np.abs(u[d:] - ref[:-d])) > 1e-3
