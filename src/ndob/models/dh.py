"""Build a `PinocchioModel` from a Denavit–Hartenberg table with link dynamics.

Each row describes joint i and the link it moves. Angles in rad, lengths in m.

**Standard DH** (Denavit–Hartenberg; Spong; Corke's `RevoluteDH`): joint i moves about or
along z_{i−1} and the link frame is

    ⁱ⁻¹Aᵢ = Rz(θᵢ) Tz(dᵢ) Tx(aᵢ) Rx(αᵢ)

**Modified DH** (Craig; Corke's `RevoluteMDH`): joint i moves about or along zᵢ and

    ⁱ⁻¹Aᵢ = Rx(αᵢ₋₁) Tx(aᵢ₋₁) Rz(θᵢ) Tz(dᵢ),

with αᵢ₋₁, aᵢ₋₁ stored on row i (as Craig's table and the toolbox do).

For a revolute row θᵢ = qᵢ + `theta` (`theta` is the offset); for a prismatic row
dᵢ = qᵢ + `d`. The link's mass, centre of mass `com` and inertia about that centre of mass
are expressed in link frame i. `inertia` is a 3×3 matrix or six numbers in the order of
Corke's Robotics Toolbox, (Ixx, Iyy, Izz, Ixy, Iyz, Ixz). `armature` is a reflected motor
inertia (G² J_m) added to Mᵢᵢ; `coulomb` and `viscous` are declared friction only (see
`PinocchioModel.declared_friction`).

In Pinocchio terms joint i is a `JointModelRZ` or `JointModelPZ`: the fixed part of the
transform before the motion becomes the joint placement, the part after it places the body.
Rz and Tz commute with the joint motion about the same axis, which is what lets θ and d
offsets sit in those fixed parts.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from ndob.errors import ModelError
from ndob.models.base import JointKind
from ndob.models.pinocchio_model import PinocchioModel

_REQUIRED = ("kind", "a", "alpha", "d", "theta", "mass", "com", "inertia")
_OPTIONAL = ("coulomb", "viscous", "armature", "name")


def _number(value: Any, field_name: str, minimum: float | None = None) -> float:
    try:
        x = float(value)
    except (TypeError, ValueError) as exc:
        raise ModelError(f"field {field_name!r} must be a number, got {value!r}") from exc
    if not np.isfinite(x):
        raise ModelError(f"field {field_name!r} must be finite, got {x}")
    if minimum is not None and x < minimum:
        raise ModelError(f"field {field_name!r} must be ≥ {minimum:g}, got {x:g}")
    return x


def _inertia(value: Any) -> tuple[tuple[float, float, float], ...]:
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ModelError(f"field 'inertia' must be numeric, got {value!r}") from exc
    if arr.shape == (6,):
        ixx, iyy, izz, ixy, iyz, ixz = arr
        arr = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
    if arr.shape != (3, 3):
        raise ModelError(
            "field 'inertia' must be a 3×3 matrix or six numbers (Ixx, Iyy, Izz, Ixy, Iyz, Ixz), "
            f"got shape {arr.shape}"
        )
    if not np.all(np.isfinite(arr)) or not np.allclose(arr, arr.T, rtol=0, atol=1e-12):
        raise ModelError(f"field 'inertia' must be a finite symmetric matrix, got {arr.tolist()}")
    if np.linalg.eigvalsh(arr).min() < -1e-12:
        raise ModelError(f"field 'inertia' must be positive semi-definite, got {arr.tolist()}")
    r0, r1, r2 = ((float(a), float(b), float(c)) for a, b, c in arr)
    return (r0, r1, r2)


@dataclass(frozen=True)
class DHRow:
    """One row of a DH table with the link's dynamics (see the module docs)."""

    kind: JointKind | str
    a: float
    alpha: float
    d: float
    theta: float
    mass: float
    com: tuple[float, float, float] | Sequence[float]
    inertia: Any
    coulomb: float = 0.0
    viscous: float = 0.0
    armature: float = 0.0
    name: str | None = None

    def __post_init__(self) -> None:
        try:
            kind = JointKind(str(getattr(self.kind, "value", self.kind)).lower())
        except ValueError as exc:
            raise ModelError(
                f"field 'kind' must be 'revolute' or 'prismatic', got {self.kind!r}"
            ) from exc
        try:
            com = np.asarray(self.com, dtype=float)
        except (TypeError, ValueError):
            com = np.zeros(0)
        if com.shape != (3,) or not np.all(np.isfinite(com)):
            raise ModelError(f"field 'com' must be three finite numbers, got {self.com!r}")
        object.__setattr__(self, "kind", kind)
        for f in ("a", "alpha", "d", "theta"):
            object.__setattr__(self, f, _number(getattr(self, f), f))
        for f in ("mass", "coulomb", "viscous", "armature"):
            object.__setattr__(self, f, _number(getattr(self, f), f, minimum=0.0))
        object.__setattr__(self, "com", tuple(float(x) for x in com))
        object.__setattr__(self, "inertia", _inertia(self.inertia))

    @classmethod
    def from_mapping(cls, row: Mapping[str, Any]) -> DHRow:
        """A row from a mapping (e.g. a TOML table); missing or unknown keys are errors."""
        missing = [k for k in _REQUIRED if k not in row]
        if missing:
            raise ModelError(f"missing field(s) {missing}; a DH row needs {list(_REQUIRED)}")
        unknown = [k for k in row if k not in _REQUIRED + _OPTIONAL]
        if unknown:
            raise ModelError(
                f"unknown field(s) {unknown}; allowed are {list(_REQUIRED + _OPTIONAL)}"
            )
        return cls(**dict(row))


def _rot(axis: str, angle: float) -> pin.SE3:
    return pin.SE3(pin.utils.rotate(axis, angle), np.zeros(3))


def _trans(x: float, y: float, z: float) -> pin.SE3:
    return pin.SE3(np.eye(3), np.array([x, y, z]))


def _transform(value: ArrayLike | None, what: str) -> pin.SE3:
    if value is None:
        return pin.SE3.Identity()
    arr = np.asarray(value, dtype=float)
    if arr.shape != (4, 4) or not np.all(np.isfinite(arr)):
        raise ModelError(f"{what} must be a finite 4×4 homogeneous transform, got {arr.shape}")
    rot = arr[:3, :3]
    if not np.allclose(rot.T @ rot, np.eye(3), atol=1e-9) or np.linalg.det(rot) < 0:
        raise ModelError(f"the rotation part of {what} is not a proper rotation matrix")
    if not np.allclose(arr[3], (0.0, 0.0, 0.0, 1.0)):
        raise ModelError(f"the last row of {what} must be (0, 0, 0, 1), got {arr[3].tolist()}")
    return pin.SE3(rot.copy(), arr[:3, 3].copy())


def _rows(rows: Sequence[DHRow | Mapping[str, Any]]) -> list[DHRow]:
    if isinstance(rows, Mapping | str) or len(rows) == 0:
        raise ModelError("a DH table must be a non-empty list of rows (DHRow or mappings)")
    out = []
    for i, row in enumerate(rows):
        try:
            if isinstance(row, DHRow):
                out.append(row)
            elif isinstance(row, Mapping):
                out.append(DHRow.from_mapping(row))
            else:
                raise ModelError(f"must be a DHRow or a mapping, got {type(row).__name__}")
        except ModelError as exc:
            label = row.get("name") if isinstance(row, Mapping) else None
            where = f"DH row {i}" + (f" ({label!r})" if label else "")
            raise ModelError(f"{where}: {exc}") from None
    return out


def from_dh(
    rows: Sequence[DHRow | Mapping[str, Any]],
    convention: Literal["standard", "modified"] = "standard",
    gravity: ArrayLike = (0.0, 0.0, -9.81),
    tool: ArrayLike | None = None,
    base: ArrayLike | None = None,
    name: str = "dh",
) -> PinocchioModel:
    """A `PinocchioModel` from a DH table (module docs give both conventions).

    `gravity` is the gravity acceleration in the base frame (m/s²); `base` places frame 0 in
    the world and `tool` places the tool frame in the last link frame (4×4 transforms,
    identity by default). Frames are named "link1".."linkn" and "tool"; joints take the
    rows' `name` or "joint1".."jointn".
    """
    if convention not in ("standard", "modified"):
        raise ModelError(f"convention must be 'standard' or 'modified', got {convention!r}")
    table = _rows(rows)
    g = np.asarray(gravity, dtype=float)
    if g.shape != (3,) or not np.all(np.isfinite(g)):
        raise ModelError(f"gravity must be three finite numbers (m/s²), got {gravity!r}")
    model = pin.Model()
    model.name = name
    model.gravity = pin.Motion(np.concatenate([g, np.zeros(3)]))
    pending = _transform(base, "base")  # fixed transform between the previous joint and this one
    parent, parent_frame, after = 0, 0, pin.SE3.Identity()
    for i, row in enumerate(table):
        revolute = row.kind is JointKind.REVOLUTE
        motion = pin.JointModelRZ() if revolute else pin.JointModelPZ()
        if convention == "standard":
            # Rz(θ)Tz(d) commute with the joint motion; Tx(a)Rx(α) place the link frame.
            before = pin.SE3.Identity()
            after = _rot("z", row.theta) * _trans(0, 0, row.d) * _trans(row.a, 0, 0)
            after = after * _rot("x", row.alpha)
        else:
            before = _rot("x", row.alpha) * _trans(row.a, 0, 0)
            before = before * _rot("z", row.theta) * _trans(0, 0, row.d)
            after = pin.SE3.Identity()
        joint_name = row.name or f"joint{i + 1}"
        jid = model.addJoint(parent, motion, pending * before, joint_name)
        inertia = pin.Inertia(row.mass, np.array(row.com), np.array(row.inertia))
        model.appendBodyToJoint(jid, after.act(inertia), pin.SE3.Identity())
        parent_frame = model.addFrame(
            pin.Frame(f"link{i + 1}", jid, parent_frame, after, pin.FrameType.BODY)
        )
        parent, pending = jid, after
    model.addFrame(
        pin.Frame(
            "tool", parent, parent_frame, after * _transform(tool, "tool"), pin.FrameType.OP_FRAME
        )
    )
    model.damping = np.array([r.viscous for r in table])
    model.friction = np.array([r.coulomb for r in table])
    model.armature = np.array([r.armature for r in table])
    return PinocchioModel(model, tool_frame="tool", name=name)
