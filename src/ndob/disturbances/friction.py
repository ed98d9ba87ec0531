"""Stribeck joint friction, eq. (18) of the paper (Armstrong-Hélouvy et al. 1994).

For joint i, with v = q̇_i:

    τ_friction,i = F_ci sgn(v) [1 − exp(−v²/v_si²)] + F_si sgn(v) exp(−v²/v_si²) + F_vi v

Friction opposes motion, so its contribution to τ_d is **−τ_friction** (NOTES.md §5).

`smooth_epsilon = ε` replaces sgn(v) by tanh(v/ε). That is an **approximation** of (18),
offered because the discontinuous sign makes adaptive integrators crawl (NOTES.md §7); it
is off by default.

Friction with memory and sticking (equations, sources, integration: docs/friction.md):

- `KarnoppFriction`: eq. (18) with Karnopp's (1985) stick: a joint with |q̇| below
  `stick_window` is held by the static friction (q̈ = 0 while that needs at most F_s);
- `LuGreFriction`: the LuGre model (Canudas de Wit et al. 1995), one bristle state per joint;
- `DahlFriction`: Dahl's model (1968, 1976), the LuGre model without Stribeck peak or σ₁.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ndob import fields as F
from ndob._validate import FloatArray, numeric_array, require_positive
from ndob.contracts import Disturbance, DisturbanceKernels, Packed
from ndob.disturbances import kernels as _k
from ndob.disturbances.base import _Joints, per_joint
from ndob.disturbances.growth import MAX_STEP_GROWTH, RK4_REAL_LIMIT, rk4_growth, verlet_growth
from ndob.errors import ConfigError, ShapeError, UnstableSampledLoop
from ndob.kinds import BuildContext, Kind

#: NOTES.md §5 recommended defaults for the paper's SCARA (the paper's (19) where it has them).
PAPER_COULOMB = (0.49, 0.31, 0.1, 0.1)
PAPER_STATIC = (3.5, 2.8, 0.7, 0.7)
PAPER_VISCOUS = (0.15, 0.12, 0.03, 0.03)
PAPER_STRIBECK_VELOCITY = (0.19, 0.15, 0.03, 0.03)
#: The smallest Stribeck velocity v_s, rad/s or m/s: the terms keep 1/v_s², which overflows
#: to inf below 2⁻⁵¹¹ ≈ 1.5e-154, and a joint at rest then computes e = exp(−0 · inf) = NaN.
MIN_STRIBECK_VELOCITY = 1e-150


def _nonneg(value: ArrayLike, name: str) -> tuple[float, ...]:
    try:
        arr = np.atleast_1d(numeric_array(value, f"friction {name}"))
    except ShapeError as exc:
        raise ConfigError(str(exc)) from None
    if arr.ndim != 1 or arr.size == 0 or not np.all(np.isfinite(arr)) or np.any(arr < 0):
        raise ConfigError(
            f"friction {name} must be a list of finite non-negative numbers, got {value!r}"
        )
    return tuple(float(x) for x in arr)


@dataclass(frozen=True)
class StribeckFriction(Disturbance):
    """Per-joint Stribeck friction, eq. (18). Arrays have one entry per joint (N·m or N)."""

    coulomb: tuple[float, ...] = PAPER_COULOMB
    static: tuple[float, ...] = PAPER_STATIC
    viscous: tuple[float, ...] = PAPER_VISCOUS
    stribeck_velocity: tuple[float, ...] = PAPER_STRIBECK_VELOCITY
    smooth_epsilon: float | None = None

    def __post_init__(self) -> None:
        fields = {
            "coulomb": self.coulomb,
            "static": self.static,
            "viscous": self.viscous,
            "stribeck_velocity": self.stribeck_velocity,
        }
        checked = {k: _nonneg(v, k) for k, v in fields.items()}
        lengths = {len(v) for v in checked.values()}
        if len(lengths) != 1:
            raise ConfigError(
                "friction coulomb, static, viscous and stribeck_velocity must have the same "
                f"length, got {[len(v) for v in checked.values()]}"
            )
        _stribeck_velocity("friction", checked["stribeck_velocity"])
        if self.smooth_epsilon is not None:
            try:
                require_positive(self.smooth_epsilon, "friction smooth_epsilon")
            except ConfigError:
                raise ConfigError(
                    "friction smooth_epsilon must be a finite positive number (or None for the "
                    f"exact sgn of eq. 18), got {self.smooth_epsilon!r}"
                ) from None
        for k, v in checked.items():
            object.__setattr__(self, k, v)

    @property
    def n_joints(self) -> int:
        return len(self.coulomb)

    kernels = DisturbanceKernels(output="torque", evaluate=_k.stribeck)

    def pack(self, n: int, slot: int = 0) -> Packed:
        """(ε, F_c, F_s, F_v, 1/v_s²), each broadcast to n joints; i = (1 if smooth)."""
        arrays = [
            per_joint(getattr(self, k), n, f"friction {k}")
            for k in ("coulomb", "static", "viscous", "stribeck_velocity")
        ]
        eps = 0.0 if self.smooth_epsilon is None else float(self.smooth_epsilon)
        inv = 1.0 / arrays[3] ** 2
        floats = np.concatenate(([eps], arrays[0], arrays[1], arrays[2], inv))
        return Packed(floats, np.array([0 if self.smooth_epsilon is None else 1]))

    def friction_torque(self, dq: ArrayLike) -> FloatArray:
        """τ_friction of eq. (18) (the torque friction *opposes* motion with)."""
        v = np.atleast_1d(np.asarray(dq, dtype=float))
        return -self.torque(0.0, np.zeros_like(v), v, _Joints(v.size))


def _build(spec: Any, ctx: BuildContext) -> StribeckFriction:
    names = ("coulomb", "static", "viscous", "stribeck_velocity")
    eps = spec["smooth_epsilon"] or None
    values = {k: tuple(ctx.per_joint(spec, k)) for k in names}
    window = spec.get("stick_window", 0.0)
    if window > 0.0:
        return KarnoppFriction(
            smooth_epsilon=eps,
            stick_window=window,
            stick_time=spec.get("stick_time", 0.0),
            **values,
        )
    return StribeckFriction(smooth_epsilon=eps, **values)


def _declared(spec: Any, ctx: BuildContext) -> StribeckFriction:
    declared = getattr(ctx.model, "declared_friction", None)
    if declared is None:
        raise ConfigError(f"{ctx.where}: the plant model declares no joint friction")
    return declared.as_stribeck()  # type: ignore[no-any-return]


def _example(model: Any) -> StribeckFriction:
    n = model.n_joints
    return StribeckFriction((0.4,) * n, (1.5,) * n, (0.1,) * n, (0.05,) * n)


def _neutral(model: Any) -> StribeckFriction:
    n = model.n_joints
    return StribeckFriction((0.0,) * n, (0.0,) * n, (0.0,) * n, (1.0,) * n)


STRIBECK = Kind(
    role="disturbance",
    name="stribeck",
    cls=StribeckFriction,
    fields={
        "coulomb": F.vector(low=0.0),
        "static": F.vector(low=0.0),
        "viscous": F.vector(low=0.0),
        "stribeck_velocity": F.vector(low=0.0, strict=True),
        "smooth_epsilon": F.nonnegative(0.0),
        "stick_window": F.nonnegative(0.0),
        "stick_time": F.nonnegative(0.0),
    },
    build=_build,
    example=_example,
    neutral=_neutral,
    summary=(
        "Stribeck joint friction, eq. (18); smooth_epsilon > 0 uses tanh(q̇/ε) for sgn; "
        "stick_window > 0 holds a joint slower than it (Karnopp; stick_time > 0 brakes it)"
    ),
)


def _stribeck_velocity(owner: str, values: tuple[float, ...]) -> None:
    if min(values) < MIN_STRIBECK_VELOCITY:
        raise ConfigError(
            f"{owner} stribeck_velocity must be ≥ {MIN_STRIBECK_VELOCITY:g} (positive, and 1/v_s² "
            f"must be a finite double), got {values!r}"
        )


def _per_joint_lengths(owner: str, checked: dict[str, tuple[float, ...]]) -> None:
    lengths = {len(v) for v in checked.values()} - {1}
    if len(lengths) > 1:
        listed = ", ".join(f"{k} {len(v)}" for k, v in checked.items())
        raise ConfigError(
            f"{owner}: per-joint parameters must have one entry or one per joint, all the "
            f"same length, got {listed}"
        )


def _positive(owner: str, checked: dict[str, tuple[float, ...]], *names: str) -> None:
    for name in names:
        if min(checked[name]) <= 0:
            raise ConfigError(f"{owner} {name} must be positive, got {checked[name]!r}")


#: Table I of Canudas de Wit et al. (1995), the LuGre paper's simulation parameters, read
#: per joint with N → N·m and m → rad: σ₀ = 10⁵ N·m/rad, σ₁ = √10⁵ N·m·s/rad (with the
#: paper's unit mass, presliding damping ratio σ₁ / (2 √(σ₀ m)) = 0.5), σ₂ = 0.4 N·m·s/rad,
#: F_c = 1 N·m, F_s = 1.5 N·m, v_s = 0.001 rad/s.
LUGRE_TABLE_I = {
    "bristle_stiffness": 1e5,
    "bristle_damping": math.sqrt(1e5),
    "viscous": 0.4,
    "coulomb": 1.0,
    "static": 1.5,
    "stribeck_velocity": 1e-3,
}


class _Bristles(Disturbance):
    """What the LuGre and Dahl terms share: their kernels (one bristle state per joint, the
    layout of `ndob.disturbances.kernels.lugre`) and the Python views of them."""

    kernels = DisturbanceKernels(
        output="torque", evaluate=_k.lugre, derivative=_k.lugre_derivative, step=_k.lugre_step
    )

    def check_plant(self, model: Any, step: float, q0: FloatArray) -> None:
        """Refuse a plant step at which RK4 cannot carry the presliding damper and spring
        (docs/friction.md, "What RK4 still sees"), at M = M(q0) of the plant's model:

            h ρ(D^½ M⁻¹ D^½) < 2.785, D = diag(σ₁ + σ₂);   h √ρ(K^½ M⁻¹ K^½) < 2, K = diag σ₀

        (the presliding linearisation, ∂ż/∂v = 1). Past either bound the joint does not
        blow up: its presliding oscillation pumps a spurious friction torque into the plant,
        which the recorded τ_d does not show. Raises `UnstableSampledLoop`."""
        n = model.n_joints
        p = self.pack(n)
        sigma0, sigma1, sigma2 = p.floats[:n], p.floats[n : 2 * n], p.floats[2 * n : 3 * n]
        inverse = np.linalg.inv(model.mass_matrix(np.asarray(q0, dtype=float)))

        def largest(gains: FloatArray) -> float:
            # ρ(G^½ M⁻¹ G^½) = s ρ((G/s)^½ M⁻¹ (G/s)^½), s = max G: gains near the largest
            # double would overflow the product to inf (and eigvalsh fail) otherwise.
            scale = float(np.max(gains))
            if scale == 0.0:
                return 0.0
            root = np.sqrt(gains / scale)
            return scale * float(np.linalg.eigvalsh(root[:, None] * inverse * root[None, :])[-1])

        damping = step * largest(sigma1 + sigma2)
        spring = step * math.sqrt(max(largest(sigma0), 0.0))
        if damping < RK4_REAL_LIMIT and spring < 2.0:
            return
        name = type(self).__name__
        growth = max(rk4_growth(damping), verlet_growth(spring))
        if not growth <= MAX_STEP_GROWTH:  # NaN too: a product that overflowed
            raise ConfigError(
                f"{name}: at plant_step = {step:g} s one RK4 step multiplies the bristles' "
                f"presliding mode by {growth:.3g} (h ρ(D M⁻¹) = {damping:.3g} for "
                f"bristle_damping σ₁ + viscous σ₂, h ω₀ = {spring:.3g} for bristle_stiffness "
                f"σ₀), more than {MAX_STEP_GROWTH:.0e}: the state would overflow to NaN within about "
                "100 plant steps. Use a smaller bristle_damping / bristle_stiffness or "
                "plant_step (stable: h ρ(D M⁻¹) < 2.785 and h ω₀ < 2; docs/friction.md)"
            )
        worst = "damping σ₁ + σ₂" if damping / RK4_REAL_LIMIT >= spring / 2.0 else "stiffness σ₀"
        limit = step * min(
            RK4_REAL_LIMIT / damping if damping else math.inf,
            2.0 / spring if spring else math.inf,
        )
        raise UnstableSampledLoop(
            f"{name}: at plant_step = {step:g} s the plant's RK4 cannot carry the bristles' "
            f"presliding {worst} on the lightest mode of M(q0) (h ρ(D M⁻¹) = {damping:.3g}, "
            f"must be < 2.785; h ω₀ = {spring:.3g}, must be < 2); the run would add a spurious "
            f"friction torque the recorded τ_d does not show. Use plant_step ≤ {limit:.2g} s, "
            "or a smaller bristle_damping / bristle_stiffness (docs/friction.md)"
        )

    def _host(self, n: int) -> Packed:
        cache = self.__dict__.setdefault("_host_packs", {})
        if (n, 0) not in cache:
            cache[(n, 0)] = self.pack(n)
        return cache[(n, 0)]  # type: ignore[no-any-return]

    def friction_torque(self, dq: ArrayLike, z: ArrayLike) -> FloatArray:
        """F = σ₀ z + σ₁ ż + σ₂ v per joint (the torque friction *opposes* motion with)."""
        v = np.atleast_1d(np.asarray(dq, dtype=float))
        return -self.torque(0.0, np.zeros_like(v), v, _Joints(v.size), z)

    def bristle_rate(self, dq: ArrayLike, z: ArrayLike) -> FloatArray:
        """ż = v − σ₀ |v| z / g(v) per joint (the `derivative` kernel)."""
        v = np.ascontiguousarray(np.atleast_1d(np.asarray(dq, dtype=float)))
        p = self._host(v.size)
        zv = np.ascontiguousarray(np.asarray(z, dtype=float).reshape(v.size))
        out = np.zeros(v.size)
        self._kern().derivative(p.floats, p.ints, np.zeros(1), 0.0, np.zeros_like(v), v, zv, out)
        return out

    def advance(self, z: ArrayLike, dq: ArrayLike, h: float) -> FloatArray:
        """z after a time h at the constant velocity q̇ (the `step` kernel: exact)."""
        v = np.ascontiguousarray(np.atleast_1d(np.asarray(dq, dtype=float)))
        p = self._host(v.size)
        zv = np.array(np.asarray(z, dtype=float).reshape(v.size))
        self._kern().step(p.floats, p.ints, np.zeros(1), 0.0, float(h), np.zeros_like(v), v, zv)
        return zv


_LUGRE_NAMES = (
    "bristle_stiffness",
    "bristle_damping",
    "viscous",
    "coulomb",
    "static",
    "stribeck_velocity",
)


@dataclass(frozen=True)
class LuGreFriction(_Bristles):
    """The LuGre friction model (Canudas de Wit, Olsson, Åström, Lischinsky, "A new model for
    control of systems with friction", IEEE TAC 40(3), 1995), per joint, v = q̇_j:

        ż = v − σ₀ |v| z / g(v),   g(v) = F_c + (F_s − F_c) exp(−(v / v_s)²),
        F = σ₀ z + σ₁ ż + σ₂ v,    and the joint torque is −F.

    z is the mean bristle deflection (rad), one state per joint, z(0) = 0. At constant v, z
    settles to g(v) sgn(v) / σ₀ and F to g(v) sgn(v) + σ₂ v: eq. (18) with F_v = σ₂. Each
    parameter has one entry (all joints) or one per joint; defaults `LUGRE_TABLE_I`.

    Discretisation (docs/friction.md): z is stiff while sliding (rate σ₀ |v| / g), so it
    is not integrated by the plant's RK4 but advanced exactly at frozen v (`advance`, the
    `step` kernel) for h/2 before and after each RK4 step of (q, q̇) with z held (Strang
    splitting, second order); ż in F is the ODE at the stage's (v, z). The RK4 step of
    (q, q̇) sees the presliding spring σ₀ and damper σ₁ + σ₂: stable while
    h √(σ₀ (M⁻¹)_jj) < 2 and 2 h (σ₁ + σ₂)(M⁻¹)_jj < 2.78 (docs/friction.md).
    """

    bristle_stiffness: tuple[float, ...] = (LUGRE_TABLE_I["bristle_stiffness"],)
    bristle_damping: tuple[float, ...] = (LUGRE_TABLE_I["bristle_damping"],)
    viscous: tuple[float, ...] = (LUGRE_TABLE_I["viscous"],)
    coulomb: tuple[float, ...] = (LUGRE_TABLE_I["coulomb"],)
    static: tuple[float, ...] = (LUGRE_TABLE_I["static"],)
    stribeck_velocity: tuple[float, ...] = (LUGRE_TABLE_I["stribeck_velocity"],)

    @classmethod
    def matching(
        cls, curve: StribeckFriction, bristle_stiffness: Any, bristle_damping: Any
    ) -> LuGreFriction:
        """The LuGre term whose steady-state friction is `curve`'s eq. (18) (F_c, F_s, v_s
        and σ₂ = F_v), with the given presliding stiffness σ₀ and damping σ₁."""
        if not isinstance(curve, StribeckFriction):
            raise ConfigError(
                f"LuGreFriction.matching: curve must be a StribeckFriction (the eq. (18) term to "
                f"match), got {curve!r:.80}"
            )
        return cls(
            bristle_stiffness=bristle_stiffness,
            bristle_damping=bristle_damping,
            viscous=curve.viscous,
            coulomb=curve.coulomb,
            static=curve.static,
            stribeck_velocity=curve.stribeck_velocity,
        )

    def __post_init__(self) -> None:
        checked = {k: _nonneg(getattr(self, k), k) for k in _LUGRE_NAMES}
        _per_joint_lengths("LuGre friction", checked)
        _positive("LuGre friction", checked, "coulomb", "static", "stribeck_velocity")
        _stribeck_velocity("LuGre friction", checked["stribeck_velocity"])
        for k, v in checked.items():
            object.__setattr__(self, k, v)

    def pack(self, n: int, slot: int = 0) -> Packed:
        """(σ₀, σ₁, σ₂, F_c, F_s, 1/v_s²), n each; state z (n)."""
        a = [per_joint(getattr(self, k), n, f"LuGre friction {k}") for k in _LUGRE_NAMES]
        floats = np.concatenate((a[0], a[1], a[2], a[3], a[4], 1.0 / a[5] ** 2))
        return Packed(floats, state=n)


_DAHL_NAMES = ("bristle_stiffness", "coulomb", "viscous")


@dataclass(frozen=True)
class DahlFriction(_Bristles):
    """Dahl's friction model (P. R. Dahl, "A solid friction model", The Aerospace Corporation,
    report TOR-0158(3107-18)-1, 1968; "Solid friction damping of mechanical vibrations", AIAA
    Journal 14(12), 1976), exponent 1, per joint, v = q̇_j:

        ż = v (1 − σ₀ z sgn(v) / F_c),   F = σ₀ z + σ₂ v,   the joint torque −F.

    It is the LuGre model with F_s = F_c and σ₁ = 0 (Canudas de Wit et al. 1995, Sec. II)
    and runs on its kernels: at constant v, z → F_c sgn(v) / σ₀ and F → F_c sgn(v) + σ₂ v
    (no Stribeck peak, no stiction). Defaults: σ₀ and F_c of `LUGRE_TABLE_I`; σ₂ = 0 (Dahl's
    model has no viscous term; `viscous` adds one). Discretised like `LuGreFriction`.
    """

    bristle_stiffness: tuple[float, ...] = (LUGRE_TABLE_I["bristle_stiffness"],)
    coulomb: tuple[float, ...] = (LUGRE_TABLE_I["coulomb"],)
    viscous: tuple[float, ...] = (0.0,)

    def __post_init__(self) -> None:
        checked = {k: _nonneg(getattr(self, k), k) for k in _DAHL_NAMES}
        _per_joint_lengths("Dahl friction", checked)
        _positive("Dahl friction", checked, "coulomb")
        for k, v in checked.items():
            object.__setattr__(self, k, v)

    def pack(self, n: int, slot: int = 0) -> Packed:
        """LuGre's layout with σ₁ = 0, F_s = F_c and 1/v_s² = 0; state z (n)."""
        s0, fc, s2 = (per_joint(getattr(self, k), n, f"Dahl friction {k}") for k in _DAHL_NAMES)
        floats = np.concatenate((s0, np.zeros(n), s2, fc, fc, np.zeros(n)))
        return Packed(floats, state=n)


def _finite_nonnegative(value: Any, name: str) -> float:
    if (
        isinstance(value, bool)
        or not isinstance(value, int | float)
        or not math.isfinite(value)
        or value < 0
    ):
        raise ConfigError(f"friction {name} must be a finite number ≥ 0, got {value!r}")
    return float(value)


@dataclass(frozen=True)
class KarnoppFriction(StribeckFriction):
    """Eq. (18) with Karnopp's stick-slip (D. Karnopp, "Computer simulation of stick-slip
    friction in mechanical dynamic systems", ASME J. Dyn. Syst. Meas. Control 107(1), 1985).

    A joint with |q̇_j| < `stick_window` (rad/s or m/s) and F_s,j > 0 is *held*: its
    friction is whatever keeps q̈_j = 0, as long as that needs at most F_s,j; otherwise it
    slips with the friction F_s,j against the push. Outside the window the friction is eq.
    (18). What decides is everything else acting on the joint: the law's torque, the other
    disturbance terms, C q̇ + G and, for coupled joints, the inertial coupling with the
    others. The `hold` kernel solves M q̈ = net + f for the holding torques f with q̈ = 0 on
    the held joints: exact for one joint and whenever every held joint needs at most its F_s;
    when some need more, they slip one at a time, the largest excess first (an active-set
    approximation of the complementarity problem). The plant (`RigidBodyPlant`) gives the
    held joints exactly that q̈, so a joint at rest under less than F_s stays at rest to the
    bit instead of chattering between ±F_s at the plant step.

    A joint that slows into the window keeps the velocity it entered with (at most the
    window): with `stick_time = 0` (Karnopp's model) it drifts by up to `stick_window` × the
    time held. `stick_time = T > 0` is an option of ndob's: a held joint is braked instead,
    q̈ = −q̇ / T (still within ±F_s), so it comes to rest and drifts by at most window × T;
    RK4 needs T > h / 2.785 (`check_plant` refuses a shorter one). The window must exceed the velocity change one plant step of
    sliding friction makes, F_s h (M⁻¹)_jj, or a joint can jump over it. Outside
    `RigidBodyPlant` (the continuous mode, `torque()` from Python) the term is eq. (18).
    `stick_window = 0` holds nothing.
    """

    stick_window: float = 0.01
    stick_time: float = 0.0

    def __post_init__(self) -> None:
        super().__post_init__()
        for name in ("stick_window", "stick_time"):
            object.__setattr__(self, name, _finite_nonnegative(getattr(self, name), name))

    kernels = DisturbanceKernels(output="torque", evaluate=_k.stribeck, hold=_k.karnopp_hold)

    def check_plant(self, model: Any, step: float, q0: FloatArray) -> None:
        """Refuse 0 < `stick_time` ≤ h / 2.785 at plant step h: a held joint's braking q̈ =
        −q̇ / T is integrated by the plant's RK4, which is unstable for h / T ≥ 2.785
        (`RK4_REAL_LIMIT`); the held velocity would then grow instead of decaying and leave
        the window, a slip no force caused. A `ConfigError`: T is ndob's numerical option,
        not a property of the joint, so there is nothing to learn from running it."""
        if self.stick_time > 0.0 and step >= RK4_REAL_LIMIT * self.stick_time:
            raise ConfigError(
                f"friction stick_time = {self.stick_time:g} s is too short for plant_step = "
                f"{step:g} s: RK4 brakes a held joint stably only for stick_time > plant_step "
                f"/ {RK4_REAL_LIMIT} = {step / RK4_REAL_LIMIT:.3g} s (docs/friction.md); use a "
                "longer stick_time (or 0, Karnopp's hold) or a smaller plant_step"
            )

    def pack(self, n: int, slot: int = 0) -> Packed:
        """`StribeckFriction.pack`'s floats, then (window, 1/T or 0); workspace 5n + n²."""
        base = super().pack(n, slot)
        rate = 1.0 / self.stick_time if self.stick_time > 0 else 0.0
        floats = np.concatenate((base.floats, [self.stick_window, rate]))
        return Packed(floats, base.ints, workspace=5 * n + n * n)

    def holding(
        self, dq: ArrayLike, mass: ArrayLike, net: ArrayLike
    ) -> tuple[FloatArray, FloatArray]:
        """(this term's torque, the q̈ imposed on each joint, NaN where none) at velocity
        q̇, mass matrix M and net = τ + τ_d − C q̇ − G with this term's eq. (18) torque in
        τ_d: its `torque` and `hold` kernels, as the plant calls them."""
        v = np.ascontiguousarray(np.atleast_1d(np.asarray(dq, dtype=float)))
        n = v.size
        p = self.pack(n)
        m = np.ascontiguousarray(np.asarray(mass, dtype=float).reshape(n, n))
        net_v = np.array(np.asarray(net, dtype=float).reshape(n))
        out, accel, ws = np.zeros(n), np.full(n, np.nan), np.zeros(p.workspace)
        k, q, z = self._kern(), np.zeros(n), np.zeros(0)
        k.evaluate(p.floats, p.ints, ws, 0.0, q, v, z, out)
        k.hold(p.floats, p.ints, ws, 0.0, q, v, z, m, net_v, out, accel)
        return out, accel


DECLARED = Kind(
    role="disturbance",
    name="declared_friction",
    cls=StribeckFriction,
    fields={},
    build=_declared,
    example=_example,
    summary="Coulomb + viscous friction as declared in the URDF/MJCF (damping, friction)",
)


def _vectors(spec: Any, ctx: BuildContext, names: tuple[str, ...]) -> dict[str, tuple[float, ...]]:
    return {k: tuple(ctx.per_joint(spec, k)) for k in names}


LUGRE = Kind(
    role="disturbance",
    name="lugre",
    cls=LuGreFriction,
    fields={
        "bristle_stiffness": F.vector(LUGRE_TABLE_I["bristle_stiffness"], low=0.0),
        "bristle_damping": F.vector(LUGRE_TABLE_I["bristle_damping"], low=0.0),
        "viscous": F.vector(LUGRE_TABLE_I["viscous"], low=0.0),
        "coulomb": F.vector(LUGRE_TABLE_I["coulomb"], low=0.0, strict=True),
        "static": F.vector(LUGRE_TABLE_I["static"], low=0.0, strict=True),
        "stribeck_velocity": F.vector(LUGRE_TABLE_I["stribeck_velocity"], low=0.0, strict=True),
    },
    build=lambda spec, ctx: LuGreFriction(**_vectors(spec, ctx, _LUGRE_NAMES)),
    example=lambda model: LuGreFriction(),
    neutral=lambda model: LuGreFriction((0.0,), (0.0,), (0.0,), (1.0,), (1.0,), (1.0,)),
    summary="LuGre friction (Canudas de Wit et al. 1995): a bristle state per joint, stiction",
)
DAHL = Kind(
    role="disturbance",
    name="dahl",
    cls=DahlFriction,
    fields={
        "bristle_stiffness": F.vector(LUGRE_TABLE_I["bristle_stiffness"], low=0.0),
        "coulomb": F.vector(LUGRE_TABLE_I["coulomb"], low=0.0, strict=True),
        "viscous": F.vector(0.0, low=0.0),
    },
    build=lambda spec, ctx: DahlFriction(**_vectors(spec, ctx, _DAHL_NAMES)),
    example=lambda model: DahlFriction(viscous=(0.4,)),
    neutral=lambda model: DahlFriction((0.0,), (1.0,), (0.0,)),
    summary="Dahl friction (1968): a bristle state per joint, Coulomb level, no stiction",
)
