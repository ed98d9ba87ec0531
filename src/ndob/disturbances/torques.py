"""Joint-space torque disturbances: constant, step, ramp and sinusoidal (one entry per joint)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ndob import fields as F
from ndob._validate import finite_vector, real
from ndob.contracts import Disturbance, DisturbanceKernels, Packed
from ndob.disturbances import kernels as _k
from ndob.disturbances.base import per_joint
from ndob.errors import ConfigError
from ndob.kinds import Kind


def _same_length(name: str, **vectors: tuple[float, ...]) -> None:
    sizes = {len(v) for v in vectors.values()} - {1}
    if len(sizes) > 1:
        listed = ", ".join(f"{k} {len(v)}" for k, v in vectors.items())
        raise ConfigError(f"{name}: per-joint vectors must have equal lengths, got {listed}")


@dataclass(frozen=True)
class ConstantTorque(Disturbance):
    """τ_d contribution = value (N·m or N per joint)."""

    value: tuple[float, ...]

    def __post_init__(self) -> None:
        object.__setattr__(self, "value", finite_vector(self.value, "constant torque value"))

    kernels = DisturbanceKernels(output="torque", evaluate=_k.constant)

    def pack(self, n: int, slot: int = 0) -> Packed:
        return Packed(per_joint(self.value, n, "constant torque value"))


@dataclass(frozen=True)
class StepTorque(Disturbance):
    """τ_d contribution = before for t < time, after for t ≥ time."""

    time: float
    before: tuple[float, ...]
    after: tuple[float, ...]

    def __post_init__(self) -> None:
        object.__setattr__(self, "time", real(self.time, "step torque time"))
        object.__setattr__(self, "before", finite_vector(self.before, "step torque before"))
        object.__setattr__(self, "after", finite_vector(self.after, "step torque after"))
        _same_length("step torque", before=self.before, after=self.after)

    kernels = DisturbanceKernels(output="torque", evaluate=_k.step)

    def pack(self, n: int, slot: int = 0) -> Packed:
        before = per_joint(self.before, n, "step torque before")
        after = per_joint(self.after, n, "step torque after")
        return Packed(np.concatenate(([self.time], before, after)))

    def breakpoints(self, t_end: float) -> tuple[float, ...]:
        return (self.time,) if 0.0 < self.time < t_end else ()


@dataclass(frozen=True)
class RampTorque(Disturbance):
    """τ_d contribution = slope · (t − start) from `start` until `stop`, then held there
    (0 before `start`); slope in N·m/s (N/s) per joint."""

    start: float
    stop: float
    slope: tuple[float, ...]

    def __post_init__(self) -> None:
        object.__setattr__(self, "start", real(self.start, "ramp torque start"))
        object.__setattr__(self, "stop", real(self.stop, "ramp torque stop"))
        object.__setattr__(self, "slope", finite_vector(self.slope, "ramp torque slope"))
        if self.stop < self.start:
            raise ConfigError(
                f"ramp torque stop ({self.stop:g}) must not be before start ({self.start:g})"
            )

    kernels = DisturbanceKernels(output="torque", evaluate=_k.ramp)

    def pack(self, n: int, slot: int = 0) -> Packed:
        slope = per_joint(self.slope, n, "ramp torque slope")
        return Packed(np.concatenate(([self.start, self.stop], slope)))

    def breakpoints(self, t_end: float) -> tuple[float, ...]:
        return tuple(t for t in (self.start, self.stop) if 0.0 < t < t_end)


@dataclass(frozen=True)
class SinusoidalTorque(Disturbance):
    """τ_d contribution = offset + amplitude · sin(2π frequency t + phase)."""

    amplitude: tuple[float, ...]
    frequency: tuple[float, ...]
    phase: tuple[float, ...] = (0.0,)
    offset: tuple[float, ...] = (0.0,)

    def __post_init__(self) -> None:
        for name in ("amplitude", "frequency", "phase", "offset"):
            object.__setattr__(
                self, name, finite_vector(getattr(self, name), f"sinusoidal torque {name}")
            )
        _same_length(
            "sinusoidal torque",
            amplitude=self.amplitude,
            frequency=self.frequency,
            phase=self.phase,
            offset=self.offset,
        )

    kernels = DisturbanceKernels(output="torque", evaluate=_k.sinusoid)

    def pack(self, n: int, slot: int = 0) -> Packed:
        names = ("amplitude", "frequency", "phase", "offset")
        parts = [per_joint(getattr(self, k), n, f"sinusoidal torque {k}") for k in names]
        return Packed(np.concatenate(parts))


def _example(model: Any) -> Any:
    n = model.n_joints
    return SinusoidalTorque((0.3,) * n, (2.0,) * n, phase=(0.1,) * n, offset=(0.05,) * n)


CONSTANT = Kind(
    role="disturbance",
    name="constant",
    cls=ConstantTorque,
    fields={"value": F.vector()},
    build=lambda spec, ctx: ConstantTorque(tuple(ctx.per_joint(spec, "value"))),
    example=lambda model: ConstantTorque((0.5,) * model.n_joints),
    neutral=lambda model: ConstantTorque((0.0,) * model.n_joints),
    summary="a constant joint torque",
)
STEP = Kind(
    role="disturbance",
    name="step",
    cls=StepTorque,
    fields={"time": F.real(), "before": F.vector(), "after": F.vector()},
    build=lambda spec, ctx: StepTorque(
        float(spec["time"]),
        tuple(ctx.per_joint(spec, "before")),
        tuple(ctx.per_joint(spec, "after")),
    ),
    example=lambda model: StepTorque(0.01, (0.0,) * model.n_joints, (1.0,) * model.n_joints),
    neutral=lambda model: StepTorque(0.0, (0.0,) * model.n_joints, (0.0,) * model.n_joints),
    summary="a joint torque that jumps from `before` to `after` at `time`",
)
RAMP = Kind(
    role="disturbance",
    name="ramp",
    cls=RampTorque,
    fields={"start": F.real(0.0), "stop": F.real(), "slope": F.vector()},
    build=lambda spec, ctx: RampTorque(
        float(spec["start"]), float(spec["stop"]), tuple(ctx.per_joint(spec, "slope"))
    ),
    example=lambda model: RampTorque(0.01, 0.03, (20.0,) * model.n_joints),
    neutral=lambda model: RampTorque(0.0, 0.0, (0.0,) * model.n_joints),
    summary="a joint torque rising at `slope` from `start` to `stop`, then held",
)
SINUSOID = Kind(
    role="disturbance",
    name="sinusoid",
    cls=SinusoidalTorque,
    fields={
        "amplitude": F.vector(),
        "frequency": F.vector(low=0.0),
        "phase": F.vector(0.0),
        "offset": F.vector(0.0),
    },
    build=lambda spec, ctx: SinusoidalTorque(
        *(tuple(ctx.per_joint(spec, k)) for k in ("amplitude", "frequency", "phase", "offset"))
    ),
    example=_example,
    neutral=lambda model: SinusoidalTorque((0.0,) * model.n_joints, (0.0,) * model.n_joints),
    summary="offset + amplitude sin(2π frequency t + phase), per joint",
)
