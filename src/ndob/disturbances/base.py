"""The disturbance contract and the sum of terms."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from ndob.models.base import FloatArray, Manipulator


@runtime_checkable
class Disturbance(Protocol):
    """A joint-torque term of τ_d (see the package docs)."""

    def torque(self, t: float, q: FloatArray, dq: FloatArray, plant: Manipulator) -> FloatArray: ...

    def breakpoints(self, t_end: float) -> tuple[float, ...]: ...


@dataclass(frozen=True)
class NoDisturbance:
    """τ_d = 0."""

    def torque(self, t: float, q: FloatArray, dq: FloatArray, plant: Manipulator) -> FloatArray:
        return np.zeros(plant.n_joints)

    def breakpoints(self, t_end: float) -> tuple[float, ...]:
        return ()


@dataclass(frozen=True)
class DisturbanceSum:
    """τ_d = Σ terms[i].torque(...); breakpoints are the union of the terms'."""

    terms: tuple[Disturbance, ...]

    def torque(self, t: float, q: FloatArray, dq: FloatArray, plant: Manipulator) -> FloatArray:
        total = np.zeros(plant.n_joints)
        for term in self.terms:
            total += term.torque(t, q, dq, plant)
        return total

    def breakpoints(self, t_end: float) -> tuple[float, ...]:
        times = {b for term in self.terms for b in term.breakpoints(t_end)}
        return tuple(sorted(times))


def total(terms: list[Disturbance] | tuple[Disturbance, ...]) -> Disturbance:
    """One disturbance from a list: nothing, the single term, or their sum."""
    if not terms:
        return NoDisturbance()
    if len(terms) == 1:
        return terms[0]
    return DisturbanceSum(tuple(terms))
