"""The `ndob excite EXCITE.toml` file: which robot, which series, which limits.

    model = "panda"                  # a bundled robot (`ndob models`) or a URDF path
                                     #   (relative to this file); it must load through
                                     #   Pinocchio (load("scara_pinocchio"), not "scara")
    harmonics = 5                    # N ≥ 2
    base_frequency = 0.1             # Hz: one period is 10 s
    offset = "middle"                # q₀ per joint (rad), or "middle" of the position limits
    margin = 0.1                     # keep 10 % of every limit free
    acceleration_limits = [10, 5, 10, 10, 10, 10, 10]   # rad/s², required (URDFs have none)
    velocity_limits = "model"        # the URDF's (default), or a number or one per joint
    position_limits = "model"        # the URDF's (default), or { lower = [...], upper = [...] }
    seed = 1                         # the search's random starts
    restarts = 4                     # default 4
    samples_per_period = 60          # instants of the criterion, default 60 (≥ 4 N)
    max_iterations = 200             # per L-BFGS-B stage, default 200
    joint_terms = ["viscous", "coulomb", "offset", "armature"]   # the default

Unknown keys and wrong types are errors that name the key and the file. Every value the
design used, defaults included, is written to its report.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ndob._validate import read_toml
from ndob.errors import ConfigError
from ndob.fields import (
    REQUIRED,
    Field,
    fill,
    integer,
    names,
    positive,
    real,
    refuse_unknown,
    text,
    vector,
)
from ndob.identify.excite import DEFAULTS

FIELDS: dict[str, Field] = {
    "model": text(),
    "harmonics": integer(REQUIRED, low=2, high=20),
    "base_frequency": positive(),
    "margin": real(REQUIRED, low=0.0),
    "acceleration_limits": vector(REQUIRED, low=0.0, strict=True),
    "seed": integer(REQUIRED, low=0, high=2**63 - 1),
    "restarts": integer(DEFAULTS["restarts"], low=1, high=100),
    "samples_per_period": integer(DEFAULTS["samples_per_period"], low=8, high=2000),
    "max_iterations": integer(DEFAULTS["max_iterations"], low=1, high=10000),
    "joint_terms": names(list(DEFAULTS["joint_terms"])),
}
#: Keys that take "model"/"middle" or numbers (checked here, not by a `Field` rule).
SPECIAL = ("offset", "velocity_limits", "position_limits")


@dataclass(frozen=True)
class ExciteFile:
    """A parsed excitation file: the robot, and the keyword arguments of
    `ndob.identify.excite.design_excitation`."""

    source: Path
    model: Any
    model_name: str
    arguments: dict[str, Any]


def _numbers(where: str, key: str, value: Any) -> Any:
    return vector(REQUIRED, low=None).check(where, key, value)


def _special(where: str, raw: dict[str, Any]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    if "offset" not in raw:
        raise ConfigError(
            f"{where}: required key 'offset' is missing (q₀ per joint, or \"middle\" of the "
            "position limits)"
        )
    offset = raw["offset"]
    out["offset"] = offset if offset == "middle" else _numbers(where, "offset", offset)
    speed = raw.get("velocity_limits", "model")
    if speed != "model":
        out["velocity_limits"] = vector(REQUIRED, low=0.0, strict=True).check(
            where, "velocity_limits", speed
        )
    position = raw.get("position_limits", "model")
    if position != "model":
        if not isinstance(position, dict):
            raise ConfigError(
                f"{where}: 'position_limits' must be \"model\" or a table {{ lower = [...], "
                f"upper = [...] }}, got {position!r:.80}"
            )
        table = fill(
            f"{where} position_limits",
            position,
            {"lower": vector(REQUIRED), "upper": vector(REQUIRED)},
        )
        out["position_limits"] = (table["lower"], table["upper"])
    return out


def _model(where: str, name: str, base: Path) -> Any:
    from ndob.models import from_urdf, load
    from ndob.models.pinocchio_model import PinocchioModel

    try:
        if name.endswith(".urdf"):
            model = from_urdf(base / name)
        else:
            model = load(name)
    except Exception as exc:  # the loaders' messages name the robots or the file
        raise ConfigError(f"{where}: model = {name!r:.80}: {' '.join(str(exc).split())}") from None
    if not isinstance(model, PinocchioModel):
        raise ConfigError(
            f"{where}: model = {name!r} is a closed-form model; an excitation needs the "
            "robot through Pinocchio (e.g. 'scara_pinocchio', or a URDF)"
        )
    return model


def load_excite_file(path: str | Path) -> ExciteFile:
    """Parse and check an excitation file (module docs); the robot is loaded."""
    file = Path(path)
    where = str(file)
    raw = read_toml(file, "excitation file")
    refuse_unknown(where, raw, [*FIELDS, *SPECIAL])
    values = fill(where, {k: v for k, v in raw.items() if k not in SPECIAL}, FIELDS)
    arguments = {k: v for k, v in values.items() if k != "model"}
    arguments["joint_terms"] = tuple(arguments["joint_terms"])
    arguments.update(_special(where, raw))
    model = _model(where, values["model"], file.parent)
    return ExciteFile(file, model, values["model"], arguments)
