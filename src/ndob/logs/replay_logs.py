"""A replay file's log tables: [log] and each entry of [detection] calibration.

One table names one log, in one of four ways (exactly one of them):

    mapping = "run_42.toml"              # a log mapping file (`ndob.logs.mapping`), or
    [log.mapping]                        #   the same content inline: [log.mapping.log],
                                         #   [log.mapping.time], [log.mapping.q], ...
    dataset = "ur10_ext_observer"        # the UR10 layout: file = "link4.csv", or
    bundled = "link4"                    #   a log shipped with ndob (link4 | ur-static | no_torque)
    dataset = "panda_excitation"         # the Panda layout: folder = "..." (default
                                         #   `ndob.logs.data_dir()`/panda_excitation)
    file = "arm.npz"                     # an NPZ with arrays time, q, tau (dq, joint_names):
    joint_names = [...]                  #   if the NPZ has none
    period = 0.001                       #   the nominal period, s

    time_base = "ticks"                  # stamps | ticks: required for a data set; for a
                                         #   mapping, overrides its [time] base (ticks needs
                                         #   its rate)

Paths are relative to the replay file. Mappings and data sets are read by their loaders
(`load_log`, `load_ur10_ext_observer`, `load_panda_excitation`), never parsed here.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from ndob.errors import ConfigError
from ndob.fields import refuse_unknown
from ndob.logs.log import RobotLog

DATASETS = ("panda_excitation", "ur10_ext_observer")
WAYS = ("mapping", "dataset", "file")
#: The keys each way allows (besides itself and time_base).
WAY_KEYS = {
    "mapping": (),
    "dataset": ("file", "bundled", "folder"),
    "file": ("joint_names", "period"),
}
TIME_BASES = ("stamps", "ticks")
LOG_KEYS = ("mapping", "dataset", "file", "bundled", "folder", "joint_names", "period", "time_base")
#: The model each data set's loader declares.
DATASET_MODELS = {"panda_excitation": "panda", "ur10_ext_observer": "ur10"}


def check_keys(where: str, table: Any, allowed: tuple[str, ...]) -> Mapping[str, Any]:
    """`table` as a mapping with no key outside `allowed`, else a `ConfigError` naming it."""
    if not isinstance(table, Mapping):
        raise ConfigError(f"{where} must be a table")
    refuse_unknown(where, table, allowed)
    return table


def _way(where: str, table: Mapping[str, Any]) -> str:
    given = [w for w in ("mapping", "dataset") if w in table]
    if not given:
        if "file" not in table:
            raise ConfigError(
                f"{where}: name the log with one of mapping (a log mapping file or table), "
                f"dataset ({' | '.join(DATASETS)}) or file (an NPZ)"
            )
        given = ["file"]
    if len(given) > 1:
        raise ConfigError(f"{where}: give either mapping or dataset, not both")
    way = given[0]
    allowed = (way, "time_base", *WAY_KEYS[way])
    extra = sorted(set(table) - set(allowed))
    if extra:
        raise ConfigError(
            f"{where}: key {extra[0]!r} does not apply to a log given by {way}; its keys are "
            f"{', '.join(allowed)}"
        )
    return way


def _time_base(where: str, table: Mapping[str, Any]) -> str | None:
    base = table.get("time_base")
    if base is not None and base not in TIME_BASES:
        raise ConfigError(
            f"{where}: time_base must be one of {', '.join(TIME_BASES)}, got {base!r}"
        )
    return base


def _required(where: str, time_base: str | None) -> str:
    if time_base is None:
        raise ConfigError(
            f"{where}: a data set log needs time_base = 'stamps' (the logged time stamps) or "
            "'ticks' (the robot's clock rebuilt from its nominal rate); there is no default"
        )
    return time_base


def _mapping_spec(where: str, value: Any, base: Path, time_base: str | None) -> Any:
    from ndob.logs.mapping import parse_mapping, read_mapping

    if isinstance(value, str):
        spec = read_mapping(base / value)
    elif isinstance(value, Mapping):
        spec = parse_mapping(dict(value), f"{where} mapping", base)
    else:
        raise ConfigError(f"{where}: mapping must be a mapping file's path or an inline table")
    if time_base is not None and time_base != spec.time_base:
        if time_base == "ticks" and spec.rate <= 0.0:
            raise ConfigError(
                f"{where}: time_base = 'ticks' needs the robot's rate: set [time] rate in the "
                "mapping"
            )
        spec = replace(spec, time_base=time_base)
    return spec


def declared_model(table: Any, base: Path, where: str) -> str | None:
    """The model a log table declares (its mapping's model or urdf, its data set's robot)."""
    table = check_keys(where, table, LOG_KEYS)
    way = _way(where, table)
    if way == "dataset":
        return DATASET_MODELS.get(str(table["dataset"]))
    if way == "mapping":
        return _mapping_spec(where, table["mapping"], base, _time_base(where, table)).model
    return None


def load_model(name: str, where: str, base: Path | None = None) -> Any:
    """A bundled robot by name, or a URDF by path (relative to `base`, the file naming it)."""
    from ndob.models import from_urdf, load

    if name.endswith(".urdf"):
        return from_urdf(name if base is None else base / name)
    try:
        return load(name)
    except Exception as exc:  # the registry's own message names the robots
        raise ConfigError(f"{where}: {exc}") from None


def load_log_table(table: Any, base: Path, where: str, model: Any) -> RobotLog:
    """One log table (module docs) → a `RobotLog` checked against `model`."""
    from ndob.logs.datasets import bundled_ur10, load_panda_excitation, load_ur10_ext_observer
    from ndob.logs.tables import load_log

    table = check_keys(where, table, LOG_KEYS)
    way = _way(where, table)
    time_base = _time_base(where, table)
    if way == "mapping":
        return load_log(_mapping_spec(where, table["mapping"], base, time_base), model=model)
    if way == "dataset":
        dataset = table["dataset"]
        if dataset not in DATASETS:
            raise ConfigError(
                f"{where}: dataset must be one of {', '.join(DATASETS)}, got {dataset!r}"
            )
        if dataset == "panda_excitation":
            if "file" in table or "bundled" in table:
                raise ConfigError(f"{where}: the panda_excitation data set takes folder, not file")
            folder = base / str(table["folder"]) if "folder" in table else None
            return load_panda_excitation(folder, time_base=_required(where, time_base), model=model)
        if "folder" in table:
            raise ConfigError(f"{where}: the ur10_ext_observer data set takes file or bundled")
        if ("file" in table) == ("bundled" in table):
            raise ConfigError(
                f"{where}: give one of file (a UR10 CSV) or bundled (link4 | ur-static | no_torque)"
            )
        csv = base / str(table["file"]) if "file" in table else bundled_ur10(str(table["bundled"]))
        return load_ur10_ext_observer(csv, time_base=_required(where, time_base), model=model)
    if time_base is not None:
        raise ConfigError(f"{where}: time_base applies to mapping and dataset logs, not an NPZ")
    return _npz(table, base, where)


def _npz(section: Mapping[str, Any], base: Path, where: str) -> RobotLog:
    path = (base / str(section["file"])).resolve()
    try:
        data = np.load(path, allow_pickle=False)
    except (OSError, ValueError) as exc:
        raise ConfigError(f"{where} file {str(path)!r}: cannot read it as NPZ ({exc})") from None
    with data:
        missing = [k for k in ("time", "q", "tau") if k not in data.files]
        if missing:
            raise ConfigError(
                f"{where} file {str(path)!r} has no array {missing[0]!r} "
                f"(it has {', '.join(data.files) or 'none'})"
            )
        names = section.get("joint_names")
        if names is None:
            if "joint_names" not in data.files:
                raise ConfigError(f"{where}: give joint_names (the NPZ {str(path)!r} has none)")
            names = [str(x) for x in data["joint_names"]]
        arrays = {k: data[k] for k in ("time", "q", "tau", "dq") if k in data.files}
    return RobotLog(
        time=arrays["time"],
        q=arrays["q"],
        tau=arrays["tau"],
        joint_names=tuple(names),
        dq=arrays.get("dq"),
        source=str(path),
        period=section.get("period"),
    )


def read_toml(file: Path) -> dict[str, Any]:
    """A replay file's tables (`ndob._validate.read_toml`)."""
    from ndob._validate import read_toml as read

    return read(file, "replay file")
