"""Pseudo-inverses: SVF properties, DLS and Moore–Penrose against numpy."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sracomp.compensation.filtering import (
    PseudoInverse,
    dls_pinv,
    mp_pinv,
    nullspace_projector,
    svf,
    svf_pinv,
)
from sracomp.errors import ConfigError

SIGMA0, NU = 0.005, 10.0


def test_svf_at_zero_is_sigma0():
    assert svf(0.0, SIGMA0, NU) == pytest.approx(SIGMA0)
    assert svf(0.0, 0.1, 3.0) == pytest.approx(0.1)


def test_svf_tends_to_sigma_for_large_sigma():
    for s in (1.0, 10.0, 100.0):
        assert svf(s, SIGMA0, NU) == pytest.approx(s, rel=2e-3 / s)
    assert abs(svf(100.0, SIGMA0, NU) - 100.0) < abs(svf(1.0, SIGMA0, NU) - 1.0)


@given(st.floats(0.0, 10.0), st.floats(1e-4, 0.1), st.floats(0.1, 19.0))
def test_svf_never_below_sigma0(sigma, sigma0, nu):
    if sigma0 * nu <= 2.0 and nu >= sigma0:
        assert svf(sigma, sigma0, nu) >= sigma0 * (1 - 1e-12)


@settings(max_examples=50, deadline=None)
@given(st.integers(0, 2**31))
def test_filtered_inverse_is_bounded(seed):
    rng = np.random.default_rng(seed)
    u, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    v, _ = np.linalg.qr(rng.normal(size=(6, 6)))
    s = np.array([0.5, 1e-3, 0.0]) * rng.uniform(0.1, 1.0, 3)
    jac = u @ np.diag(s) @ v[:3]  # near-singular and exactly singular directions
    assert np.linalg.norm(svf_pinv(jac, SIGMA0, NU), 2) <= 1.0 / SIGMA0 * (1 + 1e-9)
    assert np.linalg.norm(np.linalg.pinv(jac, rcond=1e-15), 2) > 1.0 / SIGMA0  # what SVF avoids


def test_svf_pinv_formula(rng):
    jac = rng.normal(size=(5, 6))
    u, s, vt = np.linalg.svd(jac, full_matrices=False)
    expected = sum(np.outer(vt[i], u[:, i]) / svf(s[i], SIGMA0, NU) for i in range(5))
    assert np.allclose(svf_pinv(jac, SIGMA0, NU), expected)
    # far from singularity SVF is close to the plain pseudo-inverse
    assert np.allclose(svf_pinv(jac, SIGMA0, NU), np.linalg.pinv(jac), atol=1e-2)


def test_dls_and_mp_agree_with_numpy_far_from_singularity(rng):
    for shape in ((3, 6), (5, 6), (5, 7), (6, 6)):
        jac = rng.normal(size=shape)
        ref = np.linalg.pinv(jac)
        assert np.allclose(mp_pinv(jac), ref, atol=1e-12)
        assert np.allclose(dls_pinv(jac, 1e-6), ref, atol=1e-8)
        u, s, vt = np.linalg.svd(jac, full_matrices=False)
        lam = 0.3
        assert np.allclose(dls_pinv(jac, lam), (vt.T * (s / (s**2 + lam**2))) @ u.T)


def test_nullspace_projector(rng):
    jac = rng.normal(size=(3, 6))
    n = nullspace_projector(jac)
    assert np.allclose(jac @ n, 0.0, atol=1e-12)
    assert np.allclose(n @ n, n)
    assert np.linalg.matrix_rank(n) == 3


def test_pseudo_inverse_config():
    jac = np.eye(3, 6)
    for method in ("svf", "dls", "mp"):
        assert PseudoInverse(method)(jac).shape == (6, 3)
    with pytest.raises(ConfigError):
        PseudoInverse("qr")
    with pytest.raises(ConfigError):
        PseudoInverse(sigma0=0.0)
    with pytest.raises(ConfigError):
        PseudoInverse(sigma0=0.5, nu=10.0)  # σ0·υ > 2: f dips below σ0
