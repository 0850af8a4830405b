"""Figures of merit of simulated runs (functions of a :class:`synth.sim.trace.Trace`'s arrays).

Per run, over the window after the start-up transient (``t >= settle``):

* the master–slave tracking errors: position tracking error RMS ``rms(x_m - x_s)`` (key
  ``position_rms_m``) and force tracking error RMS ``rms(f_h - f_e)`` (key ``force_rms_N``);
* in free space, the least-squares fit of what the hand feels,

  .. math::

      f_h \\approx M\\,\\ddot x_m + B\\,\\dot x_m + F\\,\\operatorname{sgn}\\dot x_m + c ,

  whose ``M`` is the apparent mass (``Im z_t/ω`` for a linear run at one frequency);
* the static friction felt at motion reversal: the Coulomb level ``F`` of the force friction
  adds to ``f_h`` — a run minus its frictionless twin, both with the master moved along ``x_d`` by a
  stiff grip (:func:`synth.sim.experiments.probe_traces`), which is also where the summary fits the
  apparent mass (friction filtered through the coupling would leak into ``M``);
* the energy absorbed by the teleoperator ``∫ (f_h v_m - f_e v_s) dt`` and an energy-growth
  rate: half the log-ratio of the peak stored energy
  ``½ M_m v_m² + ½ M_s v_s² + ½ k (x_m - x_s)²`` in the last quarter of the run to that in the
  second quarter, per second (an amplitude growth rate: ≈ 0 or negative when stable).

:func:`summarise` turns the paper's two experiments, with and without compensation, into the
``verification.simulation`` block: shares of slave inertia and of friction cancelled are
``(M_unc - M_comp)/m_s`` and ``1 - |F_comp|/F_unc`` (over-compensation counts as residual).
Energy growth is reported per run (``energy_growth_by_run_1_per_s``, keyed ``"<scenario> <variant>"``
and ``"grip probe <variant>"``) and as the largest over the compensated and over the uncompensated
runs separately; ``energy_growth_1_per_s`` is the largest over all runs.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

if TYPE_CHECKING:
    from synth.sim.trace import Trace

__all__ = ["dominant_growth_rate", "energy_growth_rate", "felt_dynamics", "friction_felt", "impedance_at", "phasor", "settle_time",
           "stored_energy", "summarise", "trace_metrics"]

Array = NDArray[np.float64]


def settle_time(trace: "Trace") -> float:
    """Start of the analysis window, s: a quarter of the run, at most 1 s.

    Parameters
    ----------
    trace : Trace
        One simulated run.

    Returns
    -------
    float
    """
    duration = float(trace.t[-1] - trace.t[0]) if len(trace.t) > 1 else 0.0
    return min(1.0, 0.25 * duration)


def _rms(x: Array) -> float:
    return float(np.sqrt(np.mean(x * x))) if x.size else math.nan


def trace_metrics(trace: "Trace") -> dict[str, Any]:
    """Metrics of one run (SI units); non-finite values are kept as NaN here.

    Parameters
    ----------
    trace : Trace
        One simulated run.

    Returns
    -------
    dict
        ``position_rms_m`` and ``force_rms_N`` (the master–slave position and force tracking
        errors, RMS), ``hand_force_rms_N``, ``hand_force_peak_N``,
        ``energy_absorbed_J``, ``energy_growth_1_per_s``, ``diverged`` and, in free space, the
        fit of :func:`felt_dynamics`: ``fit_mass_kg``, ``fit_damping_Ns_per_m``, ``fit_coulomb_N``.
    """
    w = trace.t >= settle_time(trace)
    finite = bool(np.isfinite(trace.x_m).all() and np.isfinite(trace.f_h).all())
    out: dict[str, Any] = {
        "position_rms_m": _rms((trace.x_m - trace.x_s)[w]),
        "force_rms_N": _rms((trace.f_h - trace.f_e)[w]),
        "hand_force_rms_N": _rms(trace.f_h[w]),
        "hand_force_peak_N": float(np.max(np.abs(trace.f_h[w]))) if w.any() else math.nan,
        "energy_absorbed_J": _energy_absorbed(trace),
        "energy_growth_1_per_s": energy_growth_rate(trace),
        "diverged": bool(trace.info.get("diverged", False) or not finite),
    }
    if trace.scenario.environment is None:
        fit = felt_dynamics(trace)
        out.update(fit_mass_kg=fit[0], fit_damping_Ns_per_m=fit[1], fit_coulomb_N=fit[2])
    return out


def felt_dynamics(trace: "Trace", coulomb: bool = True) -> tuple[float, float, float]:
    """``(M, B, F)`` of the fit ``f_h ≈ M a_m + B v_m + F sgn(v_m) + c`` over the window.

    Without ``coulomb`` the ``sgn`` column is left out (``F = 0``).  For a linear run driven
    at one frequency ``M = Im z_t / ω`` and ``B = Re z_t``.  Returns NaNs when the run
    diverged or the master hardly moved.

    Parameters
    ----------
    trace : Trace
        One simulated run.
    coulomb : bool
        Fit the Coulomb column ``sgn(v_m)``.

    Returns
    -------
    tuple of float
        ``M`` (kg), ``B`` (N·s/m), ``F`` (N).
    """
    w = trace.t >= settle_time(trace)
    a, v, f = trace.a_m, trace.v_m, trace.f_h
    if not (np.isfinite(a).all() and np.isfinite(v).all() and np.isfinite(f).all()) or w.sum() < 10:
        return math.nan, math.nan, math.nan
    a, v, f = (_smooth(x, trace)[w] for x in (a, v, f))
    if np.max(np.abs(v)) < 1e-9:
        return math.nan, math.nan, math.nan
    cols = [a, v, np.sign(v), np.ones_like(v)] if coulomb else [a, v, np.ones_like(v)]
    coef, *_ = np.linalg.lstsq(np.column_stack(cols), f, rcond=None)
    return float(coef[0]), float(coef[1]), float(coef[2]) if coulomb else 0.0


def _smooth(x: Array, trace: "Trace", cutoff_hz: float = 20.0) -> Array:
    """Zero-phase 4th-order Butterworth low-pass (removes the hold's ripple before a fit).

    :func:`synth.sim.filters.lowpass_filtfilt`: scipy.signal's ``sosfiltfilt(butter(4, …))``
    without the ~0.6 s import of scipy.signal.
    """
    from synth.sim.filters import lowpass_filtfilt

    fs = 1.0 / float(trace.t[1] - trace.t[0])
    if cutoff_hz >= 0.45 * fs or x.size < 30:
        return x
    return lowpass_filtfilt(x, cutoff_hz, fs)


def friction_felt(with_friction: "Trace", without: "Trace") -> float:
    """Static friction felt at motion reversal, N.

    ``Δf = f_h(friction) − f_h(no friction)`` is the extra force the hand applies for the same
    motion (both runs driven by a stiff grip).  ``F`` is the least-squares fit over the window

    .. math::

        \\Delta f \\approx F \\operatorname{sgn} \\dot x_d + c ,

    the force the hand must add against friction to keep sliding and to start each reversal
    (Dahl friction has no stiction peak: its static and sliding levels agree; uncompensated,
    ``F`` is about the sum of the arms' Coulomb levels).  Fitting over whole strokes averages
    out the coupling resonance that friction rings on a lightly damped slave, which makes any
    instantaneous reading at the reversal unreliable.  NaN when the intended motion does not
    move or a run is not finite.

    Parameters
    ----------
    with_friction, without : Trace
        The same stiff-grip motion with and without plant friction.

    Returns
    -------
    float
        ``F``, N.
    """
    w = with_friction.t >= settle_time(with_friction)
    df = (with_friction.f_h - without.f_h)[w]
    sgn = np.sign(with_friction.v_d[w])
    if not np.isfinite(df).all() or df.size < 2 or not (sgn != 0).any() or np.all(sgn == sgn[0]):
        return math.nan
    coef, *_ = np.linalg.lstsq(np.column_stack([sgn, np.ones_like(sgn)]), df, rcond=None)
    return float(coef[0])


def phasor(t: Array, y: Array, frequency_hz: float) -> complex:
    """Complex amplitude ``Y`` of ``y ≈ Re(Y e^{jωt}) + c0 + c1 t`` (least squares).

    Parameters
    ----------
    t, y : numpy.ndarray, shape (n,)
        Sample times (s) and the signal.
    frequency_hz : float
        The frequency of the phasor, Hz.

    Returns
    -------
    complex
    """
    om = 2 * math.pi * frequency_hz
    X = np.column_stack([np.cos(om * t), -np.sin(om * t), np.ones_like(t), t - t.mean()])
    coef, *_ = np.linalg.lstsq(X, y, rcond=None)
    return complex(coef[0], coef[1])


def impedance_at(trace: "Trace", frequency_hz: float, settle_s: float | None = None) -> complex:
    """``F_h / V_m`` at ``frequency_hz`` from the steady part of a sinusoidal run, N·s/m.

    The window starts at ``settle_s`` (default half the run) and spans whole periods.

    Parameters
    ----------
    trace : Trace
        One simulated run.
    frequency_hz : float
        The drive frequency, Hz.
    settle_s : float, optional
        Start of the window, s.

    Returns
    -------
    complex
    """
    t = trace.t
    start = 0.5 * t[-1] if settle_s is None else settle_s
    period = 1.0 / frequency_hz
    n_per = max(1, int((t[-1] - start) / period))
    w = (t >= t[-1] - n_per * period)
    return phasor(t[w], trace.f_h[w], frequency_hz) / phasor(t[w], trace.v_m[w], frequency_hz)


def _energy_absorbed(trace: "Trace") -> float:
    p = trace.f_h * trace.v_m - trace.f_e * trace.v_s
    if not np.isfinite(p).all():
        return math.nan
    return float(np.sum(p) * (trace.t[1] - trace.t[0])) if len(trace.t) > 1 else 0.0


def stored_energy(trace: "Trace") -> Array:
    """``½ M_m v_m² + ½ M_s v_s² + ½ k (x_m − x_s)²`` (J), shape ``(n,)``.

    Parameters
    ----------
    trace : Trace
        One simulated run.

    Returns
    -------
    numpy.ndarray, shape (n,)
    """
    m = trace.info.get("masses", {})
    mm = m.get("m_m", 0.0) + m.get("m_h", 0.0)
    ms = m.get("m_s", 0.0) + m.get("m_e", 0.0)
    k = trace.info.get("coupling_k", 0.0)
    return 0.5 * mm * trace.v_m ** 2 + 0.5 * ms * trace.v_s ** 2 + 0.5 * k * (trace.x_m - trace.x_s) ** 2


def energy_growth_rate(trace: "Trace") -> float:
    """Amplitude growth rate from the stored energy, 1/s (≈ 0 or < 0 when stable; inf if diverged).

    Parameters
    ----------
    trace : Trace
        One simulated run.

    Returns
    -------
    float
    """
    if trace.info.get("diverged"):
        return math.inf
    e = stored_energy(trace)
    if not np.isfinite(e).all():
        return math.inf
    n = e.size
    if n < 8:
        return 0.0
    q2, q4 = e[n // 4: n // 2], e[3 * n // 4:]
    e2, e4 = float(np.max(q2)), float(np.max(q4))
    span = float(trace.t[3 * n // 4] - trace.t[n // 4])
    if e2 <= 1e-300 or e4 <= 1e-300 or span <= 0:
        return 0.0
    return 0.5 * math.log(e4 / e2) / span


def dominant_growth_rate(samples: Array, rate_hz: float, rel_tol: float = 1e-11, max_order: int = 40) -> float:
    """Growth rate of the dominant mode of a sampled linear response (matrix pencil), 1/s.

    A linear time-invariant sampled system released from rest gives ``y[n] = Σ c_i λ_i^n``.
    The shift-invariance of the Hankel matrix of ``y`` gives the ``λ_i`` (the modes whose
    singular values exceed ``rel_tol`` of the largest); the result is ``ln max|λ_i| · rate_hz``.
    Unlike an envelope fit it is not biased by slowly decaying modes beside the dominant one.

    Parameters
    ----------
    samples : numpy.ndarray, shape (N,)
        One output at the controller ticks (e.g. ``x_m[::substeps]``).
    rate_hz : float
        Sample rate, Hz.
    rel_tol : float
        Singular values below ``rel_tol`` times the largest are noise.
    max_order : int
        Most modes fitted.

    Returns
    -------
    float
        NaN when the samples are not finite or too few (< ``4·max_order``).
    """
    y = np.asarray(samples, dtype=float)
    if y.size < 4 * max_order or not np.isfinite(y).all() or not np.any(y):
        return math.nan
    L = 2 * max_order
    H = np.lib.stride_tricks.sliding_window_view(y / np.max(np.abs(y)), L + 1)
    _, s, vt = np.linalg.svd(H, full_matrices=False)
    order = max(1, min(max_order, int(np.sum(s > rel_tol * s[0]))))
    v = vt[:order].T
    lam = np.linalg.eigvals(np.linalg.lstsq(v[:-1], v[1:], rcond=None)[0])
    return float(math.log(float(np.max(np.abs(lam)))) * rate_hz)


def summarise(traces: dict[str, dict[str, "Trace"]], m_s: float,
              probes: dict[str, "Trace"] | None = None) -> dict[str, Any]:
    """The ``verification.simulation`` block from :func:`synth.sim.experiments.experiment_traces`.

    Parameters
    ----------
    traces : {scenario: {"compensated": Trace, "uncompensated": Trace}}
    m_s : float
        Nominal slave mass, kg.
    probes : dict, optional
        :func:`synth.sim.experiments.probe_traces` of the free-space motion: apparent mass and friction
        felt come from them (without, from the free-space fit of the compensated runs).

    Returns
    -------
    dict
        Headline numbers (compensated run unless the key says otherwise), the energy growth per
        run and a per-scenario ``scenarios`` block; NaN where undefined (made None by the caller).
    """
    out: dict[str, Any] = {}
    any_trace = next(iter(next(iter(traces.values())).values()))
    out.update(sampled=any_trace.info["sampled"], rate_hz=any_trace.info["rate_hz"],
               substeps=any_trace.info["substeps"], step_s=any_trace.info["h_s"],
               friction_compensation_level=any_trace.info["friction_level"])
    contact = [n for n, pair in traces.items() if pair["compensated"].scenario.environment is not None]
    free = [n for n, pair in traces.items() if pair["compensated"].scenario.environment is None]
    if contact:
        c, u = traces[contact[0]]["compensated"].metrics, traces[contact[0]]["uncompensated"].metrics
        out.update(position_rms_m=c["position_rms_m"], force_rms_N=c["force_rms_N"],
                   position_rms_uncompensated_m=u["position_rms_m"], force_rms_uncompensated_N=u["force_rms_N"])
    if free:
        pair = traces[free[0]]
        c, u = pair["compensated"].metrics, pair["uncompensated"].metrics
        if probes:
            mc = felt_dynamics(probes["compensated_frictionless"], coulomb=False)[0]
            mu = felt_dynamics(probes["uncompensated_frictionless"], coulomb=False)[0]
            fc = friction_felt(probes["compensated"], probes["compensated_frictionless"])
            fu = friction_felt(probes["uncompensated"], probes["uncompensated_frictionless"])
        else:
            mc, mu, fc, fu = c["fit_mass_kg"], u["fit_mass_kg"], c["fit_coulomb_N"], u["fit_coulomb_N"]
        out.update(apparent_mass_kg=mc, apparent_mass_uncompensated_kg=mu,
                   inertia_cancelled=(mu - mc) / m_s if m_s > 0 else math.nan,
                   coulomb_felt_N=fc, coulomb_felt_uncompensated_N=fu,
                   friction_cancelled=1.0 - abs(fc) / fu if fu > 1e-6 else math.nan,
                   hand_force_rms_free_N=c["hand_force_rms_N"], hand_force_rms_free_uncompensated_N=u["hand_force_rms_N"])
    named = {f"{name} {kind}": tr for name, pair in traces.items() for kind, tr in pair.items()}
    named.update({f"grip probe {kind.replace('_', ' ')}": tr for kind, tr in (probes or {}).items()})
    runs = list(named.values())
    growth = {n: float(tr.metrics["energy_growth_1_per_s"]) for n, tr in named.items()}
    out["energy_growth_1_per_s"] = float(max(growth.values()))
    for kind in ("compensated", "uncompensated"):
        mine = [g for n, g in growth.items() if _kind(n) == kind]
        out[f"energy_growth_{kind}_1_per_s"] = float(max(mine)) if mine else math.nan
    out["energy_growth_by_run_1_per_s"] = growth
    out["diverged"] = any(tr.metrics["diverged"] for tr in runs)
    out["scenarios"] = {name: {kind: dict(tr.metrics) for kind, tr in pair.items()} for name, pair in traces.items()}
    return out


def _kind(run: str) -> str:
    """``compensated`` or ``uncompensated`` from a run name of :func:`summarise`."""
    return "uncompensated" if "uncompensated" in run else "compensated"
