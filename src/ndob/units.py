"""The kind of a joint and the SI units of its position and generalised force.

At the bottom of the import graph, so that results, figures and reports can label a joint
without importing the robot models (`ndob.models` re-exports both names).
"""

from __future__ import annotations

from enum import Enum


class JointKind(str, Enum):
    """The kind of a one-degree-of-freedom joint."""

    REVOLUTE = "revolute"
    PRISMATIC = "prismatic"


def joint_units(kind: JointKind | str) -> tuple[str, str]:
    """(position unit, generalised-force unit) of a joint kind, for labels and reports:
    ("rad", "N·m") for a revolute joint, ("m", "N") for a prismatic one."""
    return ("rad", "N·m") if JointKind(kind) is JointKind.REVOLUTE else ("m", "N")
