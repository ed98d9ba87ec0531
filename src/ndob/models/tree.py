"""Compiled rigid-body dynamics for any kinematic tree of revolute and prismatic joints.

Pinocchio stays the loader (URDF, MJCF, DH) and the reference; `pack_tree` flattens a
`pinocchio.Model` into two constant arrays that numba kernels read, in the spirit of
Pinocchio's constant `Model` plus reusable `Data`: here `TreeArrays` plus a scratch `ws`.

| kernel (`ndob.models.tree_kernels`)                     | result, Pinocchio equivalent          |
|----------------------------------------------------------|---------------------------------------|
| `mass_matrix(floats, ints, ws, q, M)`                    | M(q) + diag(armature), `crba`         |
| `bias_forces(floats, ints, ws, q, dq, out)`              | C(q, q̇) q̇ + G(q), `nonLinearEffects` |
| `mass_matrix_and_bias(floats, ints, ws, q, dq, M, out)`  | both, sharing one forward kinematics  |
| `gravity(floats, ints, ws, q, out)`                      | G(q), `computeGeneralizedGravity`     |
| `coriolis_matrix(floats, ints, ws, q, dq, C)`            | `computeCoriolisMatrix` (Christoffel) |
| `momentum_terms(floats, ints, ws, q, dq, p, c, g)`       | M q̇, Cᵀ q̇ and G in O(n)             |
| `frame_jacobian(floats, ints, ws, q, slot, J)`           | 6 × n `computeFrameJacobian`, LWA     |
| `frame_placement(floats, ints, ws, q, slot, T)`          | 4 × 4 pose of `frames[slot]`          |
| `add_frame_wrench(floats, ints, ws, q, slot, w, out)`    | out += J(q)ᵀ w, w = (f, m) at frame   |

Outputs are written in place, `ws` is a float64 array of `workspace_size` entries, and no
kernel allocates or checks its arguments (`slot` must be a packed slot). `TreeDynamics`
calls them from Python: it validates, allocates, and has no maths of its own.

**Joint order.** The kernels need only parents before children. Pinocchio's `crba` and
`computeCoriolisMatrix` also need its parsers' depth-first order (each subtree's
velocity indices contiguous): on a model built by hand in another order they return wrong
matrices, while these kernels (and Pinocchio's `rnea`) stay right.

**Coordinates.** ndob has one coordinate per joint: Pinocchio's unbounded joints (`RUB*`,
URDF `continuous`, nq = 2) take the angle q, which is Pinocchio's (cos q, sin q).

**Layout.** Joint i of the arrays is Pinocchio joint i + 1. Each joint frame is rotated by
a constant Q_i with Q_i e_z = a_i (a_i the joint's unit axis), so every joint turns or
slides about its own z axis: the placement becomes (Q_λᵀ R Q_i, Q_λᵀ p) and the body
inertia and frame placements are expressed in the rotated frame (Q_i = 1 for RZ and PZ).
Poses, Jacobians and torques are unchanged.

| `ints` entry              | meaning                                                     |
|---------------------------|-------------------------------------------------------------|
| 0, 1                      | n (joints), number of frame slots                           |
| 2 + 2i, 3 + 2i            | joint i: parent joint (−1 = base, always < i), kind (0 R, 1 P) |
| 2 + 2n + s                | frame slot s: parent joint (−1 = base)                      |

| `floats` entries          | meaning                                                        |
|---------------------------|----------------------------------------------------------------|
| 0:3                       | gravity g (base frame), e.g. (0, 0, −9.81)                     |
| 3 + 23i + (0:9, 9:12)     | joint placement in the parent frame: R row-major, p            |
| 3 + 23i + (12, 13:16)     | body mass m, centre of mass c in the joint frame               |
| 3 + 23i + 16:22           | rotational inertia about the COM: xx, xy, xz, yy, yz, zz       |
| 3 + 23i + 22              | armature (added to M_ii)                                       |
| 3 + 23n + 12s + (0:9, 9:12) | frame slot s in its parent joint frame: R row-major, p       |

`ws` holds 58 floats per joint (pose, S, v, a, inertia, force, Coriolis terms; offsets
`W_*` in `tree_kernels`) and 18 of scratch.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from ndob.errors import ConfigError, ModelError, ShapeError
from ndob.models import tree_kernels as _k
from ndob.models.base import FloatArray
from ndob.models.tree_kernels import (
    add_frame_wrench,
    bias_forces,
    coriolis_matrix,
    frame_jacobian,
    frame_placement,
    gravity,
    mass_matrix,
    mass_matrix_and_bias,
    momentum_terms,
)

__all__ = [
    "TreeArrays",
    "TreeDynamics",
    "add_frame_wrench",
    "bias_forces",
    "coriolis_matrix",
    "frame_jacobian",
    "frame_placement",
    "gravity",
    "mass_matrix",
    "mass_matrix_and_bias",
    "momentum_terms",
    "pack_tree",
]

_E = np.eye(3)
_REVOLUTE = ("RX", "RY", "RZ", "RUBX", "RUBY", "RUBZ", "RevoluteUnaligned")
_PRISMATIC = ("PX", "PY", "PZ", "PrismaticUnaligned")
_KINDS = (
    {f"JointModel{name}": _k.KIND_REVOLUTE for name in _REVOLUTE}
    | {"JointModelRevoluteUnboundedUnaligned": _k.KIND_REVOLUTE}
    | {f"JointModel{name}": _k.KIND_PRISMATIC for name in _PRISMATIC}
)


@dataclass(frozen=True, eq=False)
class TreeArrays:
    """A `pinocchio.Model` packed for the kernels (layout in the module docs).

    `floats` (float64) and `ints` (int64) are read-only; `frames` are the Pinocchio frame
    ids of the frame slots, in order; `n` is the number of joints (= `model.nv`).
    """

    floats: np.ndarray
    ints: np.ndarray
    workspace_size: int
    n: int
    frames: tuple[int, ...]

    def workspace(self) -> FloatArray:
        """A fresh scratch array for the kernels (reuse it across calls in a loop)."""
        return np.zeros(self.workspace_size)


def _z_frame(axis: np.ndarray) -> np.ndarray:
    """A rotation Q with Q e_z = axis (exact for ±x, ±y, ±z; Q = 1 for +z)."""
    helper = _E[0] if abs(axis[0]) < 0.9 else _E[1]
    x = helper - (helper @ axis) * axis
    x /= np.linalg.norm(x)
    return np.column_stack([x, np.cross(axis, x), axis])


def _joint_axis(model: pin.Model, jid: int) -> tuple[int, np.ndarray]:
    """Kind and unit axis (joint frame) of joint `jid`, read from its motion subspace S.

    S is (0, a) for a revolute and (a, 0) for a prismatic joint, whatever the joint type
    (the bindings of RevoluteUnboundedUnaligned do not expose its axis).
    """
    joint = model.joints[jid]
    short = joint.shortname()
    if short not in _KINDS or joint.nv != 1:
        raise ModelError(
            f"joint {model.names[jid]!r} (id {jid}) is a {short}; compiled tree dynamics "
            "support only 1-DOF revolute (RX/RY/RZ, RUB*, RevoluteUnaligned) and prismatic "
            "(PX/PY/PZ, PrismaticUnaligned) joints"
        )
    if joint.idx_v != jid - 1:
        raise ModelError(
            f"joint {model.names[jid]!r} has velocity index {joint.idx_v}, expected {jid - 1}"
        )
    kind = _KINDS[short]
    data = joint.createData()
    neutral = np.zeros(joint.nq)
    neutral[0] = 1.0 if joint.nq == 2 else 0.0  # (cos 0, sin 0) for unbounded joints
    joint.calc(data, neutral)
    motion = np.asarray(data.S, dtype=float).ravel()
    axis = motion[3:] if kind == _k.KIND_REVOLUTE else motion[:3]
    norm = float(np.linalg.norm(axis))
    if abs(norm - 1.0) > 1e-9:
        raise ModelError(
            f"joint {model.names[jid]!r} ({short}) has axis {axis.tolist()} of norm "
            f"{norm:.12g}; the axis must be a unit vector"
        )
    return kind, axis / norm


def pack_tree(pin_model: pin.Model, frames: Sequence[int]) -> TreeArrays:
    """Flatten `pin_model` and the frames `frames` (Pinocchio frame ids) for the kernels.

    Raises `ModelError` for a joint that is not a 1-DOF revolute or prismatic joint (it
    names the joint and its type), a model without joints or an unknown frame id.
    """
    if not isinstance(pin_model, pin.Model):
        raise ModelError(f"pack_tree needs a pinocchio.Model, got {type(pin_model).__name__}")
    model = pin_model
    n = model.njoints - 1
    if n < 1:
        raise ModelError(f"robot {model.name!r} has no joints; nothing to pack")
    frame_ids = tuple(int(f) for f in frames)
    for fid in frame_ids:
        if not 0 <= fid < model.nframes:
            raise ModelError(f"frame id {fid} does not exist (the model has {model.nframes})")
    kinds_axes = [_joint_axis(model, jid) for jid in range(1, n + 1)]
    rotations = [np.eye(3)] + [_z_frame(axis) for _, axis in kinds_axes]

    ints = np.empty(_k.I_HEAD + 2 * n + len(frame_ids), dtype=np.int64)
    ints[_k.I_N], ints[_k.I_FRAMES] = n, len(frame_ids)
    floats = np.empty(_k.F_HEAD + _k.FJ_STRIDE * n + _k.FF_STRIDE * len(frame_ids))
    floats[_k.F_GRAVITY : _k.F_GRAVITY + 3] = model.gravity.linear
    for jid in range(1, n + 1):
        parent = int(model.parents[jid])
        assert parent < jid, "Pinocchio orders parents before children"
        q_parent, q_joint = rotations[parent], rotations[jid]
        placement, body = model.jointPlacements[jid], model.inertias[jid]
        ints[_k.I_HEAD + 2 * (jid - 1)] = parent - 1
        ints[_k.I_HEAD + 2 * (jid - 1) + 1] = kinds_axes[jid - 1][0]
        at = _k.F_HEAD + _k.FJ_STRIDE * (jid - 1)
        floats[at + _k.FJ_ROT : at + _k.FJ_ROT + 9] = (
            q_parent.T @ placement.rotation @ q_joint
        ).ravel()
        floats[at + _k.FJ_POS : at + _k.FJ_POS + 3] = q_parent.T @ placement.translation
        floats[at + _k.FJ_MASS] = body.mass
        floats[at + _k.FJ_LEVER : at + _k.FJ_LEVER + 3] = q_joint.T @ body.lever
        inertia = q_joint.T @ body.inertia @ q_joint
        floats[at + _k.FJ_INERTIA : at + _k.FJ_INERTIA + 6] = inertia[np.triu_indices(3)]
        floats[at + _k.FJ_ARMATURE] = model.armature[jid - 1]
    for slot, fid in enumerate(frame_ids):
        frame = model.frames[fid]
        parent = int(frame.parentJoint)
        ints[_k.I_HEAD + 2 * n + slot] = parent - 1
        at = _k.F_HEAD + _k.FJ_STRIDE * n + _k.FF_STRIDE * slot
        rotation = rotations[parent].T
        floats[at + _k.FF_ROT : at + _k.FF_ROT + 9] = (rotation @ frame.placement.rotation).ravel()
        floats[at + _k.FF_POS : at + _k.FF_POS + 3] = rotation @ frame.placement.translation
    floats.flags.writeable = False
    ints.flags.writeable = False
    return TreeArrays(floats, ints, _k.workspace_size(n), n, frame_ids)


@dataclass(frozen=True)
class TreeDynamics:
    """The kernels called from Python: each method allocates its output and workspace.

    For hot loops call the kernels directly with one reused workspace
    (`arrays.workspace()`); this class is for tests, scripts and one-off evaluations.
    """

    arrays: TreeArrays

    @classmethod
    def from_pinocchio(cls, pin_model: pin.Model, frames: Sequence[int]) -> TreeDynamics:
        """`TreeDynamics(pack_tree(pin_model, frames))`."""
        return cls(pack_tree(pin_model, frames))

    @property
    def n(self) -> int:
        return self.arrays.n

    def _vector(self, value: ArrayLike, name: str) -> FloatArray:
        vec = np.asarray(value, dtype=float)
        if vec.shape != (self.n,):
            raise ShapeError(f"{name} must have shape ({self.n},), got {vec.shape}")
        if not np.all(np.isfinite(vec)):
            raise ShapeError(f"{name} must be finite, got {vec}")
        return np.ascontiguousarray(vec)

    def _slot(self, slot: int) -> int:
        count = len(self.arrays.frames)
        if not isinstance(slot, int | np.integer) or not 0 <= slot < count:
            raise ConfigError(f"slot must be an integer in [0, {count}), got {slot!r}")
        return int(slot)

    def mass_matrix(self, q: ArrayLike) -> FloatArray:
        """M(q), n × n, with the armature on the diagonal."""
        out = np.empty((self.n, self.n))
        a = self.arrays
        mass_matrix(a.floats, a.ints, a.workspace(), self._vector(q, "q"), out)
        return out

    def bias_forces(self, q: ArrayLike, dq: ArrayLike) -> FloatArray:
        """C(q, q̇) q̇ + G(q), shape (n,)."""
        out = np.empty(self.n)
        a = self.arrays
        bias_forces(
            a.floats, a.ints, a.workspace(), self._vector(q, "q"), self._vector(dq, "dq"), out
        )
        return out

    def gravity(self, q: ArrayLike) -> FloatArray:
        """G(q), shape (n,)."""
        out = np.empty(self.n)
        a = self.arrays
        gravity(a.floats, a.ints, a.workspace(), self._vector(q, "q"), out)
        return out

    def coriolis_matrix(self, q: ArrayLike, dq: ArrayLike) -> FloatArray:
        """C(q, q̇), n × n, Christoffel form (Ṁ − 2C skew-symmetric)."""
        out = np.empty((self.n, self.n))
        a = self.arrays
        coriolis_matrix(
            a.floats, a.ints, a.workspace(), self._vector(q, "q"), self._vector(dq, "dq"), out
        )
        return out

    def momentum_terms(
        self, q: ArrayLike, dq: ArrayLike
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """(M(q) q̇, C(q, q̇)ᵀ q̇, G(q)), each (n,), by the O(n) `momentum_terms`."""
        p, c, g = np.empty(self.n), np.empty(self.n), np.empty(self.n)
        a = self.arrays
        qv, dqv = self._vector(q, "q"), self._vector(dq, "dq")
        momentum_terms(a.floats, a.ints, a.workspace(), qv, dqv, p, c, g)
        return p, c, g

    def frame_jacobian(self, q: ArrayLike, slot: int = 0) -> FloatArray:
        """6 × n Jacobian of frame slot `slot`, rows (v; ω) in base axes."""
        out = np.empty((6, self.n))
        a = self.arrays
        frame_jacobian(a.floats, a.ints, a.workspace(), self._vector(q, "q"), self._slot(slot), out)
        return out

    def frame_placement(self, q: ArrayLike, slot: int = 0) -> FloatArray:
        """4 × 4 homogeneous transform of frame slot `slot` in the base frame."""
        out = np.empty((4, 4))
        a = self.arrays
        frame_placement(
            a.floats, a.ints, a.workspace(), self._vector(q, "q"), self._slot(slot), out
        )
        return out
