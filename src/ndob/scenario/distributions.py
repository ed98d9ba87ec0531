"""The Monte Carlo distributions of a `[sweep.parameters]` entry: their keys, their rules
(checked when a scenario is loaded, so that `ndob run` refuses what `ndob sweep` would) and
their draws. The rest of the `[sweep]` design (paths, grids, samples) is `ndob.sweep.design`.

**Distributions** (keys of a parameter entry): `uniform(low, high)`, `normal(mean, std)`,
`loguniform(low, high)` (log-uniform, 0 < low < high) and `integers(low, high)` (high
exclusive; for seeds; whole bounds within int64, −2⁶³ ≤ low < high ≤ 2⁶³, as the column
that stores them). Without `size` one scalar is drawn and replaces the value (a
scalar broadcasts over joints wherever the scenario accepts one). With `size = k`, k
*independent* draws replace it with a list. With `scale = true` the draw is a *factor* on the
nominal value: without `size` one factor shared by the whole vector, with `size` one
factor per element. The table stores what was drawn: columns `PATH` (scalar), `PATH[i]`
(per element) and `PATH:scale` / `PATH:scale[i]` (factors).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ndob.errors import ConfigError
from ndob.fields import refuse_unknown

DISTRIBUTIONS = {
    "uniform": ("low", "high"),
    "normal": ("mean", "std"),
    "loguniform": ("low", "high"),
    "integers": ("low", "high"),
}
ENTRY_KEYS = ("dist", "low", "high", "mean", "std", "size", "scale")


@dataclass(frozen=True)
class Distribution:
    """One Monte Carlo parameter: `dist(a, b)` drawn `size` times (None: a scalar)."""

    path: str
    dist: str
    a: float  # an exact int for `integers`
    b: float
    size: int | None = None
    scale: bool = False

    def draw(self, rng: np.random.Generator) -> Any:
        """A scalar, or a list of `size` independent draws."""
        shape = () if self.size is None else (self.size,)
        out: np.ndarray
        if self.dist == "uniform":
            out = rng.uniform(self.a, self.b, shape)
        elif self.dist == "normal":
            out = rng.normal(self.a, self.b, shape)
        elif self.dist == "loguniform":
            out = np.exp(rng.uniform(math.log(self.a), math.log(self.b), shape))
        else:
            out = rng.integers(int(self.a), int(self.b), shape)
        return out.tolist() if self.size is not None else out.item()

    def columns(self) -> list[str]:
        """Table column names of what is drawn (see module docs)."""
        stem = f"{self.path}:scale" if self.scale else self.path
        return [stem] if self.size is None else [f"{stem}[{k}]" for k in range(self.size)]

    def to_dict(self) -> dict[str, Any]:
        names = DISTRIBUTIONS[self.dist]
        # As floats, as designs were written before `integers` kept exact bounds: the
        # fingerprint of a sweep on disk must not change under it.
        out: dict[str, Any] = {"dist": self.dist, names[0]: float(self.a), names[1]: float(self.b)}
        if self.size is not None:
            out["size"] = self.size
        if self.scale:
            out["scale"] = True
        return out


def _number(where: str, key: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise ConfigError(f"{where}: {key} must be a finite number, got {value!r}")
    return float(value)


def check_entries(parameters: dict[str, Any], source: str) -> None:
    """The `[sweep.parameters]` tables on their own (keys, distribution, numbers, size),
    checked when the scenario is loaded, so that `ndob run` refuses what `ndob sweep`
    would; the paths and values are checked against the scenario by `parse_design`."""
    for path, entry in parameters.items():
        try:
            entry_spec(path, entry)
        except ConfigError as exc:
            raise ConfigError(f"{source} {exc}") from None


def entry_spec(path: str, entry: Any) -> Distribution:
    """The `Distribution` of one `[sweep.parameters]` entry (see module docs)."""
    where = f"[sweep.parameters] {path!r}"
    if not isinstance(entry, dict):
        raise ConfigError(
            f'{where} must be a table like {{dist = "uniform", low = 0.8, high = 1.2}}'
        )
    refuse_unknown(where, entry, ENTRY_KEYS)
    dist = entry.get("dist")
    if dist not in DISTRIBUTIONS:
        raise ConfigError(f"{where}: dist = {dist!r} is not one of {', '.join(DISTRIBUTIONS)}")
    first, second = DISTRIBUTIONS[dist]
    extra = sorted(set(entry) - {"dist", "size", "scale", first, second})
    if extra:
        raise ConfigError(f"{where}: {dist} takes {first} and {second}, not {extra[0]!r}")
    for key in (first, second):
        if key not in entry:
            raise ConfigError(f"{where}: {dist} needs {key!r}")
    a, b = _number(where, first, entry[first]), _number(where, second, entry[second])
    if dist == "integers":  # exact, not rounded to floats near 2^63
        a, b = _int64_bounds(where, entry[first], entry[second])
    if dist == "normal" and b < 0:
        raise ConfigError(f"{where}: std must be non-negative, got {b}")
    if dist != "normal" and not a < b:
        raise ConfigError(f"{where}: low must be less than high, got low = {a}, high = {b}")
    if dist == "uniform" and not math.isfinite(b - a):
        raise ConfigError(f"{where}: high - low = {b} - ({a}) overflows a float; narrow the range")
    if dist == "loguniform" and a <= 0:
        raise ConfigError(f"{where}: loguniform needs 0 < low, got low = {a}")
    size = entry.get("size")
    if size is not None and (isinstance(size, bool) or not isinstance(size, int) or size < 1):
        raise ConfigError(f"{where}: size must be a positive integer, got {size!r}")
    scale = entry.get("scale", False)
    if not isinstance(scale, bool):
        raise ConfigError(f"{where}: scale must be true or false, got {scale!r}")
    if scale and dist == "integers":
        raise ConfigError(f"{where}: integers cannot be a scale factor")
    return Distribution(path, dist, a, b, size, scale)


INT64_LOW, INT64_HIGH = -(2**63), 2**63


def _int64_bounds(where: str, low: Any, high: Any) -> tuple[int, int]:
    """(low, high) of an `integers` entry as exact integers, within int64 and whole."""
    out = []
    for key, value in (("low", low), ("high", high)):
        if not INT64_LOW <= value <= INT64_HIGH:
            raise ConfigError(
                f"{where}: integers {key} = {value!r} is outside the 64-bit range "
                f"[-2^63, 2^63] its draws are stored in"
            )
        if isinstance(value, float) and value != int(value):
            raise ConfigError(f"{where}: integers needs a whole {key}, got {value!r}")
        if isinstance(value, float) and abs(value) > 2**53:
            raise ConfigError(
                f"{where}: integers {key} = {value!r} is a float beyond 2^53, where floats "
                "are not exact integers; write it as an integer"
            )
        out.append(int(value))
    return out[0], out[1]
