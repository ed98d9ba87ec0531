"""Typed keys of ndob's input tables: what each value may be, checked once, with the key's name.

Scenario files, replay, mapping and identification files and every component's `Kind` use
these rules; this module sits at the bottom, next to `ndob.contracts`, so that a component
can give its keys without importing the scenario loader. `fill(where, given, spec)` reads
one table: the defaults of `spec` overridden by `given`, every value checked.

A `Field` is a default plus a type rule. The rules (every number must be finite; booleans
and strings are never numbers; TOML integers are accepted where a real is asked for):

| rule       | accepts                                                                  |
|------------|--------------------------------------------------------------------------|
| `real`     | one number, optionally bounded (`low`, `strict`: > rather than ≥)        |
| `vector`   | a number (broadcast over joints later) or a flat, non-empty list of them |
| `gains`    | a number (× I), a flat list (a diagonal) or a square list of lists       |
| `integer`  | a whole number (not a float), optionally bounded                         |
| `text`     | a string without NUL bytes                                               |
| `choice`   | one of the listed strings                                                |
| `reals`    | a list of numbers, possibly empty (a single number is read as [number])  |
| `vectors`  | a list of flat lists of numbers (e.g. wrenches)                          |
| `names`    | a list of strings                                                        |
| `table`    | a TOML table (checked by whoever reads it)                               |

`vector` and `gains` may also allow the empty list (`empty_ok`), meaning "not set".
Lengths that depend on the robot (one entry per joint) are checked when the case is built.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass
from typing import Any

from ndob.errors import ConfigError


def refuse_unknown(where: str, given: Any, allowed: Any) -> None:
    """A `ConfigError` naming the first key of `given` that is not in `allowed` (listed in
    the order `allowed` gives), the one unknown-key rule of every table ndob reads."""
    unknown = sorted(set(given) - set(allowed))
    if unknown:
        raise ConfigError(
            f"{where}: unknown key {unknown[0]!r}; allowed keys are {', '.join(allowed)}"
        )


REQUIRED: Any = object()


def _is_number(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


@dataclass(frozen=True)
class Field:
    """One key: its default (`REQUIRED` for none), its rule and bounds (see module docs)."""

    default: Any
    rule: str
    low: float | None = None
    strict: bool = False
    high: float | None = None
    choices: tuple[str, ...] = ()
    empty_ok: bool = False

    @property
    def required(self) -> bool:
        return self.default is REQUIRED

    def _bound(self) -> str:
        parts = []
        if self.low is not None:
            parts.append(f"{'>' if self.strict else '≥'} {self.low:g}")
        if self.high is not None:
            parts.append(f"≤ {self.high:g}")
        return " and ".join(parts)

    def describe(self) -> str:
        """One line for listings: the rule, its bounds or choices, and the default."""
        bound = self._bound()
        rule = self.rule + (f" {bound}" if bound else "")
        if self.choices:
            rule += " (" + " | ".join(self.choices) + ")"
        return f"{rule}, required" if self.required else f"{rule}, default {self.default!r}"

    def _number(self, where: str, key: str, value: Any, what: str) -> float:
        if not _is_number(value):
            raise ConfigError(f"{where}: '{key}' must be {what}, got {value!r}")
        number = float(value) if not isinstance(value, int) else value
        if isinstance(number, float) and not math.isfinite(number):
            raise ConfigError(f"{where}: '{key}' must be finite, got {value!r}")
        try:
            below = self.low is not None and (
                number <= self.low if self.strict else number < self.low
            )
            above = self.high is not None and number > self.high
        except OverflowError:  # an integer too large to compare with a float bound
            below, above = False, True
        if below or above:
            raise ConfigError(f"{where}: '{key}' must be {self._bound()}, got {value!r}")
        return number

    def _flat(self, where: str, key: str, value: list[Any], what: str) -> list[Any]:
        if any(isinstance(v, list) for v in value):
            raise ConfigError(
                f"{where}: '{key}' must be {what} (a flat list), got a nested list {value!r:.80}"
            )
        return [self._number(where, key, v, "a list of numbers") for v in value]

    def check(self, where: str, key: str, value: Any) -> Any:
        """The value of `key` checked against this field's rule (raises `ConfigError`)."""
        rule = self.rule
        if rule == "real":
            number = self._number(where, key, value, "a number")
            return float(number) if isinstance(self.default, float) else number
        if rule == "integer":
            if not isinstance(value, int) or isinstance(value, bool):
                raise ConfigError(f"{where}: '{key}' must be a whole number, got {value!r}")
            return self._number(where, key, value, "a whole number")
        if rule in ("vector", "gains"):
            return self._vector(where, key, value)
        if rule in ("text", "choice"):
            if not isinstance(value, str):
                raise ConfigError(f"{where}: '{key}' must be a string, got {value!r}")
            if "\x00" in value:
                raise ConfigError(f"{where}: '{key}' contains a NUL byte")
            if rule == "choice" and value not in self.choices:
                raise ConfigError(
                    f"{where}: {key} = {value!r} is not one of {', '.join(self.choices)}"
                )
            return value
        if rule == "reals":
            if _is_number(value):
                value = [value]
            if not isinstance(value, list):
                raise ConfigError(f"{where}: '{key}' must be a list of numbers, got {value!r}")
            return self._flat(where, key, value, "a list of numbers")
        if rule == "vectors":
            if not isinstance(value, list) or not all(isinstance(v, list) for v in value):
                raise ConfigError(
                    f"{where}: '{key}' must be a list of lists of numbers, got {value!r:.80}"
                )
            return [self._flat(where, key, v, "a list of lists of numbers") for v in value]
        if rule == "names":
            if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
                raise ConfigError(f"{where}: '{key}' must be a list of strings, got {value!r}")
            return value
        if rule == "table":
            if not isinstance(value, dict):
                raise ConfigError(f"{where}: '{key}' must be a table, got {value!r}")
            return value
        raise AssertionError(f"unknown field rule {rule!r}")

    def _vector(self, where: str, key: str, value: Any) -> Any:
        matrix = self.rule == "gains"
        what = (
            "a number, a list of numbers or a square list of lists"
            if matrix
            else "a number or a list of numbers"
        )
        if _is_number(value):
            return float(self._number(where, key, value, what))
        if not isinstance(value, list):
            raise ConfigError(f"{where}: '{key}' must be {what}, got {value!r}")
        if not value:
            if self.empty_ok:
                return []
            raise ConfigError(f"{where}: '{key}' must not be an empty list")
        if matrix and all(isinstance(v, list) for v in value):
            rows = [self._flat(where, key, v, what) for v in value]
            if any(len(r) != len(rows) for r in rows):
                raise ConfigError(
                    f"{where}: '{key}' as a matrix must be square (n lists of n numbers), "
                    f"got rows of lengths {[len(r) for r in rows]}"
                )
            return rows
        return [float(v) for v in self._flat(where, key, value, what)]


def fill(where: str, given: Any, spec: dict[str, Field]) -> dict[str, Any]:
    """`spec` defaults overridden by `given`; unknown, missing or ill-typed keys fail."""
    if not isinstance(given, dict):
        raise ConfigError(f"{where} must be a table, got {given!r:.80}")
    refuse_unknown(where, given, sorted(spec))
    out: dict[str, Any] = {}
    for key, field in spec.items():
        if key in given:
            out[key] = field.check(where, key, given[key])
        elif field.required:
            raise ConfigError(f"{where}: required key '{key}' is missing")
        else:
            out[key] = copy.deepcopy(field.default)
    return out


def real(default: Any = REQUIRED, low: float | None = None, strict: bool = False) -> Field:
    """A `real` key: one finite number, at least `low` (greater than `low` when `strict`)."""
    return Field(default, "real", low=low, strict=strict)


def positive(default: Any = REQUIRED) -> Field:
    """A `real` key that must be > 0."""
    return Field(default, "real", low=0.0, strict=True)


def nonnegative(default: Any = REQUIRED) -> Field:
    """A `real` key that must be ≥ 0."""
    return Field(default, "real", low=0.0)


def vector(
    default: Any = REQUIRED, low: float | None = None, strict: bool = False, empty_ok: bool = False
) -> Field:
    """A `vector` key: a number (broadcast over the joints) or a flat list of numbers,
    optionally bounded below like `real`; `empty_ok` lets `[]` mean "not set"."""
    return Field(default, "vector", low=low, strict=strict, empty_ok=empty_ok)


def gains(default: Any = REQUIRED, empty_ok: bool = False) -> Field:
    """A `gains` key: a number (× I), a flat list (a diagonal) or a square list of lists;
    `empty_ok` lets `[]` mean "not set"."""
    return Field(default, "gains", empty_ok=empty_ok)


def integer(default: Any = REQUIRED, low: float | None = None, high: float | None = None) -> Field:
    """An `integer` key: a whole number (never a float), optionally within [`low`, `high`]."""
    return Field(default, "integer", low=low, high=high)


def text(default: Any = REQUIRED) -> Field:
    """A `text` key: a string without NUL bytes."""
    return Field(default, "text")


def choice(default: str, *options: str) -> Field:
    """A `choice` key: one of `default` and `options`, the default listed first."""
    return Field(default, "choice", choices=(default, *[o for o in options if o != default]))


def reals(default: Any = REQUIRED) -> Field:
    """A `reals` key: a list of numbers, possibly empty (a single number is read as `[number]`)."""
    return Field(default, "reals")


def vectors(default: Any = REQUIRED) -> Field:
    """A `vectors` key: a list of flat lists of numbers (a list of wrenches, for example)."""
    return Field(default, "vectors")


def names(default: Any = REQUIRED) -> Field:
    """A `names` key: a list of strings."""
    return Field(default, "names")


def table(default: Any = REQUIRED) -> Field:
    """A `table` key: a TOML table, checked by whoever reads it."""
    return Field(default, "table")
