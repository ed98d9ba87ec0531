"""Load and validate scenario files (TOML) into a `Scenario` (`ndob.scenario.spec`), every
default filled in.

Every error is a `ConfigError` that names the file and the key (see `ndob.fields`
for the rules per value). What needs the robot (one entry per joint, gains that must be
symmetric positive definite, files a model refers to) is checked when a case is built
(`ndob.scenario.build`), before anything runs.
"""

from __future__ import annotations

import copy
from dataclasses import replace
from pathlib import Path
from typing import Any

from ndob._validate import read_toml
from ndob.errors import ConfigError
from ndob.fields import fill, text
from ndob.io.files import check_name
from ndob.scenario import schema
from ndob.scenario.distributions import check_entries
from ndob.scenario.spec import Scenario

SECTIONS = (
    "scenario",
    "simulation",
    "noise",
    "plant",
    "controller",
    "reference",
    "disturbance",
    "cases",
    "sweep",
    "compare",
    "sensing",
    "actuation",
)


def _kind(
    where: str, table: Any, key: str, role: str, registry: Any, default: str | None = None
) -> dict[str, Any]:
    if not isinstance(table, dict):
        raise ConfigError(f"{where} must be a table, got {table!r:.80}")
    name = table.get(key, default)
    spec = schema.kind_spec(registry, role, name, key, where)
    return fill(where, {key: name, **table}, spec)


def validate(raw: dict[str, Any], source: str = "<scenario>", registry: Any = None) -> Scenario:
    """Check a parsed scenario (a TOML table) and read it, every default filled in, into a
    `Scenario` (`ndob.scenario.spec`).

    `registry` (default: ndob's kinds and the `ndob.kinds` plugins) names the kinds the
    file may use; a non-default one is kept in the result (`Scenario.registry`).
    """
    return Scenario.from_dict(_validated(raw, source, registry))


def _validated(raw: dict[str, Any], source: str, registry: Any) -> dict[str, Any]:
    """The checked, filled scenario data, in the layout of the file (`Scenario.to_dict`)."""
    from ndob.registry import with_plugins

    registry = registry or with_plugins()
    if not isinstance(raw, dict):
        raise ConfigError(f"{source}: a scenario must be a TOML table")
    unknown = sorted(set(raw) - set(SECTIONS))
    if unknown:
        raise ConfigError(
            f"{source}: unknown section {unknown[0]!r}; allowed sections are {', '.join(SECTIONS)}"
        )
    out: dict[str, Any] = {"source": source}
    for section in ("scenario", "simulation", "noise", "plant"):
        out[section] = fill(f"{source} [{section}]", raw.get(section, {}), schema.allowed(section))
    stage_sections(raw, out, source, registry)
    where = f"{source} [controller]"
    ctrl = raw.get("controller", {})
    if not isinstance(ctrl, dict):
        raise ConfigError(f"{where} must be a table, got {ctrl!r:.80}")
    law_spec = schema.kind_spec(registry, "law", ctrl.get("law", "computed_torque"), "law", where)
    out["controller"] = fill(where, ctrl, {**schema.allowed("controller"), **law_spec})
    check_name(out["scenario"]["name"], f"{source} [scenario]: name")
    if "reference" not in raw:
        raise ConfigError(f"{source}: the [reference] section is missing")
    out["reference"] = _kind(
        f"{source} [reference]", raw["reference"], "kind", "reference", registry
    )
    terms = raw.get("disturbance", [])
    if not isinstance(terms, list):
        raise ConfigError(f"{source}: disturbances are written as [[disturbance]] tables")
    out["disturbance"] = [
        _kind(f"{source} [[disturbance]] #{i + 1}", term, "kind", "disturbance", registry)
        for i, term in enumerate(terms)
    ]
    cases = raw.get("cases", {"default": {"observer": "paper"}})
    if not isinstance(cases, dict) or not cases:
        raise ConfigError(f"{source}: [cases] must hold at least one [cases.NAME] table")
    law_overrides = schema.inherited({k: f for k, f in law_spec.items() if k != "law"})
    out["cases"] = {}
    for name, case in cases.items():
        check_name(name, f"{source}: case name")
        where = f"{source} [cases.{name}]"
        if not isinstance(case, dict):
            raise ConfigError(f"{where} must be a table")
        observer = schema.kind_spec(
            registry, "observer", case.get("observer", "paper"), "observer", where
        )
        out["cases"][name] = fill(where, case, {**observer, **schema.CASE_EXTRA, **law_overrides})
    if "sweep" in raw:
        out["sweep"] = fill(f"{source} [sweep]", raw["sweep"], schema.SWEEP)
        check_entries(out["sweep"]["parameters"], source)  # as `ndob sweep` checks them
    if "compare" in raw:  # checked by ndob.compare.design, which knows its structure
        if not isinstance(raw["compare"], dict):
            raise ConfigError(f"{source} [compare] must be a table")
        out["compare"] = copy.deepcopy(raw["compare"])
    _cross_checks(out, source)
    from ndob.registry import default

    if registry is not default() and registry != with_plugins():
        out["registry"] = registry
    return out


def stage_sections(
    raw: dict[str, Any],
    out: dict[str, Any],
    source: str,
    registry: Any,
    sides: tuple[str, ...] = ("sensing", "actuation"),
    fill_simulation: bool = True,
) -> None:
    """[sensing] and [actuation]: a `preset` and one table per stage kind
    (`ndob.sensing.presets`), each checked against its kind's keys plus `enabled`. The
    result, per side, is in the same form, complete: {"preset": name, kind: {"enabled":
    bool, ...every key}} (so that it validates again to itself). With `fill_simulation`, a
    preset's control period (and, on the actuation side, its torque limits) fill
    [simulation] where the file does not set them; without, a preset brings its stages
    only."""
    from ndob.sensing.presets import SIDES, merge, preset

    given_sim = raw.get("simulation", {}) if isinstance(raw.get("simulation"), dict) else {}
    periods: dict[float, str] = {}
    for side, role in SIDES.items():
        if side not in sides:
            continue
        where = f"{source} [{side}]"
        table = raw.get(side, {})
        if not isinstance(table, dict):
            raise ConfigError(f"{where} must be a table, got {table!r:.80}")
        name = fill(where, {"preset": table.get("preset", "")}, {"preset": text("")})["preset"]
        chosen = preset(name, where) if name else None
        given = {k: v for k, v in table.items() if k != "preset"}
        for kind, keys in given.items():
            registry.get_kind(role, kind, where)
            if not isinstance(keys, dict):
                raise ConfigError(
                    f"{where}: '{kind}' must be a table ([{side}.{kind}]), got {keys!r:.80}"
                )
        on = merge(chosen.tables(side) if chosen else {}, given, where)
        off = {k: v for k, v in given.items() if k not in on}  # enabled = false
        section: dict[str, Any] = {"preset": name}
        for kind in (*on, *off):
            # an empty table is a stage with its defaults: test membership, not truth
            keys = (
                on[kind] if kind in on else {k: v for k, v in off[kind].items() if k != "enabled"}
            )
            if kind in off and chosen is not None:
                keys = {**chosen.tables(side).get(kind, {}), **keys}
            spec = dict(registry.get_kind(role, kind).fields)
            section[kind] = {
                "enabled": kind in on,
                **fill(f"{source} [{side}.{kind}]", keys, spec),
            }
        out[side] = section
        if chosen is not None and fill_simulation:
            periods.setdefault(chosen.control_period, f"[{side}] preset {chosen.name!r}")
            if side == "actuation" and chosen.torque_limit and "torque_limit" not in given_sim:
                out["simulation"]["torque_limit"] = list(chosen.torque_limit)
    if periods and "control_period" not in given_sim:
        if len(periods) > 1:
            raise ConfigError(
                f"{source}: {' and '.join(periods.values())} have different control periods "
                f"({', '.join(f'{p:g} s' for p in periods)}); set [simulation] control_period"
            )
        out["simulation"]["control_period"] = next(iter(periods))


def _cross_checks(sc: dict[str, Any], source: str) -> None:
    # Imported here: ndob.simulation pulls in every component, which `fill`'s other users
    # (the log mappings of ndob.logs) do not need.
    from ndob.simulation.settings import plant_steps_per_period

    sim = sc["simulation"]
    where = f"{source} [simulation]"
    if sim["control_period"] > sim["duration"]:
        raise ConfigError(
            f"{where}: control_period ({sim['control_period']}) must not exceed duration "
            f"({sim['duration']})"
        )
    try:
        plant_steps_per_period(sim["control_period"], sim["plant_step"])
    except ConfigError as exc:
        raise ConfigError(f"{where}: {exc}") from None
    for section in ("plant", "controller"):
        sec = sc[section]
        if sec["urdf"] and sec["mjcf"]:
            raise ConfigError(f"{source} [{section}]: give either urdf or mjcf, not both")
        if sec["mjcf"].lower().endswith(".urdf"):
            raise ConfigError(
                f"{source} [{section}]: mjcf = {sec['mjcf']!r} is a URDF; give it as urdf = ..."
            )
    plant = sc["plant"]
    if plant["backend"] == "mujoco":
        for key, default in (("payload_mass", 0.0), ("mass_scale", 1.0), ("inertia_scale", 1.0)):
            if plant[key] != default:
                raise ConfigError(
                    f"{source} [plant]: '{key}' is not applied to a MuJoCo plant (MuJoCo reads "
                    "the masses from its file); change the file, or use backend = 'ndob'"
                )
    if plant["backend"] == "ndob":
        ndob_defaults: tuple[tuple[str, object], ...] = (("timestep", 0.0), ("friction", "ndob"))
        for key, expected in ndob_defaults:
            if plant[key] != expected:
                raise ConfigError(
                    f"{source} [plant]: '{key}' applies only to backend = 'mujoco' (the ndob "
                    f"backend integrates at [simulation] plant_step); remove it or set "
                    "backend = 'mujoco'"
                )


def load_scenario(path: str | Path, registry: Any = None) -> Scenario:
    """Read, validate and fill a scenario file into a `Scenario`, once: building, studies,
    sweeps and comparisons take it. Errors name the file and the key.

    `registry`: the kinds the file may use (default: ndob's and the plugins').
    """
    file = Path(path)
    raw = read_toml(file, "scenario file")
    scenario = validate(raw, str(file), registry)
    return replace(scenario, base_dir=str(file.resolve().parent))


def bundled_scenario(name: str) -> Path:
    """Path of a scenario shipped with ndob (`paper_scara`, ...)."""
    here = Path(__file__).resolve().parent.parent / "scenarios"
    path = here / f"{name}.toml"
    if not path.is_file():
        names = sorted(p.stem for p in here.glob("*.toml"))
        raise ConfigError(f"no bundled scenario {name!r}; available: {', '.join(names)}")
    return path
