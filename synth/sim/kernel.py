"""The fixed-step integrator of :mod:`synth.sim`: one compiled loop over plant steps.

Each plant step of length ``h`` advances the linear part exactly (zero-order-hold
discretisation, ``x⁺ = A_d x + B_d u`` with ``A_d, B_d`` from one matrix exponential), while the
nonlinear parts are updated between steps:

* the environment mode (free / in contact / band stretched) is chosen from ``x_s``;
* Dahl friction ``F`` of each arm follows the displacement ``Δx`` of the step exactly,

  .. math::

      \\frac{dF}{dx} = \\sigma \\Bigl(1 - \\frac{F}{f_C}\\operatorname{sgn}\\dot x\\Bigr)
      \\;\\Rightarrow\\;
      F^+ = s f_C + (F - s f_C)\\, e^{-\\sigma |\\Delta x| / f_C}, \\quad s = \\operatorname{sgn}\\Delta x,

  which keeps ``|F| <= f_C`` for any step; over the step the plant feels ``F`` at its
  predicted mid-step value ``F(Δx = v h/2)`` (second order in ``h``);
* every ``n_sub`` steps the controller ticks: it reads quantised encoder positions, advances
  the discrete controller ``ξ⁺ = A ξ + B y``, ``u = C ξ + D y`` of
  :meth:`synth.model.controller.DiscreteController.state_space` (estimators, coupling damper
  through its estimator, ``z^-d`` output delay: the certified and exported controller), updates
  its own Dahl compensator (delayed by the same ``d`` samples) and holds its forces until the
  next tick (sampled mode); in continuous mode the controller is part of the linear state and
  only the compensator, gravity and quantisation error are held inputs.

The loop is compiled with numba when it is installed (``cache=True``); otherwise it runs as
plain Python, slower but identical.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["CHUNK_STEPS", "COLUMNS", "COMPILED", "N_COLUMNS", "N_INPUTS", "N_OUTPUTS", "expm", "loop", "segment"]

# input vector u of every step
U_VD, U_FC_M, U_FC_S, U_FN_M, U_FN_S, U_E_M, U_E_S, U_ONE = range(8)
N_INPUTS = 8
# output rows of Y (linear in [x; u])
Y_FH, Y_FE, Y_FCM, Y_FCS, Y_AM, Y_AS = range(6)
N_OUTPUTS = 6
# recorded columns
COLUMNS = ("x_m", "v_m", "x_s", "v_s", "x_d", "v_d", "f_h", "f_e", "f_cm", "f_cs", "a_m", "a_s", "f_fm", "f_fs", "mode")
N_COLUMNS = len(COLUMNS)


def _dahl(f: float, dx: float, fc: float, sigma: float) -> float:
    if fc <= 0.0:
        return 0.0
    if dx == 0.0:
        return f
    s = 1.0 if dx > 0.0 else -1.0
    return s * fc + (f - s * fc) * math.exp(-sigma * abs(dx) / fc)


def _quant(x: float, q: float) -> float:
    if q <= 0.0:
        return x
    return q * math.floor(x / q + 0.5)


CHUNK_STEPS = 1 << 16
"""Plant steps per compiled call of :func:`loop`: between two calls Python runs its signal handlers,
so Ctrl-C or SIGTERM stops even a 2·10⁷-step run at once (a chunk is 6–13 ms of work at 90–200 ns
a step).  Measured against one uninterrupted call in the same process: time ratio 0.96–1.00
over 4·10⁵ and 1.6·10⁶ steps, and the output is bitwise identical."""

_N_SCALARS = 11  # carried between chunks: hm, hs, ff_m, ff_s, fh_m, fh_s, fcm, fcs, em, es, tick


def _start(x0, xi0, delay, ctrl):
    """The carried state of a run before its first step: ``(x, xi, ring_m, ring_s, scalars)``.

    Parameters
    ----------
    x0 : (n,)
        Initial plant state.
    xi0 : (nc,)
        Initial controller state.
    delay : int
        Whole controller samples of delay (the length of the delay rings is ``delay + 1``).
    ctrl : (14,)
        As in :func:`_segment`; its encoder steps give the previous tick's readings.

    Returns
    -------
    tuple of ndarray
        Fresh arrays that :func:`_segment` updates in place.
    """
    s = np.zeros(_N_SCALARS)
    x = np.array(x0, dtype=np.float64)
    s[0] = _quant(x[0], ctrl[7])    # encoder readings of the previous tick
    s[1] = _quant(x[2], ctrl[8])
    return (x, np.array(xi0, dtype=np.float64), np.zeros(delay + 1), np.zeros(delay + 1), s)


def _segment(ad, bd, y, lo, hi, xd, vd, n_sub, sampled, ctrl, fr, ca, cb, cc, cd, out, j0, j1,
             x_state, xi_state, ring_m_state, ring_s_state, s):  # pragma: no cover - compiled
    """Run plant steps ``j0 … j1 - 1``, writing row ``j`` of ``out`` for each; the state carries over.

    Parameters
    ----------
    ad, bd, y, lo, hi, xd, vd, n_sub, sampled, ctrl, fr, ca, cb, cc, cd, out : ndarray, float, int or bool
        As in :func:`_loop` (``out`` is written in place).
    j0, j1 : int
        The steps of this chunk (``j % n_sub == 0`` is a controller tick: chunks may split anywhere).
    x_state, xi_state, ring_m_state, ring_s_state, s : ndarray
        The carried state of :func:`_start`: plant and controller states, the delay rings of the
        compensator forces and the scalars ``hm, hs, ff_m, ff_s, fh_m, fh_s, fcm, fcs, em, es,
        tick``; updated in place (the loop works on local copies, which the compiler knows
        alias nothing: as fast as one uninterrupted loop).

    Returns
    -------
    int
        ``j1``, or the number of steps done when the state diverged (then ``out`` ends there).
    """
    x = x_state.copy()
    xi = xi_state.copy()
    ring_m = ring_m_state.copy()
    ring_s = ring_s_state.copy()
    n = x.shape[0]
    nc = xi.shape[0]
    xn = np.zeros(n)
    xin = np.zeros(nc)
    u = np.zeros(8)
    u[7] = 1.0
    yv = np.zeros(6)
    q_m, q_s, gh_m, gh_s, g_m, g_s, h = ctrl[7], ctrl[8], ctrl[9], ctrl[10], ctrl[11], ctrl[12], ctrl[13]
    hm, hs, ff_m, ff_s, fh_m, fh_s = s[0], s[1], s[2], s[3], s[4], s[5]
    fcm, fcs, em, es = s[6], s[7], s[8], s[9]
    tick = int(s[10])
    ring_len = ring_m.shape[0]
    done = j1
    for j in range(j0, j1):
        if j % n_sub == 0:  # controller tick
            xmq = _quant(x[0], q_m)
            xsq = _quant(x[2], q_s)
            fh_m = _dahl(fh_m, xmq - hm, fr[4], fr[5])
            fh_s = _dahl(fh_s, xsq - hs, fr[6], fr[7])
            hm = xmq
            hs = xsq
            if sampled:
                lin_m = cd[0, 0] * xmq + cd[0, 1] * xsq
                lin_s = cd[1, 0] * xmq + cd[1, 1] * xsq
                for c in range(nc):
                    lin_m += cc[0, c] * xi[c]
                    lin_s += cc[1, c] * xi[c]
                for r in range(nc):
                    acc = cb[r, 0] * xmq + cb[r, 1] * xsq
                    for c in range(nc):
                        acc += ca[r, c] * xi[c]
                    xin[r] = acc
                for r in range(nc):
                    xi[r] = xin[r]
                if tick == 0:
                    for i in range(ring_len):
                        ring_m[i] = fh_m + gh_m
                        ring_s[i] = fh_s + gh_s
                ring_m[tick % ring_len] = fh_m + gh_m
                ring_s[tick % ring_len] = fh_s + gh_s
                late = (tick + 1) % ring_len
                fcm = lin_m + ring_m[late]
                fcs = lin_s + ring_s[late]
            else:
                em = xmq - x[0]
                es = xsq - x[2]
                fcm = fh_m + gh_m
                fcs = fh_s + gh_s
            tick += 1
        u[0] = vd[j]
        u[1] = fcm
        u[2] = fcs
        # friction held at its predicted mid-step value (second order in h)
        u[3] = -_dahl(ff_m, 0.5 * h * x[1], fr[0], fr[1]) - g_m
        u[4] = -_dahl(ff_s, 0.5 * h * x[3], fr[2], fr[3]) - g_s
        u[5] = em
        u[6] = es
        mode = 0
        if x[2] > hi:
            mode = 1
        elif x[2] < lo:
            mode = 2
        for r in range(6):
            acc = 0.0
            for c in range(n):
                acc += y[mode, r, c] * x[c]
            for c in range(8):
                acc += y[mode, r, n + c] * u[c]
            yv[r] = acc
        row = out[j]
        row[0] = x[0]
        row[1] = x[1]
        row[2] = x[2]
        row[3] = x[3]
        row[4] = x[4]
        row[5] = vd[j]
        row[6] = yv[0]
        row[7] = yv[1]
        row[8] = yv[2]
        row[9] = yv[3]
        row[10] = yv[4]
        row[11] = yv[5]
        row[12] = ff_m
        row[13] = ff_s
        row[14] = mode
        for r in range(n):
            acc = 0.0
            for c in range(n):
                acc += ad[mode, r, c] * x[c]
            for c in range(8):
                acc += bd[mode, r, c] * u[c]
            xn[r] = acc
        xn[4] = xd[j + 1]
        ff_m = _dahl(ff_m, xn[0] - x[0], fr[0], fr[1])
        ff_s = _dahl(ff_s, xn[2] - x[2], fr[2], fr[3])
        bad = False
        for r in range(n):
            x[r] = xn[r]
            if not abs(xn[r]) < 1.0e6:
                bad = True
        if bad:
            done = j + 1
            break
    s[0], s[1], s[2], s[3], s[4], s[5] = hm, hs, ff_m, ff_s, fh_m, fh_s
    s[6], s[7], s[8], s[9] = fcm, fcs, em, es
    s[10] = tick
    x_state[:] = x
    xi_state[:] = xi
    ring_m_state[:] = ring_m
    ring_s_state[:] = ring_s
    return done


def _run(segment, ad, bd, y, lo, hi, xd, vd, x0, n_sub, sampled, delay, ctrl, fr, ca, cb, cc, cd, xi0, out):
    """:func:`_loop` with ``segment`` (compiled or not) called on chunks of :data:`CHUNK_STEPS` steps."""
    n_steps = out.shape[0]
    state = _start(x0, xi0, delay, ctrl)
    for j0 in range(0, n_steps, CHUNK_STEPS):
        j1 = min(n_steps, j0 + CHUNK_STEPS)
        done = segment(ad, bd, y, lo, hi, xd, vd, n_sub, sampled, ctrl, fr, ca, cb, cc, cd, out, j0, j1, *state)
        if done < j1:
            return done
    return n_steps


def _loop(ad, bd, y, lo, hi, xd, vd, x0, n_sub, sampled, delay, ctrl, fr, ca, cb, cc, cd, xi0, out):
    """Run ``out.shape[0]`` plant steps, writing one row of :data:`COLUMNS` per step.

    Parameters
    ----------
    ad : ndarray, shape (3, n, n)
        Exact step matrix ``e^{A h}`` of each environment mode (0 free, 1 upper, 2 lower).
    bd : ndarray, shape (3, n, 8)
        Input matrix of each mode; inputs ``[v_d, f_cm, f_cs, -(f_fm + g_m), -(f_fs + g_s), e_m, e_s, 1]``
        (controller forces after the delay, friction and gravity, quantisation errors, a one).
    y : ndarray, shape (3, 6, n + 8)
        Output map ``[C D]`` of each mode onto ``f_h, f_e, f_cm, f_cs, a_m, a_s`` (N, m/s²).
    lo, hi : float
        Mode 1 when ``x_s > hi``, mode 2 when ``x_s < lo``, else mode 0.
    xd, vd : (n_steps + 1,)
        Intended position at each step start and its slope over the step.
    x0 : (n,)
    n_sub : int
        Plant steps per controller tick.
    sampled : bool
    delay : int
        Whole controller samples ``d`` by which the friction compensator and gravity forces are
        held back (the linear forces carry their ``z^-d`` in ``ca … cd``).
    ctrl : (14,)
        ``k, b_c, m_m_ff, b_m_ff, m_s_ff, b_s_ff, T, q_m, q_s, ghat_m, ghat_s, g_m, g_s, h``.
    fr : (8,)
        Plant Dahl ``f_C, sigma`` of master and slave, then the compensator's.
    ca, cb, cc, cd : (nc, nc), (nc, 2), (2, nc), (2, 2)
        The discrete controller ``ξ⁺ = A ξ + B y``, ``[f_cm, f_cs] = C ξ + D y`` of
        :meth:`synth.model.controller.DiscreteController.state_space` (sampled mode only).
    xi0 : (nc,)
        Its initial state.
    out : (n_steps, 15)

    Returns
    -------
    int
        Steps completed (fewer than requested when the state diverged).
    """
    return _run(_segment, ad, bd, y, lo, hi, xd, vd, x0, n_sub, sampled, delay, ctrl, fr, ca, cb, cc, cd, xi0, out)


def _expm(m):  # pragma: no cover - compiled
    """``exp(M)`` of a small square matrix: scaling and squaring of a 16-term Taylor series.

    Written as loops so that no BLAS call (and no BLAS thread pool) is involved: the matrices
    here are at most 17 × 17 and OpenBLAS's threads cost more than the arithmetic.  With
    ``‖M/2^s‖₁ <= 1/8`` the truncation error is below ``1e-25`` relative.

    Parameters
    ----------
    m : ndarray, shape (n, n)
        A real square matrix (here ``A h`` of the plant, at most 17 × 17).

    Returns
    -------
    ndarray, shape (n, n)
        The matrix exponential ``exp(m)``.
    """
    n = m.shape[0]
    norm = 0.0
    for c in range(n):
        col = 0.0
        for r in range(n):
            col += abs(m[r, c])
        norm = max(norm, col)
    s = 0
    while norm > 0.125:
        norm *= 0.5
        s += 1
    x = m / (2.0 ** s)
    e = np.eye(n)
    term = np.eye(n)
    tmp = np.zeros((n, n))
    for k in range(1, 17):
        for r in range(n):
            for c in range(n):
                acc = 0.0
                for i in range(n):
                    acc += term[r, i] * x[i, c]
                tmp[r, c] = acc / k
        for r in range(n):
            for c in range(n):
                term[r, c] = tmp[r, c]
                e[r, c] += tmp[r, c]
    for _ in range(s):
        for r in range(n):
            for c in range(n):
                acc = 0.0
                for i in range(n):
                    acc += e[r, i] * e[i, c]
                tmp[r, c] = acc
        for r in range(n):
            for c in range(n):
                e[r, c] = tmp[r, c]
    return e


try:  # numba compiles the loop; without it the same code runs as Python
    import numba

    _dahl = numba.njit(cache=True, inline="always")(_dahl)
    _quant = numba.njit(cache=True, inline="always")(_quant)
    segment = numba.njit(cache=True, nogil=True)(_segment)
    expm = numba.njit(cache=True, nogil=True)(_expm)
    COMPILED = True
except ImportError:  # pragma: no cover - numba is a declared dependency
    from scipy.linalg import expm  # noqa: F401

    segment = _segment
    COMPILED = False


def loop(ad, bd, y, lo, hi, xd, vd, x0, n_sub, sampled, delay, ctrl, fr, ca, cb, cc, cd, xi0, out):
    """:func:`_loop` with the compiled :func:`_segment`, in chunks of :data:`CHUNK_STEPS` (interruptible).

    Parameters
    ----------
    ad, bd, y, lo, hi, xd, vd, x0, n_sub, sampled, delay, ctrl, fr, ca, cb, cc, cd, xi0, out : ndarray, float, int or bool
        As in :func:`_loop` (``out`` is written in place).

    Returns
    -------
    int
        Steps completed (fewer than requested when the state diverged).
    """
    return _run(segment, ad, bd, y, lo, hi, xd, vd, x0, n_sub, sampled, delay, ctrl, fr, ca, cb, cc, cd, xi0, out)
