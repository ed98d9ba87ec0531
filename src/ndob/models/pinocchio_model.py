"""Any serial manipulator through Pinocchio: a constant `pinocchio.Model` plus one `Data`.

`PinocchioModel` is the model contract (`ndob.contracts.Model`) for a robot described by a
URDF, an MJCF or a DH table (`ndob.models.dh`). Pinocchio loads it; its dynamics are ndob's
compiled tree kernels (`ndob.models.tree_kernels`), which reproduce Pinocchio's algorithms
(to 1e-10 in the tests) and run inside the compiled loop:

| contract function        | Pinocchio equivalent (the test oracle)                           |
|--------------------------|------------------------------------------------------------------|
| `mass_matrix(q)`         | `crba` (mirrored), including `model.armature`                    |
| `coriolis_matrix(q, dq)` | `computeCoriolisMatrix`: the Christoffel C, Ṁ − 2C skew          |
| `gravity(q)`             | `computeGeneralizedGravity`: G(q) = ∂U/∂q                        |
| `bias_forces(q, dq)`     | `nonLinearEffects`: C(q, q̇) q̇ + G(q)                             |
| `jacobian(q)`            | `computeFrameJacobian(..., LOCAL_WORLD_ALIGNED)`: [v; ω] of the  |
|                          | tool frame origin in base axes, linear rows first                |
| `tool_pose(q)`           | `forwardKinematics` + `updateFramePlacement`                     |

Only one-degree-of-freedom revolute and prismatic joints are supported. Unbounded revolute
joints (URDF `continuous`, Pinocchio `RUB*`, nq = 2) are handled: ndob's angle q is mapped to
Pinocchio's (cos q, sin q). Any other joint (free flyer, spherical, helical, mimic, ...) is a
`ModelError`; lock it with `locked_joints` if it is a gripper or similar.

**Friction is not dynamics here.** Joint friction and damping declared in the file (URDF
`<dynamics damping friction>`, MJCF `damping`, `frictionloss`) are read by Pinocchio into
`model.damping` and `model.friction`, which Pinocchio's rigid-body algorithms ignore. ndob
exposes them as `declared_friction` so they can be turned into a friction *disturbance*
(`declared_friction.as_stribeck()`), which is how the paper treats friction (eq. 18).

"""

from __future__ import annotations

import copy
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import TYPE_CHECKING, Any
from xml.etree import ElementTree

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from ndob.contracts import Model, ModelKernels, Packed
from ndob.errors import ModelError, ShapeError
from ndob.models import tree_kernels as _tree
from ndob.models.base import FloatArray, JointKind
from ndob.models.tree import pack_tree

if TYPE_CHECKING:
    from ndob.disturbances import StribeckFriction

_REVOLUTE = frozenset(
    {"JointModelRX", "JointModelRY", "JointModelRZ", "JointModelRevoluteUnaligned"}
)
_REVOLUTE_UNBOUNDED = frozenset(
    {"JointModelRUBX", "JointModelRUBY", "JointModelRUBZ", "JointModelRevoluteUnboundedUnaligned"}
)
_PRISMATIC = frozenset(
    {"JointModelPX", "JointModelPY", "JointModelPZ", "JointModelPrismaticUnaligned"}
)


@dataclass(frozen=True)
class DeclaredFriction:
    """Joint friction declared in a robot file, one entry per joint.

    `coulomb` (N·m or N) comes from URDF `friction` / MJCF `frictionloss`, `viscous`
    (N·m·s/rad or N·s/m) from `damping`. Pinocchio's dynamics ignore both.
    """

    coulomb: tuple[float, ...]
    viscous: tuple[float, ...]

    @property
    def is_zero(self) -> bool:
        """True when the file declares no friction at all."""
        return not any(self.coulomb) and not any(self.viscous)

    def as_stribeck(self) -> StribeckFriction:
        """The declared numbers as a Stribeck friction disturbance, eq. (18).

        With F_s = F_c the Stribeck term vanishes, so this is Coulomb plus viscous friction,
        τ_f = F_c sgn(q̇) + F_v q̇; the Stribeck velocity (set to 1) has no effect.
        """
        from ndob.disturbances import StribeckFriction  # lazy: disturbances import models

        n = len(self.coulomb)
        return StribeckFriction(
            coulomb=self.coulomb,
            static=self.coulomb,
            viscous=self.viscous,
            stribeck_velocity=(1.0,) * n,
        )


def _joint_kinds(model: pin.Model) -> tuple[JointKind, ...]:
    """Kinds of the model's joints; anything but a 1-DOF revolute or prismatic is an error."""
    kinds: list[JointKind] = []
    for jid in range(1, model.njoints):
        short = model.joints[jid].shortname()
        if short in _REVOLUTE or short in _REVOLUTE_UNBOUNDED:
            kinds.append(JointKind.REVOLUTE)
        elif short in _PRISMATIC:
            kinds.append(JointKind.PRISMATIC)
        else:
            raise ModelError(
                f"joint {model.names[jid]!r} is a {short}; ndob supports only one-degree-of-"
                "freedom revolute and prismatic joints. Lock it with locked_joints=[...] or "
                "remove it from the robot description."
            )
    if not kinds:
        raise ModelError(f"robot {model.name!r} has no joints; nothing to control")
    return tuple(kinds)


def _frame_list(model: pin.Model, limit: int = 25) -> str:
    names = [f.name for f in model.frames]
    shown = ", ".join(repr(n) for n in names[:limit])
    more = f", ... ({len(names) - limit} more)" if len(names) > limit else ""
    return shown + more


class PinocchioModel(Model):
    """A manipulator given by a `pinocchio.Model`, with ndob's compiled tree dynamics.

    `PinocchioModel(pin_model, tool_frame=None, name=None)` copies `pin_model`, so later
    changes to the caller's model do not leak in. `tool_frame` names the frame whose origin
    and orientation `jacobian` and `tool_pose` describe (frame slot 0); the default is the
    model's last frame. Instances are frozen. The dynamics are `ndob.models.tree_kernels`
    (tested against Pinocchio to 1e-10); `pin_model` and `pin_data` are exposed for running
    other Pinocchio algorithms — read them, do not modify them (build a new model with
    `with_payload` or `scaled` instead).
    """

    _model: pin.Model
    _tool: str
    _tool_id: int
    _name: str
    _kinds: tuple[JointKind, ...]

    def __init__(
        self, pin_model: pin.Model, tool_frame: str | None = None, name: str | None = None
    ) -> None:
        if not isinstance(pin_model, pin.Model):
            raise ModelError(f"PinocchioModel needs a pinocchio.Model, got {type(pin_model)}")
        model = copy.deepcopy(pin_model)
        kinds = _joint_kinds(model)
        tool = tool_frame if tool_frame is not None else model.frames[-1].name
        if not isinstance(tool, str) or not model.existFrame(tool):
            raise ModelError(
                f"tool frame {tool!r} does not exist in robot {model.name!r}; "
                f"available frames: {_frame_list(model)}"
            )
        for slot, value in (
            ("_model", model),
            ("_tool", tool),
            ("_tool_id", int(model.getFrameId(tool))),
            ("_name", name or model.name or "pinocchio"),
            ("_kinds", kinds),
        ):
            object.__setattr__(self, slot, value)
        self.pack()  # refuse unsupported trees now, not when first simulated

    def __setattr__(self, key: str, value: object) -> None:
        raise AttributeError(
            f"PinocchioModel is frozen; cannot set {key!r}. A changed robot is a new model "
            "(see ndob.models.with_payload and scaled)."
        )

    def __delattr__(self, key: str) -> None:
        raise AttributeError(f"PinocchioModel is frozen; cannot delete {key!r}")

    def __reduce__(self) -> tuple[Any, ...]:
        return (PinocchioModel, (self._model, self._tool, self._name))

    def __repr__(self) -> str:
        return f"PinocchioModel(name={self._name!r}, n_joints={self.n_joints}, tool={self._tool!r})"

    @property
    def pin_model(self) -> pin.Model:
        """The wrapped `pinocchio.Model` (read it, do not modify it)."""
        return self._model

    @cached_property
    def pin_data(self) -> pin.Data:
        """A `pinocchio.Data` workspace for running Pinocchio's own algorithms."""
        return self._model.createData()

    @property
    def tool_frame(self) -> str:
        return self._tool

    @property
    def name(self) -> str:
        return self._name

    @property
    def n_joints(self) -> int:
        return int(self.pin_model.nv)

    @property
    def joint_kinds(self) -> tuple[JointKind, ...]:
        return self._kinds

    @property
    def joint_names(self) -> tuple[str, ...]:
        return tuple(self.pin_model.names[j] for j in range(1, self.pin_model.njoints))

    @property
    def declared_friction(self) -> DeclaredFriction:
        """Friction and damping declared in the robot file (ignored by the dynamics)."""
        return DeclaredFriction(
            coulomb=tuple(float(x) for x in self.pin_model.friction),
            viscous=tuple(float(x) for x in self.pin_model.damping),
        )

    def frame_id(self, frame: str) -> int:
        """Pinocchio's id of the frame named `frame` ("tool": the tool frame)."""
        if frame == "tool":
            return self._tool_id
        if not isinstance(frame, str) or not self._model.existFrame(frame):
            raise ModelError(
                f"frame {frame!r} does not exist in robot {self.name!r}; available frames: "
                f"{_frame_list(self._model)}"
            )
        return int(self._model.getFrameId(frame))

    def pack(self, frames: Sequence[str] = ()) -> Packed:
        """`ndob.models.tree.pack_tree` with the tool as slot 0 and `frames` after it."""
        ids = [self._tool_id, *(self.frame_id(f) for f in frames)]
        arrays = pack_tree(self._model, ids)
        n = self.n_joints
        return Packed(arrays.floats, arrays.ints, workspace=arrays.workspace_size + n * n)

    kernels = ModelKernels(
        mass_matrix=_tree.mass_matrix,
        bias_forces=_tree.bias_forces,
        mass_and_bias=_tree.mass_matrix_and_bias,
        gravity=_tree.gravity,
        coriolis_matrix=_tree.coriolis_matrix,
        solve_mass=_tree.solve_mass,
        frame_jacobian=_tree.frame_jacobian,
        frame_placement=_tree.frame_placement,
        add_frame_wrench=_tree.add_frame_wrench,
        forward_dynamics=_tree.forward_dynamics,
        momentum_terms=_tree.momentum_terms,
    )

    def configuration(self, q: ArrayLike) -> FloatArray:
        """Pinocchio's configuration vector for joint positions q (nq ≥ n with RUB joints)."""
        q = np.asarray(q, dtype=float)
        if q.shape != (self.n_joints,):
            raise ShapeError(
                f"q for {self.name!r} must have shape ({self.n_joints},), got {q.shape}"
            )
        if self.pin_model.nq == self.pin_model.nv:  # no unbounded (cos, sin) joints
            return q
        model = self.pin_model
        out = np.empty(model.nq)
        for jid in range(1, model.njoints):
            joint = model.joints[jid]
            angle = q[joint.idx_v]
            if joint.nq == 2:
                out[joint.idx_q], out[joint.idx_q + 1] = np.cos(angle), np.sin(angle)
            else:
                out[joint.idx_q] = angle
        return out


def _lock(model: pin.Model, locked: Sequence[str] | Mapping[str, float]) -> pin.Model:
    """`model` with the named joints fixed (at neutral, or at the given positions)."""
    if not locked:
        return model
    if isinstance(locked, str):
        locked = (locked,)
    positions = dict(locked) if isinstance(locked, Mapping) else dict.fromkeys(locked)
    unknown = [n for n in positions if not model.existJointName(n)]
    if unknown:
        names = [model.names[j] for j in range(1, model.njoints)]
        raise ModelError(f"cannot lock unknown joints {unknown}; the joints are {names}")
    reference = pin.neutral(model)
    ids = []
    for joint_name, value in positions.items():
        jid = model.getJointId(joint_name)
        ids.append(jid)
        if value is not None:
            if model.joints[jid].nq != 1:
                raise ModelError(f"joint {joint_name!r} has nq != 1; lock it at neutral instead")
            reference[model.joints[jid].idx_q] = float(value)
    return pin.buildReducedModel(model, ids, reference)


def _existing(path: str | Path, kind: str) -> Path:
    if not isinstance(path, str | Path) or str(path) == "":
        raise ModelError(f"{kind} path must be a non-empty file name, got {path!r}")
    p = Path(path).expanduser()
    if p.is_dir():
        raise ModelError(f"{kind} path {str(p)!r} is a folder, not a file")
    if p.exists() and not p.is_file():
        raise ModelError(f"{kind} path {str(p)!r} is not a regular file")
    if not p.is_file():
        raise ModelError(
            f"{kind} file {str(p)!r} does not exist; check the path "
            "(bundled robots are listed by ndob.models.available())"
        )
    return p


def _check_urdf_inertials(path: Path) -> None:
    """Refuse negative or non-finite masses and inertias, which urdfdom silently zeroes."""
    try:
        root = ElementTree.parse(path).getroot()
    except ElementTree.ParseError as exc:
        raise ModelError(f"URDF {str(path)!r} is not valid XML: {exc}") from exc
    for link in root.iter("link"):
        name = link.get("name", "?")
        for inertial in link.findall("inertial"):
            values: list[tuple[str, str | None]] = []
            mass = inertial.find("mass")
            values.append(("mass", None if mass is None else mass.get("value")))
            inertia = inertial.find("inertia")
            if inertia is not None:
                values += [(k, v) for k, v in inertia.attrib.items()]
            origin = inertial.find("origin")
            if origin is not None:
                values += [(f"origin {k}", v) for k, v in origin.attrib.items()]
            for key, text in values:
                numbers = _floats(text)
                if numbers is None or not all(np.isfinite(numbers)):
                    raise ModelError(
                        f"URDF {str(path)!r}: link {name!r} has {key} = {text!r}; it must be "
                        "finite numbers"
                    )
                if key in ("mass", "ixx", "iyy", "izz") and numbers[0] < 0:
                    raise ModelError(
                        f"URDF {str(path)!r}: link {name!r} has a negative {key} ({text}); "
                        "masses and principal inertias must be ≥ 0"
                    )


def _floats(text: str | None) -> list[float] | None:
    if text is None:
        return None
    try:
        return [float(x) for x in text.split()]
    except ValueError:
        return None


def from_urdf(
    path: str | Path,
    tool_frame: str | None = None,
    locked_joints: Sequence[str] | Mapping[str, float] = (),
    name: str | None = None,
) -> PinocchioModel:
    """A `PinocchioModel` from a URDF file (meshes are not loaded: dynamics only).

    `tool_frame` defaults to the last frame Pinocchio creates (usually the end of the chain).
    `locked_joints` are fixed (at their neutral position, or at the value given in a
    mapping) with `pinocchio.buildReducedModel`; their bodies are merged into the parent
    link, e.g. a gripper's fingers.
    """
    p = _existing(path, "URDF")
    _check_arguments(tool_frame, locked_joints, name)
    _check_urdf_inertials(p)
    try:
        model = pin.buildModelFromUrdf(str(p))
    except (RuntimeError, ValueError) as exc:
        raise ModelError(f"Pinocchio could not read the URDF {str(p)!r}: {exc}") from exc
    return _named(p, model, tool_frame, locked_joints, name)


def _check_arguments(tool_frame: object, locked_joints: object, name: object) -> None:
    if tool_frame is not None and not isinstance(tool_frame, str):
        raise ModelError(f"tool_frame must be a frame name (a string), got {tool_frame!r}")
    if name is not None and not isinstance(name, str):
        raise ModelError(f"name must be a string, got {name!r}")
    if isinstance(locked_joints, Mapping):
        names = list(locked_joints)
    elif isinstance(locked_joints, str | Sequence):
        names = [locked_joints] if isinstance(locked_joints, str) else list(locked_joints)
    else:
        raise ModelError(
            f"locked_joints must be joint names or a mapping name → position, got {locked_joints!r}"
        )
    if not all(isinstance(j, str) for j in names):
        raise ModelError(f"locked_joints must be joint names (strings), got {locked_joints!r}")


def _named(
    path: Path, model: pin.Model, tool_frame: Any, locked_joints: Any, name: Any
) -> PinocchioModel:
    """The model of the file at `path`; its errors name the file."""
    try:
        return PinocchioModel(_lock(model, locked_joints), tool_frame=tool_frame, name=name)
    except ModelError as exc:
        raise ModelError(f"{path}: {exc}") from None


def _mjcf_gravity(path: Path) -> FloatArray:
    """`<option gravity>` of an MJCF file; MuJoCo's default is (0, 0, −9.81).

    Pinocchio's MJCF parser ignores `<option>` and keeps its own default gravity, so the
    value is read here (from the main file; `<include>`d files are not searched).
    """
    try:
        root = ElementTree.parse(path).getroot()
    except ElementTree.ParseError as exc:
        raise ModelError(f"MJCF {str(path)!r} is not valid XML: {exc}") from exc
    for option in root.iter("option"):
        if "gravity" in option.attrib:
            try:
                g = np.array([float(x) for x in option.attrib["gravity"].split()])
            except ValueError:
                g = np.zeros(0)
            if g.shape != (3,):
                raise ModelError(f"MJCF {str(path)!r}: <option gravity> must be three numbers")
            return g
    return np.array([0.0, 0.0, -9.81])


def from_mjcf(
    path: str | Path,
    tool_frame: str | None = None,
    locked_joints: Sequence[str] | Mapping[str, float] = (),
    name: str | None = None,
) -> PinocchioModel:
    """A `PinocchioModel` from a MuJoCo MJCF file via `pinocchio.buildModelFromMJCF`.

    Bodies become BODY frames and sites OP_FRAME frames, so a `<site>` makes a good tool
    frame. Joint `armature` enters M as in MuJoCo; `damping` and `frictionloss` are only
    declared (see `declared_friction`). `<option gravity>` is honoured (Pinocchio's parser
    alone would ignore it). Contacts, actuators and tendons are ignored.
    """
    p = _existing(path, "MJCF")
    _check_arguments(tool_frame, locked_joints, name)
    try:
        model = pin.buildModelFromMJCF(str(p))
    except (RuntimeError, ValueError) as exc:
        raise ModelError(f"Pinocchio could not read the MJCF {str(p)!r}: {exc}") from exc
    model.gravity = pin.Motion(np.concatenate([_mjcf_gravity(p), np.zeros(3)]))
    return _named(p, model, tool_frame, locked_joints, name)
