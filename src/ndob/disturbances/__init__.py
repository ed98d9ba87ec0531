"""Disturbance terms: each returns a joint torque that enters τ_d of eq. (1).

Every term implements the `Disturbance` contract:

- `torque(t, q, dq, plant) -> (n,)`: its contribution to τ_d at time t and state (q, q̇);
  `plant` is the plant's manipulator model (needed to map end-effector wrenches).
- `breakpoints(t_end) -> tuple[float, ...]`: the times in (0, t_end) where the term jumps,
  so that the integrator can land exactly on them.

Terms compose with `DisturbanceSum` (or `+`). Friction with memory and sticking (LuGre,
Dahl, Karnopp) and the sigmoid friction of identified models are in `docs/friction.md`; collisions (`Collision`) in its module.
"""

from ndob.disturbances.base import Disturbance, DisturbanceSum, NoDisturbance
from ndob.disturbances.collision import Collision
from ndob.disturbances.friction import (
    DahlFriction,
    KarnoppFriction,
    LuGreFriction,
    StribeckFriction,
)
from ndob.disturbances.sigmoid import SigmoidFriction
from ndob.disturbances.torques import ConstantTorque, RampTorque, SinusoidalTorque, StepTorque
from ndob.disturbances.wrench import EndEffectorWrench

__all__ = [
    "Collision",
    "ConstantTorque",
    "DahlFriction",
    "Disturbance",
    "DisturbanceSum",
    "EndEffectorWrench",
    "KarnoppFriction",
    "LuGreFriction",
    "NoDisturbance",
    "RampTorque",
    "SigmoidFriction",
    "SinusoidalTorque",
    "StepTorque",
    "StribeckFriction",
]
