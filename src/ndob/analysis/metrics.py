"""Per-joint performance metrics of one run.

- `rms_error`, `max_error`: RMS and maximum of |Δq| = |q_d − q| over the whole run;
- `steady_state_error`: the mean |Δq| over the last quarter of each constant stretch of the
  reference (a stretch: consecutive samples with unchanged q_d and q̇_d = 0), averaged over
  the stretches; NaN for a joint whose reference never holds still;
- `disturbance_rms_error`: RMS of τ_d − τ̂_d (meaningful only with an observer);
- `control_effort`: RMS of the commanded torque.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, fields

import numpy as np

from ndob._validate import FloatArray
from ndob.results import SimulationResult

#: A stretch shorter than this many samples is an edge, not a plateau.
MIN_STRETCH_SAMPLES = 8


@dataclass(frozen=True)
class JointMetrics:
    """Metrics with one entry per joint (see module docs)."""

    rms_error: list[float]
    max_error: list[float]
    steady_state_error: list[float]
    disturbance_rms_error: list[float]
    control_effort: list[float]

    def to_dict(self, with_observer: bool = True) -> dict[str, list[float]]:
        out = asdict(self)
        if not with_observer:
            out.pop("disturbance_rms_error")
        return out


#: The per-joint metric names, in field order (shared by the batch kernel and the sweep table).
METRIC_NAMES: tuple[str, ...] = tuple(f.name for f in fields(JointMetrics))


def constant_stretches(q_d: FloatArray, dq_d: FloatArray) -> list[tuple[int, int]]:
    """Half-open index ranges [a, b) where one joint's reference holds still."""
    still = np.concatenate(([True], np.diff(q_d) == 0.0)) & (dq_d == 0.0)
    # A jump sample starts a new stretch: it differs from its predecessor but holds after.
    starts_new = np.concatenate(([True], np.diff(q_d) != 0.0))
    stretches: list[tuple[int, int]] = []
    a: int | None = None
    for k in range(len(q_d)):
        holding = still[k] or (starts_new[k] and dq_d[k] == 0.0)
        if a is not None and (not holding or starts_new[k]):
            stretches.append((a, k))
            a = None
        if a is None and holding:
            a = k
    if a is not None:
        stretches.append((a, len(q_d)))
    return [(s, e) for s, e in stretches if e - s >= MIN_STRETCH_SAMPLES]


def steady_state_error(result: SimulationResult) -> list[float]:
    """Mean |Δq| over the last quarter of each constant stretch, averaged over stretches."""
    err = np.abs(result.position_error)
    out = []
    for j in range(result.n_joints):
        means = []
        for a, b in constant_stretches(result.q_d[:, j], result.dq_d[:, j]):
            start = b - max(1, (b - a) // 4)
            means.append(float(err[start:b, j].mean()))
        out.append(float(np.mean(means)) if means else float("nan"))
    return out


def compute_metrics(result: SimulationResult) -> JointMetrics:
    """All per-joint metrics of `result`."""
    err = result.position_error
    rms = lambda a: np.sqrt(np.mean(a * a, axis=0)).tolist()  # noqa: E731
    return JointMetrics(
        rms_error=rms(err),
        max_error=np.abs(err).max(axis=0).tolist(),
        steady_state_error=steady_state_error(result),
        disturbance_rms_error=rms(result.estimation_error),
        control_effort=rms(result.tau),
    )
