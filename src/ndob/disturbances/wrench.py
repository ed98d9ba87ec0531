"""An end-effector wrench on a piecewise-constant time schedule, mapped through Jᵀ.

    τ_d contribution = J(q)ᵀ w(t),   w = (f_x, f_y, f_z, m_x, m_y, m_z) in the base frame

with J the 6×n geometric Jacobian of the plant's tool point (linear rows first). The
paper's payload (NOTES.md §6) is a weight: f_z = −10 N for 0 ≤ t < 7 s and −5 N after,
which with row 3 of (17) adds +W to τ_d3.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ndob._validate import FloatArray
from ndob.errors import ConfigError
from ndob.models.base import Manipulator


@dataclass(frozen=True)
class EndEffectorWrench:
    """`wrenches[k]` acts from `times[k]` until `times[k+1]` (the last one until the end).

    `times` must start at 0 and increase. A 3-vector is a pure force (no moment).
    """

    times: tuple[float, ...]
    wrenches: tuple[tuple[float, ...], ...]

    def __post_init__(self) -> None:
        times = tuple(float(t) for t in self.times)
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
            arr = np.asarray(w, dtype=float)
            if arr.shape == (3,):
                arr = np.concatenate([arr, np.zeros(3)])
            if arr.shape != (6,) or not np.all(np.isfinite(arr)):
                raise ConfigError(f"each wrench must be 3 (force) or 6 finite numbers, got {w!r}")
            rows.append(tuple(float(x) for x in arr))
        object.__setattr__(self, "times", times)
        object.__setattr__(self, "wrenches", tuple(rows))
        object.__setattr__(self, "_table", np.array(rows))

    @classmethod
    def payload(
        cls, weights: tuple[float, ...], switch_times: tuple[float, ...] = ()
    ) -> EndEffectorWrench:
        """A downward force (−z in the base frame) of `weights[k]` newtons from each switch.

        `EndEffectorWrench.payload((10.0, 5.0), (7.0,))` is the paper's payload.
        """
        if len(weights) != len(switch_times) + 1:
            raise ConfigError("payload needs one more weight than switch times")
        return cls(
            times=(0.0, *switch_times), wrenches=tuple((0.0, 0.0, -float(w)) for w in weights)
        )

    def wrench(self, t: float) -> FloatArray:
        """w(t), right-continuous at the switch times."""
        k = int(np.searchsorted(self.times, t, side="right")) - 1
        return self._table[max(k, 0)]  # type: ignore[attr-defined,no-any-return]

    def torque(self, t: float, q: FloatArray, dq: FloatArray, plant: Manipulator) -> FloatArray:
        return plant.jacobian(q).T @ self.wrench(t)

    def breakpoints(self, t_end: float) -> tuple[float, ...]:
        return tuple(t for t in self.times[1:] if t < t_end)
