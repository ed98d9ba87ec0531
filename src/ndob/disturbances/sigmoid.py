"""Sigmoid joint friction, the form Gaz, Cognetti, Oliva, Robuffo Giordano and De Luca
identified for the Franka Emika Panda ("Dynamic identification of the Franka Emika Panda
robot with retrieval of feasible parameters using penalty-based optimization", IEEE RA-L
4(4), 2019, eq. 15), with an optional viscous term. For joint j, with v = q̇_j:

    τ_friction,j = φ₁ / (1 + exp(−φ₂ (v + φ₃))) − φ₁ / (1 + exp(−φ₂ φ₃)) + F_v v

φ₁ (N·m) is the span of the sigmoid, φ₂ (s/rad) its steepness and φ₃ (rad/s) its shift; the
second term makes τ_friction(0) = 0. Friction opposes motion, so its contribution to τ_d is
−τ_friction, as for `StribeckFriction`. It is smooth, so the plant's RK4 needs no special
step; `ndob.identify` fits it to a log.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ndob import fields as F
from ndob._validate import FloatArray, numeric_array
from ndob.contracts import Disturbance, DisturbanceKernels, Packed
from ndob.disturbances import kernels as _k
from ndob.disturbances.base import _Joints, per_joint
from ndob.errors import ConfigError, ShapeError
from ndob.kinds import BuildContext, Kind

_FIELDS = ("amplitude", "steepness", "shift", "viscous")


def _finite(value: ArrayLike, name: str, nonnegative: bool) -> tuple[float, ...]:
    try:
        arr = np.atleast_1d(numeric_array(value, f"sigmoid friction {name}"))
    except ShapeError as exc:
        raise ConfigError(str(exc)) from None
    bad = arr.ndim != 1 or arr.size == 0 or not np.all(np.isfinite(arr))
    if bad or (nonnegative and np.any(arr < 0)):
        sign = " non-negative" if nonnegative else ""
        raise ConfigError(
            f"sigmoid friction {name} must be a list of finite{sign} numbers, got {value!r}"
        )
    return tuple(float(x) for x in arr)


@dataclass(frozen=True)
class SigmoidFriction(Disturbance):
    """Per-joint sigmoid friction (module docs): amplitude φ₁, steepness φ₂, shift φ₃,
    viscous F_v, one entry per joint each (one entry broadcasts when packed)."""

    amplitude: tuple[float, ...]
    steepness: tuple[float, ...]
    shift: tuple[float, ...]
    viscous: tuple[float, ...] = (0.0,)

    def __post_init__(self) -> None:
        checked = {
            "amplitude": _finite(self.amplitude, "amplitude", True),
            "steepness": _finite(self.steepness, "steepness", True),
            "shift": _finite(self.shift, "shift", False),
            "viscous": _finite(self.viscous, "viscous", True),
        }
        lengths = {len(v) for v in checked.values()} - {1}
        if len(lengths) > 1:
            raise ConfigError(
                "sigmoid friction amplitude, steepness, shift and viscous must have one entry "
                f"per joint (or one for all), got lengths {[len(v) for v in checked.values()]}"
            )
        for k, v in checked.items():
            object.__setattr__(self, k, v)

    @property
    def n_joints(self) -> int:
        return max(len(getattr(self, k)) for k in _FIELDS)

    kernels = DisturbanceKernels(output="torque", evaluate=_k.sigmoid_friction)

    def pack(self, n: int, slot: int = 0) -> Packed:
        """(φ₁, φ₂, φ₃, F_v), each broadcast to n joints."""
        arrays = [per_joint(getattr(self, k), n, f"sigmoid friction {k}") for k in _FIELDS]
        return Packed(np.concatenate(arrays))

    def friction_torque(self, dq: ArrayLike) -> FloatArray:
        """τ_friction (the torque friction *opposes* motion with) at joint velocities q̇."""
        v = np.atleast_1d(np.asarray(dq, dtype=float))
        return -self.torque(0.0, np.zeros_like(v), v, _Joints(v.size))


def _build(spec: Any, ctx: BuildContext) -> SigmoidFriction:
    values = {k: tuple(ctx.per_joint(spec, k)) for k in _FIELDS}
    return SigmoidFriction(**values)


def _example(model: Any) -> SigmoidFriction:
    n = model.n_joints
    return SigmoidFriction((0.5,) * n, (20.0,) * n, (0.02,) * n, (0.1,) * n)


def _neutral(model: Any) -> SigmoidFriction:
    n = model.n_joints
    return SigmoidFriction((0.0,) * n, (0.0,) * n, (0.0,) * n, (0.0,) * n)


SIGMOID = Kind(
    role="disturbance",
    name="sigmoid_friction",
    cls=SigmoidFriction,
    fields={
        "amplitude": F.vector(low=0.0),
        "steepness": F.vector(low=0.0),
        "shift": F.vector(),
        "viscous": F.vector(0.0, low=0.0),
    },
    build=_build,
    example=_example,
    neutral=_neutral,
    summary=(
        "sigmoid joint friction φ₁/(1+e^(−φ₂(q̇+φ₃))) − φ₁/(1+e^(−φ₂φ₃)) + F_v q̇ "
        "(Gaz et al. 2019, the Panda's identified form)"
    ),
)
