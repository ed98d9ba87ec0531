"""The identified model as a robot: a `PinocchioModel`, and a URDF of it.

`identified_model(model, theta, layout)` copies the prior's `pinocchio.Model`, replaces each
body's inertia by `pinocchio.Inertia.FromDynamicParameters(π_i)` and sets `model.armature`
to a, so every path of ndob (simulate, replay, online, compiled) runs it unchanged.

`urdf_text(model)` writes a URDF of a `PinocchioModel` from the model itself (not from the
file it came from), so a body that absorbed fixed or locked links (the Panda's hand and
fingers on link 7) is written as the one body the dynamics see:

- one `<link>` per joint body, named as in the prior (its first BODY frame), with its
  `<inertial>`: mass, centre of mass (`origin xyz`) and the rotational inertia about the
  centre of mass in the body frame;
- one `<joint>` per joint: its placement in the parent body (`origin xyz rpy`, roll-pitch-
  yaw by `pinocchio.rpy.matrixToRpy`), type (`revolute`, `continuous` or `prismatic`) and
  axis, `<limit>` from the model's position, velocity and effort limits, and `<dynamics
  damping friction>` when given (a viscous and a Coulomb coefficient per joint: what
  `PinocchioModel.declared_friction` and the `declared_friction` disturbance kind read);
- the tool frame as a massless link on a fixed joint, written last, so that `from_urdf`'s
  default tool frame (the last frame) is the tool.

What a URDF cannot hold (armature, a gravity other than (0, 0, −9.81)) goes to the friction
table (`ndob.identify.tables`); `load_identified` applies both. Meshes are not written: the
file describes the dynamics.
"""

from __future__ import annotations

from collections.abc import Sequence
from xml.sax.saxutils import quoteattr

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from ndob.errors import ModelError
from ndob.identify.parameters import FloatArray, Layout, layout_of
from ndob.models.pinocchio_model import PinocchioModel

_AXES = {"X": (1.0, 0.0, 0.0), "Y": (0.0, 1.0, 0.0), "Z": (0.0, 0.0, 1.0)}


def identified_model(
    model: PinocchioModel, theta: FloatArray, layout: Layout, name: str | None = None
) -> PinocchioModel:
    """The prior `model` with the bodies and armature of `theta` (module docs)."""
    pm = model.pin_model.copy()
    masses = np.asarray(theta)[: layout.n_inertial : 10]
    if not np.all(masses > 0):
        i = int(np.argmin(masses))
        raise ModelError(
            f"body {layout.link_names[i]!r} has mass {masses[i]!r}; a body of the identified "
            "model needs a positive mass (its centre of mass is m c / m)"
        )
    for i in range(layout.n_joints):
        pm.inertias[i + 1] = pin.Inertia.FromDynamicParameters(np.array(theta[layout.body(i)]))
    pm.armature = np.array(theta[layout.group("armature")], dtype=float)
    return PinocchioModel(pm, tool_frame=model.tool_frame, name=name or f"{model.name}_identified")


def _num(x: float) -> str:
    return repr(float(x))


def _vec(values: Sequence[float]) -> str:
    return " ".join(_num(v) for v in values)


def _joint_type(pm: pin.Model, jid: int) -> tuple[str, tuple[float, ...]]:
    joint = pm.joints[jid]
    short = joint.shortname()
    for prefix, kind in (
        ("JointModelRUB", "continuous"),
        ("JointModelR", "revolute"),
        ("JointModelP", "prismatic"),
    ):
        suffix = short[len(prefix) :]
        if short.startswith(prefix) and suffix in _AXES:
            return kind, _AXES[suffix]
    unaligned = {
        "JointModelRevoluteUnaligned": "revolute",
        "JointModelRevoluteUnboundedUnaligned": "continuous",
        "JointModelPrismaticUnaligned": "prismatic",
    }
    if short in unaligned:
        return unaligned[short], tuple(float(a) for a in joint.extract().axis)
    raise ModelError(f"joint {pm.names[jid]!r} is a {short}; the URDF writer takes 1-DOF joints")


def _inertial(inertia: pin.Inertia, indent: str) -> list[str]:
    i = inertia.inertia
    return [
        f"{indent}<inertial>",
        f'{indent}  <origin xyz="{_vec(inertia.lever)}" rpy="0 0 0"/>',
        f'{indent}  <mass value="{_num(inertia.mass)}"/>',
        f'{indent}  <inertia ixx="{_num(i[0, 0])}" ixy="{_num(i[0, 1])}" ixz="{_num(i[0, 2])}" '
        f'iyy="{_num(i[1, 1])}" iyz="{_num(i[1, 2])}" izz="{_num(i[2, 2])}"/>',
        f"{indent}</inertial>",
    ]


def _origin(placement: pin.SE3) -> str:
    rpy = pin.rpy.matrixToRpy(placement.rotation)
    return f'<origin xyz="{_vec(placement.translation)}" rpy="{_vec(rpy)}"/>'


def urdf_text(
    model: PinocchioModel,
    robot_name: str | None = None,
    viscous: ArrayLike | None = None,
    coulomb: ArrayLike | None = None,
) -> str:
    """The URDF of `model` (module docs); `viscous`, `coulomb`: `<dynamics>` per joint."""
    pm = model.pin_model
    layout = layout_of(pm)
    n = layout.n_joints
    per_joint = {}
    for given, what in ((viscous, "viscous"), (coulomb, "coulomb")):
        if given is not None:
            values = np.atleast_1d(np.asarray(given, dtype=float))
            if values.shape != (n,) or not np.all(np.isfinite(values)):
                raise ModelError(f"urdf_text: {what} needs {n} finite values, got {given!r}")
            per_joint[what] = values
    root = next(
        (f.name for f in pm.frames if f.type == pin.FrameType.BODY and f.parentJoint == 0),
        "base_link",
    )
    lines = ['<?xml version="1.0"?>', f"<robot name={quoteattr(robot_name or model.name)}>"]
    lines.append(f"  <link name={quoteattr(root)}/>")
    for jid in range(1, pm.njoints):
        link = layout.link_names[jid - 1]
        parent = root if pm.parents[jid] == 0 else layout.link_names[pm.parents[jid] - 1]
        kind, axis = _joint_type(pm, jid)
        lines += [
            f"  <link name={quoteattr(link)}>",
            *_inertial(pm.inertias[jid], "    "),
            "  </link>",
        ]
        lines.append(f"  <joint name={quoteattr(pm.names[jid])} type={quoteattr(kind)}>")
        lines += [
            f"    <parent link={quoteattr(parent)}/>",
            f"    <child link={quoteattr(link)}/>",
            f"    {_origin(pm.jointPlacements[jid])}",
            f'    <axis xyz="{_vec(axis)}"/>',
        ]
        iq, iv = pm.joints[jid].idx_q, pm.joints[jid].idx_v
        effort, velocity = float(pm.effortLimit[iv]), float(pm.velocityLimit[iv])
        limit = f'effort="{_num(effort)}" velocity="{_num(velocity)}"'
        if kind != "continuous":
            lower, upper = float(pm.lowerPositionLimit[iq]), float(pm.upperPositionLimit[iq])
            limit = f'lower="{_num(lower)}" upper="{_num(upper)}" ' + limit
        if all(np.isfinite([effort, velocity])):
            lines.append(f"    <limit {limit}/>")
        if per_joint:
            d = float(per_joint["viscous"][jid - 1]) if "viscous" in per_joint else 0.0
            f = float(per_joint["coulomb"][jid - 1]) if "coulomb" in per_joint else 0.0
            lines.append(f'    <dynamics damping="{_num(d)}" friction="{_num(f)}"/>')
        lines.append("  </joint>")
    tool = pm.frames[model.frame_id("tool")]
    if tool.name not in layout.link_names and tool.name != root:
        parent = root if tool.parentJoint == 0 else layout.link_names[tool.parentJoint - 1]
        lines += [
            f"  <link name={quoteattr(tool.name)}/>",
            f'  <joint name={quoteattr(tool.name + "_joint")} type="fixed">',
            f"    <parent link={quoteattr(parent)}/>",
            f"    <child link={quoteattr(tool.name)}/>",
            f"    {_origin(tool.placement)}",
            "  </joint>",
        ]
    lines.append("</robot>")
    return "\n".join(lines) + "\n"
