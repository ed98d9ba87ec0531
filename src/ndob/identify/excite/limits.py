"""Joint limits of an excitation: what the robot allows, and the part of it a design uses.

Position and velocity limits come from the robot file (URDF `<limit lower upper
velocity>`, read by Pinocchio) unless given; a URDF has no acceleration limits, so those are
always given. A limit the file leaves unset (Pinocchio's ±1.8e308 or ±inf, or a velocity
of 0) is refused with the key to set.

`margin` (0 ≤ margin < 1) keeps every limit at a distance: the design uses (1 − margin)
of each velocity and acceleration limit, and the position range shrunk about its middle
to (1 − margin) of its width.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from ndob._validate import FloatArray
from ndob.errors import ConfigError

#: Above this magnitude a limit in a robot file means "no limit" (Pinocchio writes ±1.8e308).
UNSET = 1e100


def _vector(value: ArrayLike, n: int, key: str) -> FloatArray:
    if isinstance(value, str | bytes | bool):
        raise ConfigError(f"'{key}' must be a number or one number per joint, got {value!r:.80}")
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise ConfigError(
            f"'{key}' must be a number or one number per joint, got {value!r:.80}"
        ) from None
    if arr.ndim == 0:
        arr = np.full(n, float(arr))
    if arr.shape != (n,):
        raise ConfigError(f"'{key}' must have one value per joint ({n}), got shape {arr.shape}")
    if not np.all(np.abs(arr) < UNSET):
        raise ConfigError(f"'{key}' must be finite and below {UNSET:g}, got {arr.tolist()}")
    return arr


def _declared(values: FloatArray, names: tuple[str, ...], key: str, what: str) -> None:
    bad = [names[j] for j in range(values.size) if not abs(values[j]) < UNSET]
    if bad:
        raise ConfigError(f"the robot file declares no {what} for joint {bad[0]!r}; give '{key}'")


@dataclass(frozen=True)
class Limits:
    """Per-joint limits (n each) with where they came from, and the margin kept from them."""

    lower: FloatArray
    upper: FloatArray
    velocity: FloatArray
    acceleration: FloatArray
    margin: float
    sources: dict[str, str]

    @property
    def usable_lower(self) -> FloatArray:
        middle, half = (self.lower + self.upper) / 2, (self.upper - self.lower) / 2
        return middle - (1.0 - self.margin) * half

    @property
    def usable_upper(self) -> FloatArray:
        middle, half = (self.lower + self.upper) / 2, (self.upper - self.lower) / 2
        return middle + (1.0 - self.margin) * half

    @property
    def usable_velocity(self) -> FloatArray:
        return (1.0 - self.margin) * self.velocity

    @property
    def usable_acceleration(self) -> FloatArray:
        return (1.0 - self.margin) * self.acceleration


def joint_limits(
    model: object,
    acceleration: ArrayLike,
    margin: float,
    position: tuple[ArrayLike, ArrayLike] | None = None,
    velocity: ArrayLike | None = None,
) -> Limits:
    """The `Limits` of `model` (a `PinocchioModel`): the file's where not given (module docs)."""
    from ndob.identify.excite.regressor import pinocchio_of

    pm = pinocchio_of(model)
    n = int(pm.nv)
    names = tuple(pm.names[j] for j in range(1, pm.njoints))
    if isinstance(margin, bool) or not isinstance(margin, int | float):
        raise ConfigError(f"'margin' must be a number in [0, 1), got {margin!r:.80}")
    if not 0.0 <= float(margin) < 1.0:
        raise ConfigError(f"'margin' must be in [0, 1), got {margin!r}")
    sources = {}
    if position is None:
        idx = [pm.joints[j].idx_q for j in range(1, pm.njoints)]
        lower = np.array(pm.lowerPositionLimit, dtype=float)[idx]
        upper = np.array(pm.upperPositionLimit, dtype=float)[idx]
        if any(pm.joints[j].nq != 1 for j in range(1, pm.njoints)):
            lower, upper = np.full(n, -np.inf), np.full(n, np.inf)  # unbounded joints
        _declared(lower, names, "position_limits", "lower position limit")
        _declared(upper, names, "position_limits", "upper position limit")
        sources["position"] = "the robot file"
    else:
        if not isinstance(position, tuple | list) or len(position) != 2:
            raise ConfigError("'position_limits' must be (lower, upper), one value per joint each")
        lower = _vector(position[0], n, "position_limits lower")
        upper = _vector(position[1], n, "position_limits upper")
        sources["position"] = "given"
    bad = np.flatnonzero(~(upper > lower))
    if bad.size:
        j = int(bad[0])
        raise ConfigError(
            f"position_limits: joint {names[j]!r} has lower {lower[j]:g} ≥ upper {upper[j]:g}"
        )
    if velocity is None:
        speed = np.array(pm.velocityLimit, dtype=float)
        _declared(np.where(speed > 0, speed, np.inf), names, "velocity_limits", "velocity limit")
        sources["velocity"] = "the robot file"
    else:
        speed = _vector(velocity, n, "velocity_limits")
        sources["velocity"] = "given"
    accel = _vector(acceleration, n, "acceleration_limits")
    sources["acceleration"] = "given"
    for key, values in (("velocity_limits", speed), ("acceleration_limits", accel)):
        if not np.all(values > 0):
            raise ConfigError(f"'{key}' must be positive, got {values.tolist()}")
    return Limits(lower, upper, speed, accel, float(margin), sources)
