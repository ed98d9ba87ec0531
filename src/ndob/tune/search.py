"""The bandwidth of each family that meets a requirement (docs/tuning.md).

A `Requirement` is one of

- `"delay"`: the estimation delay (63 % of a step, `ndob.tune.predict`) at most `value` s;
  the recommendation is the *smallest* stable bandwidth that meets it (the least noise);
- `"noise"`: the τ̂ noise at most `value` (N·m or N) on every joint; the *largest* stable
  bandwidth that meets it (the fastest);
- `"detection"`: a collision step `step` detected (thresholds `threshold_sigmas` noise
  deviations) within `value` s; the smallest stable bandwidth that meets it.

The search scans ω on a geometric grid from `LOWEST` rad/s to π/T (the Nyquist rate: beyond
it the sampled loop cannot follow), then bisects between the last grid point that fails and
the first that meets it (or the reverse for "noise") to a relative width of 1e-3.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np

from ndob._validate import FloatArray
from ndob.errors import ConfigError
from ndob.tune.families import Family
from ndob.tune.predict import Prediction, Setup, per_joint, predict

LOWEST = 0.5
GRID = 48
_KINDS = ("delay", "noise", "detection")


@dataclass(frozen=True)
class Requirement:
    """What the observer must achieve (module docs). `step` (N·m or N, a number for every
    joint or one per joint) is the step disturbance whose 63 % defines the delay, and the
    collision of `"detection"`; `threshold_sigmas` the detection threshold in noise
    standard deviations (per joint)."""

    kind: Literal["delay", "noise", "detection"]
    value: float
    step: Any = 1.0
    threshold_sigmas: float = 5.0

    def __post_init__(self) -> None:
        if self.kind not in _KINDS:
            raise ConfigError(f"requirement must be one of {', '.join(_KINDS)}, got {self.kind!r}")
        value = float(self.value)
        if not math.isfinite(value) or value <= 0.0:
            unit = "N·m" if self.kind == "noise" else "s"
            raise ConfigError(f"the {self.kind} requirement must be finite and > 0 {unit}")
        object.__setattr__(self, "value", value)
        h = float(self.threshold_sigmas)
        if not math.isfinite(h) or h <= 0.0:
            raise ConfigError(
                f"threshold_sigmas must be finite and > 0, got {self.threshold_sigmas!r}"
            )
        object.__setattr__(self, "threshold_sigmas", h)

    def steps(self, n: int) -> FloatArray:
        step = per_joint(self.step, n, "step", low=-math.inf)
        if not np.any(step != 0.0):
            raise ConfigError("the step disturbance must be non-zero on at least one joint")
        return step

    def met(self, p: Prediction) -> bool:
        if not p.stable:
            return False
        if self.kind == "delay":
            return p.delay <= self.value
        if self.kind == "noise":
            return p.worst_noise <= self.value
        return p.detection_delay <= self.value

    def describe(self) -> str:
        if self.kind == "delay":
            return f"estimation delay (63 % of a step) ≤ {self.value * 1e3:.4g} ms"
        if self.kind == "noise":
            return f"τ̂ noise (standard deviation) ≤ {self.value:.4g} N·m on every joint"
        return (
            f"collision detection delay ≤ {self.value * 1e3:.4g} ms, threshold "
            f"{self.threshold_sigmas:g} σ of the τ̂ noise"
        )


@dataclass(frozen=True)
class Recommendation:
    """A family's recommended bandwidth and its prediction, or why there is none."""

    family: Family
    bandwidth: float | None
    prediction: Prediction | None
    reason: str = ""
    scanned: tuple[Prediction, ...] = field(default=(), repr=False)

    @property
    def found(self) -> bool:
        return self.bandwidth is not None


def _evaluate(
    fam: Family, setup: Setup, w: float, req: Requirement, step: FloatArray
) -> Prediction:
    return predict(fam.build(setup, w), w, setup, step, req.threshold_sigmas)


def recommend(fam: Family, setup: Setup, req: Requirement) -> Recommendation:
    """The bandwidth of `fam` that meets `req` in `setup` (module docs)."""
    step = req.steps(setup.n_joints)
    grid = np.geomspace(LOWEST, math.pi / setup.control_period, GRID)
    scanned = tuple(_evaluate(fam, setup, float(w), req, step) for w in grid)
    ok = [req.met(p) for p in scanned]
    if not any(ok):
        stable = [p for p in scanned if p.stable]
        note = ""
        if stable:
            key = {"delay": lambda p: p.delay, "noise": lambda p: p.worst_noise}.get(
                req.kind, lambda p: p.detection_delay
            )
            top = min(stable, key=key)
            note = (
                f"; the best stable bandwidth, {top.bandwidth:.4g} rad/s, gives delay "
                f"{top.delay * 1e3:.4g} ms, noise {top.worst_noise:.3g}, detection "
                f"{top.detection_delay * 1e3:.4g} ms"
            )
        return Recommendation(
            fam, None, None, f"no stable bandwidth in [{LOWEST:g}, π/T] meets it{note}", scanned
        )
    if req.kind == "noise":
        # the largest passing grid point; bisect towards the next (failing) one
        i = max(k for k, v in enumerate(ok) if v)
        good, bad = grid[i], grid[i + 1] if i + 1 < grid.size else None
    else:
        i = min(k for k, v in enumerate(ok) if v)
        good, bad = grid[i], grid[i - 1] if i > 0 else None
    chosen = scanned[i]
    if bad is not None:
        while abs(good - bad) > 1e-3 * good:
            mid = math.sqrt(good * bad)
            p = _evaluate(fam, setup, mid, req, step)
            if req.met(p):
                good, chosen = mid, p
            else:
                bad = mid
    return Recommendation(fam, float(good), chosen, "", scanned)
