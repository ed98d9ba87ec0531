"""Command stages of a real robot: low-pass filter, torque-rate limit, delay, loss.

Each class transforms the torque commanded at one control instant in place; `stages_of`
(`ndob.sensing`) chains them in the order law → low-pass → rate limit → torque limit →
delay → loss, the order of libfranka's control loop (`ControlLoop::createControlCommand`
filters with `lowpassFilter`, then applies `limitRate`; docs/sensing.md). Every filter
starts at rest at the first command. Kernels in `ndob.sensing.kernels`; scenario kinds
(role "command") beside each class.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from ndob import fields as F
from ndob._validate import per_joint_values, real
from ndob.contracts import CommandKernels, CommandStage, Packed
from ndob.disturbances.base import per_joint
from ndob.errors import ConfigError
from ndob.kinds import Kind
from ndob.sensing import kernels as _k
from ndob.sensing.sensors import (
    MAX_DELAY,
    loss_threshold,
    probability,
    seed_of,
    whole,
)

DISCRETISATIONS = {"exact": 0, "backward_euler": 1}


@dataclass(frozen=True)
class CommandLowPass(CommandStage):
    """First-order low-pass of the commanded torque, cut-off `cutoff` f_c (Hz):

        τ_k = a τ_{k−1} + (1 − a) τ_cmd,k,

    `discretization` "exact": a = e^{−2π f_c T}, the pole of the exact discretisation of
    ẏ = 2π f_c (u − y), in the EMA form (the current command enters at once); its step
    response is 1 − a^{k − k_s + 1}. "backward_euler": 1 − a = 2π f_c T / (1 + 2π f_c T),
    libfranka's `lowpassFilter` (default cut-off 100 Hz, `kDefaultCutoffFrequency`).
    Starts at rest at the first command.
    """

    cutoff: float = 100.0
    discretization: str = "exact"

    kernels = CommandKernels(_k.command_low_pass)
    chain_rank: ClassVar[int] = 10

    def __post_init__(self) -> None:
        c = real(self.cutoff, "cutoff")
        if c <= 0:
            raise ConfigError(f"cutoff must be a positive frequency in Hz, got {self.cutoff!r}")
        object.__setattr__(self, "cutoff", c)
        if not isinstance(self.discretization, str) or self.discretization not in DISCRETISATIONS:
            raise ConfigError(
                f"discretization must be one of {', '.join(DISCRETISATIONS)}, got "
                f"{self.discretization!r}"
            )

    def pack(self, n: int) -> Packed:
        return Packed(
            np.array([self.cutoff]), np.array([DISCRETISATIONS[self.discretization]]), state=n + 1
        )


@dataclass(frozen=True)
class TorqueRateLimit(CommandStage):
    """|τ_k − τ_{k−1}| ≤ R T per joint: τ_k = τ_{k−1} + clip(τ_cmd,k − τ_{k−1}, −R T, R T),
    R = `rate` (N·m/s or N/s, one number or one per joint), as libfranka's `limitRate`
    against the last command (`kMaxTorqueRate` = 1000 N·m/s). Starts at the first command."""

    rate: Any = 1000.0

    kernels = CommandKernels(_k.torque_rate_limit)
    chain_rank: ClassVar[int] = 20

    def __post_init__(self) -> None:
        object.__setattr__(self, "rate", per_joint_values(self.rate, "rate", positive=True))

    def pack(self, n: int) -> Packed:
        return Packed(per_joint(self.rate, n, "rate"), state=n)


@dataclass(frozen=True)
class CommandDelay(CommandStage):
    """The torque applied over [t_k, t_{k+1}) is the one commanded at t_{k−d}: `samples` = d
    control periods (a ring buffer of d + 1 commands); before k = d, the first is held."""

    samples: int = 1

    kernels = CommandKernels(_k.command_delay)
    chain_rank: ClassVar[int] = 40

    def __post_init__(self) -> None:
        object.__setattr__(self, "samples", whole(self.samples, "samples", 0, MAX_DELAY))

    def pack(self, n: int) -> Packed:
        return Packed(ints=np.array([self.samples]), state=(self.samples + 1) * n + 1)


@dataclass(frozen=True)
class CommandLoss(CommandStage):
    """Each command packet is lost with `probability` p and the previous command is held.
    Draw ξ_k ~ N(0, 1) from `seed`, lost when ξ_k < Φ⁻¹(p); the first command arrives."""

    probability: float = 0.0
    seed: int = 2

    kernels = CommandKernels(_k.command_loss)
    chain_rank: ClassVar[int] = 50

    def __post_init__(self) -> None:
        object.__setattr__(self, "probability", probability(self.probability, "probability"))
        object.__setattr__(self, "seed", seed_of(self.seed))

    def pack(self, n: int) -> Packed:
        return Packed(np.array([loss_threshold(self.probability)]), state=n, randoms=1)


LOW_PASS = Kind(
    role="command",
    name="low_pass",
    cls=CommandLowPass,
    fields={"cutoff": F.positive(100.0), "discretization": F.choice("exact", *DISCRETISATIONS)},
    build=lambda spec, ctx: CommandLowPass(spec["cutoff"], spec["discretization"]),
    example=lambda model: CommandLowPass(100.0),
    summary="first-order low-pass of the command (cutoff Hz; exact or libfranka's backward Euler)",
)
RATE_LIMIT = Kind(
    role="command",
    name="rate_limit",
    cls=TorqueRateLimit,
    fields={"rate": F.vector(1000.0, low=0.0, strict=True)},
    build=lambda spec, ctx: TorqueRateLimit(tuple(ctx.per_joint(spec, "rate"))),
    example=lambda model: TorqueRateLimit(1000.0),
    summary="torque-rate limit, N·m/s per joint",
)
COMMAND_DELAY = Kind(
    role="command",
    name="delay",
    cls=CommandDelay,
    fields={"samples": F.integer(1, low=0, high=MAX_DELAY)},
    build=lambda spec, ctx: CommandDelay(spec["samples"]),
    example=lambda model: CommandDelay(2),
    summary="actuation delay of a whole number of control periods",
)
COMMAND_LOSS = Kind(
    role="command",
    name="loss",
    cls=CommandLoss,
    fields={
        "probability": F.Field(0.0, "real", low=0.0, high=1.0),
        "seed": F.integer(2, low=0, high=2**63 - 1),
    },
    build=lambda spec, ctx: CommandLoss(spec["probability"], spec["seed"]),
    example=lambda model: CommandLoss(0.3, 7),
    summary="command packets lost with a probability (the last one is held)",
)
