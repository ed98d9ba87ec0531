"""The `ndob replay LOG.toml` file: which log, which model, which observers, what to detect.

    [log]                            # one log table (`ndob.logs.replay_logs`): a mapping file
    mapping = "run_42.toml"          #   or inline [log.mapping], a data set (dataset =
    time_base = "stamps"             #   "ur10_ext_observer" | "panda_excitation"), or an NPZ

    [model]                          # optional when the log declares its model
    name = "panda"                   # a bundled robot (`ndob models`) or a URDF path, or
    # identified = "out/id/model.urdf"  # `ndob identify`'s model (with its friction.toml:
                                     #   armature, gravity, tool frame)

    [replay]
    bandwidth = 20.0                 # rad/s, for every observer given without its own
    velocity = "backward_difference" # only for a log without dq: a VelocityEstimator method
    period = 0.001                   # s, what observers by kind are tuned for: required when
                                     #   the log has no nominal period (rate)
    friction = "out/id/friction.toml" # optional: `ndob identify`'s table, taken out of τ
    friction_form = "sigmoid"        #   with it: which of its forms

    [observers]                      # name = { kind = ..., its keys } (kind: the name)
    momentum = {}
    tde = { bandwidth = 40.0 }

    [detection]                      # optional: thresholds and contacts
    ...                              # (`ndob.logs.replay_detect`)

Paths are relative to this file. Unknown sections and keys are errors naming them.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ndob.analysis.calibration import METHODS
from ndob.errors import ConfigError
from ndob.fields import choice, fill, names, nonnegative, positive
from ndob.logs.log import RobotLog
from ndob.logs.replay_detect import KEYS as DETECTION_KEYS
from ndob.logs.replay_detect import DetectionSpec
from ndob.logs.replay_logs import (
    LOG_KEYS,
    check_keys,
    declared_model,
    load_log_table,
    load_model,
    read_toml,
)

SECTIONS = {
    "log": LOG_KEYS,
    "model": ("name", "identified"),
    "replay": ("bandwidth", "velocity", "period", "friction", "friction_form"),
    "observers": None,  # any names
    "detection": DETECTION_KEYS,
}


@dataclass(frozen=True)
class ReplayFile:
    """A parsed replay file; `calibration`: the [detection] calibration logs by label."""

    log: RobotLog
    model: Any
    observers: dict[str, dict[str, Any]]
    bandwidth: float | None
    velocity: Any
    detection: DetectionSpec | None = None
    period: float | None = None
    friction: Any = None
    calibration: dict[str, RobotLog] | None = None


def _friction(where: str, options: Mapping[str, Any], base: Path) -> Any:
    """[replay] friction (a friction.toml) and friction_form → its `FrictionTable`."""
    if "friction" not in options:
        if "friction_form" in options:
            raise ConfigError(f"{where}: friction_form needs friction (a friction.toml)")
        return None
    from ndob.identify.tables import read_friction

    table = read_friction(base / str(options["friction"]))
    form = options.get("friction_form")
    if not isinstance(form, str) or form not in table.tables:
        raise ConfigError(
            f"{where}: friction_form must name one of the table's forms "
            f"({', '.join(table.tables)}), got {form!r}"
        )
    return table.tables[form]


def load_log_section(section: Mapping[str, Any], base: Path, where: str) -> RobotLog:
    """[log] → a `RobotLog` without a model check (the replay checks the joint count)."""
    return load_log_table(section, base, f"{where} [log]", None)


#: [detection]'s keys by the scenario files' rules (`ndob.fields`); `calibration`
#: (a list of log tables) and `joints` are checked here.
DETECTION_FIELDS = {
    "observers": names([]),
    "method": choice("quantile", *METHODS),
    "quantile": positive(0.999),
    "margin": positive(1.5),
    "k": positive(5.0),
    "hold_off": nonnegative(0.5),
    "first_seconds": nonnegative(0.0),
}


def _detection(
    where: str, raw: Any, base: Path, model: Any, observers: Mapping[str, Any]
) -> tuple[DetectionSpec, dict[str, RobotLog]]:
    table = dict(check_keys(where, raw, DETECTION_KEYS))
    logs = table.pop("calibration", [])
    joints = table.pop("joints", [])
    values = fill(where, table, DETECTION_FIELDS)
    names_ = list(values["observers"]) or list(observers)
    for name in names_:
        if name not in observers:
            raise ConfigError(
                f"{where}: observers names {name!r}, not one of [observers] ({', '.join(observers)})"
            )
    if not isinstance(joints, list) or not all(
        isinstance(j, int) and not isinstance(j, bool) and 1 <= j <= model.n_joints for j in joints
    ):
        raise ConfigError(f"{where}: joints must be a list of joints 1..{model.n_joints}")
    spec = DetectionSpec(
        observers=tuple(names_),
        joints=tuple(joints),
        method=values["method"],
        quantile=float(values["quantile"]),
        margin=float(values["margin"]),
        k=float(values["k"]),
        hold_off=float(values["hold_off"]),
        first_seconds=float(values["first_seconds"]),
    )
    if not isinstance(logs, list):
        raise ConfigError(
            f"{where}: calibration must be a list of log tables ([[detection.calibration]])"
        )
    if bool(logs) == (spec.first_seconds > 0.0):
        raise ConfigError(
            f"{where}: calibrate on contact-free logs ([[detection.calibration]]) or on the log's "
            "first_seconds, exactly one of the two"
        )
    calibration: dict[str, RobotLog] = {}
    for i, entry in enumerate(logs):
        log = load_log_table(entry, base, f"{where} calibration[{i}]", model)
        label = Path(log.source).name
        calibration[label if label not in calibration else f"{label} ({i})"] = log
    return spec, calibration


def load_replay_file(path: str | Path) -> ReplayFile:
    """Parse and check a replay file (module docs)."""
    from ndob.sensing import VelocityEstimator

    file = Path(path)
    where = str(file)
    raw = read_toml(file)
    unknown = sorted(set(raw) - set(SECTIONS))
    if unknown:
        raise ConfigError(
            f"{where}: unknown section [{unknown[0]}]; allowed: {', '.join(SECTIONS)}"
        )
    for name in ("log", "observers"):
        if name not in raw:
            raise ConfigError(f"{where}: section [{name}] is required")
    base = file.parent
    model_section = check_keys(f"{where} [model]", raw.get("model", {}), SECTIONS["model"])  # type: ignore[arg-type]
    if "identified" in model_section:
        if "name" in model_section:
            raise ConfigError(f"{where} [model]: give name or identified, not both")
        from ndob.identify.tables import load_identified

        model = load_identified(base / str(model_section["identified"]))
    else:
        robot = model_section.get("name") or declared_model(raw["log"], base, f"{where} [log]")
        if not robot:
            raise ConfigError(
                f"{where} [model]: 'name' is required (a bundled robot, `ndob models`): the "
                "log declares no model"
            )
        model = load_model(str(robot), f"{where} [model]", base)
    log = load_log_table(raw["log"], base, f"{where} [log]", model)
    options = check_keys(f"{where} [replay]", raw.get("replay", {}), SECTIONS["replay"])  # type: ignore[arg-type]
    observers = raw["observers"]
    if not isinstance(observers, Mapping) or not observers:
        raise ConfigError(f"{where} [observers]: give at least one, e.g. momentum = {{}}")
    for key, keys in observers.items():
        if not isinstance(keys, Mapping):
            raise ConfigError(f"{where} [observers] {key}: must be a table of its keys")
    detection, calibration = None, None
    if "detection" in raw:
        detection, calibration = _detection(
            f"{where} [detection]", raw["detection"], base, model, observers
        )
    velocity = options.get("velocity")
    return ReplayFile(
        log=log,
        model=model,
        observers={k: dict(v) for k, v in observers.items()},
        bandwidth=options.get("bandwidth"),
        velocity=None if velocity is None else VelocityEstimator(method=str(velocity)),
        period=options.get("period"),
        friction=_friction(f"{where} [replay]", options, base),
        detection=detection,
        calibration=calibration,
    )
