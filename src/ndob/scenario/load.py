"""Load and validate scenario files (TOML) into a fully populated, plain-data dict."""

from __future__ import annotations

import copy
import tomllib
from pathlib import Path
from typing import Any

from ndob.errors import ConfigError
from ndob.scenario import schema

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
)


def _check_value(where: str, key: str, value: Any, default: Any) -> Any:
    numeric = isinstance(default, int | float) and not isinstance(default, bool)
    if default is None:
        if isinstance(value, str | int | float | list):
            return value
    elif numeric:
        if isinstance(value, int | float) and not isinstance(value, bool):
            return float(value) if isinstance(default, float) else value
        if isinstance(value, list) and all(isinstance(v, int | float) for v in _flat(value)):
            return value
    elif isinstance(default, str) and isinstance(value, str):
        return value
    elif isinstance(default, list) and isinstance(value, list):
        return value
    elif isinstance(default, dict) and isinstance(value, dict):
        return value
    expected = "a number or a list of numbers" if numeric else type(default).__name__
    raise ConfigError(f"{where}: key '{key}' must be {expected}, got {value!r}")


def _flat(value: list[Any]) -> list[Any]:
    out: list[Any] = []
    for v in value:
        out.extend(_flat(v) if isinstance(v, list) else [v])
    return out


def fill(where: str, given: dict[str, Any], spec: dict[str, Any]) -> dict[str, Any]:
    """`spec` defaults overridden by `given`; unknown keys and missing required keys fail."""
    if not isinstance(given, dict):
        raise ConfigError(f"{where} must be a table, got {given!r}")
    unknown = sorted(set(given) - set(spec))
    if unknown:
        raise ConfigError(
            f"{where}: unknown key '{unknown[0]}'; allowed keys are {', '.join(sorted(spec))}"
        )
    out: dict[str, Any] = {}
    for key, default in spec.items():
        if key in given:
            out[key] = _check_value(where, key, given[key], default)
        elif default is None:
            raise ConfigError(f"{where}: required key '{key}' is missing")
        else:
            out[key] = copy.deepcopy(default)
    return out


def _kind(
    where: str, table: dict[str, Any], key: str, options: dict[str, Any], default: str | None = None
) -> dict[str, Any]:
    if not isinstance(table, dict):
        raise ConfigError(f"{where} must be a table, got {table!r}")
    kind = table.get(key, default)
    if kind not in options:
        raise ConfigError(f"{where}: {key} = {kind!r} is not one of {', '.join(options)}")
    return fill(where, {key: kind, **table}, options[kind])


def validate(raw: dict[str, Any], source: str = "<scenario>") -> dict[str, Any]:
    """Check a parsed scenario and return it with every default filled in."""
    unknown = sorted(set(raw) - set(SECTIONS))
    if unknown:
        raise ConfigError(
            f"{source}: unknown section '{unknown[0]}'; allowed sections are {', '.join(SECTIONS)}"
        )
    out: dict[str, Any] = {"source": source}
    for section in ("scenario", "simulation", "noise", "plant", "controller"):
        out[section] = fill(f"{source} [{section}]", raw.get(section, {}), schema.allowed(section))
    if "reference" not in raw:
        raise ConfigError(f"{source}: the [reference] section is missing")
    out["reference"] = _kind(f"{source} [reference]", raw["reference"], "kind", schema.REFERENCES)
    terms = raw.get("disturbance", [])
    if not isinstance(terms, list):
        raise ConfigError(f"{source}: disturbances are written as [[disturbance]] tables")
    out["disturbance"] = [
        _kind(f"{source} [[disturbance]] #{i + 1}", term, "kind", schema.DISTURBANCES)
        for i, term in enumerate(terms)
    ]
    cases = raw.get("cases", {"default": {"observer": "paper"}})
    if not isinstance(cases, dict) or not cases:
        raise ConfigError(f"{source}: [cases] must hold at least one [cases.NAME] table")
    out["cases"] = {}
    for name, case in cases.items():
        where = f"{source} [cases.{name}]"
        if not isinstance(case, dict):
            raise ConfigError(f"{where} must be a table")
        observer = case.get("observer", "paper")
        if observer not in schema.OBSERVERS:
            raise ConfigError(
                f"{where}: observer = {observer!r} is not one of {', '.join(schema.OBSERVERS)}"
            )
        out["cases"][name] = fill(where, case, {**schema.OBSERVERS[observer], **schema.CASE_EXTRA})
    if "sweep" in raw:
        out["sweep"] = fill(f"{source} [sweep]", raw["sweep"], schema.SWEEP)
    _cross_checks(out, source)
    return out


def _cross_checks(sc: dict[str, Any], source: str) -> None:
    sim = sc["simulation"]
    for key, options in (
        ("integrator", ("rk4", "solve_ivp")),
        ("mode", ("sampled", "continuous")),
        ("path", ("auto", "python", "compiled")),
    ):
        if sim[key] not in options:
            raise ConfigError(
                f"{source} [simulation]: {key} = {sim[key]!r} is not one of {', '.join(options)}"
            )
    for key in ("duration", "control_period", "plant_step", "state_bound"):
        if not sim[key] > 0:
            raise ConfigError(f"{source} [simulation]: {key} must be positive, got {sim[key]}")
    ratio = sim["control_period"] / sim["plant_step"]
    if abs(ratio - round(ratio)) > 1e-6 or round(ratio) < 1:
        raise ConfigError(
            f"{source} [simulation]: control_period ({sim['control_period']}) must be a whole "
            f"multiple of plant_step ({sim['plant_step']})"
        )
    for section in ("plant", "controller"):
        backend = sc[section]["backend"]
        if backend not in ("ndob", "mujoco") or (section == "controller" and backend != "ndob"):
            raise ConfigError(f"{source} [{section}]: backend = {backend!r} is not supported")
    law = sc["controller"]["law"]
    if law not in ("computed_torque", "pd_gravity"):
        raise ConfigError(
            f"{source} [controller]: law = {law!r} is not one of computed_torque, pd_gravity"
        )


def load_scenario(path: str | Path) -> dict[str, Any]:
    """Read, validate and fill a scenario file. Errors name the file and the key."""
    file = Path(path)
    if not file.is_file():
        raise ConfigError(f"scenario file {str(file)!r} does not exist")
    try:
        raw = tomllib.loads(file.read_text())
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{file}: not valid TOML ({exc})") from exc
    scenario = validate(raw, str(file))
    scenario["base_dir"] = str(file.resolve().parent)
    return scenario


def bundled_scenario(name: str) -> Path:
    """Path of a scenario shipped with ndob (`paper_scara`, ...)."""
    here = Path(__file__).resolve().parent.parent / "scenarios"
    path = here / f"{name}.toml"
    if not path.is_file():
        names = sorted(p.stem for p in here.glob("*.toml"))
        raise ConfigError(f"no bundled scenario {name!r}; available: {', '.join(names)}")
    return path
