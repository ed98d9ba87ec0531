"""Stateless model-based robust laws: Slotine–Li passivity-based control and sliding mode.

Both are built on the reference velocity of Slotine and Li: with Δq = q_d − q and
Δq̇ = q̇_d − q̇ (the paper's errors),

    q̇_r = q̇_d + Λ Δq,   q̈_r = q̈_d + Λ Δq̇,   s = q̇_r − q̇ = Δq̇ + Λ Δq,

and the torque uses the law's own model M̂, Ĉ (Christoffel), Ĝ. Each is one class (its
gains) and one kernel (`ndob.controllers.robust_kernels`). Like every law, they are
evaluated at each control instant from that instant's sample and the torque is held over
the period (zero-order hold); they compose with any observer through
`DisturbanceCompensated(law, observer)`, τ = law − τ̂_d.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
from numpy.typing import ArrayLike

from ndob import fields as F
from ndob._validate import FloatArray, as_matrix, as_vector, require_spd
from ndob.contracts import ControlLaw, LawKernels, Model, Packed
from ndob.controllers import robust_kernels as _k
from ndob.errors import ConfigError, ShapeError
from ndob.kinds import Kind
from ndob.models.base import require_model


def _spd_gain(value: Any, n: int, name: str) -> FloatArray:
    """An n × n SPD gain (a scalar means a multiple of I, a vector a diagonal)."""
    try:
        matrix = as_matrix(value, n, name)
    except ShapeError as exc:
        raise ConfigError(str(exc)) from None
    return np.ascontiguousarray(require_spd(matrix, name))


def _per_joint(value: Any, n: int, name: str, positive: bool) -> FloatArray:
    """n finite numbers, ≥ 0 (or > 0 when `positive`); a scalar broadcasts."""
    try:
        vec = as_vector(value, n, name)
    except ShapeError as exc:
        raise ConfigError(str(exc)) from None
    bad = vec <= 0.0 if positive else vec < 0.0
    if np.any(bad):
        what = "> 0" if positive else "≥ 0"
        raise ConfigError(f"{name} must be {what} on every joint, got {vec.tolist()}")
    return np.ascontiguousarray(vec)


def _model_and_gains(law: Any, what: str) -> tuple[Model, FloatArray, FloatArray]:
    model = require_model(law.model, f"{what} model")
    n = model.n_joints
    lam = _spd_gain(law.lam, n, f"{what} lambda (Λ)")
    kd = _spd_gain(law.kd, n, f"{what} kd (K_D)")
    return model, lam, kd


@dataclass(frozen=True, eq=False)
class SlotineLi(ControlLaw):
    """Passivity-based control of Slotine and Li, non-adaptive form (J.-J. E. Slotine and
    W. Li, "On the adaptive control of robot manipulators", Int. J. Robotics Research 6(3),
    1987):

        τ = M̂(q) q̈_r + Ĉ(q, q̇) q̇_r + Ĝ(q) + K_D s

    with q̇_r, q̈_r and s as in the module docs. Λ (`lam`, 1/s) and K_D (`kd`, N·m·s/rad)
    are symmetric positive definite (a scalar means a multiple of I, a vector a diagonal).

    With an exact model and no disturbance, M ṡ + (C + K_D) s = 0, so with the Christoffel
    C (Ṁ − 2C skew) and Λ K_D symmetric (e.g. Λ scalar or both diagonal)

        V = ½ sᵀ M s + Δqᵀ Λ K_D Δq,   V̇ = −Δq̇ᵀ K_D Δq̇ − Δqᵀ Λ K_D Λ Δq ≤ 0;

    on one joint of constant inertia m, s(t) = s(0) e^{−K_D t / m} and Δq is s filtered by
    1/(p + Λ). Discretisation: evaluated from the sample of instant k, torque held over the
    control period (no state).
    """

    model: Model
    lam: FloatArray
    kd: FloatArray

    kernels = LawKernels(_k.slotine_li)
    needs: ClassVar[frozenset[str]] = frozenset({"mass_matrix", "coriolis", "gravity"})

    def __post_init__(self) -> None:
        model, lam, kd = _model_and_gains(self, "SlotineLi")
        object.__setattr__(self, "model", model)
        object.__setattr__(self, "lam", lam)
        object.__setattr__(self, "kd", kd)

    @classmethod
    def create(cls, model: Model, lam: ArrayLike, kd: ArrayLike) -> SlotineLi:
        return cls(model, lam, kd)  # type: ignore[arg-type]

    def pack(self) -> Packed:
        n = self.model.n_joints
        return Packed(np.concatenate((np.ravel(self.lam), np.ravel(self.kd))), workspace=6 * n)


@dataclass(frozen=True, eq=False)
class SlidingMode(ControlLaw):
    """Sliding-mode control with a boundary layer (J.-J. E. Slotine and W. Li, *Applied
    Nonlinear Control*, Prentice Hall, 1991, ch. 7; ch. 9.2 for manipulators):

        τ = M̂ q̈_r + Ĉ q̇_r + Ĝ + K_D s + K sat(s / φ)

    with q̇_r, q̈_r, s as in the module docs, sat(x) = max(−1, min(1, x)) per joint, K ≥ 0 the
    diagonal switching gain (`k`, N·m per joint) and φ > 0 the boundary-layer width (`phi`,
    rad/s per joint, the units of s). Λ and K_D as in `SlotineLi`; with K = 0 it is
    `SlotineLi` exactly (the switching term adds 0.0).

    On one joint of constant inertia m with an exact model and a disturbance |τ_d| ≤ D < K,
    m ṡ = −K_D s − K sat(s/φ) − τ_d: outside the layer |s| decreases at least as fast as
    m ṡ = −K_D s − (K − D), so |s| ≤ φ after at most

        t_r = (m / K_D) ln((|s(0)| + c) / (φ + c)),   c = (K − D) / K_D,

    and the layer |s| ≤ φ is invariant; inside it the law is linear with gain K_D + K/φ.
    Discretisation: evaluated from the sample of instant k, torque held over the control
    period (no state; the boundary layer also keeps the sampled switching from chattering
    while (K_D + K/φ) T / m is small).
    """

    model: Model
    lam: FloatArray
    kd: FloatArray
    k: FloatArray
    phi: FloatArray

    kernels = LawKernels(_k.sliding_mode)
    needs: ClassVar[frozenset[str]] = frozenset({"mass_matrix", "coriolis", "gravity"})

    def __post_init__(self) -> None:
        model, lam, kd = _model_and_gains(self, "SlidingMode")
        n = model.n_joints
        object.__setattr__(self, "model", model)
        object.__setattr__(self, "lam", lam)
        object.__setattr__(self, "kd", kd)
        object.__setattr__(
            self, "k", _per_joint(self.k, n, "SlidingMode k (switching gain K)", False)
        )
        object.__setattr__(
            self, "phi", _per_joint(self.phi, n, "SlidingMode phi (boundary layer φ)", True)
        )

    @classmethod
    def create(
        cls, model: Model, lam: ArrayLike, kd: ArrayLike, k: ArrayLike, phi: ArrayLike
    ) -> SlidingMode:
        return cls(model, lam, kd, k, phi)  # type: ignore[arg-type]

    def pack(self) -> Packed:
        n = self.model.n_joints
        floats = np.concatenate((np.ravel(self.lam), np.ravel(self.kd), self.k, self.phi))
        return Packed(floats, workspace=6 * n)


_PASSIVITY_FIELDS = {"lambda": F.gains(5.0), "kd": F.gains(10.0)}

SLOTINE_LI = Kind(
    role="law",
    name="slotine_li",
    cls=SlotineLi,
    fields=_PASSIVITY_FIELDS,
    build=lambda spec, ctx: SlotineLi.create(ctx.model, spec["lambda"], spec["kd"]),
    example=lambda model: SlotineLi.create(model, 5.0, 10.0),
    summary="Slotine–Li passivity-based control (non-adaptive): M q̈_r + C q̇_r + G + K_D s",
)
SLIDING_MODE = Kind(
    role="law",
    name="sliding_mode",
    cls=SlidingMode,
    fields={
        **_PASSIVITY_FIELDS,
        "k": F.vector(1.0, low=0.0),
        "phi": F.vector(0.05, low=0.0, strict=True),
    },
    build=lambda spec, ctx: SlidingMode.create(
        ctx.model,
        spec["lambda"],
        spec["kd"],
        ctx.per_joint(spec, "k"),
        ctx.per_joint(spec, "phi"),
    ),
    example=lambda model: SlidingMode.create(model, 5.0, 10.0, 2.0, 0.05),
    summary="sliding mode with a boundary layer: Slotine–Li plus K sat(s/φ)",
)
