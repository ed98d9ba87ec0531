"""The compiled fast path: the whole sampled-data loop as one numba kernel.

For closed-form models (`Scara`, `PlanarArm`) with ndob's own disturbances, references,
laws and observers, the loop of `ndob.simulation.loop` is lowered to flat int/float arrays
(`lower`, layout in `ndob.fast.layout`) and run by `@njit(cache=True)` kernels that follow
the Python loop operation for operation (fastmath off), sensor noise included (pre-drawn
with the same generator calls):

- `supports(plant, controller, reference, settings) -> (bool, reason)`;
- `simulate_compiled(...) -> SimulationResult`, the same contract as `simulate`;
- `run_batch(items, threads=None) -> list[dict]`: a Monte Carlo over many loops in a
  parallel `prange`, per-sample metrics only (`run_batch_arrays` for arrays; `stack` to
  lower and stack the items once and reuse them);
- `lower(...) -> LoweredLoop | Unsupported`: the flat spec itself.

Two kernels run the same loop. The *generic* one (`kernel_loop`, `kernel_terms`,
`kernel_models`, `kernel_run`) reads what each component is from the spec as it runs. For
SCARA loops, `specialize` generates a kernel for the loop's structure (the component kinds,
not their numbers) as straight-line scalar code: same results to the last bit, 2–3× faster.
`kernel="auto"` (the default everywhere) takes the specialised kernel when there is one and
records the choice (`metadata["kernel"]`, `BatchMetrics.kernel`).

The first call in a fresh environment compiles the generic kernels (about 25–45 s on a
2-core machine) or a specialised one (about 10 s); numba caches them on disk (beside the
sources, and beside the generated modules in `specialize.kernel_directory()`), so later
processes load them in about a second. `_cache.clear_stale_cache` drops the generic cache
when any kernel source changes (numba alone only notices changes to a function's own
file); generated modules are named by a hash of every kernel source, so an edit makes new
ones.

Anything else (Pinocchio or DH models, `NonlinearObserver` with Python callables,
`solve_ivp` plants, subclasses of the supported types) is reported unsupported and stays
on the Python path.
"""

from ndob.fast._cache import clear_stale_cache

clear_stale_cache()

from ndob.fast.api import simulate_compiled, supports  # noqa: E402
from ndob.fast.batch import (  # noqa: E402
    BatchMetrics,
    StackedLoops,
    run_batch,
    run_batch_arrays,
    stack,
)
from ndob.fast.lower import LoweredLoop, Unsupported, lower  # noqa: E402

__all__ = [
    "BatchMetrics",
    "LoweredLoop",
    "StackedLoops",
    "Unsupported",
    "lower",
    "run_batch",
    "run_batch_arrays",
    "simulate_compiled",
    "stack",
    "supports",
]
