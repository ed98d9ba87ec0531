"""The `ndob` command line: a thin layer over the library.

    ndob reproduce [--out DIR]                 the paper's SCARA study
    ndob run SCENARIO.toml [--out DIR]         any scenario file
    ndob check-gains --kp --kv --alpha --gamma [--joints N] [--json]
    ndob models                                the bundled robots
    ndob sweep SCENARIO.toml [--out DIR] ...   Monte Carlo and grid sweeps
    ndob compare SCENARIO.toml [--out DIR] ... observers side by side ([compare])
    ndob log-info MAPPING.toml | BAG_DIR        what a measured log holds (docs/data.md)
    ndob replay LOG.toml --out DIR              observers over a measured log
    ndob identify LOG.toml --out DIR            a model identified from a measured log
    ndob excite EXCITE.toml --out DIR           an excitation trajectory to record one with

Bad input exits with status 2 and a one-line message, never a traceback.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import NoReturn

from ndob.errors import ConfigError, NdobError


def _vector(text: str) -> float | list[float]:
    try:
        parts = [float(x) for x in text.replace(",", " ").split()]
    except ValueError as exc:
        raise argparse.ArgumentTypeError(
            f"expected a number or a comma-separated list, got {text!r}"
        ) from exc
    if not parts:
        raise argparse.ArgumentTypeError("expected a number")
    if not all(math.isfinite(p) for p in parts):
        raise argparse.ArgumentTypeError(f"expected finite numbers, got {text!r}")
    return parts[0] if len(parts) == 1 else parts


class _Parser(argparse.ArgumentParser):
    """argparse, with its usage errors on one line like every other ndob error."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"ndob: error: {message} (see {self.prog} --help)\n")


def _cmd_reproduce(args: argparse.Namespace) -> int:
    from ndob.io.files import out_argument
    from ndob.io.study import run_study
    from ndob.scenario import bundled_scenario, load_scenario

    out = out_argument(args.out, Path("out") / "paper")
    scenario = load_scenario(bundled_scenario("paper_scara"))
    metrics = run_study(scenario, out, quiet=args.quiet)
    _summary(metrics, out)
    return 0


def _cmd_run(args: argparse.Namespace) -> int:
    from ndob.io.files import out_argument
    from ndob.io.study import run_study
    from ndob.scenario import load_scenario

    scenario = load_scenario(args.scenario)
    out = out_argument(args.out, Path("out") / scenario.name)
    metrics = run_study(scenario, out, quiet=args.quiet)
    _summary(metrics, out)
    return 0


def _summary(metrics: dict, out: Path) -> None:
    from ndob.io.report import headline_metric

    key = headline_metric(metrics)
    for name, m in metrics["cases"].items():
        values = ", ".join("–" if v is None else f"{v:.3g}" for v in m[key])
        flag = "  DIVERGED" if m["diverged"] else ""
        print(f"{name:>18}: {key.replace('_', ' ')} [{values}]{flag}")
    print(f"wrote {out}/report.md, report.html, metrics.json, figures and time series")


def _cmd_check_gains(args: argparse.Namespace) -> int:
    from ndob.controllers.theorem1 import MAX_JOINTS, check_theorem1

    if args.joints is not None and not 1 <= args.joints <= MAX_JOINTS:
        raise ConfigError(f"--joints must be in 1..{MAX_JOINTS}, got {args.joints}")
    for flag in ("alpha", "gamma"):
        value = getattr(args, flag)
        if not isinstance(value, float) or not math.isfinite(value):
            raise ConfigError(f"--{flag} must be a finite number, got {value!r}")
    for flag in ("kp", "kv"):
        if getattr(args, flag) in ([], None):
            raise ConfigError(f"--{flag} needs a number or a comma-separated list")

    report = check_theorem1(
        args.kp, args.kv, args.alpha, args.gamma, n_joints=args.joints, warn=False
    )
    if args.json:
        print(json.dumps(report.to_dict(), indent=2))
    else:
        rows = [
            ("K_p symmetric positive definite", report.kp_spd),
            ("K_v symmetric positive definite", report.kv_spd),
            (
                f"K_v > gamma I (min eig {report.min_eig_kv_minus_gamma:.4g})",
                report.kv_greater_than_gamma,
            ),
            ("alpha > 0", report.alpha_positive),
            ("gamma > 0", report.gamma_positive),
            (
                f"K_p + gamma K_v - gamma^2 I > 0 (min eig {report.min_eig_lyapunov_matrix:.4g})",
                report.lyapunov_positive_definite,
            ),
        ]
        for text, ok in rows:
            print(f"  [{'ok' if ok else 'FAIL'}] {text}")
        print(report.summary())
    return 0


def _cmd_models(args: argparse.Namespace) -> int:
    from ndob.models import available

    for name, info in available().items():
        print(f"{name:>18}  {info}")
    return 0


def _cmd_log_info(args: argparse.Namespace) -> int:
    from ndob.logs.info import describe, load_any

    print(describe(load_any(args.log, args.topic)))
    return 0


def _cmd_kinds(args: argparse.Namespace) -> int:
    from ndob.registry import ROLES, with_plugins

    registry = with_plugins()
    roles = [args.role] if args.role else list(ROLES)
    for role in roles:
        print(f"{role}:")
        for kind in registry.of_role(role):
            print(f"  {kind.name:<16} {kind.cls.__module__}.{kind.cls.__qualname__}")
            if kind.summary:
                print(f"  {'':<16} {kind.summary}")
            for key, field in kind.fields.items():
                print(f"  {'':<4}{key:<20} {field.describe()}")
    return 0


def _cmd_sweep(args: argparse.Namespace) -> int:
    from ndob.sweep.cli import run_from_cli

    return run_from_cli(args)


def _cmd_compare(args: argparse.Namespace) -> int:
    from ndob.compare.cli import run_from_cli

    return run_from_cli(args)


def _executor_arguments(parser: argparse.ArgumentParser) -> None:
    """Where a sweep or a comparison runs (`ndob.sweep.cli.executor_options` checks them)."""
    parser.add_argument(
        "--scheduler", default=None, help="Dask scheduler address, e.g. tcp://host:8786"
    )
    parser.add_argument(
        "--dask-local",
        type=int,
        default=None,
        metavar="N",
        help="start a local Dask cluster with N workers",
    )
    parser.add_argument(
        "--workers", type=int, default=None, help="local processes (default: all cores)"
    )


def _cmd_replay(args: argparse.Namespace) -> int:
    from ndob.io.files import check_out_argument
    from ndob.logs.replay import replay
    from ndob.logs.replay_file import load_replay_file
    from ndob.logs.replay_report import write_replay

    check_out_argument(args.out)  # before the replay: an empty --out would mean "."
    spec = load_replay_file(args.log)
    result = replay(
        spec.log,
        spec.model,
        spec.observers,
        bandwidth=spec.bandwidth,
        velocity=spec.velocity,
        period=spec.period,
        friction=spec.friction,
    )
    reports = None
    if spec.detection is not None:
        from ndob.logs.replay_detect import detect_contacts

        watched = {k: spec.observers[k] for k in spec.detection.observers}
        # The same observers as on the log itself: tuned for its period, not the rest log's.
        tuned = result.metadata["tuning_period"]
        calibration = {
            label: replay(
                log,
                spec.model,
                watched,
                bandwidth=spec.bandwidth,
                velocity=spec.velocity,
                period=tuned,
                friction=spec.friction,
            )
            for label, log in (spec.calibration or {}).items()
        }
        reports = detect_contacts(spec.detection, result, calibration)
    write_replay(result, args.out, figures=not args.no_figures, detection=reports)
    for name in result.observers:
        rms = ", ".join(f"{v:.3g}" for v in result.summary(name)["rms"])
        print(f"{name:>16}: RMS |τ̂| per joint [{rms}]")
    for name, rep in (reports or {}).items():
        found = ", ".join(f"{c.start - result.t[0]:.2f} s" for c in rep.contacts) or "none"
        print(f"{name:>16}: {len(rep.contacts)} contacts at {found}")
    print(f"wrote {args.out}/report.md, report.html, tau_hat.parquet, tau_hat.csv and figures")
    return 0


def _cmd_excite(args: argparse.Namespace) -> int:
    from ndob.identify.excite.cli import run_from_cli

    return run_from_cli(args)


def _cmd_identify(args: argparse.Namespace) -> int:
    from ndob.identify.cli import run_from_cli

    return run_from_cli(args)


def build_parser() -> argparse.ArgumentParser:
    """The `ndob` argument parser: one subcommand per tool, each with its `--help`."""
    parser = _Parser(
        prog="ndob",
        description="Disturbance-observer-based trajectory tracking for robot manipulators "
        "(Mohammadi, Marquez and Tavakoli), with simulation, comparisons and sweeps.",
    )
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    rep = sub.add_parser(
        "reproduce", help="run the paper's SCARA study and write figures and a report"
    )
    rep.add_argument("--out", default=None, help="output directory (default: out/paper)")
    rep.add_argument("--quiet", action="store_true", help="no progress messages")
    rep.set_defaults(func=_cmd_reproduce)

    run = sub.add_parser("run", help="run every case of a scenario file")
    run.add_argument("scenario", help="scenario TOML file")
    run.add_argument("--out", default=None, help="output directory (default: out/<scenario name>)")
    run.add_argument("--quiet", action="store_true", help="no progress messages")
    run.set_defaults(func=_cmd_run)

    gains = sub.add_parser("check-gains", help="report which of Theorem 1's conditions hold")
    gains.add_argument(
        "--kp",
        type=_vector,
        required=True,
        help="K_p: a number (times I) or a diagonal, e.g. 16 or 16,16,20",
    )
    gains.add_argument("--kv", type=_vector, required=True, help="K_v: a number or a diagonal")
    gains.add_argument(
        "--alpha", type=float, required=True, help="observer gain alpha of L = alpha M^-1"
    )
    gains.add_argument("--gamma", type=float, required=True, help="coupling gain gamma")
    gains.add_argument(
        "--joints", type=int, default=None, help="number of joints when the gains are scalars"
    )
    gains.add_argument("--json", action="store_true", help="print the report as JSON")
    gains.set_defaults(func=_cmd_check_gains)

    mod = sub.add_parser("models", help="list the bundled robot models")
    mod.set_defaults(func=_cmd_models)

    info = sub.add_parser(
        "log-info", help="samples, duration, periods, repeats and gaps of a measured log"
    )
    info.add_argument("log", help="a log mapping TOML file, or a ROS 2 bag folder")
    info.add_argument("--topic", default=None, help="the bag's JointState topic, if several")
    info.set_defaults(func=_cmd_log_info)

    kinds = sub.add_parser(
        "kinds", help="list the component kinds a scenario can name, with their keys"
    )
    kinds.add_argument(
        "--role", choices=("disturbance", "reference", "law", "observer", "sensor", "command")
    )
    kinds.set_defaults(func=_cmd_kinds)

    sweep = sub.add_parser(
        "sweep", help="Monte Carlo or grid sweep declared in a scenario's [sweep]"
    )
    sweep.add_argument("scenario", help="scenario TOML file with a [sweep] section")
    sweep.add_argument(
        "--out", default=None, help="output directory (default: out/<scenario name>_sweep)"
    )
    _executor_arguments(sweep)
    sweep.add_argument(
        "--samples", type=int, default=None, help="override the number of Monte Carlo samples"
    )
    sweep.add_argument("--quiet", action="store_true", help="no progress bar")
    sweep.set_defaults(func=_cmd_sweep)

    compare = sub.add_parser(
        "compare", help="observers × laws × disturbance cases × noise, declared in [compare]"
    )
    compare.add_argument("scenario", help="scenario TOML file with a [compare] section")
    compare.add_argument(
        "--out", default=None, help="output directory (default: out/<scenario name>_compare)"
    )
    _executor_arguments(compare)
    compare.add_argument("--no-timing", action="store_true", help="skip the compute-time table")
    compare.add_argument("--quiet", action="store_true", help="no progress bar")
    compare.set_defaults(func=_cmd_compare)

    rp = sub.add_parser(
        "replay", help="run observers over a measured log: τ̂ per observer, report, figures"
    )
    rp.add_argument(
        "log", help="replay TOML file ([log], [model], [replay], [observers], [detection])"
    )
    rp.add_argument("--out", required=True, help="output directory")
    rp.add_argument("--no-figures", action="store_true", help="skip the figures")
    rp.set_defaults(func=_cmd_replay)

    ident = sub.add_parser(
        "identify",
        help="identify inertial parameters, friction and offsets from a measured log: "
        "report, model.urdf, friction.toml",
    )
    ident.add_argument(
        "log",
        help="identify TOML file ([log], [model], [split], [filter], [identify], [friction], "
        "[consistency]; docs/identification.md)",
    )
    ident.add_argument("--out", required=True, help="output directory")
    ident.add_argument("--no-figures", action="store_true", help="skip the figures")
    ident.set_defaults(func=_cmd_identify)
    ex = sub.add_parser(
        "excite",
        help="design a Fourier excitation trajectory for identification (minimal cond of "
        "the base regressor within joint limits)",
    )
    ex.add_argument("excite", help="excitation TOML file (robot, harmonics, limits, seed)")
    ex.add_argument("--out", required=True, help="output directory")
    ex.add_argument("--no-figures", action="store_true", help="skip the figure")
    ex.set_defaults(func=_cmd_excite)
    _tune_parser(sub)
    return parser


def _cmd_tune(args: argparse.Namespace) -> int:
    from ndob.tune.cli import run_from_cli

    return run_from_cli(args)


def _tune_parser(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    """`ndob tune`: its arguments (the run is `ndob.tune.cli`, imported when it runs)."""
    parser = sub.add_parser(
        "tune",
        help="recommend each observer family's bandwidth for a delay, noise or detection "
        "requirement, with the predicted delay, τ̂ noise and stability margin",
    )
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
    parser.add_argument("--kp", type=_vector, help="computed torque K_p: a number or a diagonal")
    parser.add_argument("--kv", type=_vector, help="computed torque K_v: a number or a diagonal")
    parser.add_argument(
        "--q0", type=_vector, default=0.0, help="rest configuration, rad or m (default: 0)"
    )
    parser.add_argument("--position-std", type=_vector, help="σ of measured q, rad or m")
    parser.add_argument("--velocity-std", type=_vector, help="σ of measured q̇, rad/s or m/s")
    parser.add_argument(
        "--log", help="a contact-free log (mapping TOML or ROS 2 bag) to estimate σ_q, σ_q̇ from"
    )
    need = parser.add_mutually_exclusive_group(required=True)
    need.add_argument("--delay", type=float, help="estimation delay (63 %% of a step) ≤ this, s")
    need.add_argument("--noise", type=float, help="τ̂ noise σ ≤ this on every joint, N·m")
    need.add_argument("--detection", type=float, help="collision detection delay ≤ this, s")
    parser.add_argument(
        "--step",
        type=_vector,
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
    parser.set_defaults(func=_cmd_tune)


def _one_line(exc: BaseException) -> str:
    return " ".join(str(exc).split())


def main(argv: Sequence[str] | None = None) -> int:
    """Run the `ndob` command with `argv` (default: `sys.argv[1:]`); returns the exit status:
    0, or 2 with a one-line `ndob: error: ...` on stderr for bad input or an inaccessible file."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args))
    except NdobError as exc:
        print(f"ndob: error: {_one_line(exc)}", file=sys.stderr)
        return 2
    except BrokenPipeError:  # the reader stopped (`ndob kinds | head`): not an error
        sys.stdout = None  # type: ignore[assignment]  # no flush of the dead pipe at exit
        return 0
    except OSError as exc:  # an output or input the system refused: name it and the cause
        where = f" {exc.filename!r}" if exc.filename else ""
        print(f"ndob: error: cannot access{where}: {exc.strerror or exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("ndob: interrupted; results written so far are kept", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
