"""Monte Carlo and grid sweeps over scenario parameters, resumable, local or on Dask.

    from ndob.sweep import run_sweep, rerun_sample, parse_design
    table = run_sweep("scenarios/scara_montecarlo.toml", "out/mc")   # pandas.DataFrame
    rows = rerun_sample("scenarios/scara_montecarlo.toml", 17)       # {case: row}, same numbers

- `design`: the `[sweep]` syntax (distributions, grids, parameter paths) and `parse_design`;
- `samples`: sample i's generator (`SeedSequence(seed).spawn(N)[i]`), values, rows;
- `executors`: local process pool or Dask; `store`: Parquet parts, resume, fingerprint;
- `progress`, `summary`, `figures`, `cli`.
"""

from ndob.sweep.api import run_sweep
from ndob.sweep.design import Design, Distribution, GridAxis, parse_design
from ndob.sweep.samples import rerun_sample, sample_values

__all__ = [
    "Design",
    "Distribution",
    "GridAxis",
    "parse_design",
    "rerun_sample",
    "run_sweep",
    "sample_values",
]
