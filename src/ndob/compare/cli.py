"""`ndob compare SCENARIO.toml [--out DIR] [--workers N | --dask-local N | --scheduler ADDR]
[--no-timing] [--quiet]`: run or resume a comparison, then write its tables, figures,
`compare.md` and `report.html` (outputs: `ndob.compare.report`; default DIR
`out/<scenario name>_compare`)."""

from __future__ import annotations

import argparse
from pathlib import Path


def run_from_cli(args: argparse.Namespace) -> int:
    """`ndob compare`: run the scenario's `[compare]` design into `--out`, write the report
    and figures, and print the overview; returns the exit status (0)."""
    from ndob.compare.design import parse_design
    from ndob.compare.report import WRITES, observer_timing, write_report
    from ndob.compare.run import run_compare
    from ndob.io.files import OutputFolder, out_argument
    from ndob.scenario import load_scenario
    from ndob.sweep.cli import executor_options

    options = executor_options(args)
    scenario = load_scenario(args.scenario)
    design = parse_design(scenario)
    out = out_argument(args.out, Path("out") / f"{scenario.name}_compare")
    OutputFolder.create(out).refuse_links(WRITES)  # before anything compiles or runs
    table = run_compare(scenario, out, **options, quiet=args.quiet)
    timing = None if args.no_timing else observer_timing(scenario, design)
    report = write_report(out, scenario, design, table, timing)
    print(report["overview"])
    print(
        f"wrote {out}/results.parquet ({len(table)} rows), summary.parquet, compare.md, "
        f"report.html and {len(report['figures'])} figures"
    )
    return 0
