"""Two-step weighted least squares of the base parameters, with standard errors.

With the stacked base regressor Y_b (N samples × n joints × r) and the measured τ (N × n):

1. **Ordinary least squares**, β₀ = argmin Σ_k ‖τ_k − Y_b,k β‖², then each joint's residual
   variance σ_j² = Σ_k r_kj² / (N − r/n) (the r parameters' degrees of freedom shared among
   the n joints' rows).
2. **Weighted least squares**, each row of joint j divided by σ_j: β̂ = argmin ‖W(τ − Y_b β)‖²,
   W = diag(1/σ_j). Joints measured in different units or with different noise then count
   alike (Swevers et al., IEEE T-RA 13(5), 1997, weight the same way).

Standard errors (the least-squares covariance, with s² estimated from the residual):

    Cov(β̂) = s² (Y_wᵀ Y_w)⁻¹,   s² = ‖τ_w − Y_w β̂‖² / (N n − r),   Y_w = W Y_b, τ_w = W τ,

computed from a triangular factor (R⁻¹ R⁻ᵀ), never by inverting Y_wᵀ Y_w. It assumes
residuals uncorrelated from sample to sample. A filtered log breaks that: at cutoff f_c
and period T the residual stays correlated over about 1/(2 f_c T) samples, so the errors
are optimistic by about √τ_int, with τ_int the residual's integrated autocorrelation time
(`correlation_time`, reported beside them).

**One pass over the data.** Every step above, the data check and the consistency problem
only need ‖[Y_j | τ_j] v‖ for vectors v, so each joint's rows are reduced once to the
triangular factor R_j of [Y_j | τ_j] = Q_j R_j (`Reduced`): ‖Y_j x − τ_j‖ = ‖R_j [x; −1]‖
exactly. The fits then work on n small triangles, not on N n rows.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg

from ndob.errors import IdentificationError
from ndob.identify.parameters import FloatArray


@dataclass(frozen=True, eq=False)
class Reduced:
    """The per-joint triangular factors of [Y_j | τ_j] (module docs), shape (n, m, p + 1)."""

    blocks: FloatArray
    samples: int

    @property
    def n_joints(self) -> int:
        return int(self.blocks.shape[0])

    def rows(
        self, columns: list[int], sigma: FloatArray | None = None
    ) -> tuple[FloatArray, FloatArray]:
        """(M, y) with ‖M x − y‖² = Σ_j ‖Y_j[:, columns] x − τ_j‖² / σ_j²."""
        w = np.ones(self.n_joints) if sigma is None else 1.0 / np.asarray(sigma)
        matrix = (self.blocks[:, :, columns] * w[:, None, None]).reshape(-1, len(columns))
        target = (self.blocks[:, :, -1] * w[:, None]).reshape(-1)
        return matrix, target

    def residual_squares(self, columns: list[int], x: FloatArray) -> FloatArray:
        """(n,) Σ_k (τ_kj − Y_kj x)² per joint."""
        r = np.einsum("jmp,p->jm", self.blocks[:, :, columns], x) - self.blocks[:, :, -1]
        return (r**2).sum(axis=1)


def reduce_data(matrix: FloatArray, tau: FloatArray) -> Reduced:
    """`Reduced` of a stacked regressor (N, n, p) and torques (N, n)."""
    count, n, p = matrix.shape
    blocks = np.zeros((n, min(count, p + 1), p + 1))
    for j in range(n):
        augmented = np.column_stack([matrix[:, j, :], tau[:, j]])
        r = scipy.linalg.qr(augmented, mode="r")[0]
        blocks[j, : r.shape[0]] = r[: blocks.shape[1]]
    return Reduced(blocks, count)


@dataclass(frozen=True)
class LinearFit:
    """β̂ with its covariance; `sigma`: each joint's residual RMS from the OLS step."""

    estimate: FloatArray
    covariance: FloatArray
    sigma: FloatArray
    scale2: float  # s²
    correlation_time: float = 1.0  # τ_int of the weighted residual (samples), mean over joints

    @property
    def std_error(self) -> FloatArray:
        return np.sqrt(np.clip(np.diag(self.covariance), 0.0, None))


def _solve(matrix: FloatArray, rhs: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    """(x, R, column scale) of min ‖A x − b‖ for a full-rank A, via QR of the column-scaled A."""
    norms = np.linalg.norm(matrix, axis=0)
    scale = np.where(norms > 0, norms, 1.0)
    q, r = scipy.linalg.qr(matrix / scale, mode="economic")
    diag = np.abs(np.diag(r))
    if diag.size and diag.min() <= 1e-13 * diag.max():
        raise IdentificationError(
            "the regressor is singular to working precision; the log does not excite every "
            "base parameter (see the data check)"
        )
    y = scipy.linalg.solve_triangular(r, q.T @ rhs)
    return y / scale, r, scale


def correlation_time(residual: FloatArray, limit: int = 5000) -> float:
    """τ_int = 1 + 2 Σ ρ_k of each column of `residual` (N, n), summed until ρ_k ≤ 0; mean."""
    out = []
    for column in np.atleast_2d(residual.T):
        x = column - column.mean()
        var = float(x @ x)
        if var <= 0.0 or x.size < 3:
            out.append(1.0)
            continue
        size = 1 << int(np.ceil(np.log2(2 * x.size)))
        spectrum = np.fft.rfft(x, size)
        rho = np.fft.irfft(spectrum * np.conj(spectrum), size)[: min(x.size, limit)] / var
        negative = np.flatnonzero(rho[1:] <= 0.0)
        stop = int(negative[0]) + 1 if negative.size else rho.size
        out.append(float(1.0 + 2.0 * rho[1:stop].sum()))
    return float(np.mean(out))


def weighted_least_squares(reduced: Reduced, columns: list[int]) -> LinearFit:
    """Two-step WLS of the module docs on the columns `columns` of the reduced regressor."""
    r = len(columns)
    n = reduced.n_joints
    matrix, target = reduced.rows(columns)
    beta0, _, _ = _solve(matrix, target)
    dof_per_joint = max(reduced.samples - r / n, 1.0)
    sigma = np.sqrt(reduced.residual_squares(columns, beta0) / dof_per_joint)
    # Noise-free data give σ at round-off; a floor keeps the weights finite without changing β.
    top = float(np.abs(reduced.blocks[:, :, -1]).max()) / np.sqrt(max(reduced.samples, 1))
    sigma = np.maximum(sigma, 1e-15 * max(top, 1.0))
    matrix, target = reduced.rows(columns, sigma)
    beta, rfac, scale = _solve(matrix, target)
    res_w = target - matrix @ beta
    scale2 = float(res_w @ res_w) / max(reduced.samples * n - r, 1)
    rinv = scipy.linalg.solve_triangular(rfac, np.eye(r))
    covariance = scale2 * (rinv @ rinv.T) / np.outer(scale, scale)
    return LinearFit(beta, covariance, sigma, scale2)
