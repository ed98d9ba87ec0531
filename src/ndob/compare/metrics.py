"""The metrics of one comparison run, from its result (one number each, over all joints).

With Δq = q_d − q, e = τ̂_d − τ_d, and W the samples after the settling time `settle`:

| metric              | definition                                                        |
|---------------------|-------------------------------------------------------------------|
| `tracking_rms`      | √(mean over samples and joints of Δq²)                             |
| `tracking_max`      | max over samples and joints of |Δq|                                |
| `estimation_rmse`   | √(mean over W and joints of e²)                                    |
| `estimation_bias`   | mean over joints of |mean over W of e|                             |
| `estimation_std`    | √(mean over joints of the variance over W of e)                    |
| `estimate_std`      | √(mean over joints of the variance over W of τ̂_d): on a case with no disturbance and sensor noise, the **noise amplification** |
| `estimation_delay`  | on a case with a `step` term (at its `time`): the mean over the joints that step of the time from the first sample at or after the step until τ̂_d has covered 90 % of the jump of τ_d (NaN if never, or no step) |
| `control_effort`    | √(mean over samples and joints of τ²)                              |
| `detection_delay`   | with a detector (`[compare] detection_threshold`): the mean over the case's detected collisions of the time from the onset to the first detection in its window (NaN if none was detected, or no detector) |
| `false_alarms_per_minute` | detections in no collision's window, per minute of the time outside the windows (after `settle`) |
| `missed_detections` | the case's collisions (after `settle`) with no detection in their window |

The detection metrics are those of `ndob.analysis.collision` (Haddadin, De Luca and
Albu-Schäffer, IEEE T-RO 2017: detection delay, false positives, false negatives).

Units mix across joints of different kinds (rad and m, N·m and N); a comparison is between
methods on the same robot, where that is the same for all.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

METRICS = (
    "tracking_rms",
    "tracking_max",
    "estimation_rmse",
    "estimation_bias",
    "estimation_std",
    "estimate_std",
    "estimation_delay",
    "control_effort",
    "detection_delay",
    "false_alarms_per_minute",
    "missed_detections",
)

#: The unit of each metric ("a|b": a on revolute joints, b on prismatic ones).
UNITS = {
    "tracking_rms": "rad|m",
    "tracking_max": "rad|m",
    "estimation_rmse": "N·m|N",
    "estimation_bias": "N·m|N",
    "estimation_std": "N·m|N",
    "estimate_std": "N·m|N",
    "estimation_delay": "s",
    "control_effort": "N·m|N",
    "detection_delay": "s",
    "false_alarms_per_minute": "1/min",
    "missed_detections": "count",
}
DETECTION_METRICS = ("detection_delay", "false_alarms_per_minute", "missed_detections")


def estimation_delay(
    t: np.ndarray, tau_d: np.ndarray, tau_hat: np.ndarray, step_time: float | None
) -> float:
    """The mean 90 % time of τ̂_d after τ_d steps at `step_time` (module docs)."""
    if step_time is None or not 0.0 < step_time < float(t[-1]):
        return math.nan
    k0 = int(np.searchsorted(t, step_time - 1e-12))
    jump = tau_d[k0] - tau_d[k0 - 1]
    if not np.any(jump != 0.0):
        return math.nan
    times = []
    for j in np.flatnonzero(np.abs(jump) > 0.05 * np.abs(jump).max()):
        covered = (tau_hat[k0:, j] - tau_hat[k0 - 1, j]) / jump[j]
        reached = np.flatnonzero(covered >= 0.9)
        if reached.size == 0:
            return math.nan
        times.append(t[k0 + reached[0]] - t[k0])
    return float(np.mean(times))


def run_metrics(
    result: Any,
    settle: float,
    step_time: float | None = None,
    detector: Any = None,
    collisions: tuple[float, ...] = (),
    detection_window: float = 0.2,
) -> dict[str, float]:
    """Every metric of the module docs for one result (`step_time`: when τ_d steps, if it
    does, for the estimation delay; `detector` (an `ndob.analysis.collision.Detector`),
    the onsets of the `collisions` and the scoring `detection_window`, s, for the detection
    metrics: NaN without a detector)."""
    t = result.t
    window = t >= min(settle, float(t[-1]))
    err = result.position_error
    est = result.tau_hat - result.tau_d
    w = est[window]
    return {
        "tracking_rms": float(np.sqrt(np.mean(err * err))),
        "tracking_max": float(np.abs(err).max()),
        "estimation_rmse": float(np.sqrt(np.mean(w * w))),
        "estimation_bias": float(np.mean(np.abs(w.mean(axis=0)))),
        "estimation_std": float(np.sqrt(np.mean(w.var(axis=0)))),
        "estimate_std": float(np.sqrt(np.mean(result.tau_hat[window].var(axis=0)))),
        "estimation_delay": estimation_delay(t, result.tau_d, result.tau_hat, step_time),
        "control_effort": float(np.sqrt(np.mean(result.tau * result.tau))),
        **detection(result, settle, detector, collisions, detection_window),
    }


def detection(
    result: Any, settle: float, detector: Any, collisions: tuple[float, ...], window: float
) -> dict[str, float]:
    """The detection metrics of the module docs (NaN without a detector)."""
    if detector is None:
        return dict.fromkeys(DETECTION_METRICS, math.nan)
    from ndob.analysis.collision import detection_metrics

    start = min(settle, float(result.t[-1]))
    return detection_metrics(result, detector, collisions, window, start=start)


def failed_metrics() -> dict[str, float]:
    """Every comparison metric as NaN: the row of a run that diverged or raised."""
    return dict.fromkeys(METRICS, math.nan)
