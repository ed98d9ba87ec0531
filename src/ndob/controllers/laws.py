"""Stateless control laws: computed torque (eq. 9 without τ̂_d) and PD plus gravity.

Each is one class (its gains) and one kernel (`ndob.controllers.kernels`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
from numpy.typing import ArrayLike

from ndob import fields as F
from ndob._validate import FloatArray, as_matrix, require_spd
from ndob.contracts import ControlLaw, LawKernels, Model, Packed
from ndob.controllers import kernels as _k
from ndob.kinds import Kind
from ndob.models.base import require_model


def _gains(model: Any, kp: ArrayLike, kv: ArrayLike) -> tuple[Model, FloatArray, FloatArray]:
    model = require_model(model, "control law model")
    n = model.n_joints
    kp_m = require_spd(as_matrix(kp, n, "K_p"), "K_p")
    kv_m = require_spd(as_matrix(kv, n, "K_v"), "K_v")
    return model, kp_m, kv_m


def _pack_gains(kp: FloatArray, kv: FloatArray) -> Packed:
    return Packed(np.concatenate((np.ravel(kp), np.ravel(kv))), workspace=4 * kp.shape[0])


@dataclass(frozen=True, eq=False)
class ComputedTorque(ControlLaw):
    """Computed torque, eq. (9) with τ̂_d = 0:

        τ = M(q) [q̈_d + K_v Δq̇ + K_p Δq] + C(q, q̇) q̇ + G(q)

    K_p, K_v symmetric positive definite (a scalar means a multiple of I).
    """

    model: Model
    kp: FloatArray
    kv: FloatArray

    kernels = LawKernels(_k.computed_torque)
    needs: ClassVar[frozenset[str]] = frozenset({"mass_matrix", "bias"})

    def pack(self) -> Packed:
        return _pack_gains(self.kp, self.kv)

    @classmethod
    def create(cls, model: Model, kp: ArrayLike, kv: ArrayLike) -> ComputedTorque:
        return cls(*_gains(model, kp, kv))


@dataclass(frozen=True, eq=False)
class PDGravity(ControlLaw):
    """PD plus gravity compensation: τ = K_p Δq + K_v Δq̇ + G(q) (a simpler baseline)."""

    model: Model
    kp: FloatArray
    kv: FloatArray

    kernels = LawKernels(_k.pd_gravity)
    needs: ClassVar[frozenset[str]] = frozenset({"gravity"})

    def pack(self) -> Packed:
        return _pack_gains(self.kp, self.kv)

    @classmethod
    def create(cls, model: Model, kp: ArrayLike, kv: ArrayLike) -> PDGravity:
        return cls(*_gains(model, kp, kv))


_GAIN_FIELDS = {"kp": F.gains(16.0), "kv": F.gains(6.0)}

COMPUTED_TORQUE = Kind(
    role="law",
    name="computed_torque",
    cls=ComputedTorque,
    fields=_GAIN_FIELDS,
    build=lambda spec, ctx: ComputedTorque.create(ctx.model, spec["kp"], spec["kv"]),
    example=lambda model: ComputedTorque.create(model, 16.0, 6.0),
    summary="computed torque, eq. (9) without τ̂_d",
)
PD_GRAVITY = Kind(
    role="law",
    name="pd_gravity",
    cls=PDGravity,
    fields=_GAIN_FIELDS,
    build=lambda spec, ctx: PDGravity.create(ctx.model, spec["kp"], spec["kv"]),
    example=lambda model: PDGravity.create(model, 16.0, 6.0),
    summary="PD plus gravity compensation",
)
