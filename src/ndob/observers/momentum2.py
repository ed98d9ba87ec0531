"""Two momentum observers with a second state per joint: a second-order filter and a
super-twisting sliding-mode observer (one kernel set, two classes).

Both start from the generalized momentum p = M(q) q̇ of `ndob.observers.momentum`, whose
rate is ṗ = τ + τ_d + Cᵀ(q, q̇) q̇ − G(q) (Christoffel C). With the model's

    u = τ + Ĉᵀ q̇ − Ĝ,      e = M̂ q̇ − p̂      (measured momentum minus its estimate)

the state is x = (p̂, σ), 2n entries, and per joint j

    p̂̇_j = u_j + σ_j + k₁ⱼ |e_j|^{1/2} sign(e_j) + k₃ⱼ e_j
    σ̇_j = k₂ⱼ sign(e_j) + k₄ⱼ e_j
    τ̂_d = σ.

`SecondOrderMomentumObserver` packs k₁ = k₂ = 0 and (k₃, k₄) = (K₁, K₂);
`SuperTwistingObserver` packs all four. With an exact model, ė = τ_d − σ − k₁|e|^{1/2}
sign(e) − k₃ e, so on each joint the error (e, w = τ_d − σ) obeys

    ė = −k₁ |e|^{1/2} sign(e) − k₃ e + w,      ẇ = −k₂ sign(e) − k₄ e + τ̇_d,

the super-twisting algorithm with linear correction terms; with k₁ = k₂ = 0 it is linear and
τ̂_d/τ_d = K₂/(s² + K₁ s + K₂). No acceleration and no M⁻¹ are needed.

Sampled data: forward Euler of ẋ at the control period T (`update` is x ← x + T ẋ, with the
applied torque held over the period). On one joint of constant inertia under a constant
τ_d this is exactly the recursion (the plant's p advances by T(τ_k + τ_d))

    e_{k+1} = e_k + T (w_k − k₁ |e_k|^{1/2} sign(e_k) − k₃ e_k),
    w_{k+1} = w_k − T (k₂ sign(e_k) + k₄ e_k).

Update order: the estimate at t_k is σ_k, which the update at t_{k−1} computed from the
sample of k − 1: an estimate from the previous instant (it does not use the sample of k).
x₀ = (M(q₀) q̇₀, 0), so e₀ = 0 and τ̂_d(0) = 0.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
from numpy.typing import ArrayLike

from ndob import fields as F
from ndob._validate import FloatArray, as_vector, require_positive
from ndob.contracts import Model, Observer, ObserverKernels, Packed
from ndob.engine.jit import kernel
from ndob.engine.linalg import sign
from ndob.errors import ConfigError, ShapeError
from ndob.kinds import BuildContext, Kind
from ndob.models.base import require_model
from ndob.observers import sampled_loop
from ndob.observers.bandwidth import require_bandwidth
from ndob.observers.kernels import generalized_momentum, momentum_input
from ndob.observers.stability import refuse_second_order

# ---- kernels; f = (k₁ (n), k₂ (n), k₃ (n), k₄ (n)); x = (p̂ (n), σ (n)) ----


@kernel
def sliding_momentum_initial(f, i, ws, t, dt, s, mats, x):  # type: ignore[no-untyped-def]
    """p̂₀ = M(q₀) q̇₀ (so that e₀ = 0), σ₀ = 0."""
    n = s.shape[1]
    for a in range(n):
        x[a] = generalized_momentum(s, mats, a)
        x[n + a] = 0.0


@kernel
def sliding_momentum_estimate(f, i, ws, t, dt, s, mats, x, out):  # type: ignore[no-untyped-def]
    """τ̂_d = σ (from the previous instant's update)."""
    n = s.shape[1]
    for j in range(n):
        out[j] = x[n + j]


@kernel
def sliding_momentum_derivative(f, i, ws, t, s, mats, tau, x, dx):  # type: ignore[no-untyped-def]
    """p̂̇ = u + σ + k₁|e|^{1/2} sign e + k₃ e,  σ̇ = k₂ sign e + k₄ e  (ws: n for e)."""
    n = s.shape[1]
    e = ws[:n]
    for a in range(n):
        e[a] = generalized_momentum(s, mats, a) - x[a]
    for j in range(n):
        u = momentum_input(s, mats, tau, j)
        sg = sign(e[j])
        root = math.sqrt(abs(e[j]))
        dx[j] = u + x[n + j] + f[j] * root * sg + f[2 * n + j] * e[j]
        dx[n + j] = f[n + j] * sg + f[3 * n + j] * e[j]


@kernel
def sliding_momentum_update(f, i, ws, t, dt, s, mats, tau, x):  # type: ignore[no-untyped-def]
    """Forward Euler x ← x + dt ẋ (ws: 3n)."""
    n = s.shape[1]
    dx = ws[n : 3 * n]
    sliding_momentum_derivative(f, i, ws, t, s, mats, tau, x, dx)
    for j in range(2 * n):
        x[j] = x[j] + dt * dx[j]


_KERNELS = ObserverKernels(
    sliding_momentum_initial,
    sliding_momentum_estimate,
    sliding_momentum_update,
    sliding_momentum_derivative,
)
_NEEDS: frozenset[str] = frozenset({"momentum"})


# ---- validation shared by both classes ----


def _per_joint(value: ArrayLike, n: int, name: str, positive: bool) -> FloatArray:
    """`value` as n finite gains (a scalar broadcasts), > 0 or ≥ 0; a ConfigError naming it."""
    try:
        arr = np.array(as_vector(value, n, name), dtype=float)
    except ShapeError as exc:
        raise ConfigError(str(exc)) from None
    bad = arr <= 0.0 if positive else arr < 0.0
    if np.any(bad):
        rule = "> 0" if positive else "≥ 0"
        raise ConfigError(f"{name} must be {rule} on every joint, got {arr.tolist()}")
    arr.setflags(write=False)
    return arr


def _damping(damping: float) -> float:
    return require_positive(damping, "damping ζ")


def _matched(bandwidth: float, damping: float, what: str) -> tuple[float, float]:
    """(2ζω, ω²), or a `ConfigError` naming the bandwidth when ω² is not a finite float."""
    w, z = require_bandwidth(bandwidth, f"{what} bandwidth"), _damping(damping)
    with np.errstate(over="ignore"):
        pair = (float(np.float64(2.0 * z) * w), float(np.float64(w) * w))
    if not all(math.isfinite(v) for v in pair):
        raise ConfigError(
            f"{what} bandwidth = {w:g} rad/s: its gain ω² is not a finite float; give a "
            "smaller bandwidth"
        )
    return pair


def _require_flag(value: Any, what: str) -> None:
    if not isinstance(value, bool):
        raise ConfigError(f"{what} check_sampled must be True or False, got {value!r}")


def _refuse_closed_loop(
    observer: Any,
    k1: FloatArray,
    k2: FloatArray,
    law: Any,
    period: float,
    q0: FloatArray,
    what: str,
    keys: tuple[str, str],
) -> None:
    """`sampled_loop.refuse_if_unstable` for the linear gains (K₁, K₂) = (k1, k2), scaled
    together as a bandwidth ω = max √K₂ (K₁ ∝ ω, K₂ ∝ ω²: the damping kept)."""
    omega = float(np.sqrt(np.max(k2)))
    model = observer.model

    def scaled(w: float) -> tuple[FloatArray, FloatArray]:
        return k1 * (w / omega), k2 * (w / omega) ** 2

    def describe(w: float) -> str:
        a, b = scaled(w)
        return f"{keys[0]} = {np.max(a):.4g}, {keys[1]} = {np.max(b):.4g} on the fastest joint"

    sampled_loop.refuse_if_unstable(
        observer,
        law,
        sampled_loop.rest_point(model, q0, period),
        what,
        f"bandwidth √{keys[1]}",
        omega,
        lambda w: SecondOrderMomentumObserver(model, *scaled(w)),
        describe,
    )


def _pack(k1: FloatArray, k2: FloatArray, k3: FloatArray, k4: FloatArray) -> Packed:
    n = k1.shape[0]
    return Packed(np.concatenate((k1, k2, k3, k4)), workspace=3 * n, state=2 * n)


# ---- the second-order momentum observer ----


@dataclass(frozen=True, eq=False)
class SecondOrderMomentumObserver(Observer):
    """Second-order generalized-momentum observer, per-joint gains K₁, K₂ > 0 (1/s, 1/s²).

        p̂̇ = u + σ + K₁ e,   σ̇ = K₂ e,   τ̂_d = σ,   u = τ + Cᵀq̇ − G,  e = M q̇ − p̂,

    so that τ̂_d/τ_d = K₂/(s² + K₁ s + K₂) on every joint, for any M(q) (the momentum
    observer of De Luca and Mattone 2003 with its first-order filter K_O/(s + K_O) replaced
    by a second-order one). Source: Haddadin, De Luca and Albu-Schäffer, "Robot collisions:
    a survey on detection, isolation, and identification", IEEE Trans. Robotics 33(6), 2017,
    momentum-based observers. (This is the standard second-order form; it was not checked
    against the survey's own typeset equations.)

    Matched tuning: `from_bandwidth(model, ω, damping=ζ)` sets K₁ = 2ζω, K₂ = ω², so the
    error obeys s² + 2ζω s + ω²: for ζ = 1 (default) a double pole at −ω and the step
    response τ̂_d/τ_d = 1 − e^{−ωt}(1 + ωt) (90 % at ωt ≈ 3.89). `error_order` = 2.

    Discretisation: forward Euler at the control period T. On one joint of constant inertia
    under a step τ_d the error (e, σ) follows a 2×2 linear recursion; at K₁ = 2ω, K₂ = ω² its
    matrix has the double eigenvalue 1 − ωT and σ_k/τ_d = 1 − (1 − ωT)^{k−1}(1 − ωT + kωT)
    (k periods after the step), within 0.16 ωT of the continuous-time response (leading
    term ωT·x(x − 1)e^{−x}/2, x = ωkT). Stable iff T K₂ < K₁, T K₁ − T² K₂ < 2 and
    4 − 2T K₁ + T² K₂ > 0 (Jury; ωT < 2 at ζ = 1), which `check_loop` enforces.
    Estimate from the previous instant (see module docs).

    On the Panda (exact model, 1 ms, computed torque, 0.1 rad at 0.2 Hz, ω = 20 rad/s) the
    estimate of a constant disturbance is within 5e-3 N·m of it from 1 s on. What remains is
    the Euler step's miss of the momentum, δ_k = ∫(u − u_k) dt over a period; the error
    filter (non-negative impulse response, unit DC gain at ζ = 1) keeps |τ̂_d − τ_d| below
    max |u_{k+1} − u_k| per joint, ≤ 4.7e-3 N·m there (`tests/test_observer_momentum2.py`).
    """

    model: Model
    k1: FloatArray
    k2: FloatArray
    check_sampled: bool = True

    kernels = _KERNELS
    needs: ClassVar[frozenset[str]] = _NEEDS
    error_order: ClassVar[int] = 2

    def __post_init__(self) -> None:
        model = require_model(self.model, "SecondOrderMomentumObserver model")
        object.__setattr__(self, "model", model)
        n = model.n_joints
        object.__setattr__(self, "k1", _per_joint(self.k1, n, "second-order observer K1", True))
        object.__setattr__(self, "k2", _per_joint(self.k2, n, "second-order observer K2", True))
        _require_flag(self.check_sampled, "SecondOrderMomentumObserver")

    @classmethod
    def create(cls, model: Model, k1: ArrayLike, k2: ArrayLike) -> SecondOrderMomentumObserver:
        """K₁, K₂: a number for every joint or one per joint."""
        return cls(model, k1, k2)  # type: ignore[arg-type]

    @classmethod
    def from_bandwidth(
        cls, model: Model, bandwidth: float, damping: float = 1.0
    ) -> SecondOrderMomentumObserver:
        """K₁ = 2ζω, K₂ = ω² on every joint (ω = `bandwidth` in rad/s, ζ = `damping`)."""
        k1, k2 = _matched(bandwidth, damping, "second-order observer")
        return cls(model, k1, k2)  # type: ignore[arg-type]

    @property
    def n_joints(self) -> int:
        return self.model.n_joints

    def check_loop(self, law: Any, settings: Any, q0: FloatArray) -> None:
        """Refuse a control period at which the error recursion is unstable (Jury's test,
        `ndob.observers.stability`; ωT < 2 at ζ = 1), then a loop whose sampled closed loop
        with `law`, linearised at q0, has spectral radius ≥ 1 (`ndob.observers.sampled_loop`).
        `check_sampled=False` skips both."""
        if not self.check_sampled:
            return
        refuse_second_order(
            self.k1,
            self.k2,
            settings.control_period,
            "second-order momentum observer",
            ("K1", "K2"),
        )
        _refuse_closed_loop(
            self,
            self.k1,
            self.k2,
            law,
            settings.control_period,
            q0,
            "second-order momentum observer",
            ("K1", "K2"),
        )

    def pack(self) -> Packed:
        """(k₁ = 0, k₂ = 0, k₃ = K₁, k₄ = K₂): the shared kernels' linear terms only."""
        zero = np.zeros(self.n_joints)
        return _pack(zero, zero, self.k1, self.k2)


# ---- the super-twisting momentum observer ----


@dataclass(frozen=True, eq=False)
class SuperTwistingObserver(Observer):
    """Super-twisting sliding-mode momentum observer, per-joint gains k₁…k₄ ≥ 0.

        p̂̇ = u + σ + k₁ |e|^{1/2} sign(e) + k₃ e,   σ̇ = k₂ sign(e) + k₄ e,   τ̂_d = σ

    (u, e as in the module docs). Sources: the super-twisting algorithm and its quadratic
    strict Lyapunov functions, Moreno and Osorio, "Strict Lyapunov functions for the
    super-twisting algorithm", IEEE Trans. Automatic Control 57(4), 2012; as a momentum
    observer of manipulators, Garofalo, Mansfeld, Jankowski and Ott, "Sliding mode momentum
    observers for estimation of external torques and joint acceleration", ICRA 2019. The
    linear terms k₃, k₄ are added to the sliding ones as in the latter; Moreno's 2009
    "generalized" STA couples them differently (σ̇ = k₂ φ₁′φ₁, which adds a
    (3/2) k₁k₃|e|^{1/2} sign(e) term to σ̇), which this class does not do. With k₁ = k₂ = 0
    it is `SecondOrderMomentumObserver` with K₁ = k₃, K₂ = k₄ (the same kernels and numbers).

    Per joint, (k₁, k₂) are both 0 or both > 0, so are (k₃, k₄), and one pair is > 0. With
    k₁, k₂ > 0 and a constant τ_d the continuous-time error reaches e = 0, σ = τ_d in finite
    time (for k₃ = k₄ = 0, in at most 2 V(ζ₀)^{1/2}/γ by Moreno and Osorio's V = ζᵀPζ,
    ζ = (|e|^{1/2} sign e, τ_d − σ)); with |τ̇_d| ≤ L it stays there for gains large enough.

    Matched tuning: `from_bandwidth(model, ω, damping=ζ, derivative_bound=L)` sets the linear
    terms as the second-order observer at ω (k₃ = 2ζω, k₄ = ω²) and the sliding ones from a
    bound L ≥ 0 (N·m/s, one number or one per joint) on |τ̇_d| by the classic choice
    k₁ = 1.5 √L, k₂ = 1.1 L (Levant's recommendation for the super-twisting differentiator,
    Automatica 34(3), 1998, found by simulation; it is not one of Moreno and Osorio's
    sufficient Lyapunov conditions). L = 0 (default) gives the purely linear observer.
    `error_order` = 2 (the linear part's; the sliding part adds finite-time convergence).

    Discretisation: forward Euler at the control period T, nothing more. sign(e) is not
    smoothed, so once e reaches 0 the estimate chatters at the sample rate: σ moves by k₂T
    every period, and e by T k₁|e|^{1/2} (e itself settles to O(T²)). After convergence to a
    constant τ_d, |τ̂_d − τ_d| stays within about 1.1–1.6 k₂T (measured; the tests bound it
    by 2 k₂T at two periods). The continuous mode integrates the discontinuous ẋ with
    solve_ivp, which is slow once e slides; use the sampled loop.
    Estimate from the previous instant (see module docs).

    On the Panda (exact model, 1 ms, computed torque, 0.1 rad at 0.2 Hz, ω = 20 rad/s,
    L = 10 N·m/s) the estimate of a constant disturbance is within 0.03 N·m of it from 1 s
    on: the chattering band (2 k₂T = 0.022 N·m) plus the Euler step's miss of the momentum
    (as for `SecondOrderMomentumObserver`, ≤ 4.7e-3 N·m there).
    """

    model: Model
    k1: FloatArray
    k2: FloatArray
    k3: FloatArray
    k4: FloatArray
    check_sampled: bool = True

    kernels = _KERNELS
    needs: ClassVar[frozenset[str]] = _NEEDS
    error_order: ClassVar[int] = 2

    def __post_init__(self) -> None:
        model = require_model(self.model, "SuperTwistingObserver model")
        object.__setattr__(self, "model", model)
        n = model.n_joints
        gains = {}
        for name in ("k1", "k2", "k3", "k4"):
            gains[name] = _per_joint(getattr(self, name), n, f"super-twisting {name}", False)
            object.__setattr__(self, name, gains[name])
        for a, b in (("k1", "k2"), ("k3", "k4")):
            if np.any((gains[a] > 0.0) != (gains[b] > 0.0)):
                raise ConfigError(
                    f"super-twisting {a} and {b} must be both 0 or both > 0 on each joint, "
                    f"got {a} = {gains[a].tolist()}, {b} = {gains[b].tolist()}"
                )
        _require_flag(self.check_sampled, "SuperTwistingObserver")
        if np.any((gains["k1"] == 0.0) & (gains["k3"] == 0.0)):
            raise ConfigError(
                "super-twisting k1, k2 (sliding) or k3, k4 (linear) must be > 0 on each joint; "
                f"got k1 = {gains['k1'].tolist()}, k3 = {gains['k3'].tolist()}"
            )

    @classmethod
    def create(
        cls, model: Model, k1: ArrayLike, k2: ArrayLike, k3: ArrayLike, k4: ArrayLike
    ) -> SuperTwistingObserver:
        """k₁…k₄: a number for every joint or one per joint."""
        return cls(model, k1, k2, k3, k4)  # type: ignore[arg-type]

    @classmethod
    def from_bandwidth(
        cls,
        model: Model,
        bandwidth: float,
        damping: float = 1.0,
        derivative_bound: ArrayLike = 0.0,
    ) -> SuperTwistingObserver:
        """k₃ = 2ζω, k₄ = ω²; k₁ = 1.5 √L, k₂ = 1.1 L with L = `derivative_bound` (N·m/s)."""
        k3, k4 = _matched(bandwidth, damping, "super-twisting observer")
        model = require_model(model, "SuperTwistingObserver model")
        bound = _per_joint(derivative_bound, model.n_joints, "derivative_bound L", False)
        return cls(model, 1.5 * np.sqrt(bound), 1.1 * bound, k3, k4)  # type: ignore[arg-type]

    @property
    def n_joints(self) -> int:
        return self.model.n_joints

    def check_loop(self, law: Any, settings: Any, q0: FloatArray) -> None:
        """Refuse a control period at which the linear part's error recursion is unstable
        (as `SecondOrderMomentumObserver`, with K₁ = k₃, K₂ = k₄), alone and, when every
        joint has one, with the loop closed (`ndob.observers.sampled_loop`). The sliding
        terms are nonlinear: at large errors their gain relative to e vanishes
        (k₁|e|^{1/2}/|e|, k₂/|e| → 0), so the linear part decides whether the sampled loop
        diverges; near e = 0 they chatter with the bounded band of docs/observers.md.
        `check_sampled=False` skips it."""
        if not self.check_sampled:
            return
        period = settings.control_period
        refuse_second_order(self.k3, self.k4, period, "super-twisting observer", ("k3", "k4"))
        if np.all(self.k3 > 0.0):
            linear = SecondOrderMomentumObserver(self.model, self.k3, self.k4)
            _refuse_closed_loop(
                linear,
                self.k3,
                self.k4,
                law,
                period,
                q0,
                "super-twisting observer's linear part",
                ("k3", "k4"),
            )

    def chattering_band(self, period: float) -> FloatArray:
        """k₂ T per joint: how far σ moves in one period once e slides (docs/observers.md:
        after convergence |τ̂_d − τ_d| stays within about 1.5 k₂T)."""
        return np.asarray(self.k2) * float(period)

    def pack(self) -> Packed:
        return _pack(self.k1, self.k2, self.k3, self.k4)


# ---- registry kinds ----


def _momentum2(spec: Mapping[str, Any], ctx: BuildContext) -> SecondOrderMomentumObserver:
    bandwidth = float(spec["bandwidth"])
    if bandwidth > 0.0:
        return SecondOrderMomentumObserver.from_bandwidth(
            ctx.model,
            bandwidth,
            damping=float(spec["damping"]),
        )
    return SecondOrderMomentumObserver.create(
        ctx.model, ctx.per_joint(spec, "k1"), ctx.per_joint(spec, "k2")
    )


def _super_twisting(spec: Mapping[str, Any], ctx: BuildContext) -> SuperTwistingObserver:
    bandwidth = float(spec["bandwidth"])
    if bandwidth > 0.0:
        return SuperTwistingObserver.from_bandwidth(
            ctx.model,
            bandwidth,
            damping=float(spec["damping"]),
            derivative_bound=ctx.per_joint(spec, "derivative_bound"),
        )
    return SuperTwistingObserver.create(
        ctx.model, *(ctx.per_joint(spec, key) for key in ("k1", "k2", "k3", "k4"))
    )


MOMENTUM2 = Kind(
    role="observer",
    name="momentum2",
    cls=SecondOrderMomentumObserver,
    fields={
        "k1": F.vector(20.0, low=0.0, strict=True),
        "k2": F.vector(100.0, low=0.0, strict=True),
        "bandwidth": F.real(0.0, low=0.0),
        "damping": F.positive(1.0),
    },
    build=_momentum2,
    example=lambda model: SecondOrderMomentumObserver.from_bandwidth(model, 10.0),
    summary="second-order momentum observer (Haddadin et al. 2017): τ̂_d/τ_d = K₂/(s²+K₁s+K₂)",
)
SUPER_TWISTING = Kind(
    role="observer",
    name="super_twisting",
    cls=SuperTwistingObserver,
    fields={
        "k1": F.vector(1.5 * math.sqrt(10.0), low=0.0),
        "k2": F.vector(11.0, low=0.0),
        "k3": F.vector(20.0, low=0.0),
        "k4": F.vector(100.0, low=0.0),
        "bandwidth": F.real(0.0, low=0.0),
        "damping": F.positive(1.0),
        "derivative_bound": F.vector(0.0, low=0.0),
    },
    build=_super_twisting,
    example=lambda model: SuperTwistingObserver.from_bandwidth(model, 10.0, derivative_bound=10.0),
    summary="super-twisting sliding-mode momentum observer (Moreno & Osorio; Garofalo et al.)",
)
