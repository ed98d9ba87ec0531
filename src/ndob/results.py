"""One labelled result object for every simulation (`SimulationResult`).

Plotting (`ndob.plots`), reports and file formats read this object; it knows nothing
about them except its own CSV/JSON round trip and `plot()`, which hands it to
`ndob.plots.timeseries` (matplotlib is imported then, not with this module).

Arrays are sampled at the control instants t_k = k T (k = 0..N), one row per instant:

| field          | meaning                                                  | shape |
|----------------|----------------------------------------------------------|-------|
| `t`            | time, s                                                  | (N+1,)   |
| `q`, `dq`      | true joint positions and velocities of the plant         | (N+1, n) |
| `q_d`, `dq_d`  | reference position and velocity                          | (N+1, n) |
| `tau`          | commanded torque, held over [t_k, t_k+1)                 | (N+1, n) |
| `tau_d`        | true lumped disturbance, as the controller's model sees it | (N+1, n) |
| `tau_hat`      | the observer's estimate τ̂_d (zeros without an observer)  | (N+1, n) |
| `lyapunov`     | V of Theorem 1's proof (NaN unless the paper's observer) | (N+1,)   |
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ndob._validate import FloatArray

if TYPE_CHECKING:
    from collections.abc import Sequence

    from matplotlib.figure import Figure

    from ndob.io.files import OutputFolder

SERIES = ("q", "dq", "q_d", "dq_d", "tau", "tau_d", "tau_hat")


@dataclass(frozen=True)
class SimulationResult:
    """The labelled time series of one closed-loop run (see module docs)."""

    t: FloatArray
    q: FloatArray
    dq: FloatArray
    q_d: FloatArray
    dq_d: FloatArray
    tau: FloatArray
    tau_d: FloatArray
    tau_hat: FloatArray
    lyapunov: FloatArray
    joint_names: tuple[str, ...]
    joint_kinds: tuple[str, ...]
    metadata: dict[str, Any] = field(default_factory=dict)
    diverged: bool = False
    error: str | None = None

    @property
    def n_joints(self) -> int:
        return len(self.joint_names)

    @property
    def position_error(self) -> FloatArray:
        """Δq = q_d − q."""
        return self.q_d - self.q

    @property
    def estimation_error(self) -> FloatArray:
        """Δτ_d = τ_d − τ̂_d."""
        return self.tau_d - self.tau_hat

    def plot(
        self,
        joints: Sequence[int | str] | None = None,
        show: Sequence[str] | None = None,
        fig: Figure | None = None,
    ) -> tuple[Figure, np.ndarray]:
        """The figure to look at first: one row per joint, q and q_d, then τ_d and τ̂_d when
        an observer ran. `joints`: names or 0-based indices (default all); `show`: the
        columns, among "position" and "disturbance"; `fig`: an empty figure to draw into.
        Returns (figure, axes of shape (joints, columns)) for further styling."""
        from ndob.plots.timeseries import simulation_figure

        return simulation_figure(self, joints, show, fig)

    def truncated(self, count: int) -> SimulationResult:
        """The first `count` samples (used to keep the partial result of a diverged run)."""
        arrays = {name: getattr(self, name)[:count] for name in ("t", *SERIES, "lyapunov")}
        return replace(self, **arrays)

    def columns(self) -> dict[str, FloatArray]:
        """The series as named columns: `t`, `q[q1]`, ..., `tau_hat[q3]`, `lyapunov`."""
        columns: dict[str, FloatArray] = {"t": self.t}
        for name in SERIES:
            data = getattr(self, name)
            for j, joint in enumerate(self.joint_names):
                columns[f"{name}[{joint}]"] = data[:, j]
        columns["lyapunov"] = self.lyapunov
        return columns

    def to_dataframe(self) -> Any:
        """Wide pandas table indexed by t, columns like `q[q1]`, `tau_hat[q3]`, `lyapunov`."""
        import pandas as pd

        columns = self.columns()
        t = columns.pop("t")
        return pd.DataFrame(columns, index=pd.Index(t, name="t"))

    def save(
        self, directory: str | Path | OutputFolder, stem: str = "timeseries"
    ) -> tuple[Path, Path]:
        """Write `<stem>.csv` (the data frame) and `<stem>.json` (metadata) into `directory`
        (an output folder: `ndob.io.files`). Returns both paths."""
        from ndob.io.files import OutputFolder, check_name

        out = OutputFolder.create(directory)
        check_name(stem, "time-series name")
        import pyarrow as pa
        import pyarrow.csv as pa_csv

        # pyarrow's writer: every float in its shortest round-trip form, ten times faster
        # than pandas' formatter (which would also round to the format given).
        # Arrays from raw buffers: `pa.array` would import pandas (a third of a second) only
        # to ask whether the input is a pandas series.
        columns = {
            name: np.ascontiguousarray(data, dtype=np.float64)
            for name, data in self.columns().items()
        }
        table = pa.Table.from_arrays(
            [
                pa.Array.from_buffers(pa.float64(), data.size, [None, pa.py_buffer(data)])
                for data in columns.values()
            ],
            names=list(columns),
        )
        with out.atomic(f"{stem}.csv") as handle:
            pa_csv.write_csv(table, handle)
        meta = {
            "joint_names": list(self.joint_names),
            "joint_kinds": list(self.joint_kinds),
            "diverged": self.diverged,
            "error": self.error,
            "metadata": self.metadata,
        }
        json_path = out.write_text(f"{stem}.json", json.dumps(meta, indent=2, default=_jsonable))
        return out.file(f"{stem}.csv"), json_path

    @classmethod
    def load(cls, directory: str | Path, stem: str = "timeseries") -> SimulationResult:
        """Read back what `save` wrote."""
        base = Path(directory)
        import pandas as pd

        meta = json.loads((base / f"{stem}.json").read_text())
        frame = pd.read_csv(base / f"{stem}.csv", index_col="t")
        return cls.from_table(frame, meta, frame.index.to_numpy(dtype=float))

    @classmethod
    def from_table(cls, frame: Any, meta: dict[str, Any], t: FloatArray) -> SimulationResult:
        """Rebuild a result from `to_dataframe()`-style columns and the metadata `save` writes."""
        names = tuple(meta["joint_names"])
        arrays = {name: frame[[f"{name}[{j}]" for j in names]].to_numpy() for name in SERIES}
        return cls(
            t=t,
            lyapunov=frame["lyapunov"].to_numpy(dtype=float),
            joint_names=names,
            joint_kinds=tuple(meta["joint_kinds"]),
            metadata=meta["metadata"],
            diverged=meta["diverged"],
            error=meta["error"],
            **arrays,
        )


def _jsonable(value: Any) -> Any:
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, Path):
        return str(value)
    return str(value)
