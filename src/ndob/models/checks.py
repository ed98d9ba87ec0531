"""A conformance checker any user can run on their own model (like Gymnasium's `check_env`).

It checks the manipulator contract of `ndob.models.base` numerically at random states:
shapes and finiteness, M symmetric positive definite, C q̇ + G = `bias_forces`, and the
passivity property Ṁ − 2C skew-symmetric (Ṁ by central finite differences along q̇).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ndob.models.base import FloatArray, JointKind, Manipulator


@dataclass(frozen=True)
class ModelCheck:
    """Outcome of `check_model`: `ok` and the worst residual of each property."""

    ok: bool
    problems: tuple[str, ...]
    residuals: dict[str, float] = field(default_factory=dict)


def random_state(model: Manipulator, rng: np.random.Generator) -> tuple[FloatArray, FloatArray]:
    """A random (q, q̇): angles in [−π, π], prismatic positions in [−0.2, 0.2] m."""
    n = model.n_joints
    span = np.array([np.pi if k is JointKind.REVOLUTE else 0.2 for k in model.joint_kinds])
    return rng.uniform(-span, span), rng.uniform(-2.0, 2.0, n)


def mass_matrix_rate(
    model: Manipulator, q: FloatArray, dq: FloatArray, h: float = 1e-6
) -> FloatArray:
    """Ṁ = dM/dt along q̇ by a central difference."""
    return (model.mass_matrix(q + h * dq) - model.mass_matrix(q - h * dq)) / (2 * h)


def check_model(
    model: Manipulator, rng: np.random.Generator | None = None, samples: int = 10, tol: float = 1e-6
) -> ModelCheck:
    """Check `model` against the manipulator contract at `samples` random states."""
    rng = rng if rng is not None else np.random.default_rng(0)
    n = model.n_joints
    problems: list[str] = []
    worst = {"symmetry": 0.0, "skew": 0.0, "bias": 0.0}
    min_eig = np.inf
    if len(model.joint_kinds) != n or len(model.joint_names) != n:
        problems.append("joint_kinds / joint_names do not have n_joints entries")
    for _ in range(samples):
        q, dq = random_state(model, rng)
        mass = model.mass_matrix(q)
        cor = model.coriolis_matrix(q, dq)
        grav = model.gravity(q)
        bias = model.bias_forces(q, dq)
        jac = model.jacobian(q)
        pose = model.tool_pose(q)
        shapes = {
            "mass_matrix": (mass.shape, (n, n)),
            "coriolis_matrix": (cor.shape, (n, n)),
            "gravity": (grav.shape, (n,)),
            "bias_forces": (bias.shape, (n,)),
            "jacobian": (jac.shape, (6, n)),
            "tool_pose": (pose.shape, (4, 4)),
        }
        bad = [
            f"{k} has shape {got}, expected {exp}" for k, (got, exp) in shapes.items() if got != exp
        ]
        if bad:
            return ModelCheck(False, tuple(problems + bad), worst)
        for label, arr in (("M", mass), ("C", cor), ("G", grav), ("J", jac), ("pose", pose)):
            if not np.all(np.isfinite(arr)):
                problems.append(f"{label} is not finite at q={q.tolist()}")
        scale = max(1.0, float(np.abs(mass).max()))
        worst["symmetry"] = max(worst["symmetry"], float(np.abs(mass - mass.T).max()) / scale)
        min_eig = min(min_eig, float(np.linalg.eigvalsh(0.5 * (mass + mass.T)).min()))
        n_mat = mass_matrix_rate(model, q, dq) - 2.0 * cor
        worst["skew"] = max(worst["skew"], float(np.abs(n_mat + n_mat.T).max()) / scale)
        worst["bias"] = max(worst["bias"], float(np.abs(cor @ dq + grav - bias).max()) / scale)
    worst["min_eigenvalue_M"] = min_eig
    if worst["symmetry"] > tol:
        problems.append(f"M is not symmetric (relative residual {worst['symmetry']:.2e})")
    if min_eig <= 0:
        problems.append(f"M is not positive definite (smallest eigenvalue {min_eig:.3g})")
    if worst["skew"] > tol:
        problems.append(
            f"Ṁ − 2C is not skew-symmetric (relative residual {worst['skew']:.2e}); "
            "is C in Christoffel form?"
        )
    if worst["bias"] > tol:
        problems.append(f"bias_forces differs from C q̇ + G (relative residual {worst['bias']:.2e})")
    return ModelCheck(not problems, tuple(problems), worst)
