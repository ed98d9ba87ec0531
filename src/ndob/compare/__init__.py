"""Observers side by side: `ndob compare SCENARIO.toml` (see `ndob.compare.design` for the
`[compare]` section, `ndob.compare.metrics` for what is measured, `ndob.compare.report` for
the outputs; `ComparisonResult.from_table(run_compare(...), scenario).plot()` draws its
bars). Built on the sweep machinery: resumable, local or Dask, Parquet."""

from ndob.compare.design import CompareDesign, parse_design
from ndob.compare.result import ComparisonResult
from ndob.compare.run import run_compare

__all__ = ["CompareDesign", "ComparisonResult", "parse_design", "run_compare"]
