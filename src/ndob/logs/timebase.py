"""Time-base policies: how a log's stamps become `RobotLog.time` (`docs/data.md`).

A logger rarely samples the robot's own clock. The Panda log of `../shared/data` is typical:
the stamps are the logging computer's clock, some rows repeat the previous reading (no robot
time passed, yet Δstamp > 0) and some intervals span two or more robot ticks. Two policies:

- **stamps**: the logger's clock as it is. Every Δt must be > 0; the first row that is not
  later than the one before is refused, by number.
- **ticks**: the robot's clock rebuilt from its nominal period T. A row identical to the one
  before in every compared signal is a repeated reading and is merged into it (the first row
  of a run is kept: its stamp is the closest to the moment the reading appeared). Each kept
  row j gets the robot tick nearest to its stamp,

      r_j = (s_j − s_0) / T,   k_j = round(r_j − c),   t_j = s_0 + T k_j,

  where c ∈ (−½, ½] is the phase of the robot's ticks in the logger's clock, the circular
  mean of the fractional parts of r_j (the first stamp alone may be off by its own jitter).
  A distinct reading that rounds onto the tick of the one before (or earlier) is moved to
  the next tick (`ticks_pushed`): k_j ← max(k_j, k_{j−1} + 1). Skipped ticks are kept as
  gaps (k_j − k_{j−1} ≥ 2), and nothing divides by a Δstamp.

Rounding each stamp on its own, rather than each interval, does not accumulate: on the
Panda log, rounding the intervals Δs_j / T assigns some 1.1–1.4 ms intervals one tick where
q moved by two, and that clock runs 77 ms (0.4 %) longer than the stamps over 21 s, with
q(t) − q(0) − ∫ q̇ dt reaching 0.077 rad; rounding the stamps keeps the span (20.999 s) and
that mismatch at 0.014 rad, the stamps' own figure, and finds the README's 1 560 skips.
It assumes the logger's clock runs at the robot's rate (a drift well below T/2 over the
log): `max_residual` (ticks, the largest |r_j − c − k_j|) shows how far that held.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ndob.errors import ConfigError, ShapeError

FloatArray = NDArray[np.float64]
POLICIES = ("stamps", "ticks")


def require_policy(value: object, where: str) -> str:
    """`value` if it names a policy; otherwise a `ConfigError` naming both (never a default:
    the clock the samples are on changes every Δt an observer integrates with)."""
    if value not in POLICIES:
        raise ConfigError(
            f"{where}: time_base must be 'stamps' (the logged time stamps) or 'ticks' (the "
            f"robot's clock rebuilt from its nominal rate), got {value!r}; there is no default"
        )
    return str(value)


@dataclass(frozen=True)
class TimeBase:
    """The outcome of a policy: which rows are kept and their times.

    Attributes:
        keep: (N,) bool, the rows of the file that become samples.
        time: (M,) s, the samples' times, strictly increasing (M = keep.sum()).
        metadata: the counts the policy found (see `stamps_time` and `ticks_time`).
    """

    keep: NDArray[np.bool_]
    time: FloatArray
    metadata: dict[str, float | int | str]


def first_not_increasing(stamps: FloatArray) -> int | None:
    """Index of the first row whose stamp is not later than the row before, or None."""
    bad = np.flatnonzero(~(np.diff(stamps) > 0.0))
    return int(bad[0]) + 1 if bad.size else None


def _interval_stats(time: FloatArray) -> dict[str, float | int | str]:
    dt = np.diff(time)
    return {
        "dt_min": float(dt.min()),
        "dt_median": float(np.median(dt)),
        "dt_max": float(dt.max()),
    }


def stamps_time(stamps: FloatArray, where: str, column: str) -> TimeBase:
    """The stamps (s) as they are; refused at the first row not later than the one before."""
    row = first_not_increasing(stamps)
    if row is not None:
        raise ShapeError(
            f"{where}: time column {column} is not strictly increasing at row {row} "
            f"({float(stamps[row - 1])!r} then {float(stamps[row])!r}); use the time base "
            "'ticks' with the nominal rate if the logger repeats readings, or fix the file"
        )
    keep = np.ones(stamps.shape[0], dtype=bool)
    metadata: dict[str, float | int | str] = {"rows_read": int(stamps.shape[0])}
    metadata.update(_interval_stats(stamps))
    return TimeBase(keep, stamps.copy(), metadata)


def repeated_rows(signals: Sequence[FloatArray]) -> NDArray[np.bool_]:
    """(N,) True where a row equals the row before in every one of `signals` (each (N, n))."""
    n_rows = signals[0].shape[0]
    same = np.ones(max(n_rows - 1, 0), dtype=bool)
    for signal in signals:
        same &= np.all(signal[1:] == signal[:-1], axis=1)
    return np.concatenate([[False], same])


def ticks_time(
    stamps: FloatArray,
    period: float,
    signals: Sequence[FloatArray],
    where: str,
    column: str,
) -> TimeBase:
    """The robot clock rebuilt from the nominal `period` (s): see the module docs.

    `signals` are the (N, n) arrays compared to find repeated readings. Metadata:
    `repeats_merged` (rows dropped), `ticks_skipped` (robot ticks with no row, Σ (Δk − 1)),
    `skip_events` (intervals with Δk ≥ 2), `ticks_pushed` (readings moved off their nearest
    tick), `phase` (c), `max_residual` (ticks), `stamp_span` and `tick_span` (s).
    """
    if not (np.isfinite(period) and period > 0.0):
        raise ShapeError(f"{where}: the nominal period must be > 0 s, got {period!r}")
    repeat = repeated_rows(signals)
    keep = ~repeat
    kept = stamps[keep]
    row = first_not_increasing(kept)
    if row is not None:
        rows = np.flatnonzero(keep)
        raise ShapeError(
            f"{where}: time column {column} is not strictly increasing at row "
            f"{int(rows[row])} ({float(kept[row - 1])!r} then {float(kept[row])!r}) between "
            "distinct readings; the tick time base needs stamps that only move forward"
        )
    r = (kept - kept[0]) / period
    phase = float(np.angle(np.mean(np.exp(2j * np.pi * r))) / (2.0 * np.pi))
    nearest = np.rint(r - phase).astype(np.int64)
    # k_j ≥ k_{j−1} + 1: with u = k − j, the smallest such k is j + the running max of u.
    index = np.arange(nearest.size, dtype=np.int64)
    ticks = index + np.maximum.accumulate(nearest - index)  # ticks[0] = 0: |c| ≤ ½
    steps = np.diff(ticks)
    time = kept[0] + period * ticks.astype(float)
    metadata: dict[str, float | int | str] = {
        "rows_read": int(stamps.shape[0]),
        "repeats_merged": int(repeat.sum()),
        "ticks_skipped": int((steps - 1).sum()),
        "skip_events": int((steps > 1).sum()),
        "ticks_pushed": int((ticks != nearest).sum()),
        "phase": phase,
        "max_residual": float(np.abs(r - phase - ticks).max()),
        "stamp_span": float(kept[-1] - kept[0]),
        "tick_span": float(time[-1] - time[0]),
    }
    return TimeBase(keep, time, metadata)
