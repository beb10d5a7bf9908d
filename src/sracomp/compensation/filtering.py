"""Pseudo-inverses for the compensation solvers (the paper's Section IV-C, singularity handling).

For ``J = U Σ Vᵀ`` (m×n, singular values σ₁ ≥ … ≥ σ_p, p = min(m, n)):

* Moore–Penrose: ``J† = Σ 1/σ_i v_i u_iᵀ`` over the non-negligible σ_i;
* damped least squares (DLS): ``J_D† = Σ σ_i / (σ_i² + λ²) v_i u_iᵀ``;
* singular value filtering (SVF, Colomé & Torras 2014): ``J_F† = Σ 1/f(σ_i) v_i u_iᵀ`` with
  ``f(σ) = (σ³ + υσ² + 2σ + 2σ₀) / (σ² + υσ + 2)``, so ``f(0) = σ₀``, ``f(σ) → σ`` for large σ
  and the inverse gain never exceeds 1/σ₀. The sum runs over all p singular directions (the
  filtered Jacobian has full rank by construction).

Units follow the Jacobian: for a position Jacobian σ is in m/rad and σ₀ too. The gains and the
SVD are the kernels of :mod:`sracomp.compensation.linalg` that the control step uses; the
matrices here are built from them (for analyses and tests, not the hot path).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sracomp.compensation.codes import PINV_CODES
from sracomp.compensation.linalg import pinv_gain, svd_rows, svf_gain
from sracomp.compensation.options import ControllerConfig, check_svf_shape
from sracomp.config import check_value, field_default
from sracomp.spatial import FloatArray, as_f8


def svf(sigma: FloatArray | float, sigma0: float, nu: float) -> FloatArray:
    """The SVF filtering function f(σ) of the paper's Section IV-C (vectorised)."""
    s = np.asarray(sigma, dtype=np.float64)
    return 1.0 / np.vectorize(svf_gain, otypes=[np.float64])(s, sigma0, nu)


def pseudo_inverse_matrix(
    jac: FloatArray,
    method: str = field_default(ControllerConfig, "pinv"),
    sigma0: float = field_default(ControllerConfig, "sigma0"),
    nu: float = field_default(ControllerConfig, "nu"),
    damping: float = field_default(ControllerConfig, "damping"),
) -> FloatArray:
    """``J†`` (n×m) of the m×n ``jac`` (m ≤ n) by ``method`` (svf, dls, mp), from the step's
    own SVD and gain kernels: ``Σ g(σ_i) v_i u_iᵀ``."""
    a = as_f8(jac)
    m, n = a.shape
    if m > n:
        raise ValueError("the pseudo-inverses here take a wide or square matrix (m <= n)")
    u, s, v = np.zeros((m, m)), np.zeros(m), np.zeros((n, m))
    svd_rows(a, m, n, u, s, v)
    kind = PINV_CODES[method]
    gains = np.array([pinv_gain(kind, si, s.max(), sigma0, nu, damping) for si in s])
    return (v * gains) @ u.T


def svf_pinv(jac: FloatArray, sigma0: float, nu: float) -> FloatArray:
    """Filtered pseudo-inverse ``J_F† = V diag(1/f(σ)) Uᵀ`` (n×m)."""
    return pseudo_inverse_matrix(jac, "svf", sigma0, nu)


def dls_pinv(jac: FloatArray, damping: float) -> FloatArray:
    """Damped least-squares inverse ``Σ σ_i/(σ_i² + λ²) v_i u_iᵀ`` (n×m), λ = ``damping``."""
    return pseudo_inverse_matrix(jac, "dls", damping=damping)


def mp_pinv(jac: FloatArray) -> FloatArray:
    """Moore–Penrose pseudo-inverse (n×m); singular values below 1e-10·σ₁ are dropped."""
    return pseudo_inverse_matrix(jac, "mp")


def nullspace_projector(jac: FloatArray) -> FloatArray:
    """``N = E − J⁺ J`` with the Moore–Penrose ``J⁺`` (the paper's NBM Eq. for N), n×n."""
    n = np.shape(jac)[1]
    return np.eye(n) - mp_pinv(jac) @ np.asarray(jac)


@dataclass(frozen=True)
class PseudoInverse:
    """A configured pseudo-inverse: ``method`` ∈ {svf, dls, mp} and its parameters.

    Attributes:
        method: ``"svf"`` (default), ``"dls"`` or ``"mp"``.
        sigma0: SVF minimum singular value σ₀ (> 0, same unit as the Jacobian).
        nu: SVF shape factor υ (≥ σ₀, and σ₀·υ ≤ 2 so that f(σ) ≥ σ₀ for every σ ≥ 0).
        damping: DLS damping factor λ (> 0).
    """

    method: str = field_default(ControllerConfig, "pinv")
    sigma0: float = field_default(ControllerConfig, "sigma0")
    nu: float = field_default(ControllerConfig, "nu")
    damping: float = field_default(ControllerConfig, "damping")

    def __post_init__(self) -> None:
        # the controller's declarations of pinv, sigma0, nu and damping (one set of checks)
        check_value(ControllerConfig, "pinv", self.method)
        for name in ("sigma0", "nu", "damping"):
            check_value(ControllerConfig, name, getattr(self, name))
        check_svf_shape(self.sigma0, self.nu)

    def __call__(self, jac: FloatArray) -> FloatArray:
        """The pseudo-inverse of ``jac`` (n×m)."""
        return pseudo_inverse_matrix(jac, self.method, self.sigma0, self.nu, self.damping)
