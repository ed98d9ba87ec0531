"""What an observer will do in the sampled closed loop at rest, predicted from its matrices.

`Setup` is the robot, its rest configuration q₀, the control period, the law's gains and
the sensor noise; `predict` builds the loop of `ndob.observers.sampled_loop` for one
observer and reads from it (docs/tuning.md):

- the **estimation delay**: the time from a step Δ of τ_d (at a control instant) until
  τ̂_j first reaches (1 − e⁻¹) Δ_j ≈ 63 % of it, linearly interpolated between control
  instants, on the slowest joint (noise off);
- the **τ̂ noise**: the stationary standard deviation of τ̂_j − τ_d,j per joint with the
  sensor noise on and τ_d constant (the discrete Lyapunov equation);
- the **collision-detection delay** of a step Δ against the per-joint thresholds
  θ_j = h σ_j (h a number of standard deviations of that noise): the first time any joint's
  τ̂_j crosses θ_j;
- the **stability margin** 1 − ρ(A) of the whole loop (law and observer), and the
  **observer's margin** 1 − ρ_obs, ρ_obs the largest modulus among the modes the observer
  adds to the law's own loop (`LoopMatrices.added_modes`): with the model exact these are
  its error recursion's, which the whole loop's margin hides wherever the law's own poles
  are the slower.

`crossing_time` is the one definition of "reaches a level" that the predictions and the
measurements on simulated runs (`ndob.tune.verify`) share.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property
from typing import Any

import numpy as np

from ndob._validate import FloatArray
from ndob.errors import ConfigError
from ndob.observers.sampled_loop import LoopMatrices, RestPoint, closed_loop, rest_point

#: The fraction of a step that defines the estimation delay: 1 − e⁻¹, the time constant of
#: a first-order lag.
FRACTION = 1.0 - math.exp(-1.0)
#: Step responses are computed up to this many control periods.
MAX_SAMPLES = 200_000


def crossing_time(values: FloatArray, levels: FloatArray, period: float) -> FloatArray:
    """Per column j, the first time (s, from row 0) at which values[:, j] reaches levels[j]
    (from below for a positive level, from above for a negative one), linearly interpolated
    between rows one `period` apart; inf when it never does."""
    values = np.asarray(values, dtype=float)
    out = np.full(values.shape[1], math.inf)
    for j, level in enumerate(np.asarray(levels, dtype=float)):
        if level == 0.0:
            out[j] = 0.0
            continue
        signal = values[:, j] * math.copysign(1.0, level)
        target = abs(level)
        hits = np.flatnonzero(signal >= target)
        if hits.size == 0:
            continue
        k = int(hits[0])
        if k == 0:
            out[j] = 0.0
            continue
        before, after = signal[k - 1], signal[k]
        out[j] = (k - 1 + (target - before) / (after - before)) * period
    return out


def per_joint(value: Any, n: int, name: str, low: float = 0.0, strict: bool = False) -> FloatArray:
    """A number for every joint or one per joint, finite and ≥ low (> low if strict)."""
    arr = np.asarray(value, dtype=float).reshape(-1)
    if arr.size == 1:
        arr = np.full(n, float(arr[0]))
    if arr.size != n or not np.all(np.isfinite(arr)):
        raise ConfigError(f"{name} must be a number or {n} numbers (one per joint), got {value!r}")
    if np.any(arr <= low) if strict else np.any(arr < low):
        raise ConfigError(f"{name} must be {'>' if strict else '≥'} {low:g} on every joint")
    return arr


@dataclass(frozen=True, eq=False)
class Setup:
    """The loop to tune for: `model` (the plant and every component's model: the prediction
    takes them equal), rest configuration `q0`, `control_period` T (s), the law (any
    `ndob.contracts.ControlLaw`; `ndob tune` uses computed torque), and white Gaussian sensor
    noise of `position_std` (rad or m) and `velocity_std` (rad/s or m/s) per joint."""

    model: Any
    q0: FloatArray
    control_period: float
    law: Any
    position_std: FloatArray
    velocity_std: FloatArray
    gamma: float = 10.0

    def __post_init__(self) -> None:
        n = int(self.model.n_joints)
        object.__setattr__(self, "q0", per_joint(self.q0, n, "q0", low=-math.inf))
        period = float(self.control_period)
        if not math.isfinite(period) or period <= 0.0:
            raise ConfigError(f"control_period must be finite and > 0 s, got {period!r}")
        object.__setattr__(self, "position_std", per_joint(self.position_std, n, "position_std"))
        object.__setattr__(self, "velocity_std", per_joint(self.velocity_std, n, "velocity_std"))

    @property
    def n_joints(self) -> int:
        return int(self.model.n_joints)

    def point(self) -> RestPoint:
        """The loop's rest point (`rest_point`), computed once per setup."""
        return self._point

    def law_loop(self) -> LoopMatrices:
        """The law's own loop at the rest point (no observer: τ̂ = 0), computed once."""
        return self._law_loop

    @cached_property
    def _point(self) -> RestPoint:  # gravity's Jacobian needs 2n calls
        return rest_point(self.model, self.q0, self.control_period)

    @cached_property
    def _law_loop(self) -> LoopMatrices:
        return closed_loop(None, self.law, self.point())


class PerJoint:
    """What a prediction and a measurement share: per-joint delays (s) and τ̂ noise σ, and
    their worst joint."""

    delays: FloatArray
    noise: FloatArray

    @property
    def delay(self) -> float:
        """The slowest joint's estimation delay (s)."""
        return float(np.max(self.delays))

    @property
    def worst_noise(self) -> float:
        """The noisiest joint's τ̂ noise σ."""
        return float(np.max(self.noise))


@dataclass(frozen=True)
class Prediction(PerJoint):
    """One observer's predicted behaviour in the loop (module docs); per-joint arrays."""

    bandwidth: float
    radius: float
    delays: FloatArray
    noise: FloatArray
    detection_delay: float
    observer_radius: float

    @property
    def stable(self) -> bool:
        return self.radius < 1.0

    @property
    def margin(self) -> float:
        """1 − ρ(A), the whole loop's stability margin."""
        return 1.0 - self.radius

    @property
    def observer_margin(self) -> float:
        """1 − ρ_obs, the margin of the slowest mode the observer adds (module docs)."""
        return 1.0 - self.observer_radius


def step_response(loop: LoopMatrices, step: FloatArray, levels: FloatArray) -> FloatArray:
    """τ̂ after the step, long enough for every joint to cross its level (or MAX_SAMPLES)."""
    samples = 256
    while True:
        values = loop.step_response(step, samples)
        done = np.all(np.any(values * np.sign(levels) >= np.abs(levels), axis=0))
        if done or samples >= MAX_SAMPLES:
            return values
        samples = min(4 * samples, MAX_SAMPLES)


def predict(
    observer: Any, bandwidth: float, setup: Setup, step: FloatArray, threshold_sigmas: float
) -> Prediction:
    """The `Prediction` of `observer` (built at `bandwidth`) in `setup`'s loop, for a step
    Δ = `step` of τ_d (N·m or N per joint) and detection thresholds of `threshold_sigmas`
    noise standard deviations."""
    loop = closed_loop(observer, setup.law, setup.point())
    radius = loop.radius()
    added = loop.added_modes(setup.law_loop())
    own = float(np.max(np.abs(added))) if added.size else 0.0
    n = setup.n_joints
    if radius >= 1.0:
        inf = np.full(n, math.inf)
        return Prediction(bandwidth, radius, inf, inf, math.inf, own)
    noise = loop.noise_std(setup.position_std, setup.velocity_std)
    thresholds = threshold_sigmas * noise * np.sign(step)
    levels = FRACTION * np.asarray(step, dtype=float)
    seen = (np.asarray(step) != 0.0) & (np.abs(thresholds) < np.abs(step))
    longest = np.where(seen, np.maximum(np.abs(levels), np.abs(thresholds)), np.abs(levels))
    values = step_response(loop, step, longest * np.sign(step))
    delays = crossing_time(values, levels, setup.control_period)
    detect = crossing_time(values, np.where(seen, thresholds, np.inf), setup.control_period)
    return Prediction(bandwidth, radius, delays, noise, float(np.min(detect)), own)
