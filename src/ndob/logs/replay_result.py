"""`ReplayResult`: what each observer estimated over one log, labelled."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ndob._validate import FloatArray


@dataclass(frozen=True, eq=False)
class ReplayResult:
    """τ̂_d of several observers over one log, side by side.

    Attributes:
        t: (N,) s, the log's time.
        tau: (N, n) the measured joint torque the observers were fed.
        tau_hat: observer name → (N, n) its τ̂_d at each sample.
        dq: (N, n) the q̇ the observers read (the log's, or the velocity estimator's).
        joint_names: n names.
        joint_kinds: n kinds, "revolute" or "prismatic" (the model's).
        metadata: the log's source and time base, each observer's class and path, the
            tuning period, how the reference rows were filled.
    """

    t: FloatArray
    tau: FloatArray
    tau_hat: Mapping[str, FloatArray]
    dq: FloatArray
    joint_names: tuple[str, ...]
    joint_kinds: tuple[str, ...]
    metadata: Mapping[str, Any] = field(default_factory=dict)

    @property
    def observers(self) -> tuple[str, ...]:
        return tuple(self.tau_hat)

    @property
    def n_joints(self) -> int:
        return len(self.joint_names)

    def plot(
        self,
        joints: Sequence[int | str] | None = None,
        detection: Mapping[str, Any] | None = None,
        fig: Any = None,
    ) -> tuple[Any, np.ndarray]:
        """The figure to look at first: one panel per joint, the measured τ and every
        observer's τ̂_d over t − t₀. `detection`: observer → its
        `ndob.logs.replay_detect.ContactReport`, to draw each watched joint's ±θ and the
        contacts found; `joints`: names or 0-based indices; `fig`: an empty figure to draw
        into. Returns (figure, the panels as a 1-D array) for further styling."""
        from ndob.plots.replay import replay_figure

        return replay_figure(self, joints, detection, fig)

    def columns(self) -> dict[str, FloatArray]:
        """`t`, `tau[joint]`, then `tau_hat.<observer>[joint]` for every observer."""
        out: dict[str, FloatArray] = {"t": self.t}
        for j, name in enumerate(self.joint_names):
            out[f"tau[{name}]"] = self.tau[:, j]
        for obs, est in self.tau_hat.items():
            for j, name in enumerate(self.joint_names):
                out[f"tau_hat.{obs}[{name}]"] = est[:, j]
        return out

    def to_dataframe(self) -> Any:
        """The columns as a pandas DataFrame."""
        import pandas as pd

        return pd.DataFrame(self.columns())

    def summary(self, observer: str) -> dict[str, FloatArray]:
        """Per joint: RMS, max |τ̂| and the 99.9th percentile of |τ̂| of one observer (on a
        contact-free log, the false-alarm baselines of a threshold)."""
        est = np.abs(self.tau_hat[observer])
        return {
            "rms": np.sqrt(np.mean(est**2, axis=0)),
            "max": np.max(est, axis=0),
            "p99.9": np.percentile(est, 99.9, axis=0),
        }
