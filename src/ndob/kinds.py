"""How a component describes itself to scenario files: its `Kind`.

A `Kind` ties a scenario name to a class: its role, the scenario keys it takes (with their
rules, `ndob.fields`), how to build it from a validated table (given a `BuildContext`), and
an example instance for the conformance checker. Each component module declares its kinds
next to its classes, importing this module, which sits at the bottom of the package next
to `ndob.contracts`; `ndob.registry`, near the top, imports the components and lists their
kinds. Nothing here imports a component.
"""

from __future__ import annotations

import sys
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

from ndob.errors import ConfigError
from ndob.fields import Field, text

ROLES = ("disturbance", "reference", "law", "observer", "sensor", "command")


@dataclass(frozen=True)
class BuildContext:
    """What a kind's builder may use: the joint count, the model it acts on (the plant's for
    disturbances, the controller's for laws and observers), the control period, and the
    scenario location for error messages."""

    n: int
    model: Any
    control_period: float
    where: str

    def per_joint(self, spec: Mapping[str, Any], key: str) -> list[float]:
        """spec[key] as n numbers: a scalar broadcasts, a list must have n entries."""
        value = spec[key]
        if isinstance(value, list):
            if len(value) != self.n:
                raise ConfigError(
                    f"{self.where}: '{key}' has {len(value)} entries but the robot has {self.n} "
                    f"joints; give {self.n} numbers or one number for all"
                )
            return [float(v) for v in value]
        return [float(value)] * self.n


@dataclass(frozen=True)
class Kind:
    """One kind of component, as scenario files name it (see module docs)."""

    role: str
    name: str
    cls: type
    fields: Mapping[str, Any]
    build: Callable[[Mapping[str, Any], BuildContext], Any]
    example: Callable[[Any], Any]
    summary: str = ""
    #: A disturbance term of this kind that adds nothing (zero amplitude), given the model:
    #: comparisons pad their cases with it so that every case shares one compiled structure.
    neutral: Callable[[Any], Any] | None = None

    def __post_init__(self) -> None:
        if self.role not in ROLES:
            raise ConfigError(f"kind {self.name!r}: role {self.role!r} is not one of {ROLES}")

    def __reduce__(self) -> tuple[Any, ...]:
        # Pickled by reference (its builders may be lambdas): the module-level name that holds
        # it in its class's module, so that sweeps can send it to other processes.
        module = sys.modules.get(self.cls.__module__)
        for attr, value in vars(module or {}).items():
            if value is self:
                return (_load_kind, (self.cls.__module__, attr))
        raise ConfigError(
            f"kind {self.name!r} cannot be sent to another process: define it at module level "
            f"in {self.cls.__module__} (the module of its class)"
        )


def _load_kind(module: str, attr: str) -> Kind:
    import importlib

    kind = getattr(importlib.import_module(module), attr)
    assert isinstance(kind, Kind)
    return kind


def kind_spec(registry: Any, role: str, name: Any, key: str, where: str) -> dict[str, Field]:
    """The keys of a table of the `role` kind `name` (looked up in `registry`, which lists
    the names there are when it has none), with `key` naming the kind."""
    kind = registry.get_kind(role, name, where)
    return {key: text(kind.name), **kind.fields}
