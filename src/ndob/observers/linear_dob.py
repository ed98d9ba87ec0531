"""The linear disturbance observer with a Q-filter (Ohnishi's DOB), per joint.

Ohnishi's DOB (Ohnishi, Shibata and Murakami, IEEE/ASME Trans. Mechatronics 1(1), 1996;
design bounds in Sariyildiz and Ohnishi, "A guide to design disturbance observer", ASME
J. Dyn. Sys. Meas. Control 136(2), 021011, 2014) treats every joint as a constant nominal
inertia J_n and low-pass filters what that nominal model cannot explain:

    τ̂_d = Q(s) [J_n q̈ + n̂(q, q̇) − τ],   Q(s) = ω/(s + ω)  (order 1)  or  ω²/(s + ω)²  (order 2)

with n̂ = Ĉ q̇ + Ĝ the observer model's bias row. It is run without the acceleration: since
Q(s) s = ω − ω Q(s),

    ẋ = −ω x + ω (τ − n̂ + ω J_n q̇),   τ̂₁ = ω J_n q̇ − x,

and order 2 filters τ̂₁ once more, ẏ = ω (τ̂₁ − y), τ̂_d = y. Kernels below; the class, the
discretisations and the stability check in `LinearDOB`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, ClassVar, Literal

import numpy as np

from ndob import fields as F
from ndob._validate import FloatArray
from ndob.contracts import BIAS, DQ, Model, Observer, ObserverKernels, Packed
from ndob.engine.jit import kernel
from ndob.errors import ConfigError, UnstableSampledLoop
from ndob.kinds import BuildContext, Kind
from ndob.models.base import require_model
from ndob.observers.bandwidth import require_bandwidth

# ---- kernels; f = (ω, 1.0 exact / 0.0 euler, J_n (n)), i = (order,) ----


@kernel
def linear_dob_pole(f, dt):  # type: ignore[no-untyped-def]
    """(a, g): the pole a of one period and the velocity gain g = (1 − a)/T.

    Euler: a = 1 − ωT, g = ω. Exact: a = e^{−ωT}, g = (1 − e^{−ωT})/T (→ ω as T → 0; ω at
    T = 0, where both forms are the continuous-time observer).
    """
    omega = f[0]
    if f[1] == 1.0 and dt > 0.0:
        a = math.exp(-omega * dt)
        return a, (1.0 - a) / dt
    return 1.0 - omega * dt, omega


@kernel
def linear_dob_initial(f, i, ws, t, dt, s, mats, x):  # type: ignore[no-untyped-def]
    """x₀ = g J_n q̇₀ (so that τ̂₁(0) = 0), y₀ = 0."""
    n = s.shape[1]
    _a, g = linear_dob_pole(f, dt)
    for j in range(n):
        x[j] = g * f[2 + j] * s[DQ, j]
    if i[0] == 2:
        for j in range(n):
            x[n + j] = 0.0


@kernel
def linear_dob_estimate(f, i, ws, t, dt, s, mats, x, out):  # type: ignore[no-untyped-def]
    """τ̂_d = g J_n q̇ − x (order 1) or y (order 2); the state is not modified."""
    n = s.shape[1]
    if i[0] == 2:
        for j in range(n):
            out[j] = x[n + j]
        return
    _a, g = linear_dob_pole(f, dt)
    for j in range(n):
        out[j] = g * f[2 + j] * s[DQ, j] - x[j]


@kernel
def linear_dob_update(f, i, ws, t, dt, s, mats, tau, x):  # type: ignore[no-untyped-def]
    """x ← a x + (1 − a)(τ − n̂ + g J_n q̇); order 2 first y ← a y + (1 − a) τ̂₁ (τ̂₁ of k)."""
    n = s.shape[1]
    a, g = linear_dob_pole(f, dt)
    b = 1.0 - a
    for j in range(n):
        p = g * f[2 + j] * s[DQ, j]
        if i[0] == 2:
            x[n + j] = a * x[n + j] + b * (p - x[j])
        x[j] = a * x[j] + b * (tau[j] - s[BIAS, j] + p)


@kernel
def linear_dob_derivative(f, i, ws, t, s, mats, tau, x, dx):  # type: ignore[no-untyped-def]
    """ẋ = −ω x + ω (τ − n̂ + ω J_n q̇); order 2: ẏ = ω (ω J_n q̇ − x − y)."""
    n = s.shape[1]
    omega = f[0]
    for j in range(n):
        p = omega * f[2 + j] * s[DQ, j]
        dx[j] = -omega * x[j] + omega * (tau[j] - s[BIAS, j] + p)
        if i[0] == 2:
            dx[n + j] = omega * ((p - x[j]) - x[n + j])


# ---- what the DOB and the time-delay estimator share ----


def nominal_inertia(model: Model, inertia: Any, q_nominal: Any, what: str) -> FloatArray:
    """The constant diagonal inertia: `inertia` (a number for every joint or one per joint,
    each finite and > 0), or by default the diagonal of the model's M(q_nom) (q_nom: zeros, or
    `q_nominal`). Errors name `what` and the argument."""
    n = model.n_joints
    if inertia is None:
        q = _joint_numbers(q_nominal, n, f"{what} q_nominal") if q_nominal is not None else None
        diag = np.diag(model.mass_matrix(np.zeros(n) if q is None else q)).copy()
        if not np.all(np.isfinite(diag)) or np.any(diag <= 0.0):
            raise ConfigError(
                f"{what}: the diagonal of M(q_nominal) is {diag.tolist()}, not all > 0; give "
                "inertia explicitly"
            )
        return diag
    if q_nominal is not None:
        raise ConfigError(f"{what}: give inertia or q_nominal, not both")
    values = _joint_numbers(inertia, n, f"{what} inertia", broadcast=True)
    if np.any(values <= 0.0):
        raise ConfigError(f"{what} inertia must be > 0 on every joint, got {values.tolist()}")
    return values


def _joint_numbers(value: Any, n: int, name: str, broadcast: bool = False) -> FloatArray:
    items = value.tolist() if isinstance(value, np.ndarray) else value
    if broadcast and not isinstance(items, list | tuple):
        items = [items] * n
    if not isinstance(items, list | tuple) or len(items) != n:
        raise ConfigError(f"{name} must be {n} numbers (one per joint), got {value!r:.80}")
    out = np.zeros(n)
    for j, v in enumerate(items):
        if isinstance(v, bool) or not isinstance(v, int | float | np.integer | np.floating):
            raise ConfigError(f"{name} must be numbers, got {v!r:.80} at joint {j}")
        if not math.isfinite(float(v)):
            raise ConfigError(f"{name} must be finite, got {v!r} at joint {j}")
        out[j] = float(v)
    return out


def sampled_radius(mass: FloatArray, inertia: FloatArray, c: float) -> float:
    """ρ(I − c M⁻¹ N), N = diag(inertia): the spectral radius of the estimate's own mode.

    On a joint held by any law τ = u − τ̂ (u not depending on τ̂ of the same instant), both
    the DOB and the time-delay estimator update as τ̂_{k+1} = (I − c N M⁻¹) τ̂_k + (terms
    in τ_d and u), with c = 1 − a the weight of the new sample (N M⁻¹ and M⁻¹ N share their
    eigenvalues); the estimate is stable when this radius is < 1, i.e. every eigenvalue of
    M⁻¹ N lies in (0, 2/c).
    """
    n = inertia.shape[0]
    step = np.eye(n) - c * np.linalg.solve(mass, np.diag(inertia))
    return float(np.max(np.abs(np.linalg.eigvals(step))))


def refuse_if_unstable(
    model: Model, inertia: FloatArray, c: float, q0: FloatArray, what: str, fix: str
) -> None:
    """An `UnstableSampledLoop` when `sampled_radius` at M(q0) is ≥ 1."""
    mass = model.mass_matrix(q0)
    radius = sampled_radius(mass, inertia, c)
    if radius >= 1.0:
        eig = np.linalg.eigvals(np.linalg.solve(mass, np.diag(inertia))).real
        raise UnstableSampledLoop(
            f"the {what} is unstable at q(0): ρ(I − c M⁻¹ N) = {radius:.3g} ≥ 1 with the new "
            f"sample's weight c = {c:.3g} and λ(M⁻¹ N) in [{eig.min():.3g}, {eig.max():.3g}] "
            f"(N its constant inertia); {fix} (check_sampled=False runs it anyway)"
        )


# ---- the class ----

Discretization = Literal["exact", "euler"]


@dataclass(frozen=True, eq=False)
class LinearDOB(Observer):
    """Ohnishi's linear DOB with a Q-filter, per joint (module docs; Ohnishi et al. 1996,
    design bounds in Sariyildiz and Ohnishi, ASME JDSMC 136(2), 2014).

        τ̂_d = Q(s) [J_n q̈ + n̂(q, q̇) − τ],   n̂ = Ĉ q̇ + Ĝ (the model's bias row),

    Q = ω/(s + ω) (`order=1`) or ω²/(s + ω)² (`order=2`, a second first-order stage on the
    estimate; 2n states). `cutoff` is ω (rad/s); J_n (`inertia`) is a constant diagonal,
    by default the diagonal of the model's M(q_nom), q_nom = 0 or `q_nominal`.

    **What it estimates.** With the model exact, M q̈ + n = τ + τ_d gives
    J_n q̈ + n̂ − τ = τ_d + (J_n − M(q)) q̈: the DOB filters τ_d **plus the inertia error
    (J_n − M(q)) q̈**, which with a constant diagonal J_n is never zero while the arm
    accelerates (as in the paper observer's discussion: only at rest, or with J_n = M, is
    the estimate τ_d filtered). Sariyildiz and Ohnishi show the bandwidth's bounds (upper
    with non-minimum-phase zeros, lower with unstable poles) and that a higher order improves
    performance at the cost of robustness.

    **State form** (no acceleration): ẋ = −ω x + ω (τ − n̂ + ω J_n q̇), τ̂₁ = ω J_n q̇ − x,
    x(0) = ω J_n q̇(0) (τ̂(0) = 0); order 2 adds ẏ = ω (τ̂₁ − y), y(0) = 0, τ̂_d = y.
    `derivative` is this continuous-time form (the continuous mode).

    **Discretisations** over the control period T, with a the pole of one period and
    g = (1 − a)/T:

        x ← a x + (1 − a)(τ − n̂ + g J_n q̇),   τ̂₁ = g J_n q̇ − x,   (order 2) y ← a y + (1 − a) τ̂₁

    - `"euler"`: forward Euler, a = 1 − ωT (so g = ω, the continuous form's gains). Stable
      for ωT < 2 on a joint with J_n = M.
    - `"exact"` (default): the exact zero-order-hold discretisation of Q with its input
      w = J_n q̈ + n̂ − τ held over the period, a = e^{−ωT}: τ̂₁,k+1 = a τ̂₁,k + (1 − a) w_k
      with J_n q̈ over the period the difference J_n (q̇_{k+1} − q̇_k)/T. In the state form
      that is the formula above with g = (1 − e^{−ωT})/T in place of ω on J_n q̇ (the held
      input is w, not the state form's τ − n̂ + ω J_n q̇: holding ω J_n q̇ while q̇ ramps
      would leave an error (ωT − 1 + e^{−ωT}) J_n q̈ ≈ (ωT)²/2 J_n q̈ in every step). Stable
      for every ωT on a joint with J_n = M. Its estimate reads the state with the period it
      is called with; the continuous mode, which integrates `derivative`, calls it with
      dt = 0, where both forms are the T → 0 one, τ̂₁ = ω J_n q̇ − x.

    On one joint of constant inertia m = J_n with n̂ exact, both give τ̂₁,k+1 = a τ̂₁,k +
    (1 − a) τ_d,k (τ_d,k the disturbance over [t_k, t_k+1]), for any law: a constant τ_d gives
    τ̂₁,k = (1 − a^k) τ_d and, for order 2, τ̂_k = (1 − a^k − k (1 − a) a^{k−1}) τ_d.

    **Update order.** `estimate` at t_k uses the sample of k (q̇_k) and the state, which
    holds τ, n̂ and q̇ up to k − 1 (order 2: y holds τ̂₁ up to k − 1); `update` then takes
    the applied τ_k and n̂_k, q̇_k.

    **Stability** (`check_loop`, at q(0)): the estimate updates as τ̂_{k+1} =
    (I − (1 − a) J_n M⁻¹) τ̂_k + ..., so the loop is refused (`UnstableSampledLoop`) when
    ρ(I − (1 − a) M⁻¹(q0) J_n) ≥ 1 (`sampled_radius`): J_n much heavier than a mode of M
    limits ωT even with the exact form.

    **Bandwidth.** `from_bandwidth(model, ω)` sets the cut-off ω; `error_order` is the
    filter's order (the class attribute is that of the default order 1; an instance's is
    its `order`).

    **In a computed-torque loop** the DOB makes the plant look like J_n (its purpose: the
    nominal plant is recovered within Q's band), so the law's M(q) v reaches the joints as
    J_n⁻¹ M(q) v: with a diagonal J_n and a coupled M the tracking modes are those of the PD
    gains scaled by the eigenvalues μ of J_n⁻¹ M (s² + μ K_v s + μ K_p), and the slowest
    of them, not ω, sets how fast the estimate settles after a transient.

    **Bound on a robot** (tests/test_observer_linear_dob.py): on the Panda under a constant
    τ_d, computed torque (K_p = 100, K_v = 20) to a rest pose, J_n = diag M(0), ω = 50 rad/s,
    T = 1 ms: |τ̂_d − τ_d| < 1e-5 N·m on every joint from 8 s on, and between 5 s and 9 s the
    error shrinks at least as fast as the slowest mode of the linearised loop predicts (rate
    ≈ 1.9 /s there, from μ_min = λ_min(J_n⁻¹ M(q_final)) ≈ 0.18), within a factor 10.
    """

    model: Model
    cutoff: float
    inertia: Any = None
    q_nominal: Any = None
    order: int = 1
    discretization: Discretization = "exact"
    check_sampled: bool = True

    kernels = ObserverKernels(
        linear_dob_initial, linear_dob_estimate, linear_dob_update, linear_dob_derivative
    )
    needs: ClassVar[frozenset[str]] = frozenset({"bias"})
    error_order: ClassVar[int] = 1

    def __post_init__(self) -> None:
        model = require_model(self.model, "LinearDOB model")
        object.__setattr__(self, "model", model)
        object.__setattr__(self, "cutoff", require_bandwidth(self.cutoff, "LinearDOB cutoff"))
        order = self.order
        if (
            isinstance(order, bool)
            or not isinstance(order, int | np.integer)
            or order not in (1, 2)
        ):
            raise ConfigError(f"LinearDOB order must be 1 or 2, got {self.order!r}")
        if self.discretization not in ("exact", "euler"):
            raise ConfigError(
                f"LinearDOB discretization must be 'exact' or 'euler', got {self.discretization!r}"
            )
        if not isinstance(self.check_sampled, bool):
            raise ConfigError(
                f"LinearDOB check_sampled must be True or False, got {self.check_sampled!r}"
            )
        object.__setattr__(
            self, "inertia", nominal_inertia(model, self.inertia, self.q_nominal, "LinearDOB")
        )
        object.__setattr__(self, "order", int(order))
        object.__setattr__(self, "error_order", int(order))

    @classmethod
    def from_bandwidth(cls, model: Any, bandwidth: float, **options: Any) -> LinearDOB:
        """Q's cut-off ω = `bandwidth` (rad/s): with the model exact and J_n = M, the estimate
        is τ_d through ω/(s + ω) (or its square for order=2). `options`: the constructor's
        other arguments (inertia, q_nominal, order, discretization, check_sampled)."""
        return cls(model, require_bandwidth(bandwidth, "LinearDOB bandwidth"), **options)

    @property
    def n_joints(self) -> int:
        return int(self.model.n_joints)

    def pole(self, period: float) -> float:
        """a: the filter's pole over one control period (e^{−ωT}, or 1 − ωT for Euler)."""
        f = self.pack().floats
        return float(linear_dob_pole(f, float(period))[0])

    def check_loop(self, law: Any, settings: Any, q0: FloatArray) -> None:
        """Refuse the loop when ρ(I − (1 − a) M⁻¹(q0) J_n) ≥ 1 (class docs)."""
        if not self.check_sampled:
            return
        c = 1.0 - self.pole(settings.control_period)
        fix = "lower the cutoff or the inertia J_n"
        if self.discretization == "euler":
            fix += ", or use discretization='exact'"
        refuse_if_unstable(
            self.model, np.asarray(self.inertia), c, q0, f"LinearDOB ({self.discretization})", fix
        )

    def pack(self) -> Packed:
        """f = (ω, 1.0 exact / 0.0 euler, J_n), i = (order,); state n (order 1) or 2n."""
        n = self.n_joints
        floats = np.concatenate(
            ([self.cutoff, 1.0 if self.discretization == "exact" else 0.0], self.inertia)
        )
        return Packed(floats, np.array([self.order]), state=self.order * n)


def inertia_options(spec: Any, ctx: BuildContext) -> dict[str, Any]:
    """The constructor's inertia and q_nominal from the scenario keys ([] means not set)."""
    return {
        "inertia": ctx.per_joint(spec, "inertia") if spec["inertia"] != [] else None,
        "q_nominal": ctx.per_joint(spec, "q_nominal") if spec["q_nominal"] != [] else None,
    }


def _linear_dob(spec: Any, ctx: BuildContext) -> LinearDOB:
    options = {
        **inertia_options(spec, ctx),
        "order": spec["order"],
        "discretization": spec["discretization"],
    }
    if spec["bandwidth"] > 0:
        return LinearDOB.from_bandwidth(ctx.model, spec["bandwidth"], **options)
    return LinearDOB(ctx.model, spec["cutoff"], **options)


#: The scenario keys the DOB and the time-delay estimator share.
INERTIA_FIELDS = {
    "inertia": F.vector([], low=0.0, strict=True, empty_ok=True),
    "q_nominal": F.vector([], empty_ok=True),
    "bandwidth": F.real(0.0, low=0.0),
}

LINEAR_DOB = Kind(
    role="observer",
    name="linear_dob",
    cls=LinearDOB,
    fields={
        "cutoff": F.positive(50.0),
        "order": F.integer(1, low=1, high=2),
        "discretization": F.choice("exact", "euler"),
        **INERTIA_FIELDS,
    },
    build=_linear_dob,
    example=lambda model: LinearDOB(model, 20.0),
    summary="Ohnishi's linear DOB: τ̂_d = Q(s)[J_n q̈ + n̂ − τ], constant diagonal J_n",
)
