"""The linear extended-state observer of active disturbance rejection control (ADRC).

Han, "From PID to active disturbance rejection control", IEEE Trans. Industrial Electronics
56(3), 2009; Gao, "Scaling and bandwidth-parameterization based controller tuning", American
Control Conference 2003 (the bandwidth parameterisation of the gains).

With the observer model's M̂(q) and n̂ = Ĉ q̇ + Ĝ, the manipulator is written per joint as a
chain of integrators with a total disturbance f in acceleration units,

    q̈ = b(q, q̇, τ) + f,   b = M̂⁻¹(q) (τ − n̂),

and f is estimated as a third state. Per joint, with e = q − q̂,

    q̂̇ = v̂ + β₁ e,   v̂̇ = f̂ + b + β₂ e,   f̂̇ = β₃ e,   τ̂_d = M̂(q) f̂,

β₁ = 3ω_o, β₂ = 3ω_o², β₃ = ω_o³: all three poles of the estimation error at −ω_o. On one joint
of constant inertia with a constant f, f̂/f = ω_o³/(s + ω_o)³, so a step disturbance is
estimated as f̂(t)/f = 1 − e^{−ω_o t}(1 + ω_o t + (ω_o t)²/2): error order 3.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any, ClassVar, Literal

import numpy as np

from ndob import fields as F
from ndob._validate import require_positive
from ndob.contracts import BIAS, DQ, MASS, Model, Observer, ObserverKernels, Packed, Q
from ndob.engine import linalg
from ndob.engine.jit import kernel
from ndob.errors import ConfigError, UnstableSampledLoop
from ndob.kinds import BuildContext, Kind
from ndob.models.base import require_model
from ndob.observers import sampled_loop

# f = (ω_o, β₁, β₂, β₃, form: 0.0 euler, 1.0 exact, 2.0 current);
# state x = (q̂ (n), v̂ (n), f̂ (n)), and for "current" a pending-correction flag (1).
EULER, EXACT, CURRENT = 0.0, 1.0, 2.0


@kernel
def eso_initial(f, i, ws, t, dt, s, mats, x):  # type: ignore[no-untyped-def]
    """q̂₀ = q₀, v̂₀ = q̇₀, f̂₀ = 0 (current: nothing to correct at k = 0)."""
    n = s.shape[1]
    for j in range(n):
        x[j] = s[Q, j]
        x[n + j] = s[DQ, j]
        x[2 * n + j] = 0.0
    if f[4] == CURRENT:
        x[3 * n] = 0.0


@kernel
def eso_current_gains(w, h):  # type: ignore[no-untyped-def]
    """(l₁, l₂, l₃) of the current estimator whose error recursion (I − l H) Φ has its three
    eigenvalues at β = e^{−w h} (Miklosovic, Radke and Gao, ACC 2006):
    l₁ = 1 − β³, l₂ = 3 (1 − β)² (1 + β) / (2h), l₃ = (1 − β)³ / h²."""
    beta = math.exp(-w * h)
    c = -math.expm1(-w * h)  # 1 − β without cancellation
    return c * (1.0 + beta + beta * beta), 1.5 * c * c * (1.0 + beta) / h, c * c * c / (h * h)


@kernel
def eso_estimate(f, i, ws, t, dt, s, mats, x, out):  # type: ignore[no-untyped-def]
    """τ̂_d = M̂(q_k) f̂_k: exact and Euler, f̂_k from the samples up to k − 1; current, first
    the correction x̂ ← x̄ + l (q_k − q̄_k) of the pending prediction (`eso_current_gains`)."""
    n = s.shape[1]
    if f[4] == CURRENT and x[3 * n] == 1.0:
        l1, l2, l3 = eso_current_gains(f[0], dt)
        for j in range(n):
            e = s[Q, j] - x[j]
            x[j] = x[j] + l1 * e
            x[n + j] = x[n + j] + l2 * e
            x[2 * n + j] = x[2 * n + j] + l3 * e
        x[3 * n] = 0.0
    for a in range(n):
        acc = 0.0
        for c in range(n):
            acc += mats[MASS, a, c] * x[2 * n + c]
        out[a] = acc


@kernel
def eso_nominal(f, i, ws, s, mats, tau, b):  # type: ignore[no-untyped-def]
    """b ← M̂⁻¹(τ − Ĉ q̇ − Ĝ), one solve (ws: n × n, M̂ copied there first)."""
    n = s.shape[1]
    for j in range(n):
        b[j] = tau[j] - s[BIAS, j]
    A = ws[: n * n].reshape((n, n))
    for r in range(n):
        for c in range(n):
            A[r, c] = mats[MASS, r, c]
    linalg.solve(A, b)


@kernel
def eso_derivative(f, i, ws, t, s, mats, tau, x, dx):  # type: ignore[no-untyped-def]
    """(q̂̇, v̂̇, f̂̇) = (v̂ + β₁ e, f̂ + b + β₂ e, β₃ e), e = q − q̂ (ws: n × n + n)."""
    n = s.shape[1]
    b = ws[n * n : n * n + n]
    eso_nominal(f, i, ws, s, mats, tau, b)
    for j in range(n):
        e = s[Q, j] - x[j]
        dx[j] = x[n + j] + f[1] * e
        dx[n + j] = x[2 * n + j] + b[j] + f[2] * e
        dx[2 * n + j] = f[3] * e
    for j in range(3 * n, x.shape[0]):  # the current form's flag does not move
        dx[j] = 0.0


@kernel
def eso_transition(w, h, phi):  # type: ignore[no-untyped-def]
    """phi (9, row-major) ← e^{A h} of one joint's linear observer, A = [[−3w, 1, 0],
    [−3w², 0, 1], [−w³, 0, 0]]: with N = A + w I (N³ = 0, A's only eigenvalue is −w),
    e^{A h} = e^{−w h} (I + h N + h² N² / 2)."""
    E = math.exp(-w * h)
    wh = w * h
    h2 = 0.5 * h * h
    phi[0] = E * (1.0 - 2.0 * wh + 0.5 * wh * wh)
    phi[1] = E * (h - w * h2)
    phi[2] = E * h2
    phi[3] = E * (-3.0 * w * wh + w * wh * wh)
    phi[4] = E * (1.0 + wh - wh * wh)
    phi[5] = E * (h + 2.0 * w * h2)
    phi[6] = E * (-w * w * wh + w * w * w * w * h2)
    phi[7] = E * (-w * w * w * h2)
    phi[8] = E * (1.0 + wh + 0.5 * wh * wh)


@kernel
def eso_update(f, i, ws, t, dt, s, mats, tau, x):  # type: ignore[no-untyped-def]
    """x_k → x_{k+1} with b_k held over the period (ws: n × n + 4n).

    Euler: x ← x + dt ẋ. Exact (q_k held too): the equilibrium of the held system is
    x* = (q_k, 0, −b_k), so x_{k+1} = x* + e^{A dt} (x_k − x*) per joint (`eso_transition`).
    Current: the prediction x̄_{k+1} = Φ x̂_k + Γ b_k of the integrator chain q̈ = b + f,
    exact under the held b_k, and the flag that `eso_estimate` corrects it with q_{k+1}.
    """
    n = s.shape[1]
    nn = n * n
    if f[4] == CURRENT:
        b = ws[nn : nn + n]
        eso_nominal(f, i, ws, s, mats, tau, b)
        for j in range(n):
            acc = x[2 * n + j] + b[j]
            x[j] = x[j] + dt * x[n + j] + 0.5 * dt * dt * acc
            x[n + j] = x[n + j] + dt * acc
        x[3 * n] = 1.0
        return
    if f[4] == EULER:
        dx = ws[nn + n : nn + 4 * n]
        eso_derivative(f, i, ws, t, s, mats, tau, x, dx)
        for j in range(3 * n):
            x[j] = x[j] + dt * dx[j]
        return
    b = ws[nn : nn + n]
    eso_nominal(f, i, ws, s, mats, tau, b)
    phi = ws[nn + n : nn + n + 9]
    eso_transition(f[0], dt, phi)
    for j in range(n):
        d0 = x[j] - s[Q, j]
        d1 = x[n + j]
        d2 = x[2 * n + j] + b[j]
        x[j] = s[Q, j] + (phi[0] * d0 + phi[1] * d1 + phi[2] * d2)
        x[n + j] = phi[3] * d0 + phi[4] * d1 + phi[5] * d2
        x[2 * n + j] = (phi[6] * d0 + phi[7] * d1 + phi[8] * d2) - b[j]


Discretization = Literal["exact", "current", "euler"]
_FORMS = {"euler": EULER, "exact": EXACT, "current": CURRENT}


@dataclass(frozen=True, eq=False)
class ExtendedStateObserver(Observer):
    """Linear extended-state observer (Han, IEEE TIE 2009) with Gao's bandwidth
    parameterisation (ACC 2003): β = (3ω_o, 3ω_o², ω_o³), τ̂_d = M̂(q) f̂ (module docs).

    State: (q̂, v̂, f̂), 3n entries (3n + 1 for "current"), x₀ = (q₀, q̇₀, 0). `omega` is
    ω_o (rad/s). b_k = M̂⁻¹(q_k)(τ_k − n̂_k), τ_k the applied torque, is held over each period
    in every form.

    `discretization` (measured on the rod of tests/test_issue16_observers.py, M = 1/3 kg·m²,
    exact model, T = 1 ms):

    - `"current"` (default): the current estimator of Miklosovic, Radke and Gao, "Discrete
      implementation and generalization of the extended state observer", ACC 2006. `update`
      predicts with the exact zero-order-hold model of the integrator chain q̈ = b + f,
      x̄_{k+1} = Φ x̂_k + Γ b_k (Φ = [[1, T, T²/2], [0, 1, T], [0, 0, 1]], Γ = (T²/2, T, 0));
      `estimate` at t_{k+1} first corrects with that instant's q,
      x̂ = x̄ + l (q_{k+1} − q̄_{k+1}), and returns M̂(q) f̂ of the corrected state. The gains
      `eso_current_gains` put the three eigenvalues of the error recursion (I − l H) Φ at
      β = e^{−ω_o T}, the discrete image of the continuous poles −ω_o: stable for every ω_o T.
      A ramp q = q̇ t and a held b are exact trajectories of the model, so on a joint moving
      at constant q̇ the estimate has no bias (measured 3e-13 N·m), and a known torque step
      leaves none (2e-14 N·m after a 10 N·m step, ω_o = 50 rad/s).
    - `"exact"`: the exact zero-order-hold discretisation of the observer ODE with q_k held
      as well, x_{k+1} = x* + e^{AT}(x_k − x*), x* = (q_k, 0, −b_k), with the closed form
      e^{AT} = e^{−ω_o T}(I + TN + T²N²/2), N = A + ω_o I; the estimate at t_k uses the
      samples up to k − 1. Its own recursion is stable for every ω_o T, but the held q_k is a
      staircase of a moving joint: at constant q̇ the estimate is biased by
      −M q̇ ω_o³ T²/12 (measured −0.04163 N·m at q̇ = 1.5 rad/s, ω_o = 100 rad/s, derived
      −0.04167), and a known 10 N·m torque step leaves up to 0.072 N·m in it (ω_o = 50
      rad/s, the first 0.1 s). In a computed-torque loop that bias is a velocity feedback
      that cuts K_v to about K_v − ω_o³T²/12: the loop is unstable from about
      ω_o = (12 K_v/T²)^{1/3} (621 rad/s for K_v = 20, T = 1 ms), which `check_loop` refuses.
    - `"euler"`: forward Euler of the observer ODE, x_{k+1} = x_k + T ẋ_k (the samples up to
      k − 1): no ramp bias, 0.069 N·m after the same torque step; its own recursion has the
      triple eigenvalue 1 − ω_o T, stable only while ω_o T < 2, and with the loop closed
      only to about ω_o T = 1.05 (computed torque, K_p, K_v from (16, 6) to (400, 40) at
      1 ms); `check_loop` refuses both.

    `check_loop` checks the sampled closed loop with the law, linearised at q(0)
    (`ndob.observers.sampled_loop`, docs/observers.md); `check_sampled=False` skips it.

    `derivative` is the continuous-time ODE (the continuous mode, where every form is it).
    """

    model: Model
    omega: float
    discretization: Discretization = "current"
    check_sampled: bool = True

    error_order: ClassVar[int] = 3
    kernels = ObserverKernels(eso_initial, eso_estimate, eso_update, eso_derivative)
    needs: ClassVar[frozenset[str]] = frozenset({"mass_matrix", "bias"})

    def __post_init__(self) -> None:
        object.__setattr__(self, "model", require_model(self.model, "ExtendedStateObserver model"))
        omega = require_positive(self.omega, "ExtendedStateObserver omega")
        with np.errstate(over="ignore"):
            cube = float(np.float64(omega) ** 3)
        if not math.isfinite(cube):
            raise ConfigError(
                f"ExtendedStateObserver omega (scenario key omega, or bandwidth) = {omega:g} "
                "rad/s: its gain β₃ = ω³ is not a finite float; give ω below 5e102 rad/s"
            )
        object.__setattr__(self, "omega", omega)
        if not isinstance(self.discretization, str) or self.discretization not in _FORMS:
            raise ConfigError(
                "ExtendedStateObserver discretization must be 'exact', 'current' or 'euler', "
                f"got {self.discretization!r}"
            )
        if not isinstance(self.check_sampled, bool):
            raise ConfigError(
                f"ExtendedStateObserver check_sampled must be True or False, got "
                f"{self.check_sampled!r}"
            )

    @classmethod
    def from_bandwidth(
        cls,
        model: Model,
        bandwidth: float,
        *,
        discretization: Discretization = "current",
        check_sampled: bool = True,
    ) -> ExtendedStateObserver:
        """ω_o = bandwidth: the three poles of the estimation error at −ω (Gao 2003)."""
        omega = require_positive(bandwidth, "ExtendedStateObserver bandwidth")
        return cls(model, omega, discretization, check_sampled)

    @property
    def n_joints(self) -> int:
        return self.model.n_joints

    def check_loop(self, law: Any, settings: Any, q0: Any) -> None:
        """Refuse a control period at which the update is unstable (Euler: ω_o T ≥ 2, an
        `UnstableSampledLoop`) or not finite (a `ConfigError`), then a loop whose sampled
        closed loop with `law`, linearised at q0, has spectral radius ≥ 1
        (`ndob.observers.sampled_loop`; docs/observers.md). `check_sampled=False` skips the
        stability checks."""
        self._check_own_update(settings.control_period)
        if not self.check_sampled:
            return
        sampled_loop.refuse_if_unstable(
            self,
            law,
            sampled_loop.rest_point(self.model, q0, settings.control_period),
            f"ExtendedStateObserver ({self.discretization})",
            "omega",
            self.omega,
            lambda w: replace(self, omega=w),
            lambda w: f"β = ({3 * w:.4g}, {3 * w * w:.4g}, {w**3:.4g})",
        )

    def _check_own_update(self, period: float) -> None:
        wt = self.omega * period
        key = "omega (scenario key omega, or bandwidth)"
        if self.discretization == "euler":
            if wt >= 2.0 and self.check_sampled:
                raise UnstableSampledLoop(
                    f"the ExtendedStateObserver's forward-Euler update is unstable at control "
                    f"period {period:g} s: its error recursion has the triple eigenvalue "
                    f"1 − ω_o T = {1.0 - wt:.3g} (ω_o T = {wt:.3g} ≥ 2); lower {key} below "
                    f"2/T = {2.0 / period:.4g} rad/s, shorten the control period, or use "
                    "discretization = 'current' (stable for every ω_o T) "
                    "(simulate(..., unstable='run') or check_sampled=False runs it anyway)"
                )
            return
        if self.discretization == "exact":
            numbers = np.zeros(9)
            eso_transition(self.omega, period, numbers)
        else:
            numbers = np.array(eso_current_gains(self.omega, period))
        if not np.all(np.isfinite(numbers)):
            raise ConfigError(
                f"the ExtendedStateObserver's {self.discretization} update is not finite at "
                f"control period {period:g} s with {key} = {self.omega:g} rad/s (ω_o T = "
                f"{wt:.3g}); give a smaller omega or bandwidth"
            )

    @property
    def gains(self) -> tuple[float, float, float]:
        """(β₁, β₂, β₃) = (3ω_o, 3ω_o², ω_o³)."""
        w = self.omega
        return 3.0 * w, 3.0 * w * w, w * w * w

    def pack(self) -> Packed:
        """(ω_o, β₁, β₂, β₃, form: 0.0 euler, 1.0 exact, 2.0 current); state 3n (+1 current)."""
        n = self.n_joints
        form = _FORMS[self.discretization]
        return Packed(
            np.array([self.omega, *self.gains, form]),
            workspace=n * n + 4 * n + 9,
            state=3 * n + (1 if form == CURRENT else 0),
        )


def _eso(spec: Any, ctx: BuildContext) -> ExtendedStateObserver:
    if spec["bandwidth"] > 0.0:
        return ExtendedStateObserver.from_bandwidth(
            ctx.model, spec["bandwidth"], discretization=spec["discretization"]
        )
    return ExtendedStateObserver(ctx.model, spec["omega"], spec["discretization"])


ESO = Kind(
    role="observer",
    name="eso",
    cls=ExtendedStateObserver,
    fields={
        "omega": F.positive(20.0),
        "discretization": F.choice("current", "exact", "euler"),
        "bandwidth": F.real(0.0, low=0.0),
    },
    build=_eso,
    example=lambda model: ExtendedStateObserver(model, 15.0),
    summary="linear extended-state observer of ADRC (Han; Gao's bandwidth tuning), f̂ → M̂ f̂",
)
