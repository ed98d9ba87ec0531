"""Input checks shared by every public entry point (shapes, finiteness, definiteness)."""

from __future__ import annotations

import stat
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ndob.errors import ConfigError, ShapeError

FloatArray = NDArray[np.float64]


def numeric_array(value: object, name: str) -> FloatArray:
    """`value` as a float array; strings, booleans, None and ragged lists are refused.

    numpy would read "1.0" as 1.0 and True as 1.0; a scenario or API user who passed them
    made a mistake, so they get a `ShapeError` naming `name` instead.
    """
    try:
        arr = np.asarray(value)
    except (TypeError, ValueError, RecursionError, OverflowError):
        raise ShapeError(f"{name} must be numeric, got {value!r:.80}") from None
    if arr.dtype.kind not in "iuf" or (arr.size == 0 and arr.ndim == 0):
        raise ShapeError(f"{name} must be numeric (numbers, not {_kind(arr)}), got {value!r:.80}")
    try:
        return arr.astype(float, copy=False)
    except OverflowError:
        raise ShapeError(f"{name} holds a number too large for a float: {value!r:.80}") from None


def _kind(arr: np.ndarray) -> str:
    return {"b": "booleans", "U": "strings", "S": "bytes", "O": "ragged lists or objects"}.get(
        arr.dtype.kind, str(arr.dtype)
    )


def as_vector(value: ArrayLike, n: int, name: str) -> FloatArray:
    """Return `value` as a finite float vector of length `n`, broadcasting a scalar."""
    arr = numeric_array(value, name)
    if arr.ndim == 0:
        arr = np.full(n, float(arr))
    if arr.shape != (n,):
        raise ShapeError(f"{name} must have shape ({n},) or be a scalar, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ShapeError(f"{name} contains non-finite values: {arr}")
    return arr


def joint_vector(value: ArrayLike, n: int, name: str) -> FloatArray:
    """`value` as a float vector of exactly n entries (no broadcasting): q, q̇, τ, ...

    Non-finite entries are allowed here (a diverging run may pass them through); the shape
    and the type are what is checked.
    """
    arr = numeric_array(value, name)
    if arr.shape != (n,):
        raise ShapeError(f"{name} must have shape ({n},) for this {n}-joint robot, got {arr.shape}")
    return arr


def as_matrix(value: ArrayLike, n: int, name: str) -> FloatArray:
    """Return `value` as a finite n×n matrix. A scalar s means s·I, a vector means diag(v)."""
    arr = numeric_array(value, name)
    if arr.ndim == 0:
        arr = float(arr) * np.eye(n)
    elif arr.ndim == 1:
        if arr.shape != (n,):
            raise ShapeError(f"{name} as a diagonal must have {n} entries, got {arr.shape[0]}")
        arr = np.diag(arr)
    if arr.shape != (n, n):
        raise ShapeError(
            f"{name} must be a scalar, a length-{n} diagonal or {n}×{n}, got {arr.shape}"
        )
    if not np.all(np.isfinite(arr)):
        raise ShapeError(f"{name} contains non-finite values")
    return arr


def is_spd(matrix: FloatArray, tol: float = 0.0) -> bool:
    """True when `matrix` is symmetric and its smallest eigenvalue exceeds `tol`."""
    if not np.allclose(matrix, matrix.T, rtol=1e-10, atol=1e-12):
        return False
    return bool(np.linalg.eigvalsh(0.5 * (matrix + matrix.T)).min() > tol)


def require_spd(matrix: FloatArray, name: str) -> FloatArray:
    """Raise a `ConfigError` unless `matrix` is symmetric positive definite."""
    if not np.allclose(matrix, matrix.T, rtol=1e-10, atol=1e-12):
        raise ConfigError(f"{name} must be symmetric; got {matrix.tolist()}")
    if not is_spd(matrix):
        eig = np.linalg.eigvalsh(matrix).min()
        raise ConfigError(
            f"{name} must be positive definite; its smallest eigenvalue is {eig:.3g}. "
            "Use positive gains."
        )
    return matrix


def real(value: object, name: str) -> float:
    """`value` as a finite float; strings, booleans, None and arrays are refused."""
    if isinstance(value, bool | str | bytes) or not isinstance(value, int | float | np.number):
        raise ConfigError(f"{name} must be a number, got {value!r:.80}")
    try:
        v = float(value)
    except OverflowError:
        raise ConfigError(f"{name} is too large for a float: {value!r:.80}") from None
    if not np.isfinite(v):
        raise ConfigError(f"{name} must be finite, got {value!r}")
    return v


def require_positive(value: float, name: str) -> float:
    """Raise unless `value` is a finite positive number."""
    v = real(value, name)
    if v <= 0:
        raise ConfigError(f"{name} must be a finite positive number, got {value!r}")
    return v


def require_nonnegative(value: float, name: str) -> float:
    """Raise unless `value` is a finite number ≥ 0."""
    v = real(value, name)
    if v < 0:
        raise ConfigError(f"{name} must be a finite number ≥ 0, got {value!r}")
    return v


def per_joint_values(value: Any, name: str, positive: bool = False) -> float | tuple[float, ...]:
    """A finite number ≥ 0 (> 0 with `positive`), or a flat list of them, for each joint."""
    if isinstance(value, bool | str) or value is None:
        raise ConfigError(f"{name} must be a number or a list of numbers, got {value!r}")
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ConfigError(f"{name} must be a number or a list of numbers, got {value!r}") from None
    if arr.ndim > 1 or arr.size == 0:
        raise ConfigError(f"{name} must be a number or a flat list of numbers, got {value!r}")
    bad = np.any(arr <= 0) if positive else np.any(arr < 0)
    if not np.all(np.isfinite(arr)) or bad:
        raise ConfigError(f"{name} must be finite and {'>' if positive else '≥'} 0, got {value!r}")
    return float(arr) if arr.ndim == 0 else tuple(float(x) for x in arr)


def finite_vector(value: object, name: str) -> tuple[float, ...]:
    """A finite per-joint vector as a tuple (a scalar is one entry, broadcast like numpy),
    or a `ConfigError` naming `name`."""
    try:
        arr = np.atleast_1d(numeric_array(value, name))
    except ShapeError as exc:
        raise ConfigError(str(exc)) from None
    if arr.ndim != 1 or arr.size == 0 or not np.all(np.isfinite(arr)):
        raise ConfigError(f"{name} must be a finite number or a flat list of them, got {value!r}")
    return tuple(float(x) for x in arr)


def check_regular(file: Path, what: str) -> int:
    """The size in bytes of `file`, a regular file; otherwise a `ConfigError` saying why."""
    shown = str(file)
    if "\x00" in shown:  # os.stat raises ValueError, not OSError, on a NUL byte
        raise ConfigError(f"{what} {shown!r} is not a valid path: it contains a NUL byte")
    try:
        info = file.stat()
    except FileNotFoundError:
        raise ConfigError(f"{what} {shown!r} does not exist") from None
    except OSError as exc:
        raise ConfigError(f"cannot read {what} {shown!r}: {exc.strerror}") from None
    if stat.S_ISDIR(info.st_mode):
        raise ConfigError(f"{what} {shown!r} is a folder, not a file")
    if not stat.S_ISREG(info.st_mode):
        raise ConfigError(f"{what} {shown!r} is not a regular file (a FIFO, socket or device)")
    return int(info.st_size)


def read_text(file: Path, what: str, suffix: str) -> str:
    """A UTF-8 text file's content (scenario files, log mappings, replay files); a missing,
    unreadable or odd path is a `ConfigError` naming `what` and the path."""
    shown = str(file)
    if shown in ("", "."):
        raise ConfigError(f"the {what} path is empty; give a {suffix} file")
    check_regular(file, what)
    try:
        return file.read_bytes().decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ConfigError(f"{shown}: not UTF-8 text (byte {exc.start}); save it as UTF-8") from None
    except OSError as exc:
        raise ConfigError(f"cannot read {what} {shown!r}: {exc.strerror}") from None


def read_toml(file: Path, what: str) -> dict[str, Any]:
    """A TOML file's tables (every ndob input file: scenarios, log mappings, replay,
    identify and excitation files, friction tables), read by `read_text`; text that is not
    TOML, or nests too deeply for the parser, is a `ConfigError` naming the file."""
    import tomllib

    text = read_text(file, what, ".toml")
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{file}: not valid TOML ({exc})") from None
    except RecursionError:
        raise ConfigError(f"{file}: lists or tables are nested too deeply to read") from None
