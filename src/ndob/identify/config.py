"""The `ndob identify LOG.toml` file: which log, which model, how to split, filter and fit.

    [log]                       # as `ndob replay`'s [log] (ndob.logs.replay_logs): a
    dataset = "panda_excitation" #   mapping file or inline mapping, a data set or an NPZ
    time_base = "ticks"          # required for a mapping or a data set: ticks | stamps

    [model]
    name = "panda"               # a bundled robot (`ndob models`) or a URDF path

    [split]                      # required
    at = 14.61                   # s from the log's first sample (or fraction = 0.7)
    fit = "before"               # before | after | all
    reverse = true               # also fit the other part and evaluate on this one

    [filter]                     # required
    cutoff = 10.0                # Hz, zero-phase Butterworth on q, q̇ and τ alike
    order = 4                    # of the one-way filter (default 4)
    sweep = [5.0, 10.0, 20.0]    # cutoffs whose effect the report shows (default none)
    trim = 0.3                   # s dropped at each end of the log (default 3 / cutoff)

    [identify]                   # defaults shown
    coulomb_epsilon = 0.01       # rad/s: s(q̇) = tanh(q̇/ε); 0 = sgn
    rank_tolerance = 1e-8        # relative, of every rank decision
    min_motion = 0.01            # rad (m): a joint moving less is still
    on_rank_deficiency = "refuse"  # or "prior": what the log cannot see stays at the prior
    seed = 0                     # random states of the structural base parameters

    [friction]
    forms = ["viscous_coulomb"]  # and/or "stribeck", "sigmoid" (the linear one always)

    [consistency]
    solver = "clarabel"          # or "scs"
    prior_weight = 1.0           # λ: the prior's spread is s_k / √λ
    min_link_mass = 0.01         # kg
    max_total_mass = 20.0        # kg (optional)

Paths are relative to this file. Unknown sections and keys are refused, naming them. The
values that change the result and have no safe default (the time base, the split, the
cutoff) must be given; every other default is printed in the report.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ndob import fields as F
from ndob.errors import ConfigError
from ndob.fields import fill, refuse_unknown
from ndob.identify.consistency import SOLVERS, ConsistencyOptions
from ndob.identify.filtering import FilterSpec
from ndob.identify.fit import RANK_POLICIES, IdentifyOptions
from ndob.identify.friction import FORMS
from ndob.identify.run import FIT_SIDES, Split
from ndob.logs.log import RobotLog

SECTIONS = ("log", "model", "split", "filter", "identify", "friction", "consistency")
REQUIRED = ("log", "split", "filter")

SPLIT = {
    "at": F.Field(None, "real", low=0.0, strict=True),
    "fraction": F.Field(None, "real", low=0.0, strict=True),
    "fit": F.choice("before", *FIT_SIDES),
    "reverse": F.Field(False, "bool"),
}
FILTER = {
    "cutoff": F.positive(),
    "order": F.integer(4, low=1, high=8),
    "sweep": F.reals([]),
    "trim": F.Field(None, "real", low=0.0),
}
IDENTIFY = {
    "coulomb_epsilon": F.nonnegative(0.01),
    "rank_tolerance": F.Field(1e-8, "real", low=0.0, strict=True),
    "min_motion": F.nonnegative(0.01),
    "on_rank_deficiency": F.choice("refuse", *RANK_POLICIES),
    "seed": F.integer(0, low=0, high=2**32 - 1),
}
FRICTION = {"forms": F.names(["viscous_coulomb"])}
CONSISTENCY = {
    "solver": F.choice("clarabel", *SOLVERS),
    "prior_weight": F.nonnegative(1.0),
    "min_link_mass": F.positive(0.01),
    "max_total_mass": F.Field(None, "real", low=0.0, strict=True),
}


@dataclass(frozen=True)
class IdentifyFile:
    """A parsed identify file (module docs)."""

    source: Path
    log: RobotLog
    model: Any
    model_name: str
    split: Split
    filter: FilterSpec
    sweep: tuple[float, ...]
    options: IdentifyOptions


def _fill(where: str, given: Any, spec: dict[str, F.Field]) -> dict[str, Any]:
    """`fill`, with the two rules `ndob.fields` lacks: booleans and optional reals."""
    if not isinstance(given, dict):
        raise ConfigError(f"{where} must be a table, got {given!r:.80}")
    refuse_unknown(where, given, list(spec))
    plain = {k: f for k, f in spec.items() if f.rule != "bool" and f.default is not None}
    out = fill(where, {k: v for k, v in given.items() if k in plain}, plain)
    for key, field in spec.items():
        if key in plain:
            continue
        value = given.get(key, field.default)
        if field.rule == "bool":
            if not isinstance(value, bool):
                raise ConfigError(f"{where}: '{key}' must be true or false, got {value!r}")
        elif value is not None:
            value = float(field.check(where, key, value))
        out[key] = value
    return out


def _model(section: Any, base: Path, where: str, declared: str | None) -> tuple[Any, str]:
    from ndob.logs.replay_logs import check_keys
    from ndob.models import from_urdf, load

    table = check_keys(where, section, ("name",))
    name = table.get("name", declared)
    if not isinstance(name, str) or not name:
        raise ConfigError(
            f"{where}: 'name' is required (a bundled robot, `ndob models`, or a URDF path): "
            "the log declares no model"
        )
    if name.endswith(".urdf"):
        return from_urdf(base / name), name
    try:
        return load(name), name
    except ConfigError:
        raise
    except Exception as exc:  # the registry's ModelError names the robots
        raise ConfigError(f"{where}: {exc}") from None


def _log(section: Any, base: Path, where: str, model: Any) -> RobotLog:
    from ndob.logs.replay_logs import LOG_KEYS, check_keys, load_log_table

    table = check_keys(where, section, LOG_KEYS)
    if ("mapping" in table or "dataset" in table) and "time_base" not in table:
        raise ConfigError(
            f"{where}: time_base is required (ticks | stamps): it decides which instants the "
            "filter and the fit see (docs/data.md, time bases)"
        )
    return load_log_table(table, base, where, model)


def parse_identify(raw: dict[str, Any], source: Path) -> IdentifyFile:
    """An `IdentifyFile` from the parsed TOML of `source` (paths relative to its folder)."""
    from ndob.logs.replay_logs import declared_model

    where = str(source)
    refuse_unknown(where, raw, SECTIONS)
    for name in REQUIRED:
        if name not in raw:
            raise ConfigError(f"{where}: section [{name}] is required")
    base = source.parent
    split = _fill(f"{where} [split]", raw["split"], SPLIT)
    filt = _fill(f"{where} [filter]", raw["filter"], FILTER)
    ident = _fill(f"{where} [identify]", raw.get("identify", {}), IDENTIFY)
    fric = _fill(f"{where} [friction]", raw.get("friction", {}), FRICTION)
    cons = _fill(f"{where} [consistency]", raw.get("consistency", {}), CONSISTENCY)
    forms = list(fric["forms"])
    unknown = [f for f in forms if f not in FORMS]
    if unknown or len(set(forms)) != len(forms):
        raise ConfigError(
            f"{where} [friction]: forms must name distinct forms of {', '.join(FORMS)}, got {forms}"
        )
    if "viscous_coulomb" not in forms:
        forms.insert(0, "viscous_coulomb")
    if any(c <= 0 for c in filt["sweep"]):
        raise ConfigError(f"{where} [filter]: every sweep cutoff must be > 0 Hz")
    try:
        spec = FilterSpec(float(filt["cutoff"]), int(filt["order"]), filt["trim"])
        split_ = Split(split["at"], split["fraction"], split["fit"], split["reverse"])
        options = IdentifyOptions(
            coulomb_epsilon=float(ident["coulomb_epsilon"]),
            rank_tolerance=float(ident["rank_tolerance"]),
            min_motion=float(ident["min_motion"]),
            on_rank_deficiency=ident["on_rank_deficiency"],
            forms=tuple(forms),
            consistency=ConsistencyOptions(
                prior_weight=float(cons["prior_weight"]),
                min_link_mass=float(cons["min_link_mass"]),
                max_total_mass=cons["max_total_mass"],
                solver=cons["solver"],
            ),
            seed=int(ident["seed"]),
        )
    except ConfigError as exc:
        raise ConfigError(f"{where}: {exc}") from None
    if options.rank_tolerance >= 1.0:
        raise ConfigError(f"{where} [identify]: rank_tolerance must be below 1")
    declared = declared_model(raw["log"], base, f"{where} [log]")
    model, model_name = _model(raw.get("model", {}), base, f"{where} [model]", declared)
    from ndob.identify.regressor import pin_model_of

    try:
        pin_model_of(model)
    except Exception as exc:
        raise ConfigError(
            f"{where} [model]: {exc} (e.g. 'scara_pinocchio' for the SCARA)"
        ) from None
    log = _log(raw["log"], base, f"{where} [log]", model)
    sweep = tuple(float(c) for c in filt["sweep"])
    return IdentifyFile(source, log, model, model_name, split_, spec, sweep, options)


def load_identify_file(path: str | Path) -> IdentifyFile:
    """Read and check an identify file (module docs)."""
    from ndob._validate import read_toml

    file = Path(path)
    raw = read_toml(file, "identify file")
    return parse_identify(raw, file)
