"""`ndob sweep SCENARIO.toml [--out DIR] [--workers N | --dask-local N | --scheduler ADDR]
[--samples N] [--quiet]`: run or resume a sweep, write the table, figures and a summary.

Outputs in DIR (default `out/<scenario name>_sweep`): `results.parquet`, `table/part-*.parquet`,
`sweep.json`, `summary.json`, `figures/*.png` and `timeseries/` for the kept samples.
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path
from typing import Any

from ndob.errors import ConfigError


def _clean(value: Any) -> Any:
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: _clean(v) for k, v in value.items()}
    return value


def executor_options(args: argparse.Namespace) -> dict[str, Any]:
    """The executor keywords of `run_sweep` / `run_compare` from --workers, --dask-local and
    --scheduler (`ConfigError` for a combination that makes no sense)."""
    if args.scheduler is not None and args.dask_local is not None:
        raise ConfigError("give either --scheduler or --dask-local, not both")
    dask = args.scheduler is not None or args.dask_local is not None
    if dask and args.workers is not None:
        raise ConfigError(
            "--workers is for the local executor; size a Dask cluster with --dask-local"
        )
    return {
        "executor": "dask" if dask else "local",
        "workers": args.workers,
        "scheduler": args.scheduler,
        "dask_local": args.dask_local,
    }


def run_from_cli(args: argparse.Namespace) -> int:
    """The `sweep` subcommand (arguments: see `ndob.cli.build_parser`)."""
    from ndob.io.files import OutputFolder, out_argument
    from ndob.scenario import load_scenario
    from ndob.sweep.api import run_sweep
    from ndob.sweep.design import parse_design
    from ndob.sweep.figures import write_figures
    from ndob.sweep.summary import summarize

    options = executor_options(args)
    scenario = load_scenario(args.scenario)
    out = out_argument(args.out, Path("out") / f"{scenario.name}_sweep")
    OutputFolder.create(out).refuse_links(("summary.json", "figures"))  # before any run
    table = run_sweep(
        scenario,
        out,
        **options,
        samples=args.samples,
        quiet=args.quiet,
    )
    design = parse_design(scenario, args.samples)
    summary = summarize(table, list(design.cases))
    OutputFolder.create(out).write_text(
        "summary.json", json.dumps(_clean(summary), indent=2) + "\n"
    )
    figures = write_figures(out, table, scenario, design)
    metric = summary["metric"]
    for case, info in summary["cases"].items():
        median = info[f"median_total_{metric}"]
        text = "–" if median is None else f"{median:.4g}"
        print(
            f"{case:>18}: median total {metric} {text}, diverged {info['diverged']}, failed {info['failed']}"
        )
    for pair, info in summary["versus"].items():
        better, base = pair.split("<")
        share = "–" if info["fraction"] is None else f"{100 * info['fraction']:.1f} %"
        print(f"{better} beats {base} on total {metric} in {share} of {info['samples']} samples")
    print(
        f"wrote {out}/results.parquet ({len(table)} rows), summary.json and {len(figures)} figures"
    )
    return 0
