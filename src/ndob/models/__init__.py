"""Robot models: the manipulator contract, the paper's SCARA and model checkers."""

from ndob.models.base import FloatArray, JointKind, Manipulator, joint_units
from ndob.models.checks import ModelCheck, check_model
from ndob.models.dh import DHRow, from_dh
from ndob.models.mismatch import scaled, with_payload
from ndob.models.pinocchio_model import DeclaredFriction, PinocchioModel, from_mjcf, from_urdf
from ndob.models.planar import PlanarArm, planar2r, planar_nr
from ndob.models.registry import RobotInfo, available, load
from ndob.models.scara import Scara, ScaraConstants

__all__ = [
    "DHRow",
    "DeclaredFriction",
    "FloatArray",
    "JointKind",
    "Manipulator",
    "ModelCheck",
    "PinocchioModel",
    "PlanarArm",
    "RobotInfo",
    "Scara",
    "ScaraConstants",
    "available",
    "check_model",
    "from_dh",
    "from_mjcf",
    "from_urdf",
    "joint_units",
    "load",
    "planar2r",
    "planar_nr",
    "scaled",
    "with_payload",
]
