"""`ndob tune`: recommend each observer family's bandwidth for a requirement (docs/tuning.md).

    ndob tune --model scara --period 1e-3 --kp 100 --kv 20 --position-std 1e-5 \\
        --velocity-std 2e-3 --delay 0.05 [--out DIR] [--json]
    ndob tune --scenario my.toml --noise 0.05

Prints the table (bandwidth, gains, predicted delay, τ̂ noise, detection delay, stability
margin per family) and Theorem 1's check; `--out DIR` writes `tuning.md`, `tuning.json` and
`tuned.toml` (a scenario with one case per family). The arguments are declared in
`ndob.cli` with every other command's, so that building the parser loads no numerics.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

from ndob.errors import ConfigError


def _setup(args: argparse.Namespace) -> tuple[Any, dict[str, Any] | None]:
    from ndob.tune.api import setup_for_model, setup_from_scenario
    from ndob.tune.predict import Setup

    noise_given = args.position_std is not None or args.velocity_std is not None
    if args.log is not None and noise_given:
        raise ConfigError("give either --log or --position-std/--velocity-std, not both")
    if args.scenario is not None:
        extra = [k for k in ("period", "kp", "kv") if getattr(args, k) is not None]
        if extra:
            raise ConfigError(f"--scenario sets the gains and period; drop --{', --'.join(extra)}")
        setup, robot = setup_from_scenario(args.scenario, args.case)
        setup = Setup(
            setup.model,
            setup.q0,
            setup.control_period,
            setup.law,
            *_noise(args, setup.position_std, setup.velocity_std),
            args.gamma,
        )
        return setup, robot
    missing = [k for k in ("period", "kp", "kv") if getattr(args, k) is None]
    if missing:
        raise ConfigError(f"--model needs --{', --'.join(missing)}")
    sq, sv = _noise(args, None, None)
    return setup_for_model(
        args.model, args.period, args.kp, args.kv, args.q0, sq, sv, args.gamma
    ), None


def _noise(args: argparse.Namespace, sq: Any, sv: Any) -> tuple[Any, Any]:
    if args.log is not None:
        from ndob.logs.info import load_any
        from ndob.tune.noise import noise_from_log

        return noise_from_log(load_any(args.log, None))
    sq = args.position_std if args.position_std is not None else sq
    sv = args.velocity_std if args.velocity_std is not None else sv
    if sq is None or sv is None:
        raise ConfigError("give the sensor noise: --position-std and --velocity-std, or --log")
    return sq, sv


def run_from_cli(args: argparse.Namespace) -> int:
    """The `tune` subcommand (arguments: `add_arguments`)."""
    from ndob.tune.api import tune
    from ndob.tune.search import Requirement

    setup, robot = _setup(args)
    kind, value = next(
        (k, getattr(args, k))
        for k in ("delay", "noise", "detection")
        if getattr(args, k) is not None
    )
    requirement = Requirement(kind, value, args.step, args.threshold_sigmas)  # type: ignore[arg-type]
    families = None if args.families is None else tuple(k.strip() for k in args.families.split(","))
    result = tune(setup, requirement, families, robot)
    data = result.to_dict()
    text = result.table()
    if args.out is not None:
        from ndob.io.files import OutputFolder

        folder = OutputFolder.create(Path(args.out))
        with folder.lock("a tuning"):
            folder.write_text("tuning.md", text + "\n")
            folder.write_text("tuning.json", json.dumps(data, indent=2, allow_nan=False) + "\n")
            folder.write_text("tuned.toml", result.scenario_toml())
    print(json.dumps(data, indent=2, allow_nan=False) if args.json else text)
    return 0
