"""A scenario read once into typed objects: what `load_scenario` returns, and what building
(`ndob.scenario.build`), studies, reports, sweeps and comparisons take.

`validate` checks a file's tables and fills every default (`ndob.scenario.load`, with the
rules of `ndob.scenario.schema`); the result is a `Scenario`, frozen, one field per section:

| section                      | field                                  | type                 |
|------------------------------|----------------------------------------|----------------------|
| `[scenario]`                 | `name`, `description`                  | str                  |
| `[simulation]`               | `simulation`                           | `SimulationSpec`     |
| `[noise]`                    | `noise`                                | `NoiseSpec`          |
| `[plant]`                    | `plant`                                | `RobotSpec`          |
| `[controller]`               | `controller` (its robot), `law`        | `RobotSpec`, `KindSpec` |
| `[reference]`                | `reference`                            | `KindSpec`           |
| `[[disturbance]]`            | `disturbance`                          | tuple of `KindSpec`  |
| `[cases.NAME]`               | `cases[NAME]`                          | `CaseSpec`           |
| `[sensing]`, `[actuation]`   | `sensing`, `actuation`                 | `Stages`             |
| `[sweep]`, `[compare]`       | `sweep`, `compare` (None: absent)      | their tables, read by `ndob.sweep` and `ndob.compare` |

The fields of `SimulationSpec`, `NoiseSpec` and `RobotSpec` are the keys of their sections.
A kind's table (the reference, a disturbance term, the law, a case's observer) is a
`KindSpec`: the kind's name and its keys, every one filled. Values are as validated
(numbers, strings, and lists for per-joint keys) and are never changed in place: a changed
scenario is a new one (`dataclasses.replace`).

`to_dict()` gives the validated data as plain dicts, in the layout of the file: what the
parameter paths of a sweep address (`ndob.sweep.design`), what the resumable stores'
fingerprints hash, and what `ndob.sweep.design.revalidate` reads back after a change.
"""

from __future__ import annotations

import copy
from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from typing import Any, Literal

from ndob.errors import ConfigError


def _plain(section: Any) -> dict[str, Any]:
    """A section dataclass as a dict of copies of its values, in field order."""
    return {f.name: copy.deepcopy(getattr(section, f.name)) for f in fields(section)}


def _of(cls: Any, table: Mapping[str, Any]) -> Any:
    return cls(**{f.name: table[f.name] for f in fields(cls)})


@dataclass(frozen=True)
class SimulationSpec:
    """`[simulation]`: the run's duration, rates, integrator, mode, bounds and path."""

    duration: float
    control_period: float
    plant_step: float
    integrator: Literal["rk4", "solve_ivp"]
    mode: Literal["sampled", "continuous"]
    path: Literal["auto", "python", "compiled"]
    state_bound: float
    torque_limit: Any  # [] for none, a number, or one per joint
    observer_torque: str


@dataclass(frozen=True)
class NoiseSpec:
    """`[noise]`: sensor noise standard deviations (a number or one per joint) and seed."""

    position_std: Any
    velocity_std: Any
    seed: int


@dataclass(frozen=True)
class RobotSpec:
    """`[plant]`, or the robot of `[controller]`: the model and its mismatch."""

    model: str
    urdf: str
    mjcf: str
    tool_frame: str
    backend: str
    payload_mass: float
    mass_scale: Any
    inertia_scale: Any
    friction: str
    timestep: float


@dataclass(frozen=True)
class KindSpec:
    """A table that names a registered kind: the kind's name and its (filled) keys."""

    kind: str
    keys: Mapping[str, Any] = field(default_factory=dict)

    @classmethod
    def of(cls, table: Mapping[str, Any], key: str) -> KindSpec:
        """From a validated table whose `key` names the kind."""
        return cls(table[key], {k: v for k, v in table.items() if k != key})

    def table(self, key: str) -> dict[str, Any]:
        """The table again, `key` naming the kind: what the kind's builder reads."""
        return {key: self.kind, **copy.deepcopy(dict(self.keys))}


@dataclass(frozen=True)
class CaseSpec:
    """`[cases.NAME]`: the case's observer, its label, and the law keys it sets (the others
    are the `[controller]`'s)."""

    name: str
    observer: KindSpec
    label: str = ""
    law_keys: Mapping[str, Any] = field(default_factory=dict)

    @classmethod
    def of(cls, name: str, table: Mapping[str, Any], law_keys: Any) -> CaseSpec:
        """From a validated case table; `law_keys`: the keys of the scenario's law (a case
        table has each, `[]` when the case leaves it to the `[controller]`)."""
        law = set(law_keys)
        observer = {k: v for k, v in table.items() if k not in law and k != "label"}
        overrides = {k: table[k] for k in law_keys if k in table and table[k] != []}
        return cls(name, KindSpec.of(observer, "observer"), table["label"], overrides)


@dataclass(frozen=True)
class Stages:
    """`[sensing]` or `[actuation]`: a preset's name ("" for none) and, per stage kind in
    chain order, its keys with `enabled` (`ndob.sensing.presets`)."""

    preset: str = ""
    tables: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)

    @classmethod
    def of(cls, section: Mapping[str, Any]) -> Stages:
        """From a validated section ({"preset": name, kind: {"enabled": ..., keys}})."""
        return cls(section.get("preset", ""), {k: v for k, v in section.items() if k != "preset"})

    def enabled(self) -> dict[str, dict[str, Any]]:
        """The stages that run, in order: kind → its keys (without `enabled`)."""
        return {
            kind: {k: v for k, v in keys.items() if k != "enabled"}
            for kind, keys in self.tables.items()
            if keys.get("enabled", True)
        }

    def to_dict(self) -> dict[str, Any]:
        return {"preset": self.preset, **copy.deepcopy(dict(self.tables))}


@dataclass(frozen=True)
class Scenario:
    """A validated scenario (module docs); `source` names its file in every error."""

    source: str
    name: str
    description: str
    simulation: SimulationSpec
    noise: NoiseSpec
    plant: RobotSpec
    controller: RobotSpec
    law: KindSpec
    reference: KindSpec
    disturbance: tuple[KindSpec, ...]
    cases: Mapping[str, CaseSpec]
    sensing: Stages = Stages()
    actuation: Stages = Stages()
    #: `[sweep]`, validated (`ndob.sweep.design` reads its design); None: no sweep.
    sweep: Mapping[str, Any] | None = None
    #: `[compare]` as written (`ndob.compare.design` checks it); None: no comparison.
    compare: Mapping[str, Any] | None = None
    #: The kinds the file may name when they are not ndob's and the plugins' (None).
    registry: Any = None
    #: Where the file's relative paths (urdf, mjcf) start.
    base_dir: str = "."

    def case(self, name: str) -> CaseSpec:
        """The case `name`, or a `ConfigError` that lists the cases."""
        if name not in self.cases:
            raise ConfigError(f"{self.source}: no case {name!r}; cases are {', '.join(self.cases)}")
        return self.cases[name]

    def law_for(self, name: str) -> KindSpec:
        """The law of case `name`: the `[controller]`'s keys, with the case's overrides."""
        return KindSpec(self.law.kind, {**self.law.keys, **self.case(name).law_keys})

    def gains(self, name: str) -> tuple[Any, Any]:
        """(K_p, K_v) of case `name`: its own when it sets them, else the `[controller]`'s
        (None for a law without them)."""
        keys = self.law_for(name).keys
        return keys.get("kp"), keys.get("kv")

    def kinds(self) -> Any:
        """The registry the file's kinds come from: its own, or ndob's with the plugins."""
        from ndob.registry import with_plugins

        return self.registry or with_plugins()

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> Scenario:
        """From validated data (`to_dict`'s layout; `ndob.scenario.load.validate` makes it)."""
        ctrl = data["controller"]
        robot = {f.name for f in fields(RobotSpec)}
        law = KindSpec.of({k: v for k, v in ctrl.items() if k not in robot}, "law")
        return cls(
            source=data["source"],
            name=data["scenario"]["name"],
            description=data["scenario"]["description"],
            simulation=_of(SimulationSpec, data["simulation"]),
            noise=_of(NoiseSpec, data["noise"]),
            plant=_of(RobotSpec, data["plant"]),
            controller=_of(RobotSpec, ctrl),
            law=law,
            reference=KindSpec.of(data["reference"], "kind"),
            disturbance=tuple(KindSpec.of(t, "kind") for t in data["disturbance"]),
            cases={n: CaseSpec.of(n, t, law.keys) for n, t in data["cases"].items()},
            sensing=Stages.of(data.get("sensing", {})),
            actuation=Stages.of(data.get("actuation", {})),
            sweep=data.get("sweep"),
            compare=data.get("compare"),
            registry=data.get("registry"),
            base_dir=data.get("base_dir", "."),
        )

    def to_dict(self) -> dict[str, Any]:
        """The validated data as plain dicts (copies), in the layout of the file (module
        docs); `registry` and `base_dir` ride along as in a loaded file's data."""
        out: dict[str, Any] = {
            "source": self.source,
            "scenario": {"name": self.name, "description": self.description},
            "simulation": _plain(self.simulation),
            "noise": _plain(self.noise),
            "plant": _plain(self.plant),
            "sensing": self.sensing.to_dict(),
            "actuation": self.actuation.to_dict(),
            "controller": {**_plain(self.controller), **self.law.table("law")},
            "reference": self.reference.table("kind"),
            "disturbance": [term.table("kind") for term in self.disturbance],
            "cases": {
                name: {
                    **case.observer.table("observer"),
                    "label": case.label,
                    **{k: copy.deepcopy(case.law_keys.get(k, [])) for k in self.law.keys},
                }
                for name, case in self.cases.items()
            },
        }
        for key in ("sweep", "compare"):
            value = getattr(self, key)
            if value is not None:
                out[key] = copy.deepcopy(dict(value))
        if self.registry is not None:
            out["registry"] = self.registry
        out["base_dir"] = self.base_dir
        return out
