"""Physically consistent standard parameters: a semidefinite program solved with cvxpy.

The least-squares base parameters say nothing about the directions of θ that torques
cannot see, and may be physically impossible (a body whose pseudo-inertia has a negative
eigenvalue). This step solves for the full standard θ instead:

    minimise   ‖W (τ − Y θ)‖² + λ ‖S⁻¹ (θ − θ₀)‖²
    subject to J_i(θ) ⪰ 0           every body's pseudo-inertia (Wensing, Kim, Slotine,
                                      "Linear matrix inequalities for physically consistent
                                      inertial parameter identification", RA-L 3(1), 2018)
               m_i ≥ m_min           every body's mass (and Σ m_i ≤ m_max if given)
               a_j, F_v,j, F_c,j ≥ 0 armature, viscous and Coulomb friction

with W = diag(1/σ_j) the weights of the least-squares step (`ndob.identify.least_squares`),
θ₀ the prior (the URDF's inertias and armature, no friction) and S = diag(s_k) the
parameter sizes of `ndob.identify.parameters.parameter_scales`. The penalty is a Gaussian
prior: θ_k − θ₀,k has standard deviation s_k / √λ. A standard parameter the torques do not
depend on at all therefore stays **exactly** at θ₀ unless a constraint moves it, and a
base combination is split among its members as the prior's metric prefers. The default
λ = 1 (prior spread 100 % of each size) is weak next to thousands of samples along every
excited direction.

The data term is reduced once: from the per-joint factors of `ndob.identify.least_squares`,
one QR of the weighted, stacked triangles gives R (p × p, p = 14n) and z with
‖W(τ − Y θ)‖² = ‖z − R θ‖² + constant, so the conic program has p variables however long
the log. The
variable is u = S⁻¹(θ − θ₀) (dimensionless), and the solver minimises the norm
‖[R S u − (z − R θ₀); √λ u]‖, whose square is the objective above: the same minimiser,
half the exponent range.

Interior-point solutions satisfy J_i ⪰ 0 to the solver's tolerance only (an eigenvalue
of −10⁻⁸ is possible); each J_i is finally projected onto the cone (negative eigenvalues
set to 0, which can only raise the mass), so the result is consistent to round-off; the
size of that step is reported (`projection`).

The solver is Clarabel (interior point) unless SCS is asked for, first with tolerances
tighter than its defaults (`SOLVER_SETTINGS`: the directions only the prior holds are flat
next to the data's, and the defaults leave them loose by ~10⁻⁴ of their size); if those are
not reached (`optimal_inaccurate`) the same solver runs again at its defaults, and the
report says which. Any other status is an `IdentificationError` naming it; no other solver
is ever tried silently.
"""

from __future__ import annotations

import time
import warnings
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.linalg

from ndob.errors import ConfigError, IdentificationError
from ndob.identify.least_squares import Reduced
from ndob.identify.parameters import (
    JOINT_GROUPS,
    FloatArray,
    Layout,
    from_pseudo_inertia,
    min_eigenvalues,
    pseudo_inertia,
)

SOLVERS = ("clarabel", "scs")
#: Tolerances tighter than the solvers' defaults (1e-8): the directions only the prior
#: holds are flat next to the data's, and the defaults leave them loose.
SOLVER_SETTINGS: dict[str, dict[str, Any]] = {
    "clarabel": {"tol_gap_abs": 1e-10, "tol_gap_rel": 1e-10, "tol_feas": 1e-10},
    "scs": {"eps_abs": 1e-7, "eps_rel": 1e-7, "max_iters": 200000},
}
#: Groups constrained to be ≥ 0 when they are free.
NONNEGATIVE = ("armature", "viscous", "coulomb")


@dataclass(frozen=True)
class ConsistencyOptions:
    """λ (`prior_weight`), m_min (kg), m_max (kg, None: no bound), the solver's name."""

    prior_weight: float = 1.0
    min_link_mass: float = 0.01
    max_total_mass: float | None = None
    solver: str = "clarabel"

    def __post_init__(self) -> None:
        if not (np.isfinite(self.prior_weight) and self.prior_weight >= 0.0):
            raise ConfigError(
                f"prior_weight must be a finite number ≥ 0, got {self.prior_weight!r}"
            )
        if not (np.isfinite(self.min_link_mass) and self.min_link_mass > 0.0):
            raise ConfigError(
                f"min_link_mass must be a finite number > 0 kg, got {self.min_link_mass!r}"
            )
        if self.max_total_mass is not None and not (
            np.isfinite(self.max_total_mass) and self.max_total_mass > 0
        ):
            raise ConfigError(f"max_total_mass must be > 0 kg, got {self.max_total_mass!r}")
        if self.solver not in SOLVERS:
            raise ConfigError(f"solver must be one of {', '.join(SOLVERS)}, got {self.solver!r}")


@dataclass(frozen=True)
class ConsistentFit:
    """θ of the semidefinite program, with what the solver said."""

    theta: FloatArray
    status: str
    solver: str
    seconds: float
    min_eigenvalues: FloatArray
    projection: float = 0.0  # the largest |Δθ| of the final projection onto the PSD cone


def reduce(reduced: Reduced, sigma: FloatArray) -> tuple[FloatArray, FloatArray, int]:
    """(R, z, rows) with ‖W(τ − Y θ)‖² = ‖z − R θ‖² + constant (module docs)."""
    size = reduced.blocks.shape[2] - 1
    stacked, target = reduced.rows(list(range(size)), sigma)
    r = scipy.linalg.qr(np.column_stack([stacked, target]), mode="r")[0]
    return r[:size, :size], r[:size, size], reduced.samples * reduced.n_joints


def _pseudo_inertia_expr(cp: Any, pi: Any) -> Any:
    """J(π) as a cvxpy expression (`ndob.identify.parameters.pseudo_inertia`)."""
    m, hx, hy, hz, ixx, ixy, iyy, ixz, iyz, izz = (pi[k] for k in range(10))
    half = 0.5 * (ixx + iyy + izz)
    rows = [
        [half - ixx, -ixy, -ixz, hx],
        [-ixy, half - iyy, -iyz, hy],
        [-ixz, -iyz, half - izz, hz],
        [hx, hy, hz, m],
    ]
    j = cp.bmat(rows)
    return 0.5 * (j + j.T)


def _problem(
    cp: Any,
    reduced: tuple[FloatArray, FloatArray, int],
    layout: Layout,
    prior: FloatArray,
    scales: FloatArray,
    options: ConsistencyOptions,
) -> tuple[Any, Any]:
    """(a new cvxpy problem of the module docs, its variable u)."""
    r, z, _ = reduced
    u = cp.Variable(layout.size)
    theta = prior + cp.multiply(scales, u)
    offset = z - r @ prior
    # ‖[R S u − z₀; √λ u]‖: a norm, not its square (module docs)
    stacked = cp.hstack([(r * scales[None, :]) @ u - offset, np.sqrt(options.prior_weight) * u])
    constraints = []
    for i in range(layout.n_joints):
        pi = theta[layout.body(i)]
        constraints += [_pseudo_inertia_expr(cp, pi) >> 0, pi[0] >= options.min_link_mass]
    if options.max_total_mass is not None:
        masses = [theta[10 * i] for i in range(layout.n_joints)]
        constraints.append(cp.sum(cp.hstack(masses)) <= options.max_total_mass)
    nonnegative = [k for g in NONNEGATIVE for k in range(layout.size)[layout.group(g)]]
    constraints.append(theta[nonnegative] >= 0)
    return cp.Problem(cp.Minimize(cp.norm(stacked, 2)), constraints), u


def consistent_fit(
    reduced: tuple[FloatArray, FloatArray, int],
    layout: Layout,
    prior: FloatArray,
    scales: FloatArray,
    options: ConsistencyOptions,
) -> ConsistentFit:
    """The semidefinite program of the module docs (`reduced`: from `reduce`)."""
    import cvxpy as cp

    solver = {"clarabel": cp.CLARABEL, "scs": cp.SCS}[options.solver]
    start = time.perf_counter()
    # a new problem for each attempt: cvxpy may keep a solver's state between solves
    problem, u = _problem(cp, reduced, layout, prior, scales, options)
    status = _solve(cp, problem, solver, options.solver, SOLVER_SETTINGS[options.solver])
    if status == "optimal":
        status = f"optimal at the tight tolerances {SOLVER_SETTINGS[options.solver]}"
    elif status == "optimal_inaccurate":  # the tight tolerances were not reached
        problem, u = _problem(cp, reduced, layout, prior, scales, options)
        status = _solve(cp, problem, solver, options.solver, {})
        if status == "optimal":
            status = "optimal at the solver's default tolerances (the tight ones were not reached)"
    seconds = time.perf_counter() - start
    if not status.startswith("optimal ") or u.value is None:
        raise IdentificationError(
            f"the {options.solver} solver ended with status {status!r} on the consistency "
            "problem; no other solver was tried (set [consistency] solver = 'scs' to try SCS, "
            "or check min_link_mass and max_total_mass)"
        )
    value, moved = _onto_the_cone(prior + scales * np.asarray(u.value), layout)
    return ConsistentFit(
        value, status, options.solver, seconds, min_eigenvalues(value, layout), moved
    )


def _onto_the_cone(theta: FloatArray, layout: Layout) -> tuple[FloatArray, float]:
    """θ with every body's pseudo-inertia projected onto the PSD cone (its negative
    eigenvalues, at the solver's tolerance, set to 0), and the largest |Δθ| it took."""
    out = theta.copy()
    for i in range(layout.n_joints):
        values, vectors = np.linalg.eigh(pseudo_inertia(theta[layout.body(i)]))
        if values[0] < 0.0:
            j = (vectors * np.clip(values, 0.0, None)) @ vectors.T
            out[layout.body(i)] = from_pseudo_inertia(j)
    return out, float(np.abs(out - theta).max())


def _solve(cp: Any, problem: Any, solver: Any, name: str, settings: dict[str, Any]) -> str:
    """Solve; the status, or an `IdentificationError` if the solver itself failed."""
    try:
        with warnings.catch_warnings():  # "may be inaccurate": the status says it, and is read
            warnings.simplefilter("ignore", UserWarning)
            problem.solve(solver=solver, **settings)
    except cp.error.SolverError as exc:
        raise IdentificationError(
            f"the {name} solver failed on the consistency problem ({exc}); no other solver "
            "was tried: set [consistency] solver to another one to try it"
        ) from None
    return str(problem.status)


def complete(
    base_estimate: FloatArray,
    combination: FloatArray,
    prior: FloatArray,
    scales: FloatArray,
) -> FloatArray:
    """θ nearest θ₀ in the prior's metric with K θ = β̂ (no constraints): the least-squares
    fit as full standard parameters, θ₀ + S² Kᵀ (K S² Kᵀ)⁻¹ (β̂ − K θ₀)."""
    s2 = scales**2
    gram = (combination * s2[None, :]) @ combination.T
    step = np.linalg.solve(gram, base_estimate - combination @ prior)
    return prior + s2 * (combination.T @ step)


__all__ = [
    "JOINT_GROUPS",
    "SOLVERS",
    "ConsistencyOptions",
    "ConsistentFit",
    "complete",
    "consistent_fit",
    "reduce",
]
