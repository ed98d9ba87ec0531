"""The `[sweep]` design of a scenario: what varies, how, and how many samples.

    [sweep]
    samples = 200                 # Monte Carlo draws (per grid point when there is a grid)
    seed = 2024                   # root of SeedSequence(seed).spawn(N)
    cases = ["ctc", "dob"]        # [] = every case of the scenario
    keep_timeseries = [0, 1, 2]   # samples whose full time series are written (>= N: ignored)
    chunk_size = 10               # samples per task and per Parquet part file

    [sweep.parameters]            # Monte Carlo: one distribution per parameter path
    "plant.mass_scale"      = { dist = "uniform", low = 0.8, high = 1.2, size = 4 }
    "disturbance.0.coulomb" = { dist = "uniform", low = 0.8, high = 1.2, scale = true }
    "cases.dob.alpha"       = { dist = "loguniform", low = 2.0, high = 50.0 }
    "noise.seed"            = { dist = "integers", low = 0, high = 1000000 }

    [sweep.grid]                  # full factorial over lists of values
    "controller.kp" = [9.0, 16.0, 25.0]
    "cases.dob.gamma" = [2.0, 5.0, 10.0]

**Parameter paths** address the scenario's data (`Scenario.to_dict`): `SECTION.KEY` for `simulation`,
`noise`, `plant`, `controller` and `reference`; `disturbance.INDEX.KEY` for the INDEX-th
(from 0) `[[disturbance]]` table; `cases.NAME.KEY` for one case; `sensing.STAGE.KEY` and
`actuation.STAGE.KEY` for a stage the scenario has (`"sensing.encoder.counts_per_revolution"
= [4096, 65536, 262144]`, `"actuation.delay.samples" = [0, 1, 2]`). `kind`, `observer`,
a stage's `enabled` and a velocity estimator's `method` cannot be swept (declare separate
cases, or separate files, instead).

**Distributions** (keys of a parameter entry, checked when the scenario is loaded):
`ndob.scenario.distributions`.

**Sizes.** A design whose table cannot fit in the memory this process may use is refused
with the estimate before anything is allocated (`ndob.sweep.budget`), and a `size` its key
cannot take (a joint vector of another length) is refused up front.

**Samples.** With a grid of P points and `samples = S` (S = 0 counts as 1 without
distributions) there are N = S·P samples; sample i takes grid point i mod P, so raising S
appends samples without changing the first ones. Its draws come from the generator of
`SeedSequence(seed).spawn(N)[i]`, in the order the parameters are written.
"""

from __future__ import annotations

import copy
import hashlib
import json
import math
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from ndob.errors import ConfigError
from ndob.scenario.distributions import Distribution, entry_spec
from ndob.scenario.spec import Scenario

SECTIONS = ("simulation", "noise", "plant", "controller", "reference")
STAGE_SIDES = ("sensing", "actuation")
FROZEN_KEYS = ("kind", "observer", "enabled", "method")


@dataclass(frozen=True)
class GridAxis:
    """One grid parameter and its values (each a number, a string or a list)."""

    path: str
    values: tuple[Any, ...]

    def columns(self) -> list[str]:
        first = self.values[0]
        if isinstance(first, list):
            return [f"{self.path}[{k}]" for k in range(len(first))]
        return [self.path]


@dataclass(frozen=True)
class Design:
    """A parsed `[sweep]` section (see module docs)."""

    seed: int
    draws: int
    parameters: tuple[Distribution, ...]
    grid: tuple[GridAxis, ...]
    cases: tuple[str, ...]
    keep_timeseries: tuple[int, ...]
    chunk_size: int

    @property
    def n_points(self) -> int:
        """Number of grid points (1 without a grid)."""
        return math.prod(len(axis.values) for axis in self.grid)

    @property
    def n_samples(self) -> int:
        """N = draws × grid points."""
        return self.draws * self.n_points

    def grid_point(self, i: int) -> dict[str, Any]:
        """The grid values of sample i (point i mod P, row-major over the axes as written)."""
        if not self.grid:
            return {}
        shape = tuple(len(axis.values) for axis in self.grid)
        combo = np.unravel_index(i % self.n_points, shape)
        return {axis.path: axis.values[int(k)] for axis, k in zip(self.grid, combo, strict=True)}

    def parameter_columns(self) -> list[str]:
        """Table columns of the swept values: grid first, then distributions."""
        return [c for axis in self.grid for c in axis.columns()] + [
            c for p in self.parameters for c in p.columns()
        ]

    def identity(self) -> dict[str, Any]:
        """What decides every sample's numbers (not the count, not the bookkeeping)."""
        return {
            "seed": self.seed,
            "parameters": {p.path: p.to_dict() for p in self.parameters},
            "grid": {a.path: list(a.values) for a in self.grid},
            "cases": list(self.cases),
        }


def fingerprint(scenario: Scenario, design: Design) -> str:
    """SHA-256 of the scenario's data (minus its location and `[sweep]`) and the design's
    identity.

    A resumed sweep must have the same fingerprint; the sample count may differ.
    """
    data = scenario.to_dict()
    body = {k: v for k, v in data.items() if k not in ("source", "base_dir", "sweep")}
    text = json.dumps({"scenario": body, "design": design.identity()}, sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()


def split_path(data: dict[str, Any], path: str, where: str) -> tuple[Any, str]:
    """(the dict holding the value, its key) in scenario data (`Scenario.to_dict`), or a
    `ConfigError` naming the bad part."""
    parts = path.split(".")
    head = parts[0]
    bad = f"{where}: unknown parameter path {path!r}"
    if head in SECTIONS and len(parts) == 2:
        table, key = data[head], parts[1]
        label = f"[{head}]"
    elif head == "disturbance" and len(parts) == 3:
        terms = data["disturbance"]
        if not parts[1].isdigit() or int(parts[1]) >= len(terms):
            raise ConfigError(
                f"{bad}: the scenario has {len(terms)} [[disturbance]] tables (0-based)"
            )
        table, key = terms[int(parts[1])], parts[2]
        label = f"[[disturbance]] {parts[1]} ({table['kind']})"
    elif head == "cases" and len(parts) == 3:
        if parts[1] not in data["cases"]:
            raise ConfigError(f"{bad}: no case {parts[1]!r}; cases are {', '.join(data['cases'])}")
        table, key = data["cases"][parts[1]], parts[2]
        label = f"[cases.{parts[1]}]"
    elif head in STAGE_SIDES and len(parts) == 3:
        stages = [k for k in data.get(head, {}) if k != "preset"]
        if parts[1] not in stages:
            raise ConfigError(
                f"{bad}: no [{head}.{parts[1]}] stage in the scenario; its stages are "
                f"{', '.join(stages) or 'none'} (give the table, then sweep its keys)"
            )
        table, key = data[head][parts[1]], parts[2]
        label = f"[{head}.{parts[1]}]"
    else:
        raise ConfigError(
            f"{bad}; write SECTION.KEY ({', '.join(SECTIONS)}), disturbance.INDEX.KEY, "
            "cases.NAME.KEY, sensing.STAGE.KEY or actuation.STAGE.KEY"
        )
    if key not in table:
        raise ConfigError(
            f"{bad}: {label} has no key {key!r}; its keys are {', '.join(sorted(table))}"
        )
    if key in FROZEN_KEYS:
        raise ConfigError(f"{where}: {path!r} cannot be swept; declare one [cases.NAME] per choice")
    return table, key


def get_path(data: dict[str, Any], path: str) -> Any:
    """The value at `path` (see module docs)."""
    table, key = split_path(data, path, "[sweep]")
    return table[key]


def set_path(data: dict[str, Any], path: str, value: Any) -> None:
    """Set the value at `path` in place."""
    table, key = split_path(data, path, "[sweep]")
    table[key] = value


def _distribution(data: dict[str, Any], path: str, entry: Any) -> Distribution:
    where = f"[sweep.parameters] {path!r}"
    spec = entry_spec(path, entry)
    size = spec.size
    nominal = get_path(data, path)
    if isinstance(nominal, str) or (isinstance(nominal, list) and not _numeric(nominal)):
        raise ConfigError(f"{where}: the value {nominal!r} is not numeric; use [sweep.grid] for it")
    if spec.scale:
        try:  # shapes only: `size` may be far too large to allocate (see `_check_sizes`)
            np.broadcast_shapes(np.shape(nominal), (size,) if size else ())
        except ValueError:
            raise ConfigError(
                f"{where}: {size} factors do not fit the nominal value {nominal!r}"
            ) from None
    return spec


#: `integers` draws int64 values (the table's column type): low ≥ −2⁶³, high (exclusive) ≤ 2⁶³.
def _numeric(value: Any) -> bool:
    if isinstance(value, list):
        return all(_numeric(v) for v in value)
    return isinstance(value, int | float) and not isinstance(value, bool)


def _kind(value: Any) -> str | None:
    if isinstance(value, bool):
        return None
    if isinstance(value, int | float):
        return "number"
    if isinstance(value, str):
        return "string"
    return "list" if isinstance(value, list) and _numeric(value) else None


def _axis(data: dict[str, Any], path: str, values: Any) -> GridAxis:
    where = f"[sweep.grid] {path!r}"
    get_path(data, path)
    if not isinstance(values, list) or not values:
        raise ConfigError(f"{where} must be a non-empty list of values, got {values!r}")
    kinds = {_kind(v) for v in values}
    if len(kinds) > 1 or None in kinds:
        raise ConfigError(f"{where}: the values must be all numbers, all strings or all lists")
    if isinstance(values[0], list) and len({len(v) for v in values}) > 1:
        raise ConfigError(f"{where}: list values must all have the same length")
    for value in values:
        trial = copy.deepcopy(data)
        set_path(trial, path, value)
        revalidate(trial)
    return GridAxis(path, tuple(values))


def revalidate(data: dict[str, Any]) -> Scenario:
    """Scenario data (`Scenario.to_dict`) in which values were set, validated again (types,
    ranges, cross checks) into a `Scenario`."""
    from ndob.scenario.load import validate

    raw = {k: v for k, v in data.items() if k not in ("source", "base_dir", "registry")}
    out = validate(raw, data.get("source", "<scenario>"), data.get("registry"))
    if "base_dir" in data:
        out = replace(out, base_dir=data["base_dir"])
    return out


def parse_design(scenario: Scenario, samples: int | None = None) -> Design:
    """The `[sweep]` design of a loaded scenario; `samples` overrides `[sweep] samples`.

    Every error names the scenario file.
    """
    source = scenario.source
    try:
        return _parse_design(scenario.to_dict(), samples)
    except ConfigError as exc:
        if source in str(exc):
            raise
        raise ConfigError(f"{source}: {exc}") from None


def _parse_design(data: dict[str, Any], samples: int | None = None) -> Design:
    source = data.get("source", "<scenario>")
    if "sweep" not in data:
        raise ConfigError(
            f"{source}: no [sweep] section; add one to run a sweep (see ndob.sweep.design)"
        )
    sweep = data["sweep"]
    where = f"{source} [sweep]"
    for key in ("seed", "chunk_size", "samples"):
        if isinstance(sweep[key], bool) or not isinstance(sweep[key], int):
            raise ConfigError(f"{where}: {key} must be an integer, got {sweep[key]!r}")
    if sweep["seed"] < 0:
        raise ConfigError(f"{where}: seed must be non-negative, got {sweep['seed']}")
    if sweep["chunk_size"] < 1:
        raise ConfigError(f"{where}: chunk_size must be at least 1, got {sweep['chunk_size']}")
    parameters = tuple(_distribution(data, p, e) for p, e in sweep["parameters"].items())
    grid = tuple(_axis(data, p, v) for p, v in sweep["grid"].items())
    clash = {p.path for p in parameters} & {a.path for a in grid}
    if clash:
        raise ConfigError(f"{where}: {sorted(clash)[0]!r} is both in parameters and in grid")
    draws = sweep["samples"] if samples is None else samples
    if isinstance(draws, bool) or not isinstance(draws, int) or draws < 0:
        raise ConfigError(f"{where}: samples must be a non-negative integer, got {draws!r}")
    if draws == 0 and (parameters or not grid):
        raise ConfigError(
            f"{where}: samples = 0; a Monte Carlo design needs samples >= 1 "
            "(set [sweep] samples or pass --samples)"
        )
    draws = max(draws, 1)
    cases = tuple(sweep["cases"]) or tuple(data["cases"])
    for name in cases:
        if name not in data["cases"]:
            raise ConfigError(f"{where}: no case {name!r}; cases are {', '.join(data['cases'])}")
    if len(set(cases)) != len(cases):
        raise ConfigError(f"{where}: cases lists a case twice: {list(cases)}")
    design = Design(int(sweep["seed"]), draws, parameters, grid, cases, (), sweep["chunk_size"])
    keep = sweep["keep_timeseries"]
    for i in keep:
        if isinstance(i, bool) or not isinstance(i, int) or i < 0:
            raise ConfigError(f"{where}: keep_timeseries entry {i!r} is not a sample index (>= 0)")
    # Indices beyond N are kept only once --samples reaches them.
    kept = tuple(sorted({i for i in keep if i < design.n_samples}))
    design = Design(design.seed, draws, parameters, grid, cases, kept, design.chunk_size)
    check_memory(design, where)
    for p in parameters:
        _check_size(data, p)
    return design


def check_memory(design: Design, where: str, metric_columns: int = 0) -> None:
    """Refuse a design whose table cannot fit in memory (`ndob.sweep.budget`), before any
    per-sample list exists. `metric_columns`: metric columns per row (0 before the robot's
    joints are known, which makes the figure a lower bound)."""
    from ndob.sweep import budget

    drawn = sum(p.size or 1 for p in design.parameters)
    drawn += sum(len(axis.columns()) for axis in design.grid)
    numbers = 1 + drawn + metric_columns  # the sample index, the draws, the metrics
    runs = design.n_samples * len(design.cases)
    needed = budget.table_bytes(design.n_samples, runs, numbers, numbers + 4)
    budget.require_memory(
        needed,
        where,
        f"{runs} runs ({design.n_samples} samples × {len(design.cases)} cases) of "
        f"{numbers} numeric columns",
        "lower [sweep] samples (or --samples), the grid's lengths or a parameter's size",
    )


def _check_size(data: dict[str, Any], p: Distribution) -> None:
    """A `size` the swept key cannot take is refused up front: its nominal value's first
    entry repeated `size` times is validated like a grid value (the key's own rules)."""
    if p.size is None:
        return
    try:
        flat = np.ravel(np.asarray(get_path(data, p.path), dtype=float))
    except ValueError:  # a ragged nominal: no one entry to copy
        return
    if flat.size in (0, p.size):
        return  # no size, a shape the key already has, or an empty nominal (no entry to copy)
    from ndob.errors import NdobError
    from ndob.scenario.build import build_case

    trial = copy.deepcopy(data)
    set_path(trial, p.path, [float(flat[0])] * p.size)
    parts = p.path.split(".")
    case = parts[1] if parts[0] == "cases" else next(iter(data["cases"]))
    try:  # validated, then built: only the robot knows how many joints a vector needs
        build_case(revalidate(trial), case)
    except NdobError as exc:
        raise ConfigError(
            f"[sweep.parameters] {p.path!r}: size = {p.size} draws do not fit the key ({exc})"
        ) from None
