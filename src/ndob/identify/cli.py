"""`ndob identify LOG.toml --out DIR`: identify a model from a measured log (module
`ndob.identify.config` documents the file; `ndob.identify.report` the outputs)."""

from __future__ import annotations

import argparse

from ndob.identify.config import load_identify_file
from ndob.identify.report import write_identify
from ndob.identify.run import run_identification
from ndob.io.files import check_out_argument


def run_from_cli(args: argparse.Namespace) -> int:
    """`ndob identify`: identify the model the file describes, write it to `--out` and print
    each friction form's RMS torque residual per joint; returns the exit status (0)."""
    check_out_argument(args.out)  # before the work: an empty --out would mean "."
    spec = load_identify_file(args.log)
    run = run_identification(
        spec.log, spec.model, spec.split, spec.filter, spec.options, spec.sweep
    )
    write_identify(run, args.out, spec.model_name, figures=not args.no_figures)
    ev = run.main
    part = "held-out" if ev.held is not None else "fit"
    for form in ev.identification.forms:
        values = ", ".join(f"{v:.3g}" for v in ev.residual[(form, part)])
        print(f"{form:>16}: {part} RMS residual per joint [{values}] N·m")
    print(
        f"identified in {run.seconds['total']:.1f} s; wrote {args.out}/report.md, model.urdf, "
        "friction.toml, Parquet tables and figures"
    )
    return 0
