"""Input checks shared by every public entry point (shapes, finiteness, definiteness)."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ndob.errors import ConfigError, ShapeError

FloatArray = NDArray[np.float64]


def as_vector(value: ArrayLike, n: int, name: str) -> FloatArray:
    """Return `value` as a finite float vector of length `n`, broadcasting a scalar."""
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ShapeError(f"{name} must be numeric, got {value!r}") from exc
    if arr.ndim == 0:
        arr = np.full(n, float(arr))
    if arr.shape != (n,):
        raise ShapeError(f"{name} must have shape ({n},) or be a scalar, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ShapeError(f"{name} contains non-finite values: {arr}")
    return arr


def as_matrix(value: ArrayLike, n: int, name: str) -> FloatArray:
    """Return `value` as a finite n×n matrix. A scalar s means s·I, a vector means diag(v)."""
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ShapeError(f"{name} must be numeric, got {value!r}") from exc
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


def require_positive(value: float, name: str) -> float:
    """Raise unless `value` is a finite positive number."""
    v = float(value)
    if not np.isfinite(v) or v <= 0:
        raise ConfigError(f"{name} must be a finite positive number, got {value!r}")
    return v
