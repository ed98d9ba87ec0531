"""Joint-space torque disturbances: constant, step and sinusoidal (one entry per joint)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ndob._validate import FloatArray
from ndob.models.base import Manipulator


def _vec(value: object) -> FloatArray:
    return np.atleast_1d(np.asarray(value, dtype=float))


@dataclass(frozen=True)
class ConstantTorque:
    """τ_d contribution = value (N·m or N per joint)."""

    value: tuple[float, ...]

    def torque(self, t: float, q: FloatArray, dq: FloatArray, plant: Manipulator) -> FloatArray:
        return _vec(self.value).copy()

    def breakpoints(self, t_end: float) -> tuple[float, ...]:
        return ()


@dataclass(frozen=True)
class StepTorque:
    """τ_d contribution = before for t < time, after for t ≥ time."""

    time: float
    before: tuple[float, ...]
    after: tuple[float, ...]

    def torque(self, t: float, q: FloatArray, dq: FloatArray, plant: Manipulator) -> FloatArray:
        return _vec(self.after if t >= self.time else self.before).copy()

    def breakpoints(self, t_end: float) -> tuple[float, ...]:
        return (self.time,) if 0.0 < self.time < t_end else ()


@dataclass(frozen=True)
class SinusoidalTorque:
    """τ_d contribution = offset + amplitude · sin(2π frequency t + phase)."""

    amplitude: tuple[float, ...]
    frequency: tuple[float, ...]
    phase: tuple[float, ...] = (0.0,)
    offset: tuple[float, ...] = (0.0,)

    def torque(self, t: float, q: FloatArray, dq: FloatArray, plant: Manipulator) -> FloatArray:
        arg = 2.0 * np.pi * _vec(self.frequency) * t + _vec(self.phase)
        return _vec(self.offset) + _vec(self.amplitude) * np.sin(arg)

    def breakpoints(self, t_end: float) -> tuple[float, ...]:
        return ()
