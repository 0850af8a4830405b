"""The companion eigenvalues of synth.certify.roots come from numpy's LAPACK ``dgeev``: the same
values, bit for bit and in the same order, as scipy's ``dgeev`` it called before (so no verdict or
design moves), without importing scipy.linalg."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
from scipy.linalg.lapack import dgeev

from synth.certify.roots import _companion_eigvals, positive_roots

from helpers import REPO

__all__: list[str] = []


def _scipy(c: np.ndarray) -> np.ndarray:
    n = len(c) - 1
    comp = np.zeros((n, n))
    comp.ravel()[n::n + 1] = 1.0
    comp[:, -1] = -c[:-1] / c[-1]
    wr, wi, _, _, info = dgeev(comp, compute_vl=0, compute_vr=0)
    assert info == 0
    return wr + 1j * wi


def test_same_bits_as_scipys_dgeev_on_random_polynomials() -> None:
    rng = np.random.default_rng(3)
    for _ in range(3000):
        n = int(rng.integers(2, 30))
        c = rng.standard_normal(n + 1) * 10.0 ** rng.uniform(-8, 8, n + 1)
        got = _companion_eigvals(c)
        assert got.dtype == np.complex128
        assert np.array_equal(got, _scipy(c))


def test_same_bits_on_polynomials_with_real_roots_only() -> None:
    """All-real spectra: numpy's eigvals would return a real array; the roots stay complex."""
    for roots in ([1.0, 2.0, 3.0], [0.5, 1e3, 1e-3, 7.0], [-2.0, 5.0]):
        c = np.polynomial.polynomial.polyfromroots(roots)
        got = _companion_eigvals(c)
        assert got.dtype == np.complex128 and np.array_equal(got, _scipy(c))
        assert np.sort(got.real) == pytest.approx(sorted(roots), rel=1e-9)


def test_non_finite_coefficients_raise() -> None:
    with pytest.raises(np.linalg.LinAlgError):
        _companion_eigvals(np.array([1.0, np.inf, 2.0, 1.0]))


def test_positive_roots_still_found() -> None:
    c = np.polynomial.polynomial.polyfromroots([0.25, 2.0, -3.0, 5.0])
    assert np.sort(positive_roots(c)) == pytest.approx([0.25, 2.0, 5.0], rel=1e-12)


def test_solve_path_imports_no_scipy() -> None:
    """The pipeline, a sampled certificate and the delay-model comparison (the grid certificate)
    run without scipy: ``solve --no-simulate`` pays no scipy start-up."""
    code = ("import sys; import synth.pipeline; from synth.spec.load import load_problem;"
            "from synth.model.twoport import plants; from synth.design_details import design_details;"
            "from synth.model.twoport import joint_gains;"
            "j = load_problem('problems/davinci_psm.yaml').joints[0];"
            "d = design_details(j, plants(j), joint_gains(j, start=True), True);"
            "assert d.delay_model_comparison['m_s_ff_delay_model_kg'] > 0;"
            "print(sorted(m for m in sys.modules if m == 'scipy' or m.startswith('scipy.')))")
    out = subprocess.run([sys.executable, "-c", code], cwd=REPO, capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"
