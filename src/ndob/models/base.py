"""The manipulator contract that every robot model in ndob satisfies.

A model is frozen parameters plus pure functions of the joint state. It describes the rigid
manipulator of eq. (1) of Mohammadi, Marquez and Tavakoli:

    M(q) q̈ + C(q, q̇) q̇ + G(q) = τ + τ_d

Signal dimensions (n = number of joints):

| function                  | returns                                             | shape  |
|---------------------------|-----------------------------------------------------|--------|
| `mass_matrix(q)`          | M(q), symmetric positive definite                   | (n, n) |
| `coriolis_matrix(q, dq)`  | C(q, q̇) in Christoffel form: Ṁ − 2C skew-symmetric  | (n, n) |
| `gravity(q)`              | G(q) = ∂U/∂q                                        | (n,)   |
| `bias_forces(q, dq)`      | C(q, q̇) q̇ + G(q)                                    | (n,)   |
| `jacobian(q)`             | geometric Jacobian of the tool point, base frame,   | (6, n) |
|                           | linear rows (v) first, then angular rows (ω)        |        |
| `tool_pose(q)`            | homogeneous transform of the tool frame in the base | (4, 4) |

Units are SI: rad and m for joints, N·m and N for generalised forces. A payload or a
mis-estimated mass is a *new* model, never a mutation of an existing one.

A class with only these numpy methods (no kernels) still runs, on the Python path:
`ProtocolModel(model)` is an `ndob.contracts.Model` whose kernels call them. It cannot be
compiled, and says so (`compiled_reason`). `require_model` and `as_model` accept either.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, Protocol, runtime_checkable

import numpy as np
from numpy.typing import NDArray

from ndob.contracts import Model, ModelKernels, Packed
from ndob.errors import ConfigError
from ndob.units import JointKind as JointKind  # re-exported: where models were always read
from ndob.units import joint_units as joint_units

FloatArray = NDArray[np.float64]


@runtime_checkable
class Manipulator(Protocol):
    """A serial rigid manipulator with n one-degree-of-freedom joints (see module docs)."""

    @property
    def name(self) -> str: ...

    @property
    def n_joints(self) -> int: ...

    @property
    def joint_kinds(self) -> tuple[JointKind, ...]: ...

    @property
    def joint_names(self) -> tuple[str, ...]: ...

    def mass_matrix(self, q: FloatArray) -> FloatArray: ...

    def coriolis_matrix(self, q: FloatArray, dq: FloatArray) -> FloatArray: ...

    def gravity(self, q: FloatArray) -> FloatArray: ...

    def bias_forces(self, q: FloatArray, dq: FloatArray) -> FloatArray: ...

    def jacobian(self, q: FloatArray) -> FloatArray: ...

    def tool_pose(self, q: FloatArray) -> FloatArray: ...


def require_model(model: object, what: str) -> Any:
    """`model` as an `ndob.contracts.Model` (a plain `Manipulator` is wrapped to run on the
    Python path), or a `ConfigError` naming `what`."""
    if not isinstance(model, Manipulator):
        raise ConfigError(
            f"{what} must be a robot model (ndob.models: Scara, load(name), from_urdf, ...), "
            f"got {model!r:.80}"
        )
    return as_model(model, what)


class ProtocolModel(Model):
    """A `Manipulator`-protocol object as a `Model` for the interpreted loop."""

    compiled_reason = (
        "the model implements only the Python Manipulator protocol; subclass "
        "ndob.contracts.Model with kernels to compile it"
    )

    def __init__(self, model: Any) -> None:
        self._model = model

    @property
    def wrapped(self) -> Any:
        return self._model

    @property
    def name(self) -> str:
        return str(getattr(self._model, "name", type(self._model).__name__))

    @property
    def n_joints(self) -> int:
        return int(self._model.n_joints)

    @property
    def joint_kinds(self) -> tuple[Any, ...]:
        return tuple(self._model.joint_kinds)

    @property
    def joint_names(self) -> tuple[str, ...]:
        return tuple(self._model.joint_names)

    def __eq__(self, other: object) -> bool:
        inner = other.wrapped if isinstance(other, ProtocolModel) else other
        return self._model is inner or bool(self._model == inner)

    __hash__ = None  # type: ignore[assignment]

    def pack(self, frames: Sequence[str] = ()) -> Packed:
        if any(f != "tool" for f in frames):
            raise ConfigError(f"model {self.name!r} has only its tool frame")
        return Packed()

    kernels = ModelKernels(*([None] * len(ModelKernels._fields)))  # type: ignore[arg-type]

    def host_kernels(self) -> ModelKernels:
        m = self._model

        def mass_matrix(f: Any, i: Any, ws: Any, q: Any, M: Any) -> None:
            M[:, :] = m.mass_matrix(np.array(q))

        def bias_forces(f: Any, i: Any, ws: Any, q: Any, dq: Any, out: Any) -> None:
            out[:] = m.bias_forces(np.array(q), np.array(dq))

        def mass_and_bias(f: Any, i: Any, ws: Any, q: Any, dq: Any, M: Any, out: Any) -> None:
            mass_matrix(f, i, ws, q, M)
            bias_forces(f, i, ws, q, dq, out)

        def gravity(f: Any, i: Any, ws: Any, q: Any, out: Any) -> None:
            out[:] = m.gravity(np.array(q))

        def coriolis_matrix(f: Any, i: Any, ws: Any, q: Any, dq: Any, C: Any) -> None:
            C[:, :] = m.coriolis_matrix(np.array(q), np.array(dq))

        def solve_mass(f: Any, i: Any, ws: Any, A: Any, b: Any) -> None:
            b[:] = np.linalg.solve(np.array(A), np.array(b))

        def frame_jacobian(f: Any, i: Any, ws: Any, q: Any, slot: int, J: Any) -> None:
            J[:, :] = m.jacobian(np.array(q))

        def frame_placement(f: Any, i: Any, ws: Any, q: Any, slot: int, T: Any) -> None:
            T[:, :] = m.tool_pose(np.array(q))

        def add_frame_wrench(f: Any, i: Any, ws: Any, q: Any, slot: int, w: Any, out: Any) -> None:
            out += m.jacobian(np.array(q)).T @ np.array(w)

        def forward_dynamics(
            f: Any, i: Any, ws: Any, q: Any, dq: Any, force: Any, acc: Any, bias: Any
        ) -> None:
            bias[:] = m.bias_forces(np.array(q), np.array(dq))
            acc[:] = np.linalg.solve(m.mass_matrix(np.array(q)), np.array(force) - bias)

        def momentum_terms(
            f: Any, i: Any, ws: Any, q: Any, dq: Any, p: Any, c: Any, g: Any
        ) -> None:
            qv, dqv = np.array(q), np.array(dq)
            p[:] = m.mass_matrix(qv) @ dqv
            c[:] = m.coriolis_matrix(qv, dqv).T @ dqv
            g[:] = m.gravity(qv)

        return ModelKernels(
            mass_matrix, bias_forces, mass_and_bias, gravity, coriolis_matrix, solve_mass,
            frame_jacobian, frame_placement, add_frame_wrench, forward_dynamics, momentum_terms,
        )  # fmt: skip


def as_model(model: Any, what: str) -> Model:
    """`model` itself if it is a `Model`, a `ProtocolModel` of it if it has the protocol."""
    if isinstance(model, Model):
        return model
    if isinstance(model, Manipulator):
        return ProtocolModel(model)
    raise ConfigError(
        f"the {what} {type(model).__name__} is not a robot model (ndob.models, or a class with "
        "the Manipulator methods mass_matrix, bias_forces, gravity, coriolis_matrix, jacobian)"
    )
