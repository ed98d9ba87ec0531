"""The column mapping of a log file: a small TOML file, validated like a scenario.

    [log]
    file = "arm.csv"              # relative to the mapping file
    format = "csv"                # csv | parquet | npz
    joint_names = ["j1", "j2"]    # or taken from the model given to `load_log`
    model = "panda"               # a bundled robot, or urdf = "arm.urdf"; recorded only
    header = true                 # csv: the first line names the columns
    delimiter = ","               # csv

    [time]
    column = "t"                  # a header name or a 0-based index (npz: array = "t")
    unit = "s"                    # s | ms | us | ns
    base = "stamps"               # required: stamps | ticks (`ndob.logs.timebase`)
    rate = 1000.0                 # nominal rate, Hz: required by ticks; 0 = not known
    repeat_signals = ["q", "dq", "tau"]   # ticks: a row equal to the previous in all = a repeat

    [q]                           # required, like [tau]; [dq] and [tau_commanded] optional
    columns = ["q1", "q2"]        # names or 0-based indices (npz: array = "q", columns = [0, 1])
    unit = "rad"                  # q: rad | deg;  dq: rad/s | deg/s

    [tau]
    columns = [7, 8]
    unit = "A"                    # N*m, or A with gains
    gains = [10.0, 10.7]          # N·m/A per joint: τ = K I

Every key is checked with the rules of `ndob.fields`; an unknown key or section is
an error naming it and the file. `read_mapping(path)` returns a `LogSpec`.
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
    choice,
    fill,
    names,
    nonnegative,
    reals,
    refuse_unknown,
    text,
)

FORMATS = ("csv", "parquet", "npz")
SIGNALS = ("q", "dq", "tau", "tau_commanded")
REQUIRED_SIGNALS = ("q", "tau")
#: Factor from the unit given to SI, by signal. Time divides (exact for ms, us, ns).
TIME_DIVISORS = {"s": 1.0, "ms": 1e3, "us": 1e6, "ns": 1e9}
ANGLE_UNITS = {"q": ("rad", "deg"), "dq": ("rad/s", "deg/s")}
TORQUE_UNITS = ("N*m", "A")

_ANY: Any = object()  # not given
#: Keys whose values this module checks itself (a list of names or of indices; a boolean).
_OWN = {"columns", "column", "header"}

LOG_KEYS: dict[str, Field] = {
    "file": text(),
    "format": choice("csv", *FORMATS),
    "joint_names": names([]),
    "model": text(""),
    "urdf": text(""),
    "header": Field(True, "text"),  # checked in `_fill`: a boolean
    "delimiter": text(","),
}
TIME_KEYS: dict[str, Field] = {
    "column": Field(_ANY, "text"),  # checked by `_columns`
    "array": text(""),
    "unit": choice("s", *TIME_DIVISORS),
    # No default: which clock the samples are on changes every Δt (`ndob.logs.timebase`).
    "base": Field(REQUIRED, "choice", choices=("stamps", "ticks")),
    "rate": nonnegative(0.0),
    "repeat_signals": names(["q", "dq", "tau"]),
}


def _signal_keys(signal: str) -> dict[str, Field]:
    units = ANGLE_UNITS.get(signal, TORQUE_UNITS)
    keys = {
        "columns": Field(_ANY, "text"),  # checked by `_columns`
        "array": text(""),
        "unit": choice(units[0], *units),
    }
    if signal in ("tau", "tau_commanded"):
        keys["gains"] = reals([])
    return keys


Column = str | int


@dataclass(frozen=True)
class SignalSpec:
    """Where one signal is: the columns (names or indices) or an NPZ array, and its unit."""

    columns: tuple[Column, ...]
    unit: str
    array: str = ""
    gains: tuple[float, ...] = ()


@dataclass(frozen=True)
class LogSpec:
    """A validated mapping: the file, its format, where each signal is, how to read time."""

    file: Path
    format: str
    time: SignalSpec
    signals: dict[str, SignalSpec]
    joint_names: tuple[str, ...] = ()
    model: str | None = None
    header: bool = True
    delimiter: str = ","
    time_base: str = "stamps"
    rate: float = 0.0
    repeat_signals: tuple[str, ...] = ("q", "dq", "tau")
    source: str = "memory"

    @property
    def period(self) -> float | None:
        return 1.0 / self.rate if self.rate > 0.0 else None


def _columns(where: str, key: str, value: Any, fmt: str, header: bool) -> tuple[Column, ...]:
    if value is _ANY:
        if fmt == "npz":
            return ()
        raise ConfigError(f"{where}: required key '{key}' is missing")
    items = value if isinstance(value, list) else [value]
    if key == "column" and isinstance(value, list):
        raise ConfigError(f"{where}: 'column' is one header name or index, got a list {value!r}")
    if not items:
        raise ConfigError(f"{where}: '{key}' must not be empty")
    ints = all(isinstance(v, int) and not isinstance(v, bool) for v in items)
    strs = all(isinstance(v, str) and v for v in items)
    if not (ints or strs):
        raise ConfigError(
            f"{where}: '{key}' must be header names or 0-based column indices (not mixed), "
            f"got {value!r:.80}"
        )
    if ints and any(v < 0 for v in items):
        raise ConfigError(f"{where}: '{key}' indices must be ≥ 0, got {value!r:.80}")
    if strs and (fmt == "npz" or (fmt == "csv" and not header)):
        what = "an npz array's columns" if fmt == "npz" else "a csv file without a header"
        raise ConfigError(f"{where}: '{key}' must be 0-based indices for {what}, got {value!r:.80}")
    if len(set(items)) != len(items):
        raise ConfigError(f"{where}: '{key}' names a column twice: {value!r:.80}")
    return tuple(items)


def _fill(where: str, table: Any, keys: dict[str, Field]) -> dict[str, Any]:
    """`fill`, with the keys of `_OWN` passed through as given (or `_ANY`) for their checks."""
    if not isinstance(table, dict):
        raise ConfigError(f"{where} must be a table, got {table!r:.80}")
    own = {k: table.get(k, keys[k].default) for k in _OWN & set(keys)}
    rest = {k: v for k, v in table.items() if k not in own}
    refuse_unknown(where, rest, sorted(keys))
    filled = fill(where, rest, {k: f for k, f in keys.items() if k not in own})
    if "header" in own and not isinstance(own["header"], bool):
        raise ConfigError(f"{where}: 'header' must be true or false, got {own['header']!r:.80}")
    return {**filled, **own}


def _signal(
    where: str, table: Any, keys: dict[str, Field], fmt: str, header: bool, column_key: str
) -> tuple[SignalSpec, dict[str, Any]]:
    filled = _fill(where, table, keys)
    array = filled["array"]
    if fmt == "npz" and not array:
        raise ConfigError(f"{where}: an npz log names its array: give 'array' (a key of the file)")
    if fmt != "npz" and array:
        raise ConfigError(f"{where}: 'array' is for npz files; give '{column_key}' for {fmt}")
    columns = _columns(where, column_key, filled[column_key], fmt, header)
    gains = tuple(filled.get("gains", ()))
    return SignalSpec(columns, filled["unit"], array, gains), filled


def parse_mapping(raw: Any, source: str, base_dir: Path) -> LogSpec:
    """A `LogSpec` from a parsed mapping (`source` names it in errors)."""
    if not isinstance(raw, dict):
        raise ConfigError(f"{source}: a log mapping must be a TOML table")
    allowed = ("log", "time", *SIGNALS)
    unknown = sorted(set(raw) - set(allowed))
    if unknown:
        raise ConfigError(
            f"{source}: unknown section {unknown[0]!r}; allowed sections are {', '.join(allowed)}"
        )
    for section in ("log", "time", *REQUIRED_SIGNALS):
        if section not in raw:
            raise ConfigError(f"{source}: the [{section}] section is missing")
    log = _fill(f"{source} [log]", raw["log"], LOG_KEYS)
    if log["model"] and log["urdf"]:
        raise ConfigError(f"{source} [log]: give either model or urdf, not both")
    if not log["file"]:
        raise ConfigError(f"{source} [log]: 'file' is empty; give the log file's path")
    if len(log["delimiter"]) != 1:
        raise ConfigError(
            f"{source} [log]: 'delimiter' must be one character, got {log['delimiter']!r}"
        )
    fmt, header = log["format"], log["header"]
    time, tfill = _signal(f"{source} [time]", raw["time"], TIME_KEYS, fmt, header, "column")
    if fmt != "npz" and len(time.columns) != 1:
        raise ConfigError(f"{source} [time]: 'column' is one column")
    signals: dict[str, SignalSpec] = {}
    for name in SIGNALS:
        if name in raw:
            where = f"{source} [{name}]"
            signals[name], _ = _signal(where, raw[name], _signal_keys(name), fmt, header, "columns")
    if tfill["base"] == "ticks" and tfill["rate"] <= 0.0:
        raise ConfigError(
            f"{source} [time]: base = 'ticks' rebuilds the robot clock from its nominal rate; "
            "give 'rate' in Hz (e.g. rate = 1000.0)"
        )
    repeat = tuple(tfill["repeat_signals"])
    for name in repeat:
        if name not in SIGNALS:
            raise ConfigError(
                f"{source} [time]: repeat_signals names {name!r}; choose among {', '.join(SIGNALS)}"
            )
        if name not in signals and name != "dq":
            raise ConfigError(
                f"{source} [time]: repeat_signals names {name!r}, which the mapping does not give"
            )
    _check_widths(source, signals, tuple(log["joint_names"]))
    model = log["model"] or (str((base_dir / log["urdf"]).resolve()) if log["urdf"] else None)
    return LogSpec(
        file=(base_dir / log["file"]),
        format=fmt,
        time=time,
        signals=signals,
        joint_names=tuple(log["joint_names"]),
        model=model,
        header=header,
        delimiter=log["delimiter"],
        time_base=tfill["base"],
        rate=float(tfill["rate"]),
        repeat_signals=tuple(r for r in repeat if r in signals),
        source=source,
    )


def _check_widths(
    source: str, signals: dict[str, SignalSpec], joint_names: tuple[str, ...]
) -> None:
    """Every signal the same number of columns (and of joint names); gains per joint."""
    widths = {name: len(s.columns) for name, s in signals.items() if s.columns}
    if joint_names:
        if len(set(joint_names)) != len(joint_names) or not all(joint_names):
            raise ConfigError(f"{source} [log]: joint_names must be distinct non-empty names")
        widths = {"joint_names": len(joint_names), **widths}
    if len(set(widths.values())) > 1:
        shown = ", ".join(f"{k} {v}" for k, v in widths.items())
        raise ConfigError(f"{source}: the signals name different numbers of joints ({shown})")
    for name, s in signals.items():
        if s.unit == "A" and not s.gains:
            raise ConfigError(
                f"{source} [{name}]: unit = 'A' (motor current) needs 'gains', the drive "
                "gains in N·m/A per joint (τ = K I)"
            )
        if s.unit != "A" and s.gains:
            raise ConfigError(f"{source} [{name}]: 'gains' apply to unit = 'A' only")
        if any(g == 0.0 for g in s.gains):
            raise ConfigError(f"{source} [{name}]: a drive gain is 0; give the gains in N·m/A")
        width = widths.get(name) or (len(joint_names) if joint_names else None)
        if s.gains and width is not None and len(s.gains) != width:
            raise ConfigError(
                f"{source} [{name}]: 'gains' has {len(s.gains)} entries for {width} joints"
            )


def read_mapping(path: str | Path) -> LogSpec:
    """Read and validate a mapping file; errors name the file and the key."""
    file = Path(path)
    raw = read_toml(file, "log mapping")
    return parse_mapping(raw, str(file), file.resolve().parent)
