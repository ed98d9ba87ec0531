"""An end-effector wrench on a piecewise-constant time schedule, mapped through Jᵀ.

    τ_d contribution = J(q)ᵀ w(t),   w = (f_x, f_y, f_z, m_x, m_y, m_z) in the base frame

with J the 6×n geometric Jacobian of the plant's tool point (linear rows first). The
paper's payload (NOTES.md §6) is a weight: f_z = −10 N for 0 ≤ t < 7 s and −5 N after,
which with row 3 of (17) adds +W to τ_d3.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ndob import fields as F
from ndob._validate import FloatArray, numeric_array, real
from ndob.contracts import Disturbance, DisturbanceKernels, Packed
from ndob.disturbances import kernels as _k
from ndob.errors import ConfigError, ShapeError
from ndob.kinds import BuildContext, Kind


def _numbers(values: object, name: str) -> tuple[float, ...]:
    """A finite number, or a list of them, as a tuple (strings are refused, not iterated)."""
    if isinstance(values, str | bytes) or isinstance(values, bool):
        raise ConfigError(f"{name} must be a number or a list of numbers, got {values!r}")
    if isinstance(values, int | float):
        values = (values,)
    if not hasattr(values, "__iter__"):
        raise ConfigError(f"{name} must be a number or a list of numbers, got {values!r}")
    return tuple(real(v, name) for v in values)  # type: ignore[attr-defined]


@dataclass(frozen=True)
class EndEffectorWrench(Disturbance):
    """`wrenches[k]` acts from `times[k]` until `times[k+1]` (the last one until the end).

    `times` must start at 0 and increase. A 3-vector is a pure force (no moment). The
    wrench acts at the origin of the plant's frame `frame` ("tool": its tool frame), in base
    axes; the plant maps it to joint torques with its own Jacobian.
    """

    times: tuple[float, ...]
    wrenches: tuple[tuple[float, ...], ...]
    frame: str = "tool"

    def __post_init__(self) -> None:
        if isinstance(self.times, str) or not hasattr(self.times, "__len__"):
            raise ConfigError(
                f"wrench schedule times must be a list of numbers, got {self.times!r}"
            )
        times = tuple(real(t, "wrench schedule times") for t in self.times)
        if isinstance(self.wrenches, str) or not hasattr(self.wrenches, "__len__"):
            raise ConfigError(f"wrench schedule wrenches must be a list, got {self.wrenches!r}")
        if (
            not times
            or times[0] != 0.0
            or any(b <= a for a, b in zip(times, times[1:], strict=False))
        ):
            raise ConfigError(
                f"wrench schedule times must start at 0 and increase, got {list(times)}"
            )
        if len(self.wrenches) != len(times):
            raise ConfigError(
                f"wrench schedule has {len(times)} times but {len(self.wrenches)} wrenches"
            )
        rows = []
        for w in self.wrenches:
            try:
                arr = numeric_array(w, "wrench")
            except ShapeError as exc:
                raise ConfigError(str(exc)) from None
            if arr.shape == (3,):
                arr = np.concatenate([arr, np.zeros(3)])
            if arr.shape != (6,) or not np.all(np.isfinite(arr)):
                raise ConfigError(f"each wrench must be 3 (force) or 6 finite numbers, got {w!r}")
            rows.append(tuple(float(x) for x in arr))
        if not isinstance(self.frame, str) or not self.frame:
            raise ConfigError(f"wrench frame must be a frame name, got {self.frame!r}")
        object.__setattr__(self, "times", times)
        object.__setattr__(self, "wrenches", tuple(rows))

    @classmethod
    def payload(
        cls, weights: tuple[float, ...], switch_times: tuple[float, ...] = ()
    ) -> EndEffectorWrench:
        """A downward force (−z in the base frame) of `weights[k]` newtons from each switch.

        `EndEffectorWrench.payload((10.0, 5.0), (7.0,))` is the paper's payload.
        """
        weights = _numbers(weights, "payload weights")
        switch_times = _numbers(switch_times, "payload switch_times")
        if len(weights) != len(switch_times) + 1:
            raise ConfigError(
                f"payload needs one more weight than switch times, got {len(weights)} weights "
                f"and {len(switch_times)} switch_times"
            )
        if any(t <= 0 for t in switch_times) or any(
            b <= a for a, b in zip(switch_times, switch_times[1:], strict=False)
        ):
            raise ConfigError(
                f"payload switch_times must be positive and increasing, got {list(switch_times)}"
            )
        return cls(
            times=(0.0, *switch_times), wrenches=tuple((0.0, 0.0, -float(w)) for w in weights)
        )

    kernels = DisturbanceKernels(output="wrench", evaluate=_k.wrench_schedule)

    def frame_name(self) -> str:
        return self.frame

    def pack(self, n: int, slot: int = 0) -> Packed:
        """(times, wrenches row-major); i = (frame slot, number of times)."""
        floats = np.concatenate((self.times, np.ravel(self.wrenches)))
        return Packed(floats, np.array([slot, len(self.times)]))

    def wrench(self, t: float) -> FloatArray:
        """w(t), right-continuous at the switch times."""
        return schedule_wrench(self, t)

    def breakpoints(self, t_end: float) -> tuple[float, ...]:
        return tuple(t for t in self.times[1:] if t < t_end)


_NONE = np.zeros(0)


def _payload(spec: Any, ctx: BuildContext) -> EndEffectorWrench:
    return EndEffectorWrench.payload(tuple(spec["weights"]), tuple(spec["switch_times"]))


def _wrench(spec: Any, ctx: BuildContext) -> EndEffectorWrench:
    return EndEffectorWrench(
        tuple(spec["times"]), tuple(tuple(w) for w in spec["wrenches"]), frame=spec["frame"]
    )


def _example(model: Any) -> EndEffectorWrench:
    return EndEffectorWrench((0.0, 0.02), ((1.0, -2.0, -5.0), (0.5, 0.3, -2.0, 0.1, 0.0, 0.2)))


def _neutral(model: Any) -> EndEffectorWrench:
    return EndEffectorWrench((0.0,), ((0.0, 0.0, 0.0),))


PAYLOAD = Kind(
    role="disturbance",
    name="payload",
    cls=EndEffectorWrench,
    fields={"weights": F.reals(), "switch_times": F.reals([])},
    build=_payload,
    example=_example,
    neutral=_neutral,
    summary="a weight at the tool (−z force) that changes at the switch times, mapped by Jᵀ",
)
WRENCH = Kind(
    role="disturbance",
    name="wrench",
    cls=EndEffectorWrench,
    fields={"times": F.reals(), "wrenches": F.vectors(), "frame": F.text("tool")},
    build=_wrench,
    example=_example,
    neutral=_neutral,
    summary="a piecewise-constant wrench (force, moment) at a frame of the plant, mapped by Jᵀ",
)


def schedule_wrench(term: Any, t: float) -> FloatArray:
    """w(t) of a term whose `pack` is a wrench schedule (`EndEffectorWrench`, `Collision`),
    by its `wrench_schedule` kernel (the schedule packed once, kept on the term). A
    non-finite t is refused: the kernel's comparisons with NaN are all false, so it would
    return the first row (zeros for a collision) as if t were a time."""
    t = real(t, "t (time, s)")
    p = term.__dict__.get("_schedule")
    if p is None:
        p = term.__dict__["_schedule"] = term.pack(0)
    w = np.zeros(6)
    _k.wrench_schedule(p.floats, p.ints, np.zeros(1), float(t), _NONE, _NONE, _NONE, w)
    return w
