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

The first call in a fresh environment compiles the kernels (about 25–45 s on a 2-core
machine); numba caches them on disk beside the sources, so later processes load them in
about a second. `_cache.clear_stale_cache` drops that cache when any kernel source changes
(numba alone only notices changes to a function's own file).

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
