"""Real-root machinery of the exact certificate (docs/theory.md §2).

The ``exact`` certificate of :mod:`synth.certify.checker` reduces Llewellyn's 3c to the sign
of polynomials in ``u = (ω/w0)²`` and the minimum of Rollett's η to the real roots of another
one.  Their coefficients span many orders of magnitude, so the roots are found with care:
trimming of coefficients that cannot matter, companion-matrix roots polished by
Aberth–Ehrlich iteration when their backward error is above round-off, Newton refinement,
and removal of coefficients that are round-off alone (:func:`drop_noise`).

The sampled certificate (docs/theory.md §2b) uses :func:`positive_roots`: the same companion
roots, Aberth polishing and Newton steps, after an exit by Descartes' rule of signs when the
coefficients have one sign (then no root lies near the positive axis at all).
"""

from __future__ import annotations

import math
from typing import Callable

import numpy as np
import numpy.polynomial.polynomial as P
from numpy.typing import NDArray

__all__ = ["positive_real_roots", "positive_roots", "backward_errors", "newton_ratio", "aberth", "drop_noise",
           "bounded_minimum"]

Real = NDArray[np.float64]
Cplx = NDArray[np.complex128]


def positive_real_roots(c: NDArray[np.float64]) -> NDArray[np.float64]:
    """The positive real roots of the polynomial ``sum c_i u^i``, polished.

    Top coefficients that cannot matter at any ``u <= 1e12`` are trimmed, the companion-matrix
    roots are polished by :func:`aberth` when their backward error is above round-off, the
    (numerically) real positive ones are kept and refined by two Newton steps.

    Parameters
    ----------
    c : ndarray of float, shape (n + 1,)
        Coefficients, lowest degree first (``numpy.polynomial.polynomial`` order).

    Returns
    -------
    ndarray of float, shape (n_roots,)
        The roots ``u > 0``, in no particular order.
    """
    c = P.polytrim(np.asarray(c, dtype=float), tol=0)
    if len(c) < 2 or not np.any(c):
        return np.empty(0)
    # top coefficients below round-off at every u <= 1e12 (the largest u used) only add roots
    # beyond it, and a tiny (e.g. subnormal) leading coefficient overflows the companion matrix
    with np.errstate(divide="ignore"):
        log_top = np.log(np.abs(c)) + np.arange(len(c)) * math.log(1e12)
    c = c[: int(np.flatnonzero(log_top >= np.max(log_top) + math.log(1e-16))[-1]) + 1]
    if len(c) < 2:
        return np.empty(0)
    scale = np.max(np.abs(c))
    r = P.polyroots(c / scale)
    if np.any(backward_errors(c / scale, r) > 1e-11):
        # the companion matrix lost some roots to coefficients of very different sizes (a
        # tiny leading one, e.g. from a tiny b_c): polish all of them simultaneously
        r = aberth(c / scale, r)
    keep = (np.abs(r.imag) <= 1e-7 * np.maximum(1.0, np.abs(r.real))) & (r.real > 0)
    u = r.real[keep]
    # two Newton steps on the polynomial itself polish eigenvalue round-off
    d = P.polyder(c)
    for _ in range(2):
        dv = P.polyval(u, d)
        ok = dv != 0
        u = np.where(ok, u - P.polyval(u, c) / np.where(ok, dv, 1.0), u)
    return u[u > 0]


def backward_errors(c: NDArray[np.float64], z: NDArray[np.complex128]) -> NDArray[np.float64]:
    """``|p(z)| / sum |c_i| |z|^i`` at each root estimate (``~1e-15`` for a good root).

    Evaluated in ``1/z`` where ``|z| > 1`` so nothing overflows.

    Parameters
    ----------
    c : ndarray of float, shape (n + 1,)
        Coefficients, lowest degree first.
    z : ndarray of complex, shape (m,)
        Root estimates.

    Returns
    -------
    ndarray of float, shape (m,)
    """
    n = len(c) - 1
    big = np.abs(z) > 1.0
    t = np.where(big, 1.0 / np.where(big, z, 1.0), z)
    v = t[:, None] ** np.arange(n + 1)
    cc = np.where(big[:, None], c[::-1][None, :], c[None, :])
    with np.errstate(invalid="ignore"):
        return np.abs((v * cc).sum(axis=1)) / (np.abs(v) * np.abs(cc)).sum(axis=1)


def newton_ratio(c: NDArray[np.float64], z: NDArray[np.complex128]) -> NDArray[np.complex128]:
    """``p(z) / p'(z)`` by Horner's rule, in ``1/z`` where ``|z| > 1``.

    Parameters
    ----------
    c : ndarray of float, shape (n + 1,)
        Coefficients, lowest degree first.
    z : ndarray of complex, shape (m,)

    Returns
    -------
    ndarray of complex, shape (m,)
    """
    n = len(c) - 1
    big = np.abs(z) > 1.0
    t = np.where(big, 1.0 / np.where(big, z, 1.0), z)
    val = np.zeros_like(z)
    der = np.zeros_like(z)
    for k in range(n + 1):
        der = der * t + val
        val = val * t + np.where(big, c[k], c[n - k])
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        return np.where(big, z * val / (n * val - t * der), val / der)


def aberth(c: NDArray[np.float64], z: NDArray[np.complex128], iters: int = 60) -> NDArray[np.complex128]:
    """All roots of ``sum c_i z^i`` by Aberth–Ehrlich iteration from the estimates ``z``.

    .. math:: z_k \\leftarrow z_k - \\frac{N_k}{1 - N_k \\sum_{j \\ne k} (z_k - z_j)^{-1}},
        \\qquad N_k = p(z_k)/p'(z_k)

    A root stops moving once its backward error is at round-off level.

    Parameters
    ----------
    c : ndarray of float, shape (n + 1,)
        Coefficients, lowest degree first.
    z : ndarray of complex, shape (n,)
        Initial estimates of all ``n`` roots.
    iters : int
        Largest number of sweeps.

    Returns
    -------
    ndarray of complex, shape (n,)
    """
    z = np.array(z, dtype=complex)
    for _ in range(iters):
        todo = backward_errors(c, z) > 1e-14
        if not np.any(todo):
            break
        ratio = newton_ratio(c, z)
        d = z[:, None] - z[None, :]
        np.fill_diagonal(d, np.inf)
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            w = ratio / (1.0 - ratio * (1.0 / d).sum(axis=1))
        z = np.where(todo & np.isfinite(w), z - w, z)
    return z


def drop_noise(c: NDArray[np.float64], bound: NDArray[np.float64]) -> NDArray[np.float64]:
    """``c`` with every coefficient round-off alone could produce (``|c_i| <= 1e-12 bound_i``) set to 0.

    Parameters
    ----------
    c : ndarray of float, shape (n + 1,)
        Coefficients.
    bound : ndarray of float, shape (>= n + 1,) or shorter
        Sum of the absolute values of the terms each coefficient was formed from; coefficients
        beyond its length are kept.

    Returns
    -------
    ndarray of float, shape (n + 1,)
    """
    out = np.array(c, dtype=float)
    n = min(out.size, len(bound))
    out[:n][np.abs(out[:n]) <= 1e-12 * np.asarray(bound)[:n]] = 0.0
    return out


# --- the sampled certificate's roots (in w = (t/t0)², ascending coefficients) -------------------


def _newton_steps(c: Real, x: Real, steps: int = 2) -> Real:
    """Newton steps on ``sum c_i x^i`` at real ``x > 0``, evaluated in ``1/x`` where ``x > 1``.

    With ``y = 1/x`` and ``r(y) = sum c_{n-i} y^i``: ``p/p' = x r/(n r - y r')`` (no overflow).
    A step that is not finite (zero derivative, overflow) is not taken.  Horner's rule on Python
    floats: the points are few (the positive real roots), so this beats array arithmetic.
    """
    n = len(c) - 1
    lo = c.tolist()
    hi = lo[::-1]
    out = []
    for xv in x.tolist():
        for _ in range(steps):
            big = xv > 1.0
            y = 1.0 / xv if big else xv
            val = der = 0.0
            for ck in (hi if big else lo)[::-1]:
                der = der * y + val
                val = val * y + ck
            den = (n * val - y * der) if big else der
            if den == 0.0 or not math.isfinite(den):
                continue
            step = (xv * val / den) if big else val / den
            if math.isfinite(step):
                xv = xv - step
        out.append(xv)
    return np.array(out, dtype=float)


def _companion_eigvals(c: Real) -> Cplx:
    """Eigenvalues of the (upper Hessenberg) companion matrix of ``c`` (ascending), shape (n,).

    :func:`numpy.linalg.eigvals`: LAPACK ``dgeev`` (balancing, Hessenberg QR), the same values
    bit for bit as scipy's ``dgeev`` (tests/certify/test_roots_eigvals.py) without importing
    scipy.linalg (0.2 s of every ``solve``'s start-up); it raises on non-finite input and when
    the QR iteration does not converge.
    """
    n = len(c) - 1
    comp = np.zeros((n, n))
    comp.ravel()[n::n + 1] = 1.0                         # ones on the subdiagonal
    comp[:, -1] = -c[:-1] / c[-1]
    return np.asarray(np.linalg.eigvals(comp), dtype=complex)


def _backward_errors_fast(c: Real, z: Cplx) -> Real:
    """:func:`synth.certify.roots.backward_errors` with two matrix products (the same quantity).

    ``|p(z)| / sum |c_i| |z|^i``, evaluated in ``1/z`` (the reversed coefficients) where ``|z| > 1``.
    """
    big = np.abs(z) > 1.0
    t = np.where(big, 1.0 / np.where(big, z, 1.0), z)
    v = np.vander(t, len(c), increasing=True)
    both = np.stack([c, c[::-1]], axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        ratio = np.abs(v @ both) / (np.abs(v) @ np.abs(both))
    return np.where(big, ratio[:, 1], ratio[:, 0])


def positive_roots(c: Real, tol: float = 1e-5) -> Real:
    """The real roots ``w > 0`` of ``sum c_i w^i`` (ascending), polished; shape (r,).

    Roots at ``w = 0`` (low zero coefficients) are factored out first.  Without a sign change
    among the coefficients (Descartes' rule) there is no positive root, and, the coefficients
    being of one sign, no root at all within ``|arg w| < π/n`` (every term of ``p(w)`` then lies
    in one open half-plane), so none within ``tol`` of the positive axis either: the answer is
    empty without an eigenvalue problem.  Otherwise: eigenvalues of the companion matrix, then
    Aberth–Ehrlich polishing of all roots when any backward error exceeds ``1e-9``; roots within
    ``tol·|r|`` of the positive real axis are kept (a spurious candidate only costs an evaluation)
    and get two Newton steps evaluated in ``1/w`` beyond ``w > 1`` (no overflow for roots near
    θ = π, where ``w → ∞``).

    Parameters
    ----------
    c : ndarray of float
        Coefficients, ascending powers of ``w``.
    tol : float
        Relative distance from the real axis within which a root counts as real.
    """
    c = np.asarray(c, dtype=float)
    nz = np.flatnonzero(c)
    if nz.size < 2:
        return np.empty(0)
    c = c[nz[0]: nz[-1] + 1]
    c = c / np.abs(c).max()
    if not ((c > 0.0).any() and (c < 0.0).any()) and np.isfinite(c).all():
        return np.empty(0)                               # no sign change (signs compared, no products)
    n = len(c) - 1
    if n == 1:
        r = np.array([-c[0] / c[1]], dtype=complex)
    else:
        r = _companion_eigvals(c)
    if (_backward_errors_fast(c, r) > 1e-9).any():
        r = aberth(c, r)
    keep = (np.abs(r.imag) <= tol * np.abs(r)) & (r.real > 0)
    if not keep.any():
        return np.empty(0)
    x = _newton_steps(c, r.real[keep])
    return x[np.isfinite(x) & (x > 0)]


def bounded_minimum(f: Callable[[float], float], lo: float, hi: float, xatol: float,
                    maxiter: int = 500) -> tuple[float, float]:
    """A local minimum of ``f`` on ``[lo, hi]``: Brent's bounded method (golden section and
    parabolic steps), the arithmetic of scipy's ``minimize_scalar(method="bounded")`` step for
    step, so the same ``(x, f(x))`` bit for bit (tests/certify/test_roots_bounded_minimum.py)
    without importing scipy.optimize (0.1 s) into the grid certificate.

    Parameters
    ----------
    f : callable
        ``f(x) -> float``.
    lo, hi : float
        The bracket, ``lo <= hi``, finite.
    xatol : float
        Absolute tolerance on ``x``.
    maxiter : int
        At most this many evaluations of ``f``.

    Returns
    -------
    x : float
        Where the smallest value found is.
    fx : float
        ``f(x)``.
    """
    sqrt_eps = math.sqrt(2.2e-16)
    golden_mean = 0.5 * (3.0 - math.sqrt(5.0))
    a, b = float(lo), float(hi)
    fulc = a + golden_mean * (b - a)
    nfc = xf = fulc
    rat = e = 0.0
    fx = f(xf)
    num = 1
    ffulc = fnfc = fx
    xm = 0.5 * (a + b)
    tol1 = sqrt_eps * abs(xf) + xatol / 3.0
    tol2 = 2.0 * tol1
    while abs(xf - xm) > (tol2 - 0.5 * (b - a)):
        golden = True
        if abs(e) > tol1:                                # try a parabolic fit
            golden = False
            r = (xf - nfc) * (fx - ffulc)
            q = (xf - fulc) * (fx - fnfc)
            p = (xf - fulc) * q - (xf - nfc) * r
            q = 2.0 * (q - r)
            if q > 0.0:
                p = -p
            q = abs(q)
            r, e = e, rat
            if abs(p) < abs(0.5 * q * r) and p > q * (a - xf) and p < q * (b - xf):
                rat = (p + 0.0) / q
                x = xf + rat
                if (x - a) < tol2 or (b - x) < tol2:
                    rat = tol1 * (_sign(xm - xf) + ((xm - xf) == 0))
            else:
                golden = True
        if golden:                                       # a golden-section step
            e = (a - xf) if xf >= xm else (b - xf)
            rat = golden_mean * e
        step = max(abs(rat), tol1) if rat == rat and tol1 == tol1 else math.nan
        x = xf + (_sign(rat) + (rat == 0)) * step
        fu = f(x)
        num += 1
        if fu <= fx:
            if x >= xf:
                a = xf
            else:
                b = xf
            fulc, ffulc = nfc, fnfc
            nfc, fnfc = xf, fx
            xf, fx = x, fu
        else:
            if x < xf:
                a = x
            else:
                b = x
            if fu <= fnfc or nfc == xf:
                fulc, ffulc = nfc, fnfc
                nfc, fnfc = x, fu
            elif fu <= ffulc or fulc == xf or fulc == nfc:
                fulc, ffulc = x, fu
        xm = 0.5 * (a + b)
        tol1 = sqrt_eps * abs(xf) + xatol / 3.0
        tol2 = 2.0 * tol1
        if num >= maxiter:
            break
    return xf, fx


def _sign(x: float) -> float:
    """``numpy.sign`` of a float: -1, 0 or 1, nan for nan."""
    return math.nan if x != x else float(x > 0) - float(x < 0)
