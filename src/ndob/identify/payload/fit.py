"""Weighted least squares, what the data cannot see, and physical consistency of a load.

**What the data can see.** With A the stacked regressor (load columns, then nuisance
columns) scaled to unit column norms, a direction of the parameters that moves no torque
is a right singular vector of A with σ_i ≤ `RANK_TOLERANCE` σ_1. Parameter k is *not
identifiable* when e_k has a component larger than `NULL_SHARE` in that null space: some
change of it, with the others, leaves every torque of the log as it was. The fit then
refuses, naming those parameters, instead of returning an arbitrary split.

**Weighted least squares**, in two steps: an ordinary fit gives each
joint's residual standard deviation σ_j; each row is divided by its joint's σ_j and the fit
is solved again. The covariance of the estimate is s² (A_wᵀ A_w)⁻¹ with s² the weighted
residual's variance over K n − p degrees of freedom; its diagonal's square roots are the
standard errors. They assume independent samples: after a low-pass at f_c of a log sampled
at f_s, neighbouring samples are correlated, and the errors are optimistic by up to about
√(f_s / (2 f_c)).

**Physical consistency** (Wensing, Kim, Slotine, "Linear matrix inequalities for
physically consistent inertial parameter identification: a statistical perspective on the
mass distribution", IEEE RA-L 3(1), 2018, online 2017): a rigid body's pseudo-inertia

    J(π) = [[½ tr(I) 𝟙 − I, m c], [(m c)ᵀ, m]]  ⪰ 0,

with I the rotational inertia about the frame origin, is positive semidefinite exactly
when some mass distribution has these parameters (m ≥ 0, and the principal moments about
the centre of mass satisfy the triangle inequalities). When the least-squares estimate
violates it or the mass bounds, the weighted problem is solved again with J(π) ⪰ 0 and
the bounds as constraints (cvxpy with Clarabel, on the p × p triangular factor of the
weighted regressor); otherwise the least-squares estimate is kept as it is.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ndob._validate import FloatArray
from ndob.errors import ConfigError, IdentificationError

#: σ_i / σ_1 below which a direction of the (column-normalised) regressor is not seen.
RANK_TOLERANCE = 1e-6
#: The share of a parameter in the unseen directions above which it is not identifiable.
NULL_SHARE = 0.01


class NotIdentifiable(IdentificationError):
    """`ndob.errors.IdentificationError` for a load: `parameters` names the ones the log
    cannot see."""

    def __init__(self, message: str, parameters: Sequence[str]) -> None:
        super().__init__(message)
        self.parameters = tuple(parameters)


def pseudo_inertia(pi: FloatArray) -> FloatArray:
    """J(π) (4, 4) of the 10 parameters in Pinocchio's order (module docs)."""
    m, h = pi[0], pi[1:4]
    ixx, ixy, iyy, ixz, iyz, izz = pi[4:10]
    inertia = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
    out = np.empty((4, 4))
    out[:3, :3] = 0.5 * np.trace(inertia) * np.eye(3) - inertia
    out[:3, 3] = out[3, :3] = h
    out[3, 3] = m
    return out


def _smallest(matrix: Any) -> float:
    return float(np.linalg.eigvalsh(matrix)[0])


def unseen(a: FloatArray, names: Sequence[str]) -> list[str]:
    """The parameters (by name) that `a`'s columns cannot identify (module docs)."""
    norms = np.linalg.norm(a, axis=0)
    zero = norms == 0.0
    scaled = a / np.where(zero, 1.0, norms)
    sigma, vt = np.linalg.svd(scaled, full_matrices=False)[1:]
    null = vt[sigma <= RANK_TOLERANCE * sigma[0]] if sigma[0] > 0 else vt
    share = np.linalg.norm(null, axis=0) if null.size else np.zeros(a.shape[1])
    return [names[k] for k in range(a.shape[1]) if zero[k] or share[k] > NULL_SHARE]


@dataclass(frozen=True)
class Fit:
    """A weighted fit: `parameters` (consistent), `least_squares`, `standard_errors`, the
    joints' residual RMS, the condition number of the weighted regressor (unit columns),
    and whether the constraints had to be imposed (`constrained`)."""

    parameters: FloatArray
    least_squares: FloatArray
    standard_errors: FloatArray
    residual_rms: FloatArray
    condition_number: float
    constrained: bool
    min_pseudo_inertia_eigenvalue: float


def _weighted(a: FloatArray, b: FloatArray, n: int) -> tuple[FloatArray, FloatArray, FloatArray]:
    """(A_w, b_w, σ_j) of the two-step weighting (module docs)."""
    first = np.linalg.lstsq(a, b, rcond=None)[0]
    resid = (b - a @ first).reshape(-1, n)
    sigma = np.sqrt(np.mean(resid**2, axis=0))
    floor = max(float(sigma.max()) * 1e-6, 1e-300)
    sigma = np.maximum(sigma, floor)  # a noise-free joint keeps a finite weight
    w = np.tile(1.0 / sigma, a.shape[0] // n)
    return a * w[:, None], b * w, sigma


def _consistent(a_w: FloatArray, b_w: FloatArray, mass_bounds: tuple[float, float]) -> FloatArray:
    import cvxpy as cp

    # one common scale (a noise-free joint's weight can be 1e6): same minimiser, and the
    # solver sees O(1) numbers; the variables stay in SI so the LMI's are O(1) too
    scale = float(np.linalg.norm(a_w, axis=0).max())
    q, r = np.linalg.qr(a_w / scale)
    target = q.T @ (b_w / scale)
    theta = cp.Variable(a_w.shape[1])
    m, h = theta[0], theta[1:4]
    ixx, ixy, iyy, ixz, iyz, izz = (theta[k] for k in range(4, 10))
    half = 0.5 * (ixx + iyy + izz)
    pseudo = cp.bmat(
        [
            [half - ixx, -ixy, -ixz, h[0]],
            [-ixy, half - iyy, -iyz, h[1]],
            [-ixz, -iyz, half - izz, h[2]],
            [h[0], h[1], h[2], m],
        ]
    )
    constraints = [(pseudo + pseudo.T) / 2 >> 0, m >= mass_bounds[0]]
    if np.isfinite(mass_bounds[1]):
        constraints.append(m <= mass_bounds[1])
    problem = cp.Problem(cp.Minimize(cp.sum_squares(r @ theta - target)), constraints)
    problem.solve(solver=cp.CLARABEL)
    if theta.value is None or problem.status not in ("optimal", "optimal_inaccurate"):
        raise ConfigError(
            f"the physically consistent fit failed ({problem.status}); check mass_bounds"
        )
    return np.asarray(theta.value, dtype=np.float64)


def fit_load(
    a: FloatArray, b: FloatArray, n: int, names: Sequence[str], mass_bounds: tuple[float, float]
) -> Fit:
    """Fit θ = (π, nuisance) to b ≈ A θ (rows sample by sample, n per sample), or refuse
    naming what the data cannot see (module docs)."""
    if a.shape[0] <= a.shape[1]:
        raise NotIdentifiable(
            f"{a.shape[0] // n} samples cannot fit {a.shape[1]} parameters; record a longer log",
            names,
        )
    missing = unseen(a, names)
    if missing:
        raise NotIdentifiable(
            "the motion cannot identify " + ", ".join(missing) + " (no change of the torques "
            "tells them apart); move more joints, through more of their range, for longer",
            missing,
        )
    a_w, b_w, _ = _weighted(a, b, n)
    theta: FloatArray = np.asarray(np.linalg.lstsq(a_w, b_w, rcond=None)[0], dtype=np.float64)
    resid_w = b_w - a_w @ theta
    dof = a.shape[0] - a.shape[1]
    s2 = float(resid_w @ resid_w) / dof
    norms = np.linalg.norm(a_w, axis=0)
    sv = np.linalg.svd(a_w / norms, compute_uv=False)
    inv = np.linalg.pinv((a_w / norms).T @ (a_w / norms)) / np.outer(norms, norms)
    errors = np.sqrt(np.maximum(np.diag(inv) * s2, 0.0))
    low, high = mass_bounds
    eig = _smallest(pseudo_inertia(theta[:10]))
    feasible = eig >= 0.0 and low <= theta[0] <= high
    final = theta if feasible else _consistent(a_w, b_w, mass_bounds)
    resid = (b - a @ final).reshape(-1, n)
    return Fit(
        parameters=final,
        least_squares=theta,
        standard_errors=errors,
        residual_rms=np.sqrt(np.mean(resid**2, axis=0)),
        condition_number=float(sv[0] / sv[-1]),
        constrained=not feasible,
        min_pseudo_inertia_eigenvalue=_smallest(pseudo_inertia(final[:10])),
    )
