"""From a `RobotLog` to filtered `Signals`: one zero-phase filter for q, q̇ and τ; q̈ from q̇.

The regressor needs q̈, which no robot logs; differentiating a noisy q̇ amplifies its noise
by ω. So, as dynamic_calibration's `filterData.m` and Gaz et al. (2019) do:

1. **A uniform grid.** The samples are put on the grid t_0 + k T (T: the log's nominal
   `period`, else its median Δt, stated in `info`). A log on the `ticks` time base already
   sits on that grid, with gaps where ticks were skipped (`docs/data.md`); a `stamps` log
   does not. Every signal is **linearly interpolated** onto the whole grid, so the filter
   runs across gaps (a gap of the Panda log is at most 16 ticks, during which the motion is
   smooth at the cutoffs used here). Only the logged samples are kept afterwards: the
   interpolated points are never fitted.
2. **One zero-phase low-pass**, a Butterworth filter of order `order` and cutoff `cutoff`
   (Hz), run forward and backward (`scipy.signal.sosfiltfilt`: amplitude response |H|², no
   phase lag, effective order 2 × `order`), applied **alike** to q, q̇ and τ, so that the
   delay and attenuation of the filtered τ match those of the states it is compared with.
3. **q̈ by central differences** of the filtered q̇ on the grid (`numpy.gradient`, second
   order inside, one-sided at the two ends). A log without q̇ gets q̇ the same way from the
   filtered q.

Then the filtered signals are read back at the logged instants (exact for a ticks log;
linear interpolation for stamps), and the samples within `trim` seconds of either end are
dropped: there the filter runs over `sosfiltfilt`'s odd extension of the signal, not over
the signal, and q̈ is wrong by up to half its size within 1/f_c of the end of a log that
stops in motion (by 0.6 % at 1.5/f_c, 0.06 % at 3/f_c in `tests/test_identify_cli.py`'s
synthetic log). The default trim is 3/f_c (0.3 s at 10 Hz); a log that starts and ends at
rest can take `trim = 0`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.signal

from ndob.errors import ConfigError
from ndob.identify.parameters import FloatArray
from ndob.identify.signals import Signals
from ndob.logs.log import RobotLog

#: The largest grid a log may be interpolated onto (a 1 kHz hour is 3.6 M points).
MAX_GRID = 50_000_000


#: Default edge trim, in periods of the cutoff: `trim = TRIM_CYCLES / cutoff` seconds.
TRIM_CYCLES = 3.0


@dataclass(frozen=True)
class FilterSpec:
    """A zero-phase Butterworth low-pass: `cutoff` in Hz, `order` of the one-way filter;
    `trim` (s): samples this close to either end of the log are dropped (None: 3/cutoff)."""

    cutoff: float
    order: int = 4
    trim: float | None = None

    @property
    def trim_seconds(self) -> float:
        return TRIM_CYCLES / self.cutoff if self.trim is None else float(self.trim)

    def __post_init__(self) -> None:
        if self.trim is not None and not (
            isinstance(self.trim, int | float) and np.isfinite(self.trim) and self.trim >= 0
        ):
            raise ConfigError(f"filter trim must be a finite number of s ≥ 0, got {self.trim!r}")
        if not (isinstance(self.cutoff, int | float) and np.isfinite(self.cutoff)):
            raise ConfigError(f"filter cutoff must be a finite number of Hz, got {self.cutoff!r}")
        if self.cutoff <= 0.0:
            raise ConfigError(f"filter cutoff must be > 0 Hz, got {self.cutoff!r}")
        if (
            not isinstance(self.order, int)
            or isinstance(self.order, bool)
            or not 1 <= self.order <= 8
        ):
            raise ConfigError(f"filter order must be a whole number in 1..8, got {self.order!r}")

    def describe(self) -> str:
        default = " (3 / cutoff)" if self.trim is None else ""
        return (
            f"Butterworth order {self.order}, cutoff {self.cutoff:g} Hz, zero-phase "
            f"(sosfiltfilt), on q, q̇ and τ alike; q̈ by central differences of the filtered "
            f"q̇; the first and last {self.trim_seconds:.3g} s{default} dropped"
        )


def grid_period(log: RobotLog) -> tuple[float, str]:
    """The grid's period T and where it came from (module docs)."""
    if log.period is not None:
        return float(log.period), "the log's nominal period"
    return float(np.median(np.diff(log.time))), "the median Δt of the log (it has no period)"


def _on_grid(values: FloatArray, index: FloatArray, size: int) -> FloatArray:
    grid = np.arange(size, dtype=float)
    return np.column_stack([np.interp(grid, index, values[:, j]) for j in range(values.shape[1])])


def prepare(log: RobotLog, spec: FilterSpec) -> Signals:
    """The filtered `Signals` of `log` (module docs)."""
    period, source = grid_period(log)
    nyquist = 0.5 / period
    if spec.cutoff >= nyquist:
        raise ConfigError(
            f"filter cutoff {spec.cutoff:g} Hz must be below the Nyquist frequency "
            f"{nyquist:g} Hz of the log's {period:g} s grid"
        )
    span = log.duration
    if spec.cutoff * span < 2.0:
        raise ConfigError(
            f"filter cutoff {spec.cutoff:g} Hz is below 2 / the log's duration ({span:g} s): "
            "it would smooth away the motion itself; a cutoff of a few Hz or more is usual"
        )
    index = (log.time - log.time[0]) / period  # fractional grid positions of the samples
    size = int(np.floor(index[-1] + 1e-9)) + 1
    if size > MAX_GRID:
        raise ConfigError(
            f"the log spans {size} grid points of {period:g} s; at most {MAX_GRID} are allowed"
        )
    sos = scipy.signal.butter(spec.order, spec.cutoff, fs=1.0 / period, output="sos")
    pad = 3 * (2 * len(sos) + 1)
    if size <= pad:
        raise ConfigError(
            f"the log is too short to filter: {size} grid points of {period:g} s, the "
            f"order-{spec.order} zero-phase filter needs more than {pad}"
        )

    def filtered(values: FloatArray) -> FloatArray:
        try:
            out = scipy.signal.sosfiltfilt(sos, _on_grid(values, index, size), axis=0)
        except (ValueError, np.linalg.LinAlgError) as exc:
            raise ConfigError(
                f"the filter (cutoff {spec.cutoff:g} Hz, order {spec.order}) cannot run on this "
                f"log's {period:g} s grid: {exc}"
            ) from None
        if not np.all(np.isfinite(out)):
            raise ConfigError(
                f"the filter (cutoff {spec.cutoff:g} Hz, order {spec.order}) is numerically "
                f"unstable on this log's {period:g} s grid; raise the cutoff or lower the order"
            )
        return out

    q = filtered(log.q)
    if log.dq is not None:
        dq = filtered(log.dq)
        velocity = "the log's q̇, filtered"
    else:
        dq = np.gradient(q, period, axis=0)
        velocity = "central differences of the filtered q (the log has no q̇)"
    ddq = np.gradient(dq, period, axis=0)
    tau = filtered(log.tau)
    grid = np.arange(size, dtype=float)

    def back(values: FloatArray) -> FloatArray:
        return np.column_stack(
            [np.interp(index, grid, values[:, j]) for j in range(values.shape[1])]
        )

    trim = spec.trim_seconds
    rel = log.time - log.time[0]
    keep = (rel >= trim - 1e-12) & (rel <= rel[-1] - trim + 1e-12)
    if not keep.any():
        raise ConfigError(
            f"the log ({rel[-1]:g} s) is too short for the filter's edge trim of {trim:g} s "
            "at each end; give a longer log or a smaller [filter] trim"
        )
    gaps = np.diff(np.round(index)) - 1
    info = {
        "filter": spec.describe(),
        "cutoff": spec.cutoff,
        "order": spec.order,
        "grid_period": period,
        "grid_period_source": source,
        "grid_points": size,
        "interpolated_points": int(size - log.n_samples) if size >= log.n_samples else 0,
        "largest_gap": int(gaps.max()) if gaps.size else 0,
        "velocity": velocity,
        "trim": trim,
        "trimmed_samples": int(log.n_samples - np.count_nonzero(keep)),
        "time_base": log.time_base,
        "source": log.source,
    }
    return Signals(
        rel[keep],
        back(q)[keep],
        back(dq)[keep],
        back(ddq)[keep],
        back(tau)[keep],
        log.joint_names,
        info,
    )
