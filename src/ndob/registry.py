"""The registry of component kinds: what scenario files, the CLI, the docs and the checker read.

A `Kind` (`ndob.kinds`) ties a scenario name to a class: its role, the scenario keys it
takes (with their rules, `ndob.fields`), how to build it from a validated table, and an
example instance for the conformance checker. Each component module declares its kinds next
to its classes, importing `ndob.kinds` (at the bottom of the package), never this module;
this module, near the top, imports the components and lists their kinds, one line each.
`default()` is immutable: a user's kinds are added with `default().extended(kind, ...)`,
which returns a new registry (pass it to `ndob.scenario.load_scenario(path,
registry=...)`), or published by a package under the entry-point group `ndob.kinds` (a
`Kind` or a list of them), which the CLI loads.

An unknown name is an error that lists the names there are, on every path.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator, Mapping
from dataclasses import dataclass, field
from typing import Any

from ndob.errors import ConfigError
from ndob.kinds import ROLES, BuildContext, Kind

__all__ = ["ROLES", "BuildContext", "Kind", "Registry", "default", "with_plugins"]


@dataclass(frozen=True)
class Registry(Mapping[tuple[str, str], Kind]):
    """Kinds by (role, name); immutable (`extended` returns a new one)."""

    kinds: tuple[Kind, ...] = ()
    _index: dict[tuple[str, str], Kind] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        index: dict[tuple[str, str], Kind] = {}
        for kind in self.kinds:
            if not isinstance(kind, Kind):
                raise ConfigError(f"a registry holds Kind entries, got {kind!r:.80}")
            key = (kind.role, kind.name)
            if key in index:
                raise ConfigError(f"the {kind.role} kind {kind.name!r} is registered twice")
            index[key] = kind
        object.__setattr__(self, "_index", index)

    def __getitem__(self, key: tuple[str, str]) -> Kind:
        return self._index[key]

    def __iter__(self) -> Iterator[tuple[str, str]]:
        return iter(self._index)

    def __len__(self) -> int:
        return len(self._index)

    def names(self, role: str) -> tuple[str, ...]:
        return tuple(k.name for k in self.kinds if k.role == role)

    def of_role(self, role: str) -> tuple[Kind, ...]:
        """The kinds of `role`, in registration order."""
        return tuple(k for k in self.kinds if k.role == role)

    def get_kind(self, role: str, name: object, where: str = "") -> Kind:
        """The kind, or a `ConfigError` that lists the kinds of this role."""
        kind = self._index.get((role, name)) if isinstance(name, str) else None
        if kind is None:
            prefix = f"{where}: " if where else ""
            raise ConfigError(
                f"{prefix}{role} kind {name!r} is not one of {', '.join(self.names(role))}"
            )
        return kind

    def extended(self, *kinds: Kind) -> Registry:
        """A new registry with `kinds` added."""
        return Registry((*self.kinds, *kinds))


def _default() -> Registry:
    from ndob import references
    from ndob.controllers import laws, robust
    from ndob.disturbances import collision, friction, sigmoid, torques, wrench
    from ndob.observers import eso, kalman, linear_dob, momentum, momentum2, nonlinear, tde
    from ndob.sensing import actuators, sensors

    return Registry(
        (
            friction.STRIBECK,
            friction.DECLARED,
            friction.LUGRE,
            friction.DAHL,
            sigmoid.SIGMOID,
            wrench.PAYLOAD,
            wrench.WRENCH,
            collision.COLLISION,
            torques.CONSTANT,
            torques.STEP,
            torques.RAMP,
            torques.SINUSOID,
            references.SQUARE,
            references.STEP,
            references.SINUSOID,
            references.QUINTIC,
            references.FOURIER,
            laws.COMPUTED_TORQUE,
            laws.PD_GRAVITY,
            robust.SLOTINE_LI,
            robust.SLIDING_MODE,
            nonlinear.NONE,
            nonlinear.PAPER,
            nonlinear.ACCELERATION,
            momentum.MOMENTUM,
            momentum2.MOMENTUM2,
            momentum2.SUPER_TWISTING,
            eso.ESO,
            kalman.KALMAN,
            linear_dob.LINEAR_DOB,
            tde.TDE,
            sensors.ENCODER,
            sensors.VELOCITY,
            sensors.SENSOR_DELAY,
            sensors.SENSOR_LOSS,
            actuators.LOW_PASS,
            actuators.RATE_LIMIT,
            actuators.COMMAND_DELAY,
            actuators.COMMAND_LOSS,
        )
    )


_CACHE: dict[str, Registry] = {}


def default() -> Registry:
    """ndob's own kinds (built once; immutable)."""
    if "default" not in _CACHE:
        _CACHE["default"] = _default()
    return _CACHE["default"]


def with_plugins(registry: Registry | None = None) -> Registry:
    """`registry` (default: `default()`) extended with the `ndob.kinds` entry points."""
    from importlib.metadata import entry_points

    base = registry or default()
    extra: list[Kind] = []
    for point in entry_points(group="ndob.kinds"):
        loaded = point.load()
        items: Iterable[Any] = loaded if isinstance(loaded, list | tuple) else (loaded,)
        for item in items:
            if not isinstance(item, Kind):
                raise ConfigError(
                    f"entry point {point.name!r} ({point.value}) gives {item!r:.80}, not an "
                    "ndob.registry.Kind"
                )
            extra.append(item)
    return base.extended(*extra) if extra else base
