"""`ndob excite EXCITE.toml --out DIR [--no-figures]`: design an excitation trajectory and
write `excitation.toml`, `report.md` and its figure (`ndob.identify.excite.report`)."""

from __future__ import annotations

import argparse


def run_from_cli(args: argparse.Namespace) -> int:
    """`ndob excite`: design the excitation the file describes and write it to `--out`;
    returns the exit status (0)."""
    from ndob.errors import ConfigError
    from ndob.identify.excite import design_excitation
    from ndob.identify.excite.config import load_excite_file
    from ndob.identify.excite.report import write_excitation
    from ndob.io.files import check_out_argument

    check_out_argument(args.out)
    spec = load_excite_file(args.excite)
    try:
        result = design_excitation(spec.model, **spec.arguments)
    except ConfigError as exc:  # the API's messages name the key; this names the file
        raise ConfigError(f"{spec.source}: {exc}") from None
    write_excitation(result, args.out, spec.model_name, figures=not args.no_figures)
    print(
        f"cond of the base regressor: {result.condition_number:.4g} (random feasible start "
        f"{result.initial_condition_number:.4g}); period {result.period:.4g} s; "
        f"designed in {result.seconds:.1f} s"
    )
    print(f"wrote {args.out}/excitation.toml, report.md and excitation.png")
    return 0
