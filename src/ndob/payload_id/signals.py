"""The signals a fit reads from a log: q, q̇, q̈ and τ, filtered alike, without phase.

q̈ is never logged, and differentiating a measured q̇ amplifies its noise by the frequency.
The log's q̇ (or, without one, the central difference of q) and its τ go through the same
zero-phase low-pass filter, a 4th-order Butterworth at `cutoff` Hz run forwards and
backwards (`scipy.signal.sosfiltfilt`: gain |H(f)|², no delay), so the model and the
measurement see the same attenuation; q̈ is the central difference of the filtered q̇
(`numpy.gradient`, second order on the log's own time stamps). q itself is not filtered:
position noise is small and the regressor is smooth in q. `cutoff=None` skips the
filter (noise-free or already filtered data); it must be said explicitly.

The filter assumes evenly spaced samples: a log whose Δt varies by more than `JITTER` of
its median is refused. `trim` samples are dropped at each end, where the forward-backward
filter and the differences are least accurate: 3 / (cutoff Δt) of them (three time
constants of the filter), and one without a filter.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ndob._validate import FloatArray
from ndob.errors import ConfigError

#: Largest spread of Δt (relative to the median) a filtered log may have.
JITTER = 0.05
#: Order of the Butterworth low-pass.
ORDER = 4


@dataclass(frozen=True)
class Signals:
    """What the fit reads: (K,) times and (K, n) q, q̇, q̈, τ, after filtering and trimming."""

    time: FloatArray
    q: FloatArray
    dq: FloatArray
    ddq: FloatArray
    tau: FloatArray
    cutoff: float | None
    trimmed: int


def _cutoff(cutoff: object, period: float) -> float | None:
    if cutoff is None:
        return None
    if isinstance(cutoff, bool) or not isinstance(cutoff, int | float):
        raise ConfigError(f"filter_cutoff must be a number (Hz) or None, got {cutoff!r:.80}")
    value = float(cutoff)
    nyquist = 0.5 / period
    if not 0.0 < value < nyquist:
        raise ConfigError(
            f"filter_cutoff must be in (0, {nyquist:g}) Hz (the log's Nyquist frequency), "
            f"got {cutoff!r}"
        )
    return value


def prepare(log: Any, cutoff: float | None) -> Signals:
    """The fit's signals of a `RobotLog` (module docs)."""
    from scipy.signal import butter, sosfiltfilt

    t: Any = np.asarray(log.time, dtype=np.float64)
    q: Any = np.asarray(log.q, dtype=np.float64)
    tau: Any = np.asarray(log.tau, dtype=np.float64)
    dq_logged = log.dq
    dt = np.diff(t)
    period = float(np.median(dt))
    fc = _cutoff(cutoff, period)
    trim = 1 if fc is None else int(math.ceil(3.0 / (fc * period)))
    if t.size < 2 * trim + 3:
        raise ConfigError(
            f"the log has {t.size} samples; a fit with filter_cutoff = {cutoff!r} drops {trim} "
            f"at each end and needs at least {2 * trim + 3}: record a longer log"
        )
    dq: Any = (
        np.gradient(q, t, axis=0) if dq_logged is None else np.asarray(dq_logged, dtype=np.float64)
    )
    if fc is not None:
        spread = float(np.max(np.abs(dt - period))) / period
        if spread > JITTER:
            raise ConfigError(
                f"the log's sample period varies by {100 * spread:.3g} % of its median "
                f"({period:g} s), more than the {100 * JITTER:g} % a zero-phase filter allows; "
                "resample it or give filter_cutoff = None with filtered signals"
            )
        sos = butter(ORDER, fc, btype="low", fs=1.0 / period, output="sos")
        dq = sosfiltfilt(sos, dq, axis=0)
        tau = sosfiltfilt(sos, tau, axis=0)
    ddq = np.gradient(dq, t, axis=0)
    keep = slice(trim, t.size - trim)
    return Signals(t[keep], q[keep], dq[keep], ddq[keep], tau[keep], fc, trim)
