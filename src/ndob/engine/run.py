"""Run packed loops: one (recorded) or many (metrics only, in parallel), compiled or not.

- `run_single(spec, how)`: the whole loop, every series recorded; `how` is "compiled" (the
  composed module) or "interpreted" (the same source in Python).
- `run_batch(specs, threads)`: many loops through the compiled `run_many` (a numba
  `prange`), grouped by structure; each group runs in its own composed module. Samples of
  a batch must share the number of joints and of control periods.

Both return plain arrays; `ndob.simulation.run` turns them into results.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numba
import numpy as np

from ndob.engine import compose, precompile
from ndob.engine import layout as L
from ndob.engine.spec import LoopSpec
from ndob.errors import ConfigError

#: Pre-drawn random numbers per chunk of batch samples are kept below this many bytes.
RANDOM_CHUNK_BYTES = 256 * 2**20


@dataclass(frozen=True)
class RunOutput:
    """What one loop produced: the record (7, K, n) (K = 0 unless recorded), the metrics
    (N_METRICS, n), the number of recorded instants, and the divergence (code, joint, value)."""

    record: np.ndarray
    metrics: np.ndarray
    count: int
    code: int
    joint: int
    value: float


def _arrays(spec: LoopSpec, buffer_size: Any) -> tuple[np.ndarray, ...]:
    i = spec.ints
    n = spec.n_joints
    randoms = spec.randoms()
    if randoms.size == 0:
        randoms = np.zeros((spec.steps + 1, 0))
    work = np.zeros(max(1, int(i[L.H_NWS])))
    buf = np.zeros(buffer_size(n, int(i[L.H_NZ]), int(i[L.H_NXO]), int(i[L.H_NXS])))
    z0 = spec.initial_disturbance_state if spec.initial_disturbance_state.size else np.zeros(0)
    return spec.initial_position, spec.initial_velocity, z0, randoms, work, buf


def run_single(spec: LoopSpec, how: str = "compiled", record: bool = True) -> RunOutput:
    """Run one loop (see module docs)."""
    if how == "compiled":
        module = compose.compiled(spec)
        precompile.ensure_compiled(spec, module, "run_loop")
        run, size = module.run_loop, module.buffer_size
    elif how == "interpreted":
        namespace = compose.interpreted(spec)
        run, size = namespace["run_loop"], namespace["buffer_size"]
    else:
        raise ConfigError(f"how must be 'compiled' or 'interpreted', got {how!r}")
    q0, dq0, z0, randoms, work, buf = _arrays(spec, size)
    n = spec.n_joints
    rec = np.zeros((len(L.RECORDED), spec.steps + 1 if record else 0, n))
    out = np.zeros((L.N_METRICS, n))
    count, code, joint, value = run(
        spec.ints, spec.floats, q0, dq0, z0, randoms, rec, out, work, buf
    )
    return RunOutput(rec, out, int(count), int(code), int(joint), float(value))


@dataclass(frozen=True)
class BatchOutput:
    """Per-sample metrics (S, N_METRICS, n), status (S, 3: count, code, joint), values (S,)."""

    metrics: np.ndarray
    status: np.ndarray
    values: np.ndarray


def _stack(specs: Sequence[LoopSpec], rows: np.ndarray) -> tuple[np.ndarray, ...]:
    chosen = [specs[s] for s in rows]
    ints = np.zeros((len(chosen), max(sp.ints.size for sp in chosen)), dtype=np.int64)
    floats = np.zeros((len(chosen), max(max(sp.floats.size for sp in chosen), 1)))
    nz = max(sp.initial_disturbance_state.size for sp in chosen)
    z0 = np.zeros((len(chosen), nz))
    for k, sp in enumerate(chosen):
        ints[k, : sp.ints.size] = sp.ints
        floats[k, : sp.floats.size] = sp.floats
        z0[k, : sp.initial_disturbance_state.size] = sp.initial_disturbance_state
    q0 = np.array([sp.initial_position for sp in chosen])
    dq0 = np.array([sp.initial_velocity for sp in chosen])
    nr = int(chosen[0].ints[L.H_NR])
    randoms = np.zeros((len(chosen), chosen[0].steps + 1, nr))
    if nr:
        for k, sp in enumerate(chosen):
            randoms[k] = sp.randoms()
    return ints, floats, q0, dq0, z0, randoms


def run_batch(specs: Sequence[LoopSpec], threads: int | None = None) -> BatchOutput:
    """Metrics of every loop, compiled, in parallel (see module docs)."""
    if not specs:
        raise ConfigError("a batch needs at least one sample")
    first = specs[0]
    for k, sp in enumerate(specs):
        if sp.n_joints != first.n_joints or sp.steps != first.steps:
            raise ConfigError(
                f"batch sample {k} has {sp.n_joints} joints and {sp.steps} control periods, "
                f"sample 0 has {first.n_joints} and {first.steps}; a batch must share both"
            )
    count, n = len(specs), first.n_joints
    metrics = np.zeros((count, L.N_METRICS, n))
    status = np.zeros((count, 3), dtype=np.int64)
    values = np.zeros(count)
    groups: dict[Any, list[int]] = {}
    for k, sp in enumerate(specs):
        groups.setdefault(sp.structure.key(), []).append(k)
    if len(groups) > 1:  # several structures: their batch loops compile side by side
        precompile.precompile([specs[m[0]] for m in groups.values()], entry="run_many")
    previous = numba.get_num_threads()
    if threads is not None:
        numba.set_num_threads(int(threads))
    try:
        for members in groups.values():
            module = compose.compiled(specs[members[0]])
            precompile.ensure_compiled(specs[members[0]], module, "run_many")
            nr = int(specs[members[0]].ints[L.H_NR])
            per_sample = (first.steps + 1) * max(nr, 1) * 8
            chunk = max(1, RANDOM_CHUNK_BYTES // per_sample) if nr else len(members)
            for lo in range(0, len(members), chunk):
                rows = np.array(members[lo : lo + chunk])
                ints, floats, q0, dq0, z0, randoms = _stack(specs, rows)
                m = np.zeros((rows.size, L.N_METRICS, n))
                st = np.zeros((rows.size, 3), dtype=np.int64)
                v = np.zeros(rows.size)
                module.run_many(ints, floats, q0, dq0, z0, randoms, np.zeros((7, 0, n)), m, st, v)
                metrics[rows], status[rows], values[rows] = m, st, v
    finally:
        numba.set_num_threads(previous)
    return BatchOutput(metrics, status, values)
