"""`ndob tune`: recommend each observer family's bandwidth for a requirement (docs/tuning.md).

    ndob tune --model scara --period 1e-3 --kp 100 --kv 20 --position-std 1e-5 \\
        --velocity-std 2e-3 --delay 0.05 [--out DIR] [--json]
    ndob tune --scenario my.toml --noise 0.05

Prints the table (bandwidth, gains, predicted delay, τ̂ noise, detection delay, stability
margin per family) and Theorem 1's check; `--out DIR` writes `tuning.md`, `tuning.json` and
`tuned.toml` (a scenario with one case per family).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

from ndob.errors import ConfigError


def numbers(text: str) -> float | list[float]:
    """A number, or comma-separated numbers (one per joint)."""
    try:
        values = [float(v) for v in text.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected a number or numbers separated by commas, got {text!r}"
        ) from None
    return values[0] if len(values) == 1 else values


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The subcommand's arguments."""
    parser.description = (
        "For each observer family, the bandwidth that meets a requirement on the estimation "
        "delay (63 % of a step), the τ̂ noise or the collision-detection delay, predicted "
        "from the sampled closed loop at rest with computed torque, with the predicted "
        "delay, noise and stability margin, Theorem 1's check and a scenario that runs the "
        "recommendations (docs/tuning.md)."
    )
    robot = parser.add_mutually_exclusive_group(required=True)
    robot.add_argument("--model", help="a bundled robot (ndob models), e.g. scara or panda")
    robot.add_argument(
        "--scenario",
        help="a scenario file: its controller model, law gains, control period, [noise] and "
        "q0 = the reference at t = 0",
    )
    parser.add_argument("--case", default=None, help="with --scenario: the case (default: first)")
    parser.add_argument("--period", type=float, help="control period T, s (with --model)")
    parser.add_argument("--kp", type=numbers, help="computed torque K_p: a number or a diagonal")
    parser.add_argument("--kv", type=numbers, help="computed torque K_v: a number or a diagonal")
    parser.add_argument(
        "--q0", type=numbers, default=0.0, help="rest configuration, rad or m (default: 0)"
    )
    parser.add_argument("--position-std", type=numbers, help="σ of measured q, rad or m")
    parser.add_argument("--velocity-std", type=numbers, help="σ of measured q̇, rad/s or m/s")
    parser.add_argument(
        "--log", help="a contact-free log (mapping TOML or ROS 2 bag) to estimate σ_q, σ_q̇ from"
    )
    need = parser.add_mutually_exclusive_group(required=True)
    need.add_argument("--delay", type=float, help="estimation delay (63 %% of a step) ≤ this, s")
    need.add_argument("--noise", type=float, help="τ̂ noise σ ≤ this on every joint, N·m")
    need.add_argument("--detection", type=float, help="collision detection delay ≤ this, s")
    parser.add_argument(
        "--step",
        type=numbers,
        default=1.0,
        help="the step disturbance (N·m, per joint) of the delay, and the collision of "
        "--detection (default: 1 on every joint)",
    )
    parser.add_argument(
        "--threshold-sigmas",
        type=float,
        default=5.0,
        help="--detection threshold per joint, in τ̂ noise deviations (default: 5)",
    )
    parser.add_argument(
        "--families", default=None, help="comma-separated kinds to tune (default: all)"
    )
    parser.add_argument(
        "--gamma", type=float, default=10.0, help="the paper observer's γ (default: 10)"
    )
    parser.add_argument("--out", default=None, help="write tuning.md, tuning.json, tuned.toml")
    parser.add_argument("--json", action="store_true", help="print the result as JSON")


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
