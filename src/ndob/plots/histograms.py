"""Histograms of per-sample metrics, one panel per joint, one histogram per case.

- `draw_histogram(ax, values, xlabel)`: one panel; bins shared by the cases, log-spaced
  (and a log axis) when every value is positive;
- `log_ticks(axis, low, high)`: at most `MAX_LOG_TICKS` labelled ticks on a log axis,
  in steps of 1-9, 1-2-5 or 1 per decade, plain numbers (matplotlib's own labels of a range under a decade are its
  minor ticks in scientific notation, which overlap);
- `metric_figure`: one panel per joint (`BatchResult.plot`, the sweep's histograms).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from matplotlib.figure import Figure
from matplotlib.ticker import FixedLocator, FuncFormatter, NullFormatter, NullLocator

from ndob.errors import ConfigError
from ndob.plots.common import joint_grid, select_joints, units_of

#: The per-sample metrics of a batch and which unit of the joint each is in (0: its
#: position's, 1: its generalised force's), with the words of an axis label.
METRIC_LABELS: dict[str, tuple[str, int]] = {
    "rms_error": ("RMS tracking error", 0),
    "max_error": ("maximum tracking error", 0),
    "steady_state_error": ("steady-state error", 0),
    "disturbance_rms_error": ("RMS error of τ̂_d", 1),
    "control_effort": ("RMS torque", 1),
}
MAX_LOG_TICKS = 5
BINS = 30


def _tick_label(value: float, _: Any = None) -> str:
    return f"{value:.6g}"


def log_ticks(axis: Any, low: float, high: float) -> list[float]:
    """Label a log axis (`ax.xaxis`, `ax.yaxis`) over [low, high] with at most
    `MAX_LOG_TICKS` ticks (module docs); returns the ticks."""
    lo, hi = math.floor(math.log10(low)), math.ceil(math.log10(high))

    def within(steps: tuple[float, ...]) -> list[float]:
        every = [m * 10.0**k for k in range(lo, hi + 1) for m in steps]
        return [v for v in every if low <= v <= high]

    # The densest of 1-9, 1-2-3-5, 1-2-5 and 1 steps per decade that fits; every stride-th decade
    # when even one per decade does not; three inner ticks, rounded to as few digits as
    # keep them apart, when no step lands twice.
    ticks = within((1.0,))
    for steps in ((1.0, 2.0, 5.0), (1.0, 2.0, 3.0, 5.0), tuple(float(m) for m in range(1, 10))):
        denser = within(steps)
        if len(denser) > MAX_LOG_TICKS:
            break
        ticks = denser
    if len(ticks) > MAX_LOG_TICKS:
        ticks = ticks[:: math.ceil(len(ticks) / MAX_LOG_TICKS)]
    inner = np.geomspace(low, high, 5)[1:4]
    for digits in range(2, 7):
        if len(ticks) >= 2:
            break
        ticks = sorted({float(f"{v:.{digits}g}") for v in inner})
    axis.set_major_locator(FixedLocator(ticks))
    axis.set_major_formatter(FuncFormatter(_tick_label))
    axis.set_minor_locator(NullLocator())
    axis.set_minor_formatter(NullFormatter())
    return ticks


def draw_histogram(ax: Any, values: Mapping[str, np.ndarray], xlabel: str) -> None:
    """One histogram per case of its finite values (NaN, inf left out), shared bins."""
    finite = {case: v[np.isfinite(v)] for case, v in values.items()}
    every = np.concatenate([v for v in finite.values()] or [np.zeros(0)])
    positive = every.size > 0 and every.min() > 0
    bins: Any = 10 if every.size == 0 else BINS
    if positive:
        bins = np.geomspace(every.min(), every.max() * (1 + 1e-9), BINS)
    for case, data in finite.items():
        if data.size:
            ax.hist(data, bins=bins, alpha=0.55, label=f"{case} (n = {data.size})")
    if positive:
        ax.set_xscale("log")
        log_ticks(ax.xaxis, float(bins[0]), float(bins[-1]))
    ax.set_xlabel(xlabel)
    ax.set_ylabel("samples")
    ax.grid(alpha=0.3)


def metric_label(metric: str, joint: str, kind: str | None) -> str:
    """`q1: RMS tracking error [rad]` (no unit when the joint's kind is not known)."""
    if metric not in METRIC_LABELS:
        raise ConfigError(
            f"metric: {metric!r} is not a per-sample metric; choose among "
            + ", ".join(METRIC_LABELS)
        )
    words, which = METRIC_LABELS[metric]
    unit = f" [{units_of(kind)[which]}]" if kind is not None else ""
    return f"{joint}: {words}{unit}"


def metric_figure(
    values: Mapping[str, np.ndarray],
    metric: str,
    joint_names: Sequence[str],
    joint_kinds: Sequence[str] | None,
    joints: Sequence[int | str] | None = None,
    fig: Figure | None = None,
) -> tuple[Figure, np.ndarray]:
    """Histograms of `metric` per joint: `values` maps a case to its (samples, joints)
    array. Returns (figure, the joint panels as a 1-D array)."""
    picked = select_joints(joint_names, joints)
    for case, v in values.items():
        if np.ndim(v) != 2 or np.shape(v)[1] != len(joint_names):
            raise ConfigError(
                f"{metric} of {case!r} must be (samples, {len(joint_names)} joints), "
                f"got shape {np.shape(v)}"
            )
    fig, axes = joint_grid(fig, len(picked), xlabel="", sharex=False)
    for ax, j in zip(axes, picked, strict=True):
        kind = None if joint_kinds is None else joint_kinds[j]
        draw_histogram(
            ax,
            {case: np.asarray(v, dtype=float)[:, j] for case, v in values.items()},
            metric_label(metric, joint_names[j], kind),
        )
    axes[0].legend(fontsize=7)
    fig.suptitle(f"{METRIC_LABELS[metric][0]} across samples")
    fig.tight_layout()
    return fig, np.array(axes, dtype=object)
