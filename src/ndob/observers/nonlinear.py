"""The nonlinear disturbance observers of the paper, eqs. (2), (5)–(7) and (11)–(14).

Each class holds validated gains; the maths is in `ndob.observers.kernels`, except for
`NonlinearObserver`, whose gain and auxiliary functions are arbitrary Python callables and
which therefore runs only on the interpreted path (it says so when asked to compile).
"""

from __future__ import annotations

import math
import sys
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, ClassVar, Literal

import numpy as np
from numpy.typing import ArrayLike

from ndob import fields as F
from ndob._validate import FloatArray, as_matrix, require_positive, require_spd
from ndob.contracts import BIAS, DQ, Model, Observer, ObserverKernels, Packed
from ndob.errors import ConfigError
from ndob.kinds import BuildContext, Kind
from ndob.models.base import require_model
from ndob.observers import kernels as _k
from ndob.observers.bandwidth import largest_inertia, require_bandwidth
from ndob.observers.stability import refuse_first_order


@dataclass(frozen=True)
class NoObserver(Observer):
    """τ̂_d = 0: plain computed torque when wrapped by `DisturbanceCompensated`."""

    n_joints: int

    kernels = ObserverKernels(_k.none_initial, _k.none_estimate, _k.none_update, _k.none_derivative)
    error_order: ClassVar[int] = 0

    @classmethod
    def from_bandwidth(cls, model: Any, bandwidth: float, **options: Any) -> NoObserver:
        """No observer at any bandwidth (so that comparisons treat it like the others)."""
        require_bandwidth(bandwidth)
        return cls(require_model(model, "NoObserver model").n_joints)

    def __post_init__(self) -> None:
        if isinstance(self.n_joints, bool) or not isinstance(self.n_joints, int | np.integer):
            raise ConfigError(f"NoObserver n_joints must be a whole number, got {self.n_joints!r}")
        if self.n_joints < 1:
            raise ConfigError(f"NoObserver n_joints must be ≥ 1, got {self.n_joints}")

    def pack(self) -> Packed:
        return Packed()


@dataclass(frozen=True, eq=False)
class AccelerationObserver(Observer):
    """Eq. (2): dτ̂_d/dt = −L τ̂_d + L (M(q) q̈ + C(q, q̇) q̇ + G(q) − τ), constant gain L.

    It uses `sample.ddq`, which in the sampled-data loop is the backward difference of the
    measured velocities (noise included), q̈_k = (q̇_k − q̇_{k−1})/T: the mean acceleration
    over [t_{k−1}, t_k], which the zero-order-held τ_{k−1} caused. The sampled update
    (forward Euler) pairs it with that torque,

        τ̂_{k+1} = τ̂_k + T L (M(q_k) q̈_k + C q̇_k + G − τ_{k−1} − τ̂_k),

    so the state is (τ̂_d, τ_{k−1}), 2n entries, x₀ = (0, M q̈₀ + C q̇₀ + G): the update at
    k = 0 (no acceleration measured yet) adds nothing. On one joint of constant inertia with
    the model exact this is τ̂_{k+1} = (1 − ωT) τ̂_k + ωT τ_d,k−1 (L = ω), whatever the law:
    the first-order filter one period late, stable for ωT < 2 (`check_loop`). Paired with
    τ_k instead, the filter's input would be τ_d + τ_{k−1} − τ_k, which the law feeds back.
    The continuous mode (`derivative`) pairs the true q̈ with the τ of the same instant.
    """

    model: Model
    gain: FloatArray

    error_order: ClassVar[int] = 1

    @classmethod
    def create(cls, model: Model, gain: ArrayLike) -> AccelerationObserver:
        model = require_model(model, "AccelerationObserver model")
        gain_m = require_spd(as_matrix(gain, model.n_joints, "observer gain L"), "observer gain L")
        return cls(model, gain_m)

    @classmethod
    def from_bandwidth(cls, model: Model, bandwidth: float) -> AccelerationObserver:
        """L = ω I: with the model exact, dτ̂/dt = ω (τ_d − τ̂) on every joint."""
        return cls.create(model, require_bandwidth(bandwidth))

    @property
    def n_joints(self) -> int:
        return self.model.n_joints

    kernels = ObserverKernels(
        _k.acceleration_initial,
        _k.acceleration_estimate,
        _k.acceleration_update,
        _k.acceleration_derivative,
    )
    needs: ClassVar[frozenset[str]] = frozenset({"mass_matrix", "bias"})

    def check_loop(self, law: Any, settings: Any, q0: FloatArray) -> None:
        """Refuse a control period T at which the update is unstable, T λ_max(L) ≥ 2
        (`ndob.observers.stability`)."""
        refuse_first_order(
            self.gain,
            settings.control_period,
            "acceleration observer",
            "the gain L (scenario key gain, or bandwidth)",
        )

    def pack(self) -> Packed:
        n = self.n_joints
        return Packed(np.ravel(self.gain), workspace=2 * n, state=2 * n)


GainFunction = Callable[[FloatArray, FloatArray], FloatArray]


@dataclass(frozen=True, eq=False)
class NonlinearObserver(Observer):
    """Eqs. (5)–(7): the acceleration-free observer with a general gain L(q, q̇) and p(q, q̇).

        ż    = −L z + L (C q̇ + G − τ − p)
        τ̂_d  = z + p

    The caller guarantees dp/dt = L M q̈ (eq. 6); then the estimation error obeys (8).
    State: z, with z(0) = −p(q(0), q̇(0)) so that τ̂_d(0) = 0 (NOTES.md §6). `gain` and
    `auxiliary` are Python callables of (q, q̇), so this observer runs on the interpreted
    path only; `PaperObserver` is its compiled special case L = α M⁻¹, p = α q̇.
    """

    model: Model
    gain: GainFunction
    auxiliary: GainFunction

    compiled_reason: ClassVar[str | None] = (
        "NonlinearObserver calls arbitrary Python functions L(q, q̇) and p(q, q̇); write the "
        "observer as kernels (see ndob.contracts) to compile it"
    )
    needs: ClassVar[frozenset[str]] = frozenset({"bias"})

    def __post_init__(self) -> None:
        object.__setattr__(self, "model", require_model(self.model, "NonlinearObserver model"))
        for name in ("gain", "auxiliary"):
            if not callable(getattr(self, name)):
                raise ConfigError(f"NonlinearObserver {name} must be a function of (q, dq)")

    @property
    def n_joints(self) -> int:
        return self.model.n_joints

    def pack(self) -> Packed:
        return Packed(state=self.n_joints)

    def host_kernels(self) -> ObserverKernels:
        def p_of(s: Any) -> FloatArray:
            return np.asarray(self.auxiliary(s[0].copy(), s[DQ].copy()), dtype=float)

        def initial(
            f: Any, i: Any, ws: Any, t: float, dt: float, s: Any, mats: Any, x: Any
        ) -> None:
            x[:] = -p_of(s)

        def derivative(
            f: Any, i: Any, ws: Any, t: float, s: Any, mats: Any, tau: Any, x: Any, dx: Any
        ) -> None:
            gain = np.asarray(self.gain(s[0].copy(), s[DQ].copy()), dtype=float)
            dx[:] = gain @ (s[BIAS] - tau - p_of(s) - x)

        def estimate(
            f: Any, i: Any, ws: Any, t: float, dt: float, s: Any, mats: Any, x: Any, out: Any
        ) -> None:
            out[:] = x + p_of(s)

        def update(
            f: Any, i: Any, ws: Any, t: float, dt: float, s: Any, mats: Any, tau: Any, x: Any
        ) -> None:
            dx = np.zeros_like(x)
            derivative(f, i, ws, t, s, mats, tau, x, dx)
            x += dt * dx

        return ObserverKernels(initial, estimate, update, derivative)

    kernels = ObserverKernels(  # never compiled: see `compiled_reason`
        _k.none_initial, _k.none_estimate, _k.none_update, _k.none_derivative
    )


CouplingSign = Literal["corrected", "printed"]
_LARGEST_SQUARABLE = math.sqrt(sys.float_info.max)


@dataclass(frozen=True, eq=False)
class PaperObserver(Observer):
    """The paper's observer, eqs. (11), (13), (14): L = α M⁻¹(q), p = α q̇, and

        ż    = −L z + L (C q̇ + G − τ − p) ∓ M⁻¹(q) (Δq̇ + γ Δq)
        τ̂_d  = z + α q̇

    With `coupling_sign="corrected"` (default) the coupling term enters with a **minus**
    sign, the one for which the cross terms of V̇ cancel and V̇ is exactly (15) (NOTES.md
    §1). `coupling_sign="printed"` uses the + of (11) as printed, which can destabilise the
    loop. Δq = q_d − q, Δq̇ = q̇_d − q̇.

    `discretization` sets the sampled-data update over a control period T:

    - `"euler"` (default): z_{k+1} = z_k + T ż_k. Stable while α λ_max(M⁻¹) T < 2 — about
      0.2 for the SCARA at 1 kHz, but far above 2 for the light wrists of real arms, where
      the direct feedthrough α q̇ of the estimate turns into a sampled velocity feedback.
    - `"implicit"`: backward Euler in the *estimate*. M ż = α(C q̇ + G − τ) − α(α q̇ + z) ∓ s,
      with M ż ≈ M_{k+1}(z_{k+1} − z_k)/T and the α(α q̇ + z) = α τ̂ term taken at k+1
      (which needs q̇_{k+1}, measured at the next instant):

          (M_{k+1} + T α I) z_{k+1} = M_{k+1} z_k + c_k − T α² q̇_{k+1},
          c_k = T [α (C q̇ + G − τ)_k ∓ s_k].

      The solve happens in `estimate` at k+1, so the state carries (z, c, a pending flag),
      2n + 1 entries. On one joint of constant inertia m this is exactly
      τ̂_{k+1} = (m τ̂_k + α T τ_d)/(m + αT) under a zero-order-held torque: stable for any
      α and m. (An earlier form carried w = M_k z_k + c_k, i.e. it discretised d(Mz)/dt
      instead of M ż and dropped −Ṁz: a bias of about Ṁ q̇ that does not shrink with T.)
      `sample_time`, when given, must equal the control period.
    """

    model: Model
    alpha: float
    gamma: float
    coupling_sign: CouplingSign = "corrected"
    discretization: Literal["euler", "implicit"] = "euler"
    sample_time: float | None = None
    check_sampled: bool = True

    error_order: ClassVar[int] = 1

    @classmethod
    def from_bandwidth(
        cls,
        model: Model,
        bandwidth: float,
        gamma: float = 10.0,
        q_nominal: Any = None,
        discretization: Literal["euler", "implicit"] = "implicit",
        **options: Any,
    ) -> PaperObserver:
        """α = ω λ_max(M(q_nom)) (q_nom = 0 by default). τ̂ obeys dτ̂/dt = α M⁻¹ (τ_d − τ̂), so
        the mode λ of M has bandwidth α/λ: the heaviest has ω, every lighter one more (a
        scalar α cannot give all modes the same bandwidth; on one joint it is exactly ω).
        The light modes then have α T/λ far above 2 on most arms, where forward Euler is
        unstable, so the discretisation defaults to "implicit" here (give "euler" to
        override; the sampled-data check still applies). `options`: the other constructor
        arguments (coupling_sign, sample_time, ...)."""
        model = require_model(model, "PaperObserver model")
        alpha = require_bandwidth(bandwidth) * largest_inertia(model, q_nominal)
        return cls(model, alpha, gamma, discretization=discretization, **options)

    def __post_init__(self) -> None:
        object.__setattr__(self, "model", require_model(self.model, "PaperObserver model"))
        if require_positive(self.alpha, "observer alpha") > _LARGEST_SQUARABLE:
            raise ConfigError(
                f"observer alpha = {self.alpha:g} (scenario key alpha, or bandwidth through "
                "α = ω λ_max(M)): α² enters its update (α τ̂ with τ̂ = z + α q̇) and is not a "
                f"finite float; give α below {_LARGEST_SQUARABLE:.3g}"
            )
        require_positive(self.gamma, "observer gamma")
        if self.coupling_sign not in ("corrected", "printed"):
            raise ConfigError(
                f"coupling_sign must be 'corrected' or 'printed', got {self.coupling_sign!r}"
            )
        if self.discretization not in ("euler", "implicit"):
            raise ConfigError(
                f"discretization must be 'euler' or 'implicit', got {self.discretization!r}"
            )
        if self.sample_time is not None:
            require_positive(self.sample_time, "observer sample_time")

    @property
    def n_joints(self) -> int:
        return self.model.n_joints

    kernels = ObserverKernels(
        _k.paper_initial, _k.paper_estimate, _k.paper_update, _k.paper_derivative
    )

    def check_replay(self, q: FloatArray, dt: FloatArray, time: FloatArray) -> None:
        """Refuse a log on which the forward-Euler update is unstable. Its error obeys
        e_(k+1) ≈ (I − Δt_k α M⁻¹(q_k)) e_k, which scales a mode of M by at most
        g_k = max |1 − Δt_k α / λ(M(q_k))|; a rare long Δt (a skipped tick) can make one
        g_k > 1 harmlessly, so the check is on the growth over any stretch of the log,
        Π g_k, refused beyond 10⁶ ("implicit" is stable at any α and is not checked)."""
        if self.discretization != "euler" or q.shape[0] < 2:
            return
        masses = np.array([self.model.mass_matrix(row) for row in q[:-1]])
        eig = np.linalg.eigvalsh(masses)
        ratio = self.alpha * dt[:, None] / eig
        log_gain = np.log(np.max(np.abs(1.0 - ratio), axis=1))
        best, begin, run, run_begin, stop = -np.inf, 0, 0.0, 0, 0
        for k, value in enumerate(log_gain):  # the stretch of largest growth (Kadane)
            if run <= 0.0:
                run, run_begin = 0.0, k
            run += float(value)
            if run > best:
                best, begin, stop = run, run_begin, k
        if best <= math.log(1e6):
            return
        worst = begin + int(np.argmax(ratio[begin : stop + 1, 0]))
        limit = 2.0 * eig[worst, 0] / dt[worst]
        raise ConfigError(
            f"the paper's observer with forward Euler (α = {self.alpha:g}) is unstable on this "
            f"log: its error recursion e_(k+1) = (I − Δt α M⁻¹(q)) e_k grows by "
            f"10^{best / math.log(10):.3g} between t = {time[begin]:g} and {time[stop + 1]:g} s, "
            f"where Δt α / λ_min(M(q)) reaches {ratio[worst, 0]:.3g} (stable below 2; "
            f"λ_min(M) = {eig[worst, 0]:.4g}, Δt = {dt[worst]:.4g} s); give α below "
            f"{limit:.4g}, or discretization = 'implicit' (stable at any α)"
        )

    def check_loop(self, law: Any, settings: Any, q0: FloatArray) -> None:
        """Refuse a sampled loop that this observer's discretisation makes unstable although
        the continuous-time loop is stable (`ndob.analysis.sampled`; computed torque with
        scalar gains only). `check_sampled=False` skips it."""
        from ndob.analysis import sampled
        from ndob.controllers.laws import ComputedTorque

        if not self.check_sampled or not isinstance(law, ComputedTorque):
            return
        kp, kv = sampled.uniform_gain(law.kp), sampled.uniform_gain(law.kv)
        if kp is None or kv is None:
            return
        sampled.refuse_if_unstable(
            self.model.mass_matrix(q0),
            tuple(self.model.joint_names),
            kp,
            kv,
            self.alpha,
            self.gamma,
            settings.control_period,
            -1.0 if self.coupling_sign == "corrected" else 1.0,
            self.discretization == "implicit",
        )

    needs: ClassVar[frozenset[str]] = frozenset({"mass_matrix", "bias"})

    def pack(self) -> Packed:
        """(α, γ, coupling sign −1 corrected / +1 printed, 1.0 if implicit)."""
        n = self.n_joints
        implicit = self.discretization == "implicit"
        sign = -1.0 if self.coupling_sign == "corrected" else 1.0
        return Packed(
            np.array([self.alpha, self.gamma, sign, 1.0 if implicit else 0.0]),
            workspace=n * n + n,
            state=2 * n + 1 if implicit else n,
        )


def _paper(spec: Any, ctx: BuildContext) -> PaperObserver:
    scheme = spec["discretization"]  # "auto": euler for a given α, implicit for a bandwidth
    if spec["bandwidth"] > 0:  # matched tuning: α from ω
        return PaperObserver.from_bandwidth(
            ctx.model,
            spec["bandwidth"],
            float(spec["gamma"]),
            coupling_sign=spec["coupling_sign"],
            discretization="implicit" if scheme == "auto" else scheme,
            sample_time=ctx.control_period,
        )
    alpha = float(spec["alpha"])
    return PaperObserver(
        ctx.model,
        alpha,
        float(spec["gamma"]),
        spec["coupling_sign"],
        "euler" if scheme == "auto" else scheme,
        sample_time=ctx.control_period,
    )


NONE = Kind(
    role="observer",
    name="none",
    cls=NoObserver,
    fields={},
    build=lambda spec, ctx: NoObserver(ctx.n),
    example=lambda model: NoObserver(model.n_joints),
    summary="no observer: τ̂_d = 0 (the bare control law)",
)
PAPER = Kind(
    role="observer",
    name="paper",
    cls=PaperObserver,
    fields={
        "alpha": F.positive(10.0),
        "gamma": F.positive(10.0),
        "coupling_sign": F.choice("corrected", "printed"),
        "discretization": F.choice("auto", "euler", "implicit"),
        "bandwidth": F.real(0.0, low=0.0),
    },
    build=_paper,
    example=lambda model: PaperObserver(model, 5.0, 4.0),
    summary="the paper's observer, eqs. (11), (13), (14), L = α M⁻¹, p = α q̇",
)
ACCELERATION = Kind(
    role="observer",
    name="acceleration",
    cls=AccelerationObserver,
    fields={"gain": F.gains(10.0), "bandwidth": F.real(0.0, low=0.0)},
    build=lambda spec, ctx: (
        AccelerationObserver.from_bandwidth(ctx.model, spec["bandwidth"])
        if spec["bandwidth"] > 0
        else AccelerationObserver.create(ctx.model, spec["gain"])
    ),
    example=lambda model: AccelerationObserver.create(model, 5.0),
    summary="eq. (2): needs the (backward-difference) joint acceleration",
)
