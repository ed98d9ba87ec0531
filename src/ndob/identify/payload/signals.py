"""The signals a payload fit reads from a log: q, q̇, q̈ and τ.

With a cutoff, they are `ndob.identify.filtering.prepare`'s, the one filter of ndob's
identification (a zero-phase Butterworth on q, q̇ and τ alike on the log's grid, q̈ by
central differences of the filtered q̇, 3 / cutoff s dropped at each end), so a payload is
fitted on signals made exactly as the links' parameters are. `cutoff=None`, which must be
said explicitly, skips the filter for noise-free or already filtered data: q̇ is the log's
(or the central difference of q), q̈ its central difference on the log's own stamps, and
one sample is dropped at each end.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ndob.errors import ConfigError
from ndob.identify.signals import Signals


def _cutoff(cutoff: object) -> float | None:
    if cutoff is None:
        return None
    if isinstance(cutoff, bool) or not isinstance(cutoff, int | float):
        raise ConfigError(f"filter_cutoff must be a number (Hz) or None, got {cutoff!r:.80}")
    return float(cutoff)


def prepare(log: Any, cutoff: float | None) -> Signals:
    """The fit's signals of a `RobotLog` (module docs): `ndob.identify`'s `Signals`, with
    the cutoff used (None: unfiltered) in `info["cutoff"]`."""
    from ndob.identify.filtering import FilterSpec
    from ndob.identify.filtering import prepare as filtered

    fc = _cutoff(cutoff)
    if fc is not None:
        try:
            return filtered(log, FilterSpec(fc))  # its info["cutoff"] is fc
        except ConfigError as exc:
            raise ConfigError(f"filter_cutoff = {cutoff!r}: {exc}") from None
    t = np.asarray(log.time, dtype=np.float64)
    if t.size < 5:
        raise ConfigError(
            f"the log has {t.size} samples; a fit needs at least 5: record a longer log"
        )
    q = np.asarray(log.q, dtype=np.float64)
    dq = np.gradient(q, t, axis=0) if log.dq is None else np.asarray(log.dq, dtype=np.float64)
    ddq = np.gradient(dq, t, axis=0)
    keep = slice(1, t.size - 1)
    tau = np.asarray(log.tau, dtype=np.float64)
    info = {"cutoff": None, "filter": "none (filter_cutoff = None)"}
    return Signals(t[keep], q[keep], dq[keep], ddq[keep], tau[keep], log.joint_names, info)
