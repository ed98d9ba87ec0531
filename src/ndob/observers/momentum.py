"""The generalized-momentum observer (De Luca and Mattone 2003; NOTES.md §8).

With the generalized momentum P = M(q) q̇, Ṗ = τ + τ_d + Cᵀ(q, q̇) q̇ − G(q) (this needs the
Christoffel C, for which Ṁ = C + Cᵀ). The residual

    r = K_O (M q̇ − ∫₀ᵗ (τ + Cᵀ q̇ − G + r) ds − P(0))

obeys ṙ = K_O (τ_d − r): a first-order filter of τ_d, with no acceleration and no M⁻¹.
State: x = P(0) + ∫ (τ + Cᵀq̇ − G + r), so r = K_O (M q̇ − x) and x(0) = M(q0) q̇0. The
sampled-data update is forward Euler of ẋ at the control period (kernels in
`ndob.observers.kernels`).

Matched tuning: `MomentumObserver.from_bandwidth(model, ω)` sets K_O = ω I, so every joint's
error decays as e^{−ωt} (`error_order` = 1). Sampled at T under a step τ_d on one joint of
constant inertia, r_k = (1 − (1 − ωT)^k) τ_d exactly, k periods after the step (stable for
ωT < 2, which `check_loop` enforces). Update order: the estimate at t_k uses the sample of k (M q̇_k).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
from numpy.typing import ArrayLike

from ndob import fields as F
from ndob._validate import FloatArray, as_matrix, require_spd
from ndob.contracts import Model, Observer, ObserverKernels, Packed
from ndob.kinds import Kind
from ndob.models.base import require_model
from ndob.observers import kernels as _k
from ndob.observers.bandwidth import require_bandwidth
from ndob.observers.stability import refuse_first_order


@dataclass(frozen=True, eq=False)
class MomentumObserver(Observer):
    """Generalized-momentum observer with SPD gain K_O (1/s) (De Luca and Mattone, ICRA
    2003): ṙ = K_O (τ_d − r), forward Euler at the control period; `from_bandwidth` sets
    K_O = ω I (module docs)."""

    model: Model
    gain: FloatArray

    kernels = ObserverKernels(
        _k.momentum_initial, _k.momentum_estimate, _k.momentum_update, _k.momentum_derivative
    )
    needs: ClassVar[frozenset[str]] = frozenset({"momentum"})
    error_order: ClassVar[int] = 1

    @classmethod
    def create(cls, model: Model, gain: ArrayLike) -> MomentumObserver:
        model = require_model(model, "MomentumObserver model")
        gain_m = as_matrix(gain, model.n_joints, "momentum observer gain K_O")
        return cls(model, require_spd(gain_m, "momentum observer gain K_O"))

    @classmethod
    def from_bandwidth(cls, model: Model, bandwidth: float) -> MomentumObserver:
        """K_O = ω I (ω = `bandwidth`, rad/s): ṙ = ω (τ_d − r) on every joint."""
        return cls.create(model, require_bandwidth(bandwidth))

    @property
    def n_joints(self) -> int:
        return self.model.n_joints

    def check_loop(self, law: Any, settings: Any, q0: FloatArray) -> None:
        """Refuse a control period T at which the update is unstable, T λ_max(K_O) ≥ 2
        (`ndob.observers.stability`)."""
        refuse_first_order(
            self.gain,
            settings.control_period,
            "momentum observer",
            "the gain K_O (scenario key gain, or bandwidth)",
        )

    def pack(self) -> Packed:
        n = self.n_joints
        return Packed(np.ravel(self.gain), workspace=3 * n, state=n)


MOMENTUM = Kind(
    role="observer",
    name="momentum",
    cls=MomentumObserver,
    fields={"gain": F.gains(10.0), "bandwidth": F.real(0.0, low=0.0)},
    build=lambda spec, ctx: (
        MomentumObserver.from_bandwidth(ctx.model, spec["bandwidth"])
        if spec["bandwidth"] > 0.0
        else MomentumObserver.create(ctx.model, spec["gain"])
    ),
    example=lambda model: MomentumObserver.create(model, 5.0),
    summary="generalized-momentum observer (De Luca et al.): a first-order filter of τ_d",
)
