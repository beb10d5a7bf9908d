"""Pseudo-inverses for the compensation solvers (the paper's Section IV-C, singularity handling).

For ``J = U Σ Vᵀ`` (m×n, singular values σ₁ ≥ … ≥ σ_p, p = min(m, n)):

* Moore–Penrose: ``J† = Σ 1/σ_i v_i u_iᵀ`` over the non-negligible σ_i;
* damped least squares (DLS): ``J_D† = Σ σ_i / (σ_i² + λ²) v_i u_iᵀ``;
* singular value filtering (SVF, Colomé & Torras 2014): ``J_F† = Σ 1/f(σ_i) v_i u_iᵀ`` with
  ``f(σ) = (σ³ + υσ² + 2σ + 2σ₀) / (σ² + υσ + 2)``, so ``f(0) = σ₀``, ``f(σ) → σ`` for large σ
  and the inverse gain never exceeds 1/σ₀. The sum runs over all p singular directions (the
  filtered Jacobian has full rank by construction).

Units follow the Jacobian: for a position Jacobian σ is in m/rad and σ₀ too.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sracomp.errors import ConfigError
from sracomp.spatial import FloatArray

PINV_METHODS = ("svf", "dls", "mp")


def svf(sigma: FloatArray | float, sigma0: float, nu: float) -> FloatArray:
    """The SVF filtering function f(σ) of the paper's Section IV-C (vectorised)."""
    s = np.asarray(sigma, dtype=np.float64)
    return (s**3 + nu * s**2 + 2.0 * s + 2.0 * sigma0) / (s**2 + nu * s + 2.0)


def svf_pinv(jac: FloatArray, sigma0: float, nu: float) -> FloatArray:
    """Filtered pseudo-inverse ``J_F† = V diag(1/f(σ)) Uᵀ`` (n×m)."""
    u, s, vt = np.linalg.svd(jac, full_matrices=False)
    return (vt.T / svf(s, sigma0, nu)) @ u.T


def dls_pinv(jac: FloatArray, damping: float) -> FloatArray:
    """Damped least-squares inverse ``Σ σ_i/(σ_i² + λ²) v_i u_iᵀ`` (n×m), λ = ``damping``.

    The paper's SVD form; equal to ``Jᵀ (J Jᵀ + λ² E)⁻¹`` but without squaring the condition
    number of J.
    """
    u, s, vt = np.linalg.svd(jac, full_matrices=False)
    return (vt.T * (s / (s * s + damping * damping))) @ u.T


def mp_pinv(jac: FloatArray, rcond: float = 1e-10) -> FloatArray:
    """Moore–Penrose pseudo-inverse (n×m); singular values below ``rcond·σ₁`` are dropped."""
    return np.linalg.pinv(jac, rcond=rcond)


def nullspace_projector(jac: FloatArray, rcond: float = 1e-10) -> FloatArray:
    """``N = E − J⁺ J`` with the Moore–Penrose ``J⁺`` (the paper's NBM Eq. for N), n×n."""
    n = jac.shape[1]
    return np.eye(n) - mp_pinv(jac, rcond) @ jac


@dataclass(frozen=True)
class PseudoInverse:
    """A configured pseudo-inverse: ``method`` ∈ {svf, dls, mp} and its parameters.

    Attributes:
        method: ``"svf"`` (default), ``"dls"`` or ``"mp"``.
        sigma0: SVF minimum singular value σ₀ (> 0, same unit as the Jacobian).
        nu: SVF shape factor υ (≥ σ₀, and σ₀·υ ≤ 2 so that f(σ) ≥ σ₀ for every σ ≥ 0).
        damping: DLS damping factor λ (> 0).
    """

    method: str = "svf"
    sigma0: float = 0.005
    nu: float = 10.0
    damping: float = 0.01

    def __post_init__(self) -> None:
        if self.method not in PINV_METHODS:
            raise ConfigError(f"pinv must be one of {', '.join(PINV_METHODS)}, not {self.method!r}")
        if not self.sigma0 > 0.0:
            raise ConfigError(f"sigma0 must be > 0, got {self.sigma0}")
        if not (self.nu >= self.sigma0 and self.sigma0 * self.nu <= 2.0):
            raise ConfigError(
                f"SVF shape factor nu={self.nu} must satisfy sigma0 <= nu <= 2/sigma0 "
                "(otherwise f(sigma) dips below sigma0)"
            )
        if not self.damping > 0.0:
            raise ConfigError(f"damping must be > 0, got {self.damping}")

    def __call__(self, jac: FloatArray) -> FloatArray:
        """The pseudo-inverse of ``jac`` (n×m)."""
        if self.method == "svf":
            return svf_pinv(jac, self.sigma0, self.nu)
        if self.method == "dls":
            return dls_pinv(jac, self.damping)
        return mp_pinv(jac)
