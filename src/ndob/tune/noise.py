"""Sensor noise levels from a contact-free log (`ndob tune --log`).

For white noise n_k of deviation σ on a signal x that is smooth at the sample rate, the
second difference Δ²x_k = x_{k+1} − 2x_k + x_{k−1} is n_{k+1} − 2n_k + n_{k−1} plus ẍT²,
of variance 6σ² + O(ẍ²T⁴): σ ≈ std(Δ²x)/√6 (per joint, for q and for q̇). It is the level
of what changes from one sample to the next; a velocity a drive has already filtered, or
quantised encoder counts, give a rough estimate (docs/tuning.md).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ndob._validate import FloatArray
from ndob.errors import ConfigError


def second_difference_std(signal: FloatArray) -> FloatArray:
    """std(Δ²x)/√6 per column (module docs)."""
    x = np.asarray(signal, dtype=float)
    if x.ndim != 2 or x.shape[0] < 4:
        raise ConfigError(f"a noise estimate needs at least 4 samples per joint, got {x.shape}")
    return np.std(np.diff(x, n=2, axis=0), axis=0) / math.sqrt(6.0)


def noise_from_log(log: Any) -> tuple[FloatArray, FloatArray]:
    """(σ_q, σ_q̇) per joint from a `ndob.logs.RobotLog` recorded without contact; the log
    must hold measured velocities."""
    if log.dq is None:
        raise ConfigError(
            f"log {log.source}: it has no measured velocities (dq), so their noise cannot be "
            "estimated; give --velocity-std instead"
        )
    return second_difference_std(log.q), second_difference_std(log.dq)
