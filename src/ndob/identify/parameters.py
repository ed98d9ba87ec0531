"""The standard parameters of an identification: their order, names, prior and scales.

For a robot of n joints the standard parameter vector θ (length 14 n) is

    θ = [π_1, …, π_n, a_1…a_n, F_v,1…F_v,n, F_c,1…F_c,n, o_1…o_n]

- π_i, the 10 inertial parameters of the body carried by joint i, in Pinocchio's order
  (`pinocchio.Inertia.toDynamicParameters`): m, m c_x, m c_y, m c_z, I_xx, I_xy, I_yy,
  I_xz, I_yz, I_zz, with c the centre of mass and I the rotational inertia **about the
  joint frame's origin**, both in the joint frame (kg, kg·m, kg·m²);
- a_j the armature (rotor inertia reflected to the joint, kg·m², added to M_jj);
- F_v,j viscous friction (N·m·s/rad), F_c,j Coulomb friction (N·m), o_j a constant torque
  offset (N·m, e.g. a torque sensor's bias).

The **pseudo-inertia** of body i (Wensing, Kim, Slotine, RA-L 2017, eq. 7) is

    J_i = [[Σ_i, h_i], [h_iᵀ, m_i]],   Σ_i = ½ tr(I_i) 1₃ − I_i,   h_i = m_i c_i,

the second moment of the body's mass distribution; π_i is physically consistent (some
non-negative density produces it) exactly when J_i ⪰ 0 (their Theorem 1).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]
IntArray = NDArray[np.intp]

#: Pinocchio's order of a body's 10 inertial parameters (`Inertia.toDynamicParameters`).
INERTIAL = ("m", "mcx", "mcy", "mcz", "Ixx", "Ixy", "Iyy", "Ixz", "Iyz", "Izz")
#: The per-joint groups after the inertial block, in θ's order.
JOINT_GROUPS = ("armature", "viscous", "coulomb", "offset")
#: Units of each parameter kind, for tables and reports.
UNITS = {
    "m": "kg",
    "mcx": "kg·m",
    "mcy": "kg·m",
    "mcz": "kg·m",
    **dict.fromkeys(("Ixx", "Ixy", "Iyy", "Ixz", "Iyz", "Izz"), "kg·m²"),
    "armature": "kg·m²",
    "viscous": "N·m·s/rad",
    "coulomb": "N·m",
    "offset": "N·m",
}


@dataclass(frozen=True)
class Layout:
    """Names of the standard parameters of a robot: `link_names[i]` is the body of joint i."""

    link_names: tuple[str, ...]
    joint_names: tuple[str, ...]

    @property
    def n_joints(self) -> int:
        return len(self.joint_names)

    @property
    def n_inertial(self) -> int:
        return 10 * self.n_joints

    @property
    def size(self) -> int:
        return 14 * self.n_joints

    @cached_property
    def names(self) -> tuple[str, ...]:
        """`link.m`, `link.mcx`, …, then `armature.joint`, `viscous.joint`, …"""
        inertial = [f"{link}.{p}" for link in self.link_names for p in INERTIAL]
        joint = [f"{g}.{j}" for g in JOINT_GROUPS for j in self.joint_names]
        return (*inertial, *joint)

    @cached_property
    def units(self) -> tuple[str, ...]:
        kinds = [
            name.rsplit(".", 1)[1] if i < self.n_inertial else name.split(".", 1)[0]
            for i, name in enumerate(self.names)
        ]
        return tuple(UNITS[k] for k in kinds)

    def group(self, name: str) -> slice:
        """The slice of θ holding one per-joint group (`JOINT_GROUPS`)."""
        k = JOINT_GROUPS.index(name)
        start = self.n_inertial + k * self.n_joints
        return slice(start, start + self.n_joints)

    def body(self, i: int) -> slice:
        """The slice of θ holding body i's 10 inertial parameters (0-based)."""
        return slice(10 * i, 10 * i + 10)

    def joint_of(self, index: int) -> int:
        """The 0-based joint (for a per-joint parameter) or body (inertial) of θ[index]."""
        if index < self.n_inertial:
            return index // 10
        return (index - self.n_inertial) % self.n_joints


def layout_of(pin_model: pin.Model) -> Layout:
    """The layout of a Pinocchio model: each joint's body named by its first BODY frame."""
    links = []
    for jid in range(1, pin_model.njoints):
        name = next(
            (
                f.name
                for f in pin_model.frames
                if f.type == pin.FrameType.BODY and f.parentJoint == jid
            ),
            f"link_{pin_model.names[jid]}",
        )
        links.append(name)
    joints = tuple(pin_model.names[j] for j in range(1, pin_model.njoints))
    return Layout(tuple(links), joints)


def prior_vector(pin_model: pin.Model) -> FloatArray:
    """θ of the model as described: its inertias and armature; no friction, no offset."""
    n = pin_model.nv
    inertial = [pin_model.inertias[j].toDynamicParameters() for j in range(1, pin_model.njoints)]
    return np.concatenate([*inertial, np.asarray(pin_model.armature, float), np.zeros(3 * n)])


def pseudo_inertia(pi: FloatArray) -> FloatArray:
    """J (4 × 4) of one body's 10 parameters (module docs)."""
    m, hx, hy, hz, ixx, ixy, iyy, ixz, iyz, izz = (float(v) for v in pi)
    inertia = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
    sigma = 0.5 * np.trace(inertia) * np.eye(3) - inertia
    out = np.empty((4, 4))
    out[:3, :3] = sigma
    out[:3, 3] = out[3, :3] = (hx, hy, hz)
    out[3, 3] = m
    return out


def from_pseudo_inertia(j: FloatArray) -> FloatArray:
    """The 10 parameters of a pseudo-inertia J: m = J₃₃, h = J[:3, 3], I = tr(Σ) 1₃ − Σ."""
    sigma = 0.5 * (j[:3, :3] + j[:3, :3].T)
    inertia = np.trace(sigma) * np.eye(3) - sigma
    h = j[:3, 3]
    return np.array(
        [
            j[3, 3],
            h[0],
            h[1],
            h[2],
            inertia[0, 0],
            inertia[0, 1],
            inertia[1, 1],
            inertia[0, 2],
            inertia[1, 2],
            inertia[2, 2],
        ]
    )


def min_eigenvalues(theta: FloatArray, layout: Layout) -> FloatArray:
    """(n,) the smallest eigenvalue of each body's pseudo-inertia (≥ 0: consistent)."""
    return np.array(
        [
            np.linalg.eigvalsh(pseudo_inertia(theta[layout.body(i)]))[0]
            for i in range(layout.n_joints)
        ]
    )


def parameter_scales(
    prior: FloatArray,
    layout: Layout,
    torque: FloatArray,
    velocity: FloatArray,
    acceleration: FloatArray,
) -> FloatArray:
    """A typical size s_k of every standard parameter, for the prior's weighting.

    Body i: with m the prior's mass and ℓ² = tr(Σ)/m = tr(I)/(2m) the mean squared distance
    of its mass from the joint origin, s = m for the mass, m ℓ for the first moments and
    m ℓ² for the inertias. Joint j, from the log's RMS torque τ_j, velocity v_j and
    acceleration a_j: τ_j / a_j for the armature, τ_j / v_j viscous, τ_j Coulomb and
    offset. Zero or non-finite sizes are replaced by 1 (in the parameter's unit).
    """
    n = layout.n_joints
    scales = np.ones(layout.size)
    for i in range(n):
        pi = prior[layout.body(i)]
        mass = pi[0]
        length2 = (pi[4] + pi[6] + pi[9]) / (2.0 * mass) if mass > 0 else 0.0
        length = np.sqrt(max(length2, 0.0))
        scales[layout.body(i)] = [mass] + [mass * length] * 3 + [mass * length2] * 6
    with np.errstate(divide="ignore", invalid="ignore"):
        scales[layout.group("armature")] = torque / acceleration
        scales[layout.group("viscous")] = torque / velocity
    scales[layout.group("coulomb")] = torque
    scales[layout.group("offset")] = torque
    bad = ~(np.isfinite(scales) & (scales > 0))
    scales[bad] = 1.0
    return scales
