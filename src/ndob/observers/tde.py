"""Time-delay estimation (Youcef-Toumi and Ito, ASME JDSMC 112(1), 1990; Hsia and Gao,
IEEE ICRA 1990): the disturbance from the previous sample's torque and a finite-difference
acceleration with a constant inertia M̄,

    raw_k = M̄ (q̇_k − q̇_{k−1})/T + n̂(q_k, q̇_k) − τ_{k−1},

then an optional first-order low-pass applied exactly. Kernels below; the class in
`TimeDelayEstimator`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from ndob import fields as F
from ndob._validate import FloatArray
from ndob.contracts import BIAS, DQ, Model, Observer, ObserverKernels, Packed
from ndob.engine.jit import kernel
from ndob.errors import ConfigError
from ndob.kinds import BuildContext, Kind
from ndob.models.base import require_model
from ndob.observers.bandwidth import require_bandwidth
from ndob.observers.linear_dob import (
    INERTIA_FIELDS,
    inertia_options,
    nominal_inertia,
    refuse_if_unstable,
)

# ---- kernels; f = (ω, 0.0 for no filter; M̄ (n)); x = (q̇_{k−1}, τ_{k−1}, τ̂_{k−1}) ----


@kernel
def tde_weight(f, dt):  # type: ignore[no-untyped-def]
    """b = 1 − e^{−ωT}, the weight of the new raw estimate (1: no filter)."""
    if f[0] == 0.0:
        return 1.0
    return 1.0 - math.exp(-f[0] * dt)


@kernel
def tde_initial(f, i, ws, t, dt, s, mats, x):  # type: ignore[no-untyped-def]
    """x₀ = (q̇₀, n̂(q₀, q̇₀), 0): then raw₀ = 0 and τ̂₀ = 0."""
    n = s.shape[1]
    for j in range(n):
        x[j] = s[DQ, j]
        x[n + j] = s[BIAS, j]
        x[2 * n + j] = 0.0


@kernel
def tde_estimate(f, i, ws, t, dt, s, mats, x, out):  # type: ignore[no-untyped-def]
    """τ̂_k = τ̂_{k−1} + b (raw_k − τ̂_{k−1}) (raw_k itself without a filter); x unchanged."""
    n = s.shape[1]
    b = tde_weight(f, dt)
    for j in range(n):
        raw = f[1 + j] * (s[DQ, j] - x[j]) / dt + s[BIAS, j] - x[n + j]
        if f[0] == 0.0:
            out[j] = raw
        else:
            out[j] = x[2 * n + j] + b * (raw - x[2 * n + j])


@kernel
def tde_update(f, i, ws, t, dt, s, mats, tau, x):  # type: ignore[no-untyped-def]
    """x ← (q̇_k, τ_k, τ̂_k) (ws: n)."""
    n = s.shape[1]
    hat = ws[:n]
    tde_estimate(f, i, ws, t, dt, s, mats, x, hat)
    for j in range(n):
        x[j] = s[DQ, j]
        x[n + j] = tau[j]
        x[2 * n + j] = hat[j]


# ---- the class ----


@dataclass(frozen=True, eq=False)
class TimeDelayEstimator(Observer):
    """Time-delay estimation (Youcef-Toumi and Ito, ASME JDSMC 1990; Hsia and Gao, ICRA
    1990), a discrete-time observer:

        raw_k = M̄ (q̇_k − q̇_{k−1})/T + n̂(q_k, q̇_k) − τ_{k−1},   raw_0 = 0,
        τ̂_k   = τ̂_{k−1} + (1 − e^{−ωT}) (raw_k − τ̂_{k−1})   (τ̂_k = raw_k without a filter)

    n̂ = Ĉ q̇ + Ĝ is the model's bias row, M̄ (`inertia`) a constant diagonal, by default the
    diagonal of the model's M(q_nom) (q_nom = 0 or `q_nominal`). The low-pass is the exact
    zero-order-hold discretisation of ω/(s + ω) with raw held; `cutoff` = ω (rad/s), or
    None / math.inf / "none" for the raw estimate. State (3n): q̇_{k−1}, τ_{k−1}, τ̂_{k−1};
    x₀ = (q̇₀, n̂₀, 0), which makes raw_0 = 0. No continuous-time form (`derivative` None).

    **What it estimates, one sample late.** Under a zero-order-held τ the difference
    (q̇_k − q̇_{k−1})/T is the mean acceleration over [t_{k−1}, t_k], during which τ_{k−1}
    acted: with the model exact and M̄ = M constant, raw_k is exactly the mean of τ_d over
    the previous period (a constant τ_d is recovered at k = 1), and the filtered estimate is
    the geometric series τ̂_k = (1 − e^{−ωkT}) τ_d. With M̄ ≠ M(q) the raw estimate is
    τ_d + (M̄ − M) q̈ (q̈ that mean acceleration).

    **Stability.** The classical time-delay-control condition is ‖I − M⁻¹(q) M̄‖ < 1 (M̄
    not too heavy: every eigenvalue of M⁻¹M̄ in (0, 2) is its spectral form). Under a law
    τ = u − τ̂ the estimate updates as τ̂_k = (I − b M̄ M⁻¹) τ̂_{k−1} + ..., b = 1 − e^{−ωT}
    (b = 1 raw), so the filter relaxes the condition to ρ(I − b M⁻¹ M̄) < 1; `check_loop`
    refuses (`UnstableSampledLoop`) a loop that breaks it at q(0).

    **Update order.** `estimate` at t_k uses the sample of k (q̇_k, n̂_k) with q̇_{k−1},
    τ_{k−1} and τ̂_{k−1} from the state: the disturbance it sees is that of the previous
    period. `update` stores q̇_k, the applied τ_k and τ̂_k.

    **Bandwidth.** `from_bandwidth(model, ω)` sets the filter's cut-off to ω; `error_order`
    = 1 (the filter), plus the one sample of delay above.

    **Bound on a robot** (tests/test_observer_tde.py): on the Panda under a constant τ_d,
    computed torque (K_p = 100, K_v = 20) to a rest pose, M̄ = diag M(0), ω = 50 rad/s,
    T = 1 ms: |τ̂_d − τ_d| < 1e-5 N·m on every joint from 8 s on. (Filtered, it is the exact
    `LinearDOB` with J_n = M̄ and n̂ taken one sample later, so the loop's slow modes are those
    of `LinearDOB`'s docs: the PD gains scaled by the eigenvalues of M̄⁻¹ M.) The raw estimate
    with this M̄ is refused there: λ_max(M⁻¹(q(0)) M̄) ≈ 4.4 > 2.
    """

    model: Model
    cutoff: Any = None
    inertia: Any = None
    q_nominal: Any = None
    check_sampled: bool = True

    kernels = ObserverKernels(tde_initial, tde_estimate, tde_update, None)
    needs: ClassVar[frozenset[str]] = frozenset({"bias"})
    error_order: ClassVar[int] = 1

    def __post_init__(self) -> None:
        model = require_model(self.model, "TimeDelayEstimator model")
        object.__setattr__(self, "model", model)
        cutoff = self.cutoff
        if cutoff is None or (isinstance(cutoff, str) and cutoff == "none"):
            cutoff = None
        elif isinstance(cutoff, float | int | np.floating) and not isinstance(cutoff, bool):
            cutoff = (
                None
                if float(cutoff) == math.inf
                else require_bandwidth(cutoff, "TimeDelayEstimator cutoff")
            )
        else:
            raise ConfigError(
                "TimeDelayEstimator cutoff must be a number in rad/s, or None / math.inf / "
                f"'none' for no filter, got {cutoff!r:.80}"
            )
        object.__setattr__(self, "cutoff", cutoff)
        if not isinstance(self.check_sampled, bool):
            raise ConfigError(
                f"TimeDelayEstimator check_sampled must be True or False, got "
                f"{self.check_sampled!r}"
            )
        object.__setattr__(
            self,
            "inertia",
            nominal_inertia(model, self.inertia, self.q_nominal, "TimeDelayEstimator"),
        )

    @classmethod
    def from_bandwidth(cls, model: Any, bandwidth: float, **options: Any) -> TimeDelayEstimator:
        """The low-pass cut-off ω = `bandwidth` (rad/s): with the model exact and M̄ = M, the
        estimate is τ_d one sample late through the exact discretisation of ω/(s + ω).
        `options`: inertia, q_nominal, check_sampled."""
        return cls(model, require_bandwidth(bandwidth, "TimeDelayEstimator bandwidth"), **options)

    @property
    def n_joints(self) -> int:
        return int(self.model.n_joints)

    def weight(self, period: float) -> float:
        """b: the weight of the new raw estimate over one period (1 without a filter)."""
        return float(tde_weight(self.pack().floats, float(period)))

    def check_loop(self, law: Any, settings: Any, q0: FloatArray) -> None:
        """Refuse the loop when ρ(I − b M⁻¹(q0) M̄) ≥ 1 (class docs)."""
        if not self.check_sampled:
            return
        fix = "lower the inertia M̄" + (" or the cutoff" if self.cutoff else ", or add a filter")
        refuse_if_unstable(
            self.model,
            np.asarray(self.inertia),
            self.weight(settings.control_period),
            q0,
            "time-delay estimator",
            fix,
        )

    def pack(self) -> Packed:
        """f = (ω, 0.0 for no filter; M̄); state 3n; workspace n."""
        n = self.n_joints
        omega = 0.0 if self.cutoff is None else float(self.cutoff)
        return Packed(np.concatenate(([omega], self.inertia)), workspace=n, state=3 * n)


def _tde(spec: Any, ctx: BuildContext) -> TimeDelayEstimator:
    options = inertia_options(spec, ctx)
    if spec["bandwidth"] > 0:
        if spec["filter"] == "none":
            raise ConfigError(
                f"{ctx.where}: bandwidth = {spec['bandwidth']:g} sets the low-pass cut-off, "
                "but filter = 'none'; drop one of them"
            )
        return TimeDelayEstimator.from_bandwidth(ctx.model, spec["bandwidth"], **options)
    cutoff = None if spec["filter"] == "none" else spec["cutoff"]
    return TimeDelayEstimator(ctx.model, cutoff, **options)


TDE = Kind(
    role="observer",
    name="tde",
    cls=TimeDelayEstimator,
    fields={
        "cutoff": F.positive(50.0),
        "filter": F.choice("lowpass", "none"),
        **INERTIA_FIELDS,
    },
    build=_tde,
    example=lambda model: TimeDelayEstimator(model, 20.0),
    summary="time-delay estimation: M̄ Δq̇/T + n̂ − τ_{k−1}, optionally low-passed",
)
