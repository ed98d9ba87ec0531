"""Collisions: short wrenches at a frame of the plant, on a schedule of events.

Event k acts from its onset t_k for its duration D_k with the wrench w_k (force, moment)
in base axes at the origin of the plant's frame `frame` ("tool": its tool frame, or a link
frame of the model by name), mapped to joint torques by the plant's own Jacobian of that
frame:

    τ_d contribution = J_frame(q)ᵀ w_k   for t_k ≤ t < t_k + D_k,   0 outside every event.

The events are a piecewise-constant wrench schedule, so the term is evaluated by the
`wrench_schedule` kernel of `EndEffectorWrench` (one definition): `Collision` only turns
its events into that schedule (zero wrench between events) and gives the plant the
onsets and ends as breakpoints, so the integrator lands on them. It is the contact of a
*collision event* in the sense of Haddadin, De Luca and Albu-Schäffer, "Robot collisions:
a survey on detection, isolation, and identification", IEEE T-RO 33(6), 2017: a short,
unexpected external wrench somewhere on the structure; `ndob.analysis.collision` detects
it from an observer's τ̂_d.

Scenario kind `collision`:

    [[disturbance]]
    kind = "collision"
    times = [0.5, 1.2]             # onsets, s, increasing
    durations = [0.02]             # s, one per event or one for all
    wrenches = [[0.0, 0.0, -30.0]] # 3 (force) or 6 (force, moment) per event, or one for all
    frame = "tool"                 # or a frame of the plant's model
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ndob import fields as F
from ndob._validate import FloatArray, numeric_array, real
from ndob.contracts import Disturbance, DisturbanceKernels, Packed
from ndob.disturbances import kernels as _k
from ndob.disturbances.wrench import schedule_wrench
from ndob.errors import ConfigError, ShapeError
from ndob.kinds import BuildContext, Kind


def _sequence(value: object, name: str) -> tuple[Any, ...]:
    if isinstance(value, str | bytes) or not hasattr(value, "__len__"):
        raise ConfigError(f"collision {name} must be a list, got {value!r:.80}")
    return tuple(value)  # type: ignore[arg-type]


def _wrench(value: object) -> tuple[float, ...]:
    try:
        arr = numeric_array(value, "collision wrench")
    except ShapeError as exc:
        raise ConfigError(str(exc)) from None
    if arr.shape == (3,):
        arr = np.concatenate([arr, np.zeros(3)])
    if arr.shape != (6,) or not np.all(np.isfinite(arr)):
        raise ConfigError(
            f"each collision wrench must be 3 (force) or 6 (force, moment) finite numbers, "
            f"got {value!r:.80}"
        )
    return tuple(float(x) for x in arr)


@dataclass(frozen=True)
class Collision(Disturbance):
    """Collision events: wrench `wrenches[k]` at `frame` from `times[k]` for `durations[k]`
    seconds (module docs). `times` are the onsets, ≥ 0 and increasing; events must not
    overlap (t_k + D_k ≤ t_{k+1}). One duration or one wrench is used for every event; a
    3-vector is a pure force. No events (empty `times`) adds nothing."""

    times: tuple[float, ...]
    durations: tuple[float, ...]
    wrenches: tuple[tuple[float, ...], ...]
    frame: str = "tool"

    def __post_init__(self) -> None:
        times = tuple(real(t, "collision times") for t in _sequence(self.times, "times"))
        durations = tuple(
            real(d, "collision durations") for d in _sequence(self.durations, "durations")
        )
        wrenches = tuple(_wrench(w) for w in _sequence(self.wrenches, "wrenches"))
        m = len(times)
        if any(t < 0.0 for t in times) or any(
            b <= a for a, b in zip(times, times[1:], strict=False)
        ):
            raise ConfigError(f"collision times must be ≥ 0 and increase, got {list(times)}")
        for label, values in (("durations", durations), ("wrenches", wrenches)):
            if m and len(values) not in (1, m):
                raise ConfigError(
                    f"collision {label}: give one per event ({m}) or one for all, got {len(values)}"
                )
        if m and len(durations) == 1:
            durations = durations * m
        if m and len(wrenches) == 1:
            wrenches = wrenches * m
        if not m:
            durations, wrenches = (), ()
        if any(d <= 0.0 for d in durations):
            raise ConfigError(f"collision durations must be > 0, got {list(durations)}")
        for k in range(m - 1):
            if times[k] + durations[k] > times[k + 1]:
                raise ConfigError(
                    f"collision events overlap: event {k} at {times[k]:g} s lasts "
                    f"{durations[k]:g} s, past the next onset {times[k + 1]:g} s (shorten its "
                    "durations or space the times)"
                )
        if not isinstance(self.frame, str) or not self.frame:
            raise ConfigError(f"collision frame must be a frame name, got {self.frame!r}")
        object.__setattr__(self, "times", times)
        object.__setattr__(self, "durations", durations)
        object.__setattr__(self, "wrenches", wrenches)

    kernels = DisturbanceKernels(output="wrench", evaluate=_k.wrench_schedule)

    @property
    def onsets(self) -> tuple[float, ...]:
        """t_k, s."""
        return self.times

    @property
    def ends(self) -> tuple[float, ...]:
        """t_k + D_k, s."""
        return tuple(t + d for t, d in zip(self.times, self.durations, strict=True))

    def frame_name(self) -> str:
        return self.frame

    def schedule(self) -> tuple[tuple[float, ...], tuple[tuple[float, ...], ...]]:
        """The events as `EndEffectorWrench`'s (times, wrenches): from 0, each wrench from its
        onset, zero from its end (unless the next event starts there)."""
        zero = (0.0,) * 6
        times: list[float] = [0.0]
        rows: list[tuple[float, ...]] = [zero]
        for onset, end, w in zip(self.times, self.ends, self.wrenches, strict=True):
            if onset == times[-1]:
                rows[-1] = w
            else:
                times.append(onset)
                rows.append(w)
            times.append(end)
            rows.append(zero)
        return tuple(times), tuple(rows)

    def pack(self, n: int, slot: int = 0) -> Packed:
        """The schedule as `EndEffectorWrench.pack`: (times, wrenches row-major); i = (frame
        slot, number of times)."""
        times, rows = self.schedule()
        return Packed(np.concatenate((times, np.ravel(rows))), np.array([slot, len(times)]))

    def wrench(self, t: float) -> FloatArray:
        """w(t), right-continuous at the onsets and ends."""
        return schedule_wrench(self, t)

    def breakpoints(self, t_end: float) -> tuple[float, ...]:
        times = sorted({*self.times, *self.ends})
        return tuple(t for t in times if 0.0 < t < t_end)


def _build(spec: Any, ctx: BuildContext) -> Collision:
    return Collision(
        tuple(spec["times"]),
        tuple(spec["durations"]),
        tuple(tuple(w) for w in spec["wrenches"]),
        frame=spec["frame"],
    )


def _example(model: Any) -> Collision:
    wrenches = ((20.0, -5.0, 3.0), (0.0, 0.0, -10.0, 0.5, 0.0, 0.2), (1.0, 2.0, 3.0))
    return Collision((0.1, 0.4, 0.45), (0.02, 0.05, 0.3), wrenches)


def _neutral(model: Any) -> Collision:
    return Collision((), (), ())


COLLISION = Kind(
    role="disturbance",
    name="collision",
    cls=Collision,
    fields={
        "times": F.reals(),
        "durations": F.reals(),
        "wrenches": F.vectors(),
        "frame": F.text("tool"),
    },
    build=_build,
    example=_example,
    neutral=_neutral,
    summary="collision events: short wrenches at a frame of the plant (onsets, durations), by Jᵀ",
)
