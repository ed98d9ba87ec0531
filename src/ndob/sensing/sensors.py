"""Sensor stages of a real robot: encoder quantisation, velocity estimation, delay, loss.

Each class transforms the measured (q, q̇) of one control instant in place; `stages_of`
(`ndob.sensing`) chains them in the order quantisation → velocity estimation → noise →
delay → loss (docs/sensing.md). Before the first sample every signal is taken to have
held its first value, so no stage invents a start-up transient. Kernels in
`ndob.sensing.kernels`; scenario kinds (role "sensor") beside each class.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from statistics import NormalDist
from typing import Any, ClassVar

import numpy as np

from ndob import fields as F
from ndob._validate import per_joint_values, real, require_positive
from ndob.contracts import Packed, SensorKernels, SensorStage
from ndob.disturbances.base import per_joint
from ndob.errors import ConfigError
from ndob.kinds import Kind
from ndob.sensing import kernels as _k

#: Φ⁻¹(p) is clipped to ±LOSS_BOUND: Φ(−40) ≈ 4e-350, below any double a draw can take.
LOSS_BOUND = 40.0
#: Velocity estimators by scenario name, with the kernel's method code.
METHODS = {
    "backward_difference": 0,
    "low_pass": 1,
    "savitzky_golay": 2,
    "alpha_beta": 3,
    "kalman": 4,
}
#: The keys each velocity method reads (the others are kept but unused).
METHOD_KEYS = {
    "backward_difference": (),
    "low_pass": ("cutoff",),
    "savitzky_golay": ("window", "order"),
    "alpha_beta": ("alpha", "beta"),
    "kalman": ("acceleration_std", "position_std"),
}
#: σ_q default of the Kalman tracker: the quantisation noise r/√12 of a 2¹⁸-count encoder.
QUANTISATION_STD_18_BIT = 2 * math.pi / 2**18 / math.sqrt(12.0)
MAX_WINDOW = 1000
MAX_DELAY = 100_000
#: The finest encoder resolution, rad or m: 2⁻⁴⁰ ≈ 9.1e-13 is the spacing of doubles at
#: |q| = 4096, so a finer step cannot even be held by q on a joint within ±4096 rad (m),
#: and q / r stays below 2⁵² there (whole counts exact in a double, far from int64's
#: 9.2e18). Finer values (5e-324) make q / r overflow to inf and the measured q NaN.
MIN_RESOLUTION = 2.0**-40
#: The largest σ_a / σ_q of the Kalman tracker, s⁻². Its tracking index is Λ = σ_a T² / σ_q
#: and its stability margin 4 − 2α − β = 16 / (Λ + 4 + √(Λ² + 8Λ)) ≈ 8 / Λ: past Λ ≈ 10¹⁵
#: the margin is a few rounding errors of α and β and the tracker sits on the edge of its
#: stability region β = 4 − 2α (α = 1, β = 2 to double precision). 10¹⁵ s⁻² keeps Λ ≤ 10¹⁵
#: for every control period T ≤ 1 s (Λ ≤ 10⁹ at 1 ms), and admits e.g. σ_a = 10⁶ rad/s²
#: with σ_q = 10⁻⁹ rad.
MAX_TRACKING_RATIO = 1e15


def whole(value: Any, name: str, low: int = 0, high: int | None = None) -> int:
    """A whole number in [low, high], or a `ConfigError` naming `name`."""
    if isinstance(value, bool) or not isinstance(value, int | np.integer):
        raise ConfigError(f"{name} must be a whole number, got {value!r}")
    if value < low or (high is not None and value > high):
        upper = f" and ≤ {high}" if high is not None else ""
        raise ConfigError(f"{name} must be ≥ {low}{upper}, got {value!r}")
    return int(value)


def probability(value: Any, name: str) -> float:
    """`value` as a float in [0, 1], or a `ConfigError` naming `name`."""
    p = real(value, name)
    if not 0.0 <= p <= 1.0:
        raise ConfigError(f"{name} must be a probability in [0, 1], got {value!r}")
    return p


def loss_threshold(p: float) -> float:
    """Φ⁻¹(p), clipped to ±LOSS_BOUND: a standard normal draw below it has probability p."""
    if p <= 0.0:
        return -LOSS_BOUND
    if p >= 1.0:
        return LOSS_BOUND
    return min(LOSS_BOUND, max(-LOSS_BOUND, NormalDist().inv_cdf(p)))


def seed_of(value: Any, name: str = "seed") -> int:
    """`value` as a seed: a whole number in [0, 2⁶³ − 1], or a `ConfigError` naming `name`."""
    return whole(value, name, 0, 2**63 - 1)


def fine_enough(resolution: float | tuple[float, ...], name: str) -> None:
    """Refuse an encoder resolution r with 0 < r < `MIN_RESOLUTION` (its docs say why), or
    a non-finite one (2π / counts overflows for counts below 2π / 1.8e308)."""
    values = resolution if isinstance(resolution, tuple) else (resolution,)
    for r in values:
        if not math.isfinite(r):
            raise ConfigError(f"{name} gives a resolution of {r}, which must be finite")
        if 0.0 < r < MIN_RESOLUTION:
            raise ConfigError(
                f"{name} gives a resolution of {r:.3g} rad (or m), finer than {MIN_RESOLUTION:.3g} "
                "= 2⁻⁴⁰: doubles cannot hold q to that step, and q / r overflows for the "
                "finest values (NaN measurements). Use 0 for an exact joint"
            )


@dataclass(frozen=True)
class EncoderQuantisation(SensorStage):
    """Encoder quantisation of the measured position: q ← ⌊q / r + ½⌋ r, per joint.

    `resolution` r in rad (revolute joints) or m (prismatic), one number or one per joint;
    r = 0 leaves a joint exact. `from_counts(model, counts_per_revolution, linear_resolution)`
    sets r = 2π / counts for the revolute joints and `linear_resolution` for the prismatic
    ones. The velocity is left as measured (a velocity estimator after this stage
    differentiates the quantised position). Rounds half up.
    """

    resolution: Any = 0.0

    kernels = SensorKernels(_k.encoder_quantise)
    chain_rank: ClassVar[int] = 10

    def __post_init__(self) -> None:
        resolution = per_joint_values(self.resolution, "resolution")
        fine_enough(resolution, "resolution")
        object.__setattr__(self, "resolution", resolution)

    @classmethod
    def from_counts(
        cls, model: Any, counts_per_revolution: Any = 2**18, linear_resolution: Any = 1e-6
    ) -> EncoderQuantisation:
        """r = 2π / counts on revolute joints (counts 0: exact), `linear_resolution` m on
        prismatic ones; scalars apply to every joint."""
        n = model.n_joints
        counts = per_joint(per_joint_values(counts_per_revolution, "counts_per_revolution"), n,
                           "counts_per_revolution")  # fmt: skip
        linear = per_joint(per_joint_values(linear_resolution, "linear_resolution"), n,
                           "linear_resolution")  # fmt: skip
        res = []
        for j, kind in enumerate(model.joint_kinds):
            if getattr(kind, "value", kind) == "prismatic":
                res.append(float(linear[j]))
                fine_enough(res[-1], f"linear_resolution of joint {j}")
            else:
                res.append(0.0 if counts[j] == 0 else 2.0 * math.pi / float(counts[j]))
                fine_enough(res[-1], f"counts_per_revolution of joint {j} (2π / counts)")
        return cls(tuple(res))

    def pack(self, n: int) -> Packed:
        return Packed(per_joint(self.resolution, n, "resolution"))


@dataclass(frozen=True)
class VelocityEstimator(SensorStage):
    """The measured q̇ replaced by an estimate from the (quantised) positions, T the period:

    - "backward_difference": q̇_k = (q_k − q_{k−1}) / T;
    - "low_pass": y_k = a y_{k−1} + (1 − a)(q_k − q_{k−1}) / T with a = e^{−2π f_c T}, the
      pole of the exact discretisation of a first-order low-pass of cut-off f_c (`cutoff`,
      Hz), in the EMA form (the current difference enters at once, no sample of delay);
    - "savitzky_golay": the slope at the newest sample of the least-squares polynomial of
      degree `order` through the last `window` samples (causal Savitzky–Golay; Savitzky &
      Golay, Anal. Chem. 36, 1964): q̇_k = (1/T) Σ_m w_m q_{k−m}, w computed in `pack()`;
      exact for polynomials of degree ≤ `order`;
    - "alpha_beta": the α-β tracker (Kalata, IEEE Trans. AES 20, 1984): p = x̂ + T v̂,
      r = q − p, x̂ ← p + α r, v̂ ← v̂ + (β/T) r, q̇ = v̂; stable for 0 < α < 2,
      0 < β < 4 − 2α;
    - "kalman": the same tracker with the steady-state gains of a Kalman filter on the
      constant-velocity model with piecewise-constant white acceleration of standard
      deviation `acceleration_std` σ_a and position noise `position_std` σ_q: α, β from the
      tracking index Λ = σ_a T² / σ_q (Kalata 1984; equal to the gains of the discrete
      algebraic Riccati equation, which the tests check with scipy).

    Before the first sample the position is taken to have rested at q_0 (so every method
    gives q̇_0 = 0).
    """

    method: str = "backward_difference"
    cutoff: float = 100.0
    window: int = 5
    order: int = 2
    alpha: float = 0.5
    beta: float = 0.1
    acceleration_std: float = 10.0
    position_std: float = QUANTISATION_STD_18_BIT

    kernels = SensorKernels(_k.velocity_estimate)
    chain_rank: ClassVar[int] = 20

    def __post_init__(self) -> None:
        if not isinstance(self.method, str) or self.method not in METHODS:
            raise ConfigError(f"method must be one of {', '.join(METHODS)}, got {self.method!r}")
        c = real(self.cutoff, "cutoff")
        if c <= 0:
            raise ConfigError(f"cutoff must be a positive frequency in Hz, got {self.cutoff!r}")
        object.__setattr__(self, "cutoff", c)
        order = whole(self.order, "order", 1, 10)
        window = whole(self.window, "window", 2, MAX_WINDOW)
        if window < order + 1:
            raise ConfigError(
                f"window ({window}) must be at least order + 1 ({order + 1}) samples for a "
                "least-squares fit of that order"
            )
        object.__setattr__(self, "order", order)
        object.__setattr__(self, "window", window)
        a, b = real(self.alpha, "alpha"), real(self.beta, "beta")
        if not (0 < a < 2 and 0 < b < 4 - 2 * a):
            raise ConfigError(
                f"alpha = {a:g}, beta = {b:g} is outside the α-β tracker's stability region "
                "0 < alpha < 2, 0 < beta < 4 − 2 alpha"
            )
        object.__setattr__(self, "alpha", a)
        object.__setattr__(self, "beta", b)
        for name in ("acceleration_std", "position_std"):
            value = real(getattr(self, name), name)
            if value <= 0:
                raise ConfigError(f"{name} must be positive, got {getattr(self, name)!r}")
            object.__setattr__(self, name, value)
        ratio = self.acceleration_std / self.position_std
        if ratio > MAX_TRACKING_RATIO:
            raise ConfigError(
                f"acceleration_std / position_std = {ratio:.3g} s⁻² is above "
                f"{MAX_TRACKING_RATIO:.0e}: the Kalman tracker's index Λ = acceleration_std T² "
                "/ position_std would put it on the edge of its stability region (α = 1, β = 2 "
                "to double precision) or overflow; a smaller acceleration_std or a larger "
                "position_std"
            )

    def used_fields(self) -> tuple[str, ...]:
        """The fields its method reads (`METHOD_KEYS`), for records and reports."""
        return ("method", *METHOD_KEYS[self.method])

    def weights(self) -> np.ndarray:
        """w_m, m = 0..window−1 (newest first): slope per sample of the least-squares fit.

        With N = `window` samples and τ = −m T the time of sample m before the newest, the
        fit is in s = 1 + 2τ / ((N − 1) T) ∈ [−1, 1] (s = 1: the newest sample) on the
        Legendre basis P_0..P_d, d = `order`. The monomials (−m)^i of the raw sample index
        make a Vandermonde matrix whose condition number passes 1/ε for long windows or
        high orders, and its pseudo-inverse then drops the low orders (issue 16); Legendre
        columns on [−1, 1] stay well conditioned for every allowed (window, order). With
        the thin QR B = QR of the basis matrix the coefficients are c = R⁻¹ Qᵀ q, and with
        p′_i = P_i'(1) = i (i + 1) / 2 (Legendre's equation (1 − x²) P'' − 2x P' + i (i + 1) P
        = 0 at x = 1, P_i(1) = 1),

            T q̇ = (2 / (N − 1)) Σ_i c_i p′_i,   so   w = (2 / (N − 1)) Q R⁻ᵀ p′.
        """
        size, degree = self.window, self.order
        s = 1.0 - 2.0 * np.arange(size, dtype=float) / (size - 1)
        basis = np.polynomial.legendre.legvander(s, degree)
        q, r = np.linalg.qr(basis)
        slope = np.array([i * (i + 1) / 2.0 for i in range(degree + 1)])
        u = np.linalg.solve(r.T, slope)
        return np.ascontiguousarray((2.0 / (size - 1)) * (q @ u))

    def pack(self, n: int) -> Packed:
        code = METHODS[self.method]
        head = [self.cutoff, self.alpha, self.beta]
        if code == 2:
            return Packed(
                np.concatenate((head, self.weights())),
                np.array([code, self.window]),
                state=self.window * n,
            )
        if code == 4:
            floats = np.array([*head, self.acceleration_std, self.position_std])
            return Packed(floats, np.array([code, 1]), state=2 * n)
        state = {0: n, 1: 2 * n, 3: 2 * n}[code]
        return Packed(np.array(head), np.array([code, 1]), state=state)

    def tracker_gains(self, period: float) -> tuple[float, float]:
        """(α, β) the tracker runs with at control period T: its own for "alpha_beta", the
        steady-state Kalman gains (`kernels.kalata_gains`) for "kalman". T > 0, finite."""
        period = require_positive(period, "period")
        if self.method == "kalman":
            index = self.acceleration_std * period * period / self.position_std
            if not index <= MAX_TRACKING_RATIO:  # Λ as bounded by the ratio for T ≤ 1 s
                raise ConfigError(
                    f"period = {period:g} s gives the Kalman tracker an index Λ = "
                    f"acceleration_std T² / position_std = {index:.3g} above "
                    f"{MAX_TRACKING_RATIO:.0e}, on the edge of its stability region (see "
                    "MAX_TRACKING_RATIO)"
                )
            alpha, beta = _k.kalata_gains(self.acceleration_std, self.position_std, period)
            return float(alpha), float(beta)
        return self.alpha, self.beta


@dataclass(frozen=True)
class SensorDelay(SensorStage):
    """(q, q̇) measured at t_k is the sample of t_{k−d}: `samples` = d ≥ 0 control periods
    (a ring buffer of d + 1 samples); before k = d, the first sample is held."""

    samples: int = 1

    kernels = SensorKernels(_k.sensor_delay)
    chain_rank: ClassVar[int] = 40

    def __post_init__(self) -> None:
        object.__setattr__(self, "samples", whole(self.samples, "samples", 0, MAX_DELAY))

    def pack(self, n: int) -> Packed:
        return Packed(ints=np.array([self.samples]), state=(self.samples + 1) * 2 * n + 1)


@dataclass(frozen=True)
class SensorLoss(SensorStage):
    """Each sample (q, q̇ of every joint: one packet) is lost with `probability` p; a lost
    sample holds the previous measurement. Draw ξ_k ~ N(0, 1) from `seed`, lost when
    ξ_k < Φ⁻¹(p); the first sample always arrives."""

    probability: float = 0.0
    seed: int = 1

    kernels = SensorKernels(_k.sensor_loss)
    chain_rank: ClassVar[int] = 50

    def __post_init__(self) -> None:
        object.__setattr__(self, "probability", probability(self.probability, "probability"))
        object.__setattr__(self, "seed", seed_of(self.seed))

    def pack(self, n: int) -> Packed:
        return Packed(np.array([loss_threshold(self.probability)]), state=2 * n, randoms=1)


ENCODER = Kind(
    role="sensor",
    name="encoder",
    cls=EncoderQuantisation,
    fields={
        "counts_per_revolution": F.vector(float(2**18), low=0.0),
        "linear_resolution": F.vector(1e-6, low=0.0),
    },
    build=lambda spec, ctx: EncoderQuantisation.from_counts(
        ctx.model, spec["counts_per_revolution"], spec["linear_resolution"]
    ),
    example=lambda model: EncoderQuantisation.from_counts(model, 2**12, 1e-4),
    summary="encoder quantisation: counts per revolution (revolute), resolution in m (prismatic)",
)
#: The velocity kind's keys, in the order of `VelocityEstimator`'s fields.
VELOCITY_KEYS = (
    "method",
    "cutoff",
    "window",
    "order",
    "alpha",
    "beta",
    "acceleration_std",
    "position_std",
)
VELOCITY = Kind(
    role="sensor",
    name="velocity",
    cls=VelocityEstimator,
    fields={
        "method": F.choice(VelocityEstimator.method, *METHODS),
        "cutoff": F.positive(VelocityEstimator.cutoff),
        "window": F.integer(VelocityEstimator.window, low=2, high=MAX_WINDOW),
        "order": F.integer(VelocityEstimator.order, low=1, high=10),
        "alpha": F.positive(VelocityEstimator.alpha),
        "beta": F.positive(VelocityEstimator.beta),
        "acceleration_std": F.positive(VelocityEstimator.acceleration_std),
        "position_std": F.positive(VelocityEstimator.position_std),
    },
    build=lambda spec, ctx: VelocityEstimator(*(spec[k] for k in VELOCITY_KEYS)),
    example=lambda model: VelocityEstimator("savitzky_golay", window=5, order=2),
    summary="q̇ estimated from q: backward_difference, low_pass (cutoff Hz), savitzky_golay "
    "(window, order), alpha_beta, kalman (acceleration_std, position_std)",
)
SENSOR_DELAY = Kind(
    role="sensor",
    name="delay",
    cls=SensorDelay,
    fields={"samples": F.integer(1, low=0, high=MAX_DELAY)},
    build=lambda spec, ctx: SensorDelay(spec["samples"]),
    example=lambda model: SensorDelay(2),
    summary="measurement delay of a whole number of control periods",
)
SENSOR_LOSS = Kind(
    role="sensor",
    name="loss",
    cls=SensorLoss,
    fields={
        "probability": F.Field(0.0, "real", low=0.0, high=1.0),
        "seed": F.integer(1, low=0, high=2**63 - 1),
    },
    build=lambda spec, ctx: SensorLoss(spec["probability"], spec["seed"]),
    example=lambda model: SensorLoss(0.3, 5),
    summary="measurement packets lost with a probability (the last one is held)",
)
