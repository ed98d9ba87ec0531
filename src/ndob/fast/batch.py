"""Monte Carlo through the compiled kernel: many loops, metrics only, in parallel.

    metrics = run_batch([(plant, controller, reference, settings), ...], threads=2)
    metrics[0]["rms_error"]  # per joint, as compute_metrics(simulate(...)).to_dict()

Samples are lowered (`ndob.fast.lower`) and stacked into 2-D spec arrays (`stack`); each row
is padded to the longest spec, which is harmless because every block is addressed by its
own offsets. Samples may differ in any parameter and even in structure, but must share the
number of joints and of control periods. Memory is O(samples × joints), plus, only while
sensor noise is on, the pre-drawn noise of one chunk of samples at a time.

Samples are grouped by structure (`specialize.structure_key`). With `kernel="auto"` (the
default) a group runs in the kernel generated for its structure when there is one
(`ndob.fast.specialize`; the same numbers as the generic kernel, about 2–4× sooner), else
in the generic kernel; `BatchMetrics.kernel` says which, per sample.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numba
import numpy as np

from ndob.errors import ConfigError
from ndob.fast import layout as L
from ndob.fast import specialize
from ndob.fast.kernel_run import run_many
from ndob.fast.lower import LoweredLoop, Unsupported, lower

#: Pre-drawn noise per chunk of samples is kept below this many bytes.
NOISE_CHUNK_BYTES = 256 * 2**20


@dataclass(frozen=True)
class StackedLoops:
    """Lowered loops as stacked arrays: one row per sample (see module docs)."""

    ints: np.ndarray  # (S, max int length)
    floats: np.ndarray  # (S, max float length)
    initial_position: np.ndarray  # (S, n)
    initial_velocity: np.ndarray  # (S, n)
    noisy: np.ndarray  # (S,) bool
    seeds: np.ndarray  # (S,) int
    steps: int
    structure: np.ndarray  # (S,) index into `structures`
    structures: tuple[tuple[int, ...], ...]  # distinct `specialize.structure_key`s

    @property
    def n_samples(self) -> int:
        return int(self.ints.shape[0])

    @property
    def n_joints(self) -> int:
        return int(self.initial_position.shape[1])


@dataclass(frozen=True)
class BatchMetrics:
    """Per-sample metrics, each (S, n), with `diverged` (S,) and `recorded` instants (S,)."""

    rms_error: np.ndarray
    max_error: np.ndarray
    steady_state_error: np.ndarray
    disturbance_rms_error: np.ndarray
    control_effort: np.ndarray
    diverged: np.ndarray
    recorded: np.ndarray
    kernel: tuple[str, ...] = ()  # per sample: "specialized" or "generic"

    def to_dicts(self) -> list[dict[str, object]]:
        """One dict per sample: the keys of `JointMetrics.to_dict()` plus the two flags."""
        out = []
        for s in range(self.diverged.shape[0]):
            row: dict[str, object] = {name: getattr(self, name)[s].tolist() for name in L.METRICS}
            row["diverged"] = bool(self.diverged[s])
            row["recorded"] = int(self.recorded[s])
            if self.kernel:
                row["kernel"] = self.kernel[s]
            out.append(row)
        return out


Item = LoweredLoop | tuple[object, object, object, object]


def _as_lowered(index: int, item: Item) -> LoweredLoop:
    if isinstance(item, LoweredLoop):
        return item
    lowered = lower(*item)  # type: ignore[arg-type]
    if isinstance(lowered, Unsupported):
        raise ConfigError(f"batch sample {index} has no compiled form: {lowered.reason}")
    return lowered


def stack(items: Sequence[Item]) -> StackedLoops:
    """Stack lowered loops or (plant, controller, reference, settings) tuples."""
    loops = [_as_lowered(i, item) for i, item in enumerate(items)]
    if not loops:
        raise ConfigError("a batch needs at least one sample")
    first = loops[0]
    for i, lp in enumerate(loops):
        if lp.n_joints != first.n_joints or lp.steps != first.steps:
            raise ConfigError(
                f"batch sample {i} has {lp.n_joints} joints and {lp.steps} control periods, "
                f"sample 0 has {first.n_joints} and {first.steps}; a batch must share both"
            )
    ints = np.zeros((len(loops), max(lp.ints.size for lp in loops)), dtype=np.int64)
    floats = np.zeros((len(loops), max(lp.floats.size for lp in loops)))
    keys: dict[tuple[int, ...], int] = {}
    structure = np.zeros(len(loops), dtype=np.int64)
    for s, lp in enumerate(loops):
        ints[s, : lp.ints.size] = lp.ints
        floats[s, : lp.floats.size] = lp.floats
        structure[s] = keys.setdefault(specialize.structure_key(lp.ints), len(keys))
    return StackedLoops(
        ints=ints,
        floats=floats,
        initial_position=np.array([lp.initial_position for lp in loops]),
        initial_velocity=np.array([lp.initial_velocity for lp in loops]),
        noisy=np.array([lp.noisy for lp in loops]),
        seeds=np.array([lp.seed for lp in loops], dtype=np.int64),
        steps=first.steps,
        structure=structure,
        structures=tuple(keys),
    )


def _noise(batch: StackedLoops, rows: np.ndarray) -> np.ndarray:
    n = batch.n_joints
    if not batch.noisy[rows].any():
        return np.zeros((rows.size, 0, 2, n))
    out = np.zeros((rows.size, batch.steps + 1, 2, n))
    for i, s in enumerate(rows):
        if batch.noisy[s]:
            rng = np.random.default_rng(int(batch.seeds[s]))
            out[i] = rng.standard_normal((batch.steps + 1, 2, n))
    return out


def _kernel(key: tuple[int, ...], choice: str) -> tuple[Callable[..., None], str]:
    """The batch kernel for one structure and the label recorded for its samples."""
    module = specialize.select(np.array(key), choice)
    return (run_many, "generic") if module is None else (module.run_many, "specialized")


def run_batch_arrays(
    items: StackedLoops | Sequence[Item], threads: int | None = None, kernel: str = "auto"
) -> BatchMetrics:
    """Metrics of every sample as arrays (see `BatchMetrics`); `threads` numba threads.

    `threads=None` uses numba's current setting (all cores unless changed); the previous
    setting is restored afterwards. `kernel` is "auto", "specialized" or "generic" (see
    the module docs).
    """
    batch = items if isinstance(items, StackedLoops) else stack(items)
    count, n = batch.n_samples, batch.n_joints
    metrics = np.zeros((count, L.N_METRICS, n))
    status = np.zeros((count, 3), dtype=np.int64)
    values = np.zeros(count)
    labels = [""] * count
    chunk = count
    if batch.noisy.any():
        chunk = max(1, NOISE_CHUNK_BYTES // ((batch.steps + 1) * 2 * n * 8))
    previous = numba.get_num_threads()
    if threads is not None:
        numba.set_num_threads(int(threads))
    try:
        for group, key in enumerate(batch.structures):
            members = np.flatnonzero(batch.structure == group)
            run, label = _kernel(key, kernel)
            for lo in range(0, members.size, chunk):
                rows = members[lo : lo + chunk]
                part_metrics = np.zeros((rows.size, L.N_METRICS, n))
                part_status = np.zeros((rows.size, 3), dtype=np.int64)
                part_values = np.zeros(rows.size)
                run(
                    batch.ints[rows],
                    batch.floats[rows],
                    batch.initial_position[rows],
                    batch.initial_velocity[rows],
                    _noise(batch, rows),
                    np.zeros((len(L.RECORDED), 0, n)),
                    part_metrics,
                    part_status,
                    part_values,
                    L.workspace_size(n),
                )
                metrics[rows], status[rows], values[rows] = part_metrics, part_status, part_values
                for s in rows:
                    labels[s] = label
    finally:
        numba.set_num_threads(previous)
    per_metric = {name: metrics[:, m, :] for m, name in enumerate(L.METRICS)}
    return BatchMetrics(
        diverged=status[:, 1] != L.OK, recorded=status[:, 0], kernel=tuple(labels), **per_metric
    )


def run_batch(
    items: StackedLoops | Sequence[Item], threads: int | None = None, kernel: str = "auto"
) -> list[dict[str, object]]:
    """Metric dicts, one per sample, in order (see `BatchMetrics.to_dicts`)."""
    return run_batch_arrays(items, threads, kernel).to_dicts()
