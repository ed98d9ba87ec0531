"""A Kalman filter of the generalized momentum with a random-walk disturbance state.

The momentum-based Kalman disturbance observer (Wahrburg, Bös, Listmann, Dai, Matthias and
Frank, "Motor-current-based estimation of Cartesian contact forces and torques for robotic
manipulators and its application to force control", IEEE Trans. Automation Science and
Engineering 15(2), 2018; the Kalman observer of Mikhel et al.'s ext_observer library).

Per joint, the generalized momentum p = M̂(q) q̇ obeys ṗ = τ + Ĉᵀ(q, q̇) q̇ − Ĝ(q) + d (Ĉ the
Christoffel form, Ṁ = Ĉ + Ĉᵀ), and the disturbance is a random walk, ḋ = w. Sampled at the
control period T, per joint:

    x = (p, d),  x_{k+1} = A x_k + B u_k + w_k,  y_k = H x_k + v_k,
    A = [[1, T], [0, 1]],  B = [T, 0]ᵀ,  u = τ + Ĉᵀ q̇ − Ĝ,  H = [1, 0],  y = M̂(q) q̇,
    cov w = diag(q_p, q_d),  var v = r,

and x̂, P follow the textbook recursions (time-varying gain):

    measurement (in `estimate`, with y_k):  S = P₁₁ + r,  K = P Hᵀ / S,
        x̂ ← x̂ + K (y_k − p̂),  P ← (I − K H) P;
    prediction (in `update`, with τ_k):     x̂ ← A x̂ + B u_k,  P ← A P Aᵀ + diag(q_p, q_d).

τ̂_d = d̂. Error order 2.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
from numpy.typing import ArrayLike
from scipy.linalg import solve_discrete_are

from ndob import fields as F
from ndob._validate import FloatArray, as_vector, require_positive
from ndob.contracts import Model, Observer, ObserverKernels, Packed
from ndob.engine.jit import kernel
from ndob.errors import ConfigError, ShapeError
from ndob.kinds import BuildContext, Kind
from ndob.models.base import require_model
from ndob.observers import sampled_loop
from ndob.observers.kernels import generalized_momentum, momentum_input

# f = (q_p (n), q_d (n), r (n), P₀,pp (n), P₀,pd (n), P₀,dd (n));
# state x = (p̂ (n), d̂ (n), P_pp (n), P_pd (n), P_dd (n)).


@kernel
def kalman_initial(f, i, ws, t, dt, s, mats, x):  # type: ignore[no-untyped-def]
    """p̂ = M̂(q₀) q̇₀, d̂ = 0, P = P₀ (the prior of instant 0)."""
    n = s.shape[1]
    for a in range(n):
        x[a] = generalized_momentum(s, mats, a)
        x[n + a] = 0.0
        x[2 * n + a] = f[3 * n + a]
        x[3 * n + a] = f[4 * n + a]
        x[4 * n + a] = f[5 * n + a]


@kernel
def kalman_estimate(f, i, ws, t, dt, s, mats, x, out):  # type: ignore[no-untyped-def]
    """The measurement update with y_k = M̂(q_k) q̇_k, then τ̂_d = d̂_{k|k}."""
    n = s.shape[1]
    for j in range(n):
        y = generalized_momentum(s, mats, j)
        r = f[2 * n + j]
        p11 = x[2 * n + j]
        p12 = x[3 * n + j]
        p22 = x[4 * n + j]
        sk = p11 + r
        k1 = p11 / sk
        k2 = p12 / sk
        nu = y - x[j]
        x[j] = x[j] + k1 * nu
        x[n + j] = x[n + j] + k2 * nu
        x[2 * n + j] = p11 - k1 * p11
        x[3 * n + j] = p12 - k1 * p12
        x[4 * n + j] = p22 - k2 * p12
        out[j] = x[n + j]


@kernel
def kalman_update(f, i, ws, t, dt, s, mats, tau, x):  # type: ignore[no-untyped-def]
    """The prediction with u_k = τ_k + Ĉᵀ q̇_k − Ĝ_k: x̂ ← A x̂ + B u, P ← A P Aᵀ + Q."""
    n = s.shape[1]
    for j in range(n):
        u = momentum_input(s, mats, tau, j)
        x[j] = x[j] + dt * (u + x[n + j])
        p11 = x[2 * n + j]
        p12 = x[3 * n + j]
        p22 = x[4 * n + j]
        x[2 * n + j] = p11 + dt * (2.0 * p12 + dt * p22) + f[j]
        x[3 * n + j] = p12 + dt * p22
        x[4 * n + j] = p22 + f[n + j]


def matched_ratio(bandwidth: float, sample_time: float) -> float:
    """q_d / r (with q_p = 0) for which the steady-state filter has bandwidth ω at period T.

    Bandwidth: the rate −ln|z|/T of the poles z of the steady-state filter's error
    dynamics, the eigenvalues of (I − K̄ H) A (equivalently A − A K̄ H). With q_p = 0 and the
    steady-state prior P̄ = r [[a, b], [b, c]], the Riccati fixed point gives b² = λ(1 + a),
    c = λ + ab/((1 + a)T) and a² = T b (a + 2), λ = q_d/r. Then det((I − K̄H)A) = 1/(1 + a) and
    the discriminant of the characteristic polynomial is 16/(a + 2)² − 4/(1 + a) < 0 for
    every a > 0: the poles are a complex pair of modulus (1 + a)^{−1/2}. So a = e^{2ωT} − 1
    and λ = a⁴/(T²(1 + a)(a + 2)²), i.e.

        q_d / r = (2 sinh(ωT) tanh(ωT) / T)²   (→ 4 ω⁴ T² as ωT → 0),

    the continuous-time limit being the Kalman–Bucy filter s² + 2ωs + 2ω² (poles −ω ± jω).
    """
    x = require_positive(bandwidth, "bandwidth") * require_positive(sample_time, "sample_time")
    return (2.0 * math.sinh(x) * math.tanh(x) / sample_time) ** 2


def steady_covariance(bandwidth: float, sample_time: float) -> tuple[float, float, float]:
    """(P̄_pp, P̄_pd, P̄_dd) / r, the steady-state prior of `matched_ratio`'s filter."""
    lam = matched_ratio(bandwidth, sample_time)
    a = math.expm1(2.0 * bandwidth * sample_time)
    b = math.sqrt(lam * (1.0 + a))
    c = lam + a * b / ((1.0 + a) * sample_time)
    return a, b, c


def _per_joint(value: ArrayLike, n: int, name: str, strict: bool) -> FloatArray:
    try:
        v = as_vector(value, n, name)
    except ShapeError as exc:
        raise ConfigError(str(exc)) from None
    if np.any(v <= 0.0) if strict else np.any(v < 0.0):
        bound = "> 0" if strict else "≥ 0"
        raise ConfigError(f"{name} must be {bound} on every joint, got {v.tolist()}")
    v.setflags(write=False)
    return v


@dataclass(frozen=True, eq=False)
class KalmanDisturbanceObserver(Observer):
    """Kalman filter of (p, d) per joint, p = M̂ q̇, d a random walk (module docs; Wahrburg et
    al., IEEE T-ASE 2018; Mikhel et al.'s ext_observer).

    Per-joint numbers (a scalar is broadcast): `process_momentum` q_p ≥ 0 and
    `process_disturbance` q_d > 0, the per-period process variances ((N·m·s)², (N·m)²);
    `measurement` r > 0, the variance of y = M̂ q̇ ((N·m·s)²); the initial prior covariance
    P₀ = [[initial_momentum, initial_cross], [initial_cross, initial_disturbance]], positive
    semidefinite. State: (p̂, d̂, P_pp, P_pd, P_dd), 5n entries; initially (M̂(q₀)q̇₀, 0, P₀).

    Discrete-time by construction (the filter of the sampled model, exact for a
    zero-order-held u and a piecewise-constant d); no continuous-time derivative.

    Update order: `estimate` at t_k first makes the measurement update with y_k (so τ̂_d,k
    uses the sample of k), then returns d̂_{k|k}; `update` makes the prediction to k + 1
    with the applied τ_k. `sample_time`, when given (`from_bandwidth` sets it), must equal
    the control period.
    """

    model: Model
    process_momentum: FloatArray
    process_disturbance: FloatArray
    measurement: FloatArray
    initial_momentum: FloatArray
    initial_cross: FloatArray
    initial_disturbance: FloatArray
    sample_time: float | None = None
    check_sampled: bool = True

    error_order: ClassVar[int] = 2
    kernels = ObserverKernels(kalman_initial, kalman_estimate, kalman_update)
    needs: ClassVar[frozenset[str]] = frozenset({"momentum"})

    def __post_init__(self) -> None:
        model = require_model(self.model, "KalmanDisturbanceObserver model")
        object.__setattr__(self, "model", model)
        n = model.n_joints
        for name, strict in (
            ("process_momentum", False),
            ("process_disturbance", True),
            ("measurement", True),
            ("initial_momentum", False),
            ("initial_disturbance", False),
        ):
            value = _per_joint(getattr(self, name), n, f"Kalman observer {name}", strict)
            object.__setattr__(self, name, value)
        try:
            cross = as_vector(self.initial_cross, n, "Kalman observer initial_cross")
        except ShapeError as exc:
            raise ConfigError(str(exc)) from None
        cross.setflags(write=False)
        object.__setattr__(self, "initial_cross", cross)
        if np.any(cross * cross > self.initial_momentum * self.initial_disturbance):
            raise ConfigError(
                "Kalman observer initial_cross: P₀ = [[initial_momentum, initial_cross], "
                "[initial_cross, initial_disturbance]] must be positive semidefinite "
                "(initial_cross² ≤ initial_momentum · initial_disturbance on every joint)"
            )
        if self.sample_time is not None:
            object.__setattr__(
                self,
                "sample_time",
                require_positive(self.sample_time, "Kalman observer sample_time"),
            )
        if not isinstance(self.check_sampled, bool):
            raise ConfigError(
                f"Kalman observer check_sampled must be True or False, got {self.check_sampled!r}"
            )

    @classmethod
    def create(
        cls,
        model: Model,
        process_disturbance: ArrayLike,
        measurement: ArrayLike,
        *,
        process_momentum: ArrayLike = 0.0,
        initial_momentum: ArrayLike | None = None,
        initial_cross: ArrayLike = 0.0,
        initial_disturbance: ArrayLike = 1.0,
        sample_time: float | None = None,
        check_sampled: bool = True,
    ) -> KalmanDisturbanceObserver:
        """The filter from its variances; P₀,pp defaults to r (p̂₀ is one measurement)."""
        return cls(
            model,
            process_momentum,  # type: ignore[arg-type]
            process_disturbance,  # type: ignore[arg-type]
            measurement,  # type: ignore[arg-type]
            measurement if initial_momentum is None else initial_momentum,  # type: ignore[arg-type]
            initial_cross,  # type: ignore[arg-type]
            initial_disturbance,  # type: ignore[arg-type]
            sample_time,
            check_sampled,
        )

    @classmethod
    def from_bandwidth(
        cls,
        model: Model,
        bandwidth: float,
        *,
        sample_time: float | None = None,
        measurement: ArrayLike = 1.0,
        check_sampled: bool = True,
    ) -> KalmanDisturbanceObserver:
        """The filter whose steady state has bandwidth ω at the control period T.

        q_p = 0, q_d = r · `matched_ratio(ω, T)`: both poles of the steady-state error
        dynamics have modulus e^{−ωT} (the error decays as e^{−ωt}); P₀ is the steady-state
        prior r · `steady_covariance(ω, T)`, so the gain is the steady-state one from the
        first sample. r only scales P (the estimates do not depend on it). `sample_time`
        (the control period T) is required: the variances depend on ωT.
        """
        omega = require_positive(bandwidth, "Kalman observer bandwidth")
        if sample_time is None:
            raise ConfigError(
                "KalmanDisturbanceObserver.from_bandwidth needs sample_time=T, the control "
                "period in s: the matched variances depend on ωT (there is no default period)"
            )
        period = require_positive(sample_time, "Kalman observer sample_time")
        model = require_model(model, "KalmanDisturbanceObserver model")
        r = _per_joint(measurement, model.n_joints, "Kalman observer measurement", True)
        try:
            a, b, c = steady_covariance(omega, period)
            ratio = matched_ratio(omega, period)
        except OverflowError:
            a = b = c = ratio = math.inf
        with np.errstate(over="ignore"):
            scaled = np.concatenate((ratio * r, a * r, b * r, c * r))
        if not np.all(np.isfinite(scaled)):
            raise ConfigError(
                f"Kalman observer bandwidth = {omega:g} rad/s at sample_time {period:g} s "
                f"(ωT = {omega * period:.3g}): the matched filter's variances "
                "(q_d / r = (2 sinh(ωT) tanh(ωT) / T)², P̄ ∝ e^{2ωT}) are not finite floats; "
                "give a bandwidth with ωT below about 300"
            )
        return cls(
            model,
            np.zeros(model.n_joints),
            ratio * r,
            r,
            a * r,
            b * r,
            c * r,
            period,
            check_sampled,
        )

    @property
    def n_joints(self) -> int:
        return self.model.n_joints

    def steady_prior(self, period: float) -> FloatArray:
        """(P̄_pp, P̄_pd, P̄_dd) per joint, shape (3, n): the prior covariance the recursions
        converge to at period T, the stabilising solution of the discrete algebraic Riccati
        equation P̄ = A (P̄ − P̄Hᵀ(HP̄Hᵀ + r)⁻¹HP̄) Aᵀ + diag(q_p, q_d) (scipy's
        `solve_discrete_are`; it exists for q_d > 0, r > 0: (A, H) is observable and the
        random walk reaches both states)."""
        a = np.array([[1.0, period], [0.0, 1.0]])
        h = np.array([[1.0], [0.0]])
        out = np.zeros((3, self.n_joints))
        for j in range(self.n_joints):
            noise = np.diag([self.process_momentum[j], self.process_disturbance[j]])
            p = solve_discrete_are(a.T, h, noise, np.array([[self.measurement[j]]]))
            out[:, j] = (p[0, 0], p[0, 1], p[1, 1])
        return out

    def steady_state(self, period: float) -> FloatArray:
        """The state at rest with the covariance at `steady_prior` (the operating point of
        `ndob.observers.sampled_loop`)."""
        n = self.n_joints
        x = np.zeros(5 * n)
        x[2 * n :] = self.steady_prior(period).reshape(-1)
        return x

    def steady_bandwidth(self, period: float) -> float:
        """−ln ρ / T of the steady-state filter's error dynamics (I − K̄H)A, the slowest joint:
        the bandwidth `from_bandwidth` matches."""
        a = np.array([[1.0, period], [0.0, 1.0]])
        prior = self.steady_prior(period)
        rates = []
        for j in range(self.n_joints):
            pp, pd = prior[0, j], prior[1, j]
            gain = np.array([[pp], [pd]]) / (pp + self.measurement[j])
            step = (np.eye(2) - gain @ np.array([[1.0, 0.0]])) @ a
            rates.append(-math.log(float(np.max(np.abs(np.linalg.eigvals(step))))) / period)
        return min(rates)

    def check_loop(self, law: Any, settings: Any, q0: FloatArray) -> None:
        """Refuse a loop whose sampled closed loop with `law`, linearised at q0 with the
        covariance at its steady state, has spectral radius ≥ 1 (`ndob.observers.
        sampled_loop`; docs/observers.md: for q_d, r > 0 the steady filter is stable, so
        this guards the loop, not the filter). `check_sampled=False` skips it."""
        if not self.check_sampled:
            return
        period = settings.control_period
        measurement = self.measurement
        sampled_loop.refuse_if_unstable(
            self,
            law,
            sampled_loop.rest_point(self.model, q0, period),
            "Kalman disturbance observer",
            "bandwidth",
            self.steady_bandwidth(period),
            lambda w: KalmanDisturbanceObserver.from_bandwidth(
                self.model, w, sample_time=period, measurement=measurement
            ),
            lambda w: f"q_d / r = {matched_ratio(w, period):.4g}, q_p = 0",
        )

    def pack(self) -> Packed:
        """(q_p, q_d, r, P₀,pp, P₀,pd, P₀,dd), n each."""
        floats = np.concatenate(
            (
                self.process_momentum,
                self.process_disturbance,
                self.measurement,
                self.initial_momentum,
                self.initial_cross,
                self.initial_disturbance,
            )
        )
        return Packed(floats, state=5 * self.n_joints)


def _kalman(spec: Any, ctx: BuildContext) -> KalmanDisturbanceObserver:
    measurement = ctx.per_joint(spec, "measurement")
    if spec["bandwidth"] > 0.0:
        return KalmanDisturbanceObserver.from_bandwidth(
            ctx.model, spec["bandwidth"], sample_time=ctx.control_period, measurement=measurement
        )
    return KalmanDisturbanceObserver.create(
        ctx.model,
        ctx.per_joint(spec, "process_disturbance"),
        measurement,
        process_momentum=ctx.per_joint(spec, "process_momentum"),
        initial_momentum=ctx.per_joint(spec, "initial_momentum"),
        initial_cross=ctx.per_joint(spec, "initial_cross"),
        initial_disturbance=ctx.per_joint(spec, "initial_disturbance"),
    )


KALMAN = Kind(
    role="observer",
    name="kalman",
    cls=KalmanDisturbanceObserver,
    fields={
        "process_momentum": F.vector(0.0, low=0.0),
        "process_disturbance": F.vector(1e-4, low=0.0, strict=True),
        "measurement": F.vector(1e-4, low=0.0, strict=True),
        "initial_momentum": F.vector(1e-4, low=0.0),
        "initial_cross": F.vector(0.0),
        "initial_disturbance": F.vector(1.0, low=0.0),
        "bandwidth": F.real(0.0, low=0.0),
    },
    build=_kalman,
    example=lambda model: KalmanDisturbanceObserver.create(model, 1e-2, 1e-4),
    summary="Kalman filter of the generalized momentum with a random-walk disturbance state",
)
