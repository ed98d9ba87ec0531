"""Reference trajectories q_d(t) with q̇_d(t) and q̈_d(t), one entry per joint.

Every reference implements:

- `evaluate(t) -> ReferenceSample` with `position`, `velocity`, `acceleration` (n,);
- `breakpoints(t_end) -> tuple[float, ...]`: the times in (0, t_end) where q_d, q̇_d or q̈_d
  jump, which the simulator lands on exactly;
- `n_joints`.

All signals are right-continuous at their discontinuities. Between the edges of a square
wave or a step, q̇_d = q̈_d = 0 (NOTES.md §6).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ndob import fields as F
from ndob import reference_kernels as _k
from ndob._validate import as_vector, numeric_array, real, require_positive
from ndob.contracts import Packed, Reference, ReferenceKernels
from ndob.contracts import ReferenceSample as ReferenceSample  # defined with the contract
from ndob.errors import ConfigError, ShapeError
from ndob.kinds import BuildContext, Kind


def _frozen(value: ArrayLike, n: int, name: str) -> tuple[float, ...]:
    return tuple(float(x) for x in as_vector(value, n, name))


def _normalise(ref: object, names: tuple[str, ...], what: str) -> None:
    """Each per-joint field as a finite tuple; the first sets n, scalars broadcast to it."""
    first = numeric_array(getattr(ref, names[0]), f"{what} {names[0]}")
    if first.ndim > 1 or first.size == 0:
        raise ShapeError(
            f"{what} {names[0]} must be a number or a flat list of numbers, got shape {first.shape}"
        )
    n = first.size
    for name in names:
        object.__setattr__(ref, name, _frozen(getattr(ref, name), n, f"{what} {name}"))


def _positive(values: tuple[float, ...], name: str) -> None:
    if min(values) <= 0:
        raise ConfigError(f"{name} must be positive, got {list(values)}")


@dataclass(frozen=True)
class SquareWave(Reference):
    """q_d = offset + amplitude for the first half of each period, offset − amplitude after.

    Per joint: `amplitude` (rad or m), `period` (s), `offset`. Edges at multiples of
    period/2.
    """

    amplitude: tuple[float, ...]
    period: tuple[float, ...]
    offset: tuple[float, ...]

    def __post_init__(self) -> None:
        _normalise(self, ("amplitude", "period", "offset"), "square wave")
        _positive(self.period, "square-wave period")

    @classmethod
    def create(cls, amplitude: ArrayLike, period: ArrayLike, offset: ArrayLike = 0.0) -> SquareWave:
        return cls(amplitude, period, offset)  # type: ignore[arg-type]

    @property
    def n_joints(self) -> int:
        return len(self.amplitude)

    kernels = ReferenceKernels(_k.square)

    def pack(self) -> Packed:
        return Packed(np.concatenate((self.amplitude, self.period, self.offset)))

    def breakpoints(self, t_end: float) -> tuple[float, ...]:
        edges: set[float] = set()
        for p in self.period:
            k = 1
            while k * p / 2 < t_end:
                edges.add(round(k * p / 2, 12))
                k += 1
        return tuple(sorted(edges))


@dataclass(frozen=True)
class Step(Reference):
    """q_d = initial for t < time, final for t ≥ time (per joint)."""

    initial: tuple[float, ...]
    final: tuple[float, ...]
    time: tuple[float, ...]

    def __post_init__(self) -> None:
        _normalise(self, ("final", "initial", "time"), "step reference")

    @classmethod
    def create(cls, initial: ArrayLike, final: ArrayLike, time: ArrayLike) -> Step:
        return cls(initial, final, time)  # type: ignore[arg-type]

    @property
    def n_joints(self) -> int:
        return len(self.final)

    kernels = ReferenceKernels(_k.step)

    def pack(self) -> Packed:
        return Packed(np.concatenate((self.initial, self.final, self.time)))

    def breakpoints(self, t_end: float) -> tuple[float, ...]:
        return tuple(sorted({t for t in self.time if 0.0 < t < t_end}))


@dataclass(frozen=True)
class Sinusoid(Reference):
    """q_d = offset + amplitude · sin(2π frequency t + phase) (per joint, frequency in Hz)."""

    amplitude: tuple[float, ...]
    frequency: tuple[float, ...]
    phase: tuple[float, ...]
    offset: tuple[float, ...]

    def __post_init__(self) -> None:
        _normalise(self, ("amplitude", "frequency", "phase", "offset"), "sinusoid reference")

    @classmethod
    def create(
        cls,
        amplitude: ArrayLike,
        frequency: ArrayLike,
        phase: ArrayLike = 0.0,
        offset: ArrayLike = 0.0,
    ) -> Sinusoid:
        return cls(amplitude, frequency, phase, offset)  # type: ignore[arg-type]

    @property
    def n_joints(self) -> int:
        return len(self.amplitude)

    kernels = ReferenceKernels(_k.sinusoid)

    def pack(self) -> Packed:
        return Packed(np.concatenate((self.amplitude, self.frequency, self.phase, self.offset)))

    def breakpoints(self, t_end: float) -> tuple[float, ...]:
        return ()


@dataclass(frozen=True)
class Quintic(Reference):
    """Point-to-point move from `start` to `goal` over [t_start, t_start + duration].

    The quintic s(τ) = 10τ³ − 15τ⁴ + 6τ⁵, τ = (t − t_start)/duration, has zero velocity and
    acceleration at both ends; q_d is held at `start` before and at `goal` after the move.
    q̈_d is continuous, so the move adds no breakpoints beyond its two ends.
    """

    start: tuple[float, ...]
    goal: tuple[float, ...]
    t_start: float
    duration: float

    def __post_init__(self) -> None:
        _normalise(self, ("goal", "start"), "quintic reference")
        object.__setattr__(self, "t_start", real(self.t_start, "quintic t_start"))
        object.__setattr__(self, "duration", require_positive(self.duration, "quintic duration"))

    @classmethod
    def create(
        cls, start: ArrayLike, goal: ArrayLike, t_start: float = 0.0, duration: float = 1.0
    ) -> Quintic:
        return cls(start, goal, t_start, duration)  # type: ignore[arg-type]

    @property
    def n_joints(self) -> int:
        return len(self.goal)

    kernels = ReferenceKernels(_k.quintic)

    def pack(self) -> Packed:
        return Packed(np.concatenate((self.start, self.goal, (self.t_start, self.duration))))

    def breakpoints(self, t_end: float) -> tuple[float, ...]:
        return tuple(t for t in (self.t_start, self.t_start + self.duration) if 0.0 < t < t_end)


@dataclass(frozen=True)
class Fourier(Reference):
    """A finite Fourier series per joint, the excitation trajectory of identification.

    With ω_f = 2π `base_frequency` and N harmonics (Swevers, Ganseman, Tükel, De Schutter,
    Van Brussel, "Optimal robot excitation and identification", IEEE T-RA 13(5), 1997):

        q_d,j = offset_j + Σ_l (a_jl sin(l ω_f t) − b_jl cos(l ω_f t)) / (l ω_f),
        q̇_d,j = Σ_l a_jl cos(l ω_f t) + b_jl sin(l ω_f t),

    periodic with period 1 / base_frequency, smooth (no breakpoints). `a` and `b` are
    (n, N): one row of N coefficients (rad/s) per joint.
    """

    base_frequency: float
    a: tuple[tuple[float, ...], ...]
    b: tuple[tuple[float, ...], ...]
    offset: tuple[float, ...]

    def __post_init__(self) -> None:
        what = "fourier reference"
        object.__setattr__(
            self, "base_frequency", require_positive(self.base_frequency, f"{what} base_frequency")
        )
        rows = {}
        for name in ("a", "b"):
            arr = numeric_array(getattr(self, name), f"{what} {name}")
            if arr.ndim == 1 and arr.size:
                arr = arr[:, None]  # one harmonic per joint
            if arr.ndim != 2 or 0 in arr.shape:
                raise ShapeError(
                    f"{what} {name} must be one list of N coefficients per joint (n × N), got "
                    f"shape {arr.shape}"
                )
            rows[name] = arr
        if rows["a"].shape != rows["b"].shape:
            raise ShapeError(
                f"{what}: a has shape {rows['a'].shape} but b has {rows['b'].shape}; give both "
                "as n lists of N coefficients"
            )
        for name, arr in rows.items():
            object.__setattr__(self, name, tuple(tuple(float(v) for v in row) for row in arr))
        n = rows["a"].shape[0]
        object.__setattr__(self, "offset", _frozen(self.offset, n, f"{what} offset"))

    @classmethod
    def create(
        cls, base_frequency: float, a: ArrayLike, b: ArrayLike, offset: ArrayLike = 0.0
    ) -> Fourier:
        return cls(base_frequency, a, b, offset)  # type: ignore[arg-type]

    @property
    def n_joints(self) -> int:
        return len(self.a)

    @property
    def harmonics(self) -> int:
        return len(self.a[0])

    @property
    def period(self) -> float:
        """1 / base_frequency, s."""
        return 1.0 / self.base_frequency

    kernels = ReferenceKernels(_k.fourier)

    def pack(self) -> Packed:
        omega = 2.0 * np.pi * self.base_frequency
        floats = np.concatenate(([omega], np.ravel(self.a), np.ravel(self.b), self.offset))
        return Packed(floats, np.array([self.harmonics]))

    def breakpoints(self, t_end: float) -> tuple[float, ...]:
        return ()


def _square(spec: Any, ctx: BuildContext) -> SquareWave:
    v = {k: ctx.per_joint(spec, k) for k in ("amplitude", "period", "offset")}
    return SquareWave.create(v["amplitude"], v["period"], v["offset"])


def _step(spec: Any, ctx: BuildContext) -> Step:
    v = {k: ctx.per_joint(spec, k) for k in ("initial", "final", "time")}
    return Step.create(v["initial"], v["final"], v["time"])


def _sinusoid(spec: Any, ctx: BuildContext) -> Sinusoid:
    v = {k: ctx.per_joint(spec, k) for k in ("amplitude", "frequency", "phase", "offset")}
    return Sinusoid.create(v["amplitude"], v["frequency"], v["phase"], v["offset"])


def _quintic(spec: Any, ctx: BuildContext) -> Quintic:
    start, goal = ctx.per_joint(spec, "start"), ctx.per_joint(spec, "goal")
    return Quintic.create(start, goal, spec["t_start"], spec["duration"])


def _fourier(spec: Any, ctx: BuildContext) -> Fourier:
    for key in ("a", "b"):
        if len(spec[key]) != ctx.n:
            raise ConfigError(
                f"{ctx.where}: '{key}' has {len(spec[key])} rows but the robot has {ctx.n} "
                "joints; give one list of N coefficients per joint"
            )
    return Fourier.create(
        spec["base_frequency"], spec["a"], spec["b"], ctx.per_joint(spec, "offset")
    )


SQUARE = Kind(
    role="reference",
    name="square",
    cls=SquareWave,
    fields={
        "amplitude": F.vector(),
        "period": F.vector(low=0.0, strict=True),
        "offset": F.vector(0.0),
    },
    build=_square,
    example=lambda model: SquareWave.create([0.1] * model.n_joints, 0.04),
    summary="offset ± amplitude, + for the first half of each period (the paper's references)",
)
STEP = Kind(
    role="reference",
    name="step",
    cls=Step,
    fields={"initial": F.vector(0.0), "final": F.vector(), "time": F.vector()},
    build=_step,
    example=lambda model: Step.create([0.0] * model.n_joints, [0.1] * model.n_joints, 0.01),
    summary="initial before `time`, final after (per joint)",
)
SINUSOID = Kind(
    role="reference",
    name="sinusoid",
    cls=Sinusoid,
    fields={
        "amplitude": F.vector(),
        "frequency": F.vector(low=0.0),
        "phase": F.vector(0.0),
        "offset": F.vector(0.0),
    },
    build=_sinusoid,
    example=lambda model: Sinusoid.create([0.1] * model.n_joints, 2.0, 0.3, 0.05),
    summary="offset + amplitude sin(2π frequency t + phase), with its derivatives",
)
QUINTIC = Kind(
    role="reference",
    name="quintic",
    cls=Quintic,
    fields={
        "start": F.vector(),
        "goal": F.vector(),
        "t_start": F.real(0.0),
        "duration": F.positive(),
    },
    build=_quintic,
    example=lambda model: Quintic.create([0.0] * model.n_joints, [0.2] * model.n_joints, 0.0, 0.03),
    summary="a rest-to-rest quintic move from start to goal",
)
FOURIER = Kind(
    role="reference",
    name="fourier",
    cls=Fourier,
    fields={
        "base_frequency": F.positive(),
        "a": F.vectors(),
        "b": F.vectors(),
        "offset": F.vector(0.0),
    },
    build=_fourier,
    example=lambda model: Fourier.create(
        0.5, [[0.2, -0.1]] * model.n_joints, [[0.05, 0.1]] * model.n_joints
    ),
    summary="a finite Fourier series (base frequency, harmonics a, b): excitation for identification",
)
