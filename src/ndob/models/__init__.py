"""Robot models: the manipulator contract, the paper's SCARA and model checkers."""

from ndob.models.base import FloatArray, JointKind, Manipulator, joint_units
from ndob.models.checks import ModelCheck, check_model
from ndob.models.scara import Scara, ScaraConstants

__all__ = [
    "FloatArray",
    "JointKind",
    "Manipulator",
    "ModelCheck",
    "Scara",
    "ScaraConstants",
    "check_model",
    "joint_units",
]
