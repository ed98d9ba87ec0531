"""`Signals`: the joint states and torques an identification fits, sample by sample.

A `Signals` holds, at N instants, q, q̇, q̈ and the measured torque τ, shape (N, n) each,
already filtered (`ndob.identify.filtering.prepare` makes one from a `RobotLog`) or exact
(a simulation, the tests' noise-free data). Every array is checked on construction: the
shapes agree, every value is finite, the times strictly increase.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ndob.errors import ShapeError
from ndob.identify.parameters import BoolArray, FloatArray


def _checked(value: Any, name: str, shape: tuple[int, ...] | None) -> FloatArray:
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise ShapeError(f"identification signals: {name} must be numeric") from None
    if shape is not None and arr.shape != shape:
        raise ShapeError(
            f"identification signals: {name} must have shape {shape} (N samples × n joints), "
            f"got {arr.shape}"
        )
    bad = ~np.isfinite(arr)
    if bad.any():
        index = tuple(int(i) for i in np.argwhere(bad)[0])
        raise ShapeError(
            f"identification signals: {name} is not finite at {index} ({float(arr[index])!r})"
        )
    return arr


@dataclass(frozen=True, eq=False)
class Signals:
    """q, q̇, q̈, τ at N instants (module docs); `info` says how they were made."""

    time: FloatArray
    q: FloatArray
    dq: FloatArray
    ddq: FloatArray
    tau: FloatArray
    joint_names: tuple[str, ...]
    info: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        time = _checked(self.time, "time", None)
        if time.ndim != 1 or time.size < 1:
            raise ShapeError(f"identification signals: time must have shape (N,), got {time.shape}")
        if time.size > 1 and not np.all(np.diff(time) > 0):
            raise ShapeError("identification signals: time must be strictly increasing")
        names = tuple(self.joint_names)
        shape = (time.size, len(names))
        object.__setattr__(self, "time", time)
        for name in ("q", "dq", "ddq", "tau"):
            object.__setattr__(self, name, _checked(getattr(self, name), name, shape))
        object.__setattr__(self, "joint_names", names)
        object.__setattr__(self, "info", dict(self.info))

    @property
    def n_samples(self) -> int:
        return int(self.time.size)

    @property
    def n_joints(self) -> int:
        return len(self.joint_names)

    def select(self, mask: BoolArray) -> Signals:
        """The samples where `mask` (a boolean (N,) array) is true."""
        keep = np.asarray(mask, dtype=bool)
        return Signals(
            self.time[keep],
            self.q[keep],
            self.dq[keep],
            self.ddq[keep],
            self.tau[keep],
            self.joint_names,
            self.info,
        )
