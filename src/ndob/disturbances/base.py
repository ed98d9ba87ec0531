"""Sums of disturbance terms, the empty disturbance, and per-joint broadcasting.

A plant's disturbance is one term (`ndob.contracts.Disturbance`), a `DisturbanceSum` of
terms, or `NoDisturbance()` (defined beside the term's contract, in `ndob.contracts`, since
`term + term` is part of it; exported from here). The compiled loop sees the flat list of
terms (`terms_of`), evaluated in order and summed from 0, as `DisturbanceSum.torque` does.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np

from ndob._validate import FloatArray, numeric_array
from ndob.contracts import Disturbance, DisturbanceSum, NoDisturbance, terms_of
from ndob.errors import ConfigError, ShapeError


class _Joints(NamedTuple):
    """Stands in for a plant where a joint-torque term only needs the number of joints."""

    n_joints: int


def per_joint(value: object, n: int, what: str) -> FloatArray:
    """A per-joint parameter as n floats: length 1 broadcasts, length n is kept."""
    try:
        arr = np.atleast_1d(numeric_array(value, what))
    except ShapeError as exc:
        raise ConfigError(str(exc)) from None
    if arr.ndim != 1 or arr.shape[0] not in (1, n):
        raise ConfigError(f"{what} has {arr.shape[0]} entries but the plant has {n} joints")
    return np.ascontiguousarray(np.broadcast_to(arr, (n,)), dtype=float)


def total(terms: list[Any] | tuple[Any, ...]) -> Any:
    """One disturbance from a list: nothing, the single term, or their sum."""
    if not terms:
        return NoDisturbance()
    if len(terms) == 1:
        return terms[0]
    return DisturbanceSum(tuple(terms))


__all__ = ["Disturbance", "DisturbanceSum", "NoDisturbance", "per_joint", "terms_of", "total"]
