"""The sampled closed loop of an observer and a control law, linearised at rest.

Any observer whose kernels are linear in their state and signals (every ndob observer but
the super-twisting one's sliding terms), with any law, gives at a rest configuration q₀ one
linear recursion per control period T. With δq = q − q₀, the measured δq_m = δq + n_q,
q̇_m = q̇ + n_v (white sensor noise), M = M(q₀) and K = ∂G/∂q(q₀) (C(q, q̇) q̇ and Cᵀq̇ are
quadratic in q̇, so they vanish to first order at rest):

    plant, exactly over the period (torque held):  M δq̈ + K δq = τ_k + τ_d,k
    sample seen by the law and the observer:       q = δq_m, q̇ = q̇_m, C q̇ + G = K δq_m,
                                                   M q̇ = M q̇_m, q̈ = (q̇_m,k − q̇_m,k−1)/T
    the loop's order:                              τ̂_k = estimate, τ_k = law(k) − τ̂_k, update

so, with z = (δq, q̇, q̇_m,k−1, the observer's state) and the inputs τ_d, n_q, n_v,

    z_{k+1} = A z_k + B_d τ_d,k + B_q n_q,k + B_v n_v,k,
    τ̂_k    = C z_k + D_q n_q,k + D_v n_v,k.

`closed_loop` builds A, B, C, D by running the observer's and the law's own kernels (the
ones the simulation calls) on unit perturbations of z and of the inputs, so no observer's
update is written a second time here. State entries that no signal moves (the Kalman
filter's covariance, the "pending correction" flags of the current ESO and of the implicit
paper observer) are held at their steady value and left out of z; a kernel that is not
linear there (sign and square root of the super-twisting terms) is refused by a
superposition check.

What follows from the matrices (`LoopMatrices`):

- the loop is stable at T iff ρ(A) < 1 (its stability margin is 1 − ρ(A)); the modes the
  observer adds to the law's own loop are `added_modes`;
- the response of τ̂ to a step of τ_d at a control instant is z_{k+1} = A z_k + B_d Δ
  from z₀ = 0, τ̂_k = C z_k (τ̂ at the step instant has not seen it yet);
- with noise on and τ_d constant, the stationary covariance P of z solves the discrete
  Lyapunov equation P = A P Aᵀ + B Σ Bᵀ (Σ = diag(σ_q², σ_v²); summed by doubling), and
  cov τ̂ = C P Cᵀ + D Σ Dᵀ (n_k is independent of z_k).

With the model exact and K = 0 the loop is block triangular for the observers that cancel
the law's torque exactly (momentum-based, Kalman, the current ESO): ρ(A) is then the larger
of the law's own loop and the observer's error recursion (tests/test_sampled_loop.py).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.linalg import expm

from ndob._validate import FloatArray
from ndob.contracts import BIAS, DDQ, DQ, GRAV, MASS, MOM, SAMPLE_ROWS, Q
from ndob.errors import ConfigError, UnstableSampledLoop

#: Perturbation of the unit vectors: small, so that a law or observer that is only
#: piecewise linear (a saturation) is linearised inside its linear region.
_EPS = 1e-6
#: Superposition must hold to this relative error for the kernels to count as linear.
_LINEAR_TOL = 1e-6


@dataclass(frozen=True)
class RestPoint:
    """M(q₀) and K = ∂G/∂q(q₀) of the plant (and of the observer's and law's models, which
    this analysis takes to be exact), at control period `period` (s)."""

    mass: FloatArray
    stiffness: FloatArray
    period: float

    @property
    def n_joints(self) -> int:
        return int(self.mass.shape[0])


def rest_point(model: Any, q0: Any, period: float, gravity: bool = True) -> RestPoint:
    """M(q₀), and K by central differences of G (step 1e-6 rad or m); `gravity=False`
    takes K = 0 (the noise-free loop, where the law's Ĝ(q) cancels the plant's)."""
    q = np.asarray(q0, dtype=float).reshape(-1)
    n = int(model.n_joints)
    if q.size != n or not np.all(np.isfinite(q)):
        raise ConfigError(f"the rest configuration q0 must be {n} finite numbers, got {q0!r}")
    mass = np.asarray(model.mass_matrix(q), dtype=float)
    stiffness = np.zeros((n, n))
    if gravity:
        h = 1e-6
        for j in range(n):
            step = np.zeros(n)
            step[j] = h
            stiffness[:, j] = (model.gravity(q + step) - model.gravity(q - step)) / (2 * h)
    return RestPoint(0.5 * (mass + mass.T), stiffness, float(period))


def unit_inertia(period: float) -> RestPoint:
    """One joint of inertia 1 and no gravity: the reference case of the per-joint checks."""
    return RestPoint(np.eye(1), np.zeros((1, 1)), float(period))


@dataclass(frozen=True)
class LoopMatrices:
    """z_{k+1} = A z + B_d τ_d + B_q n_q + B_v n_v, τ̂ = C z + D_q n_q + D_v n_v (module
    docs); `period` T."""

    transition: FloatArray
    disturbance: FloatArray
    position_noise: FloatArray
    velocity_noise: FloatArray
    output: FloatArray
    output_position_noise: FloatArray
    output_velocity_noise: FloatArray
    period: float

    def radius(self) -> float:
        """ρ(A): the loop decays iff it is below 1."""
        return float(np.max(np.abs(np.linalg.eigvals(self.transition))))

    def added_modes(self, without: LoopMatrices) -> np.ndarray:
        """The eigenvalues of this loop's A beyond those of `without` (the same law and
        point with no observer): each eigenvalue of `without` removes the nearest one left.
        Where the loop is block triangular (module docs) these are exactly the eigenvalues
        of the observer's error recursion; otherwise they are the modes the observer adds,
        as its coupling with the law has moved them."""
        left = list(np.linalg.eigvals(self.transition))
        for mode in np.linalg.eigvals(without.transition):
            left.pop(int(np.argmin(np.abs(np.asarray(left) - mode))))
        return np.asarray(left)

    def step_response(self, step: FloatArray, samples: int) -> FloatArray:
        """τ̂_k for k = 0..samples − 1 after a step Δ = `step` of τ_d at instant 0, noise off,
        from rest (shape (samples, n))."""
        z = np.zeros(self.transition.shape[0])
        drive = self.disturbance @ np.asarray(step, dtype=float)
        out = np.zeros((samples, self.output.shape[0]))
        for k in range(samples):
            out[k] = self.output @ z
            z = self.transition @ z + drive
        return out

    def noise_std(self, position_std: FloatArray, velocity_std: FloatArray) -> FloatArray:
        """The stationary standard deviation of τ̂ per joint under white Gaussian sensor noise
        of these deviations per joint (Lyapunov equation, module docs)."""
        n = self.output.shape[0]
        sq = np.broadcast_to(np.asarray(position_std, dtype=float), (n,))
        sv = np.broadcast_to(np.asarray(velocity_std, dtype=float), (n,))
        b = np.hstack((self.position_noise * sq, self.velocity_noise * sv))
        d = np.hstack((self.output_position_noise * sq, self.output_velocity_noise * sv))
        if self.radius() >= 1.0:
            return np.full(n, np.inf)
        p = _lyapunov(self.transition, b @ b.T)
        cov = self.output @ p @ self.output.T + d @ d.T
        return np.sqrt(np.maximum(np.diag(cov), 0.0))


def _lyapunov(a: FloatArray, q: FloatArray) -> FloatArray:
    """P = Σ_k A^k Q (A^k)ᵀ = A P Aᵀ + Q for ρ(A) < 1, by doubling (P ← P + A P Aᵀ, A ← A²):
    no linear solve, so no trouble with the badly scaled states of a fast ESO."""
    p, power = q.copy(), a.copy()
    for _ in range(200):
        step = power @ p @ power.T
        p = p + step
        power = power @ power
        if np.max(np.abs(step)) <= 1e-17 * max(float(np.max(np.abs(p))), 1e-300):
            return p
    raise ConfigError("the noise covariance did not converge (a loop at the edge of stability)")


def _plant(point: RestPoint) -> tuple[FloatArray, FloatArray]:
    """(Φ, Γ): the exact zero-order hold of M δq̈ + K δq = u over T."""
    n = point.n_joints
    minv = np.linalg.inv(point.mass)
    cont = np.zeros((3 * n, 3 * n))
    cont[:n, n : 2 * n] = np.eye(n)
    cont[n : 2 * n, :n] = -minv @ point.stiffness
    cont[n : 2 * n, 2 * n :] = minv
    big = expm(cont * point.period)
    return big[: 2 * n, : 2 * n], big[: 2 * n, 2 * n :]


def _work(size: int) -> FloatArray:
    return np.zeros(max(int(size), 1))


class _Loop:
    """One period of the loop on the full state (observer state with its frozen entries)."""

    def __init__(self, observer: Any, law: Any, point: RestPoint) -> None:
        self.observer, self.law, self.point = observer, law, point
        self.n = point.n_joints
        self.phi, self.gamma = _plant(point)
        self.obs = None if observer is None else (observer._packed, observer._kern())
        self.lk = (law._packed, law._kern())

    def sample(self, dq_meas: FloatArray, v_meas: FloatArray, v_prev: FloatArray) -> Any:
        s = np.zeros((SAMPLE_ROWS, self.n))
        mats = np.zeros((2, self.n, self.n))
        s[Q] = dq_meas
        s[DQ] = v_meas
        s[DDQ] = (v_meas - v_prev) / self.point.period
        s[BIAS] = self.point.stiffness @ dq_meas
        s[GRAV] = s[BIAS]
        s[MOM] = self.point.mass @ v_meas
        mats[MASS] = self.point.mass
        return s, mats

    def initial(self) -> FloatArray:
        if self.obs is None:
            return np.zeros(0)
        p, k = self.obs
        s, mats = self.sample(np.zeros(self.n), np.zeros(self.n), np.zeros(self.n))
        x = np.zeros(p.state)
        k.initial(p.floats, p.ints, _work(p.workspace), 0.0, self.point.period, s, mats, x)
        return x

    def step(
        self, loop: FloatArray, x: FloatArray, tau_d: FloatArray, nq: FloatArray, nv: FloatArray
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """(loop state, observer state, τ̂) after one period; loop = (δq, q̇, q̇_m,k−1)."""
        n, T = self.n, self.point.period
        dq, v, v_prev = loop[:n], loop[n : 2 * n], loop[2 * n :]
        s, mats = self.sample(dq + nq, v + nv, v_prev)
        x = x.copy()
        hat = np.zeros(n)
        if self.obs is not None:
            p, k = self.obs
            k.estimate(p.floats, p.ints, _work(p.workspace), 0.0, T, s, mats, x, hat)
        lp, lk = self.lk
        law = np.zeros(n)
        lk.torque(lp.floats, lp.ints, _work(lp.workspace), 0.0, s, mats, law)
        tau = law - hat
        if self.obs is not None:
            p, k = self.obs
            k.update(p.floats, p.ints, _work(p.workspace), 0.0, T, s, mats, tau, x)
        plant = self.phi @ loop[: 2 * n] + self.gamma @ (tau + tau_d)
        return np.concatenate((plant, v + nv)), x, hat


def _steady(loop: _Loop) -> FloatArray:
    """The observer's state at rest with every signal zero: its initial state, advanced
    until it stops changing (flags set, covariances at their steady value; `steady_state`
    of the observer when it has one)."""
    if loop.observer is None:
        return np.zeros(0)
    hook = getattr(loop.observer, "steady_state", None)
    x = loop.initial() if hook is None else np.asarray(hook(loop.point.period), dtype=float)
    zero = np.zeros(loop.n)
    rest = np.zeros(3 * loop.n)
    for _ in range(20):
        _, nxt, _ = loop.step(rest, x, zero, zero, zero)
        if np.allclose(nxt, x, rtol=1e-10, atol=0.0):
            return nxt
        x = nxt
    raise ConfigError(
        f"{type(loop.observer).__name__}: its state at rest keeps changing with every signal "
        "zero, so the sampled-loop analysis has no operating point (give it a steady_state)"
    )


def closed_loop(observer: Any, law: Any, point: RestPoint) -> LoopMatrices:
    """The matrices of the module docs for `observer` (None: τ̂ = 0) and `law` at `point`."""
    loop = _Loop(observer, law, point)
    n = point.n_joints
    base = _steady(loop)
    rest = np.zeros(3 * n)
    zero = np.zeros(n)
    b_loop, b_x, b_hat = loop.step(rest, base, zero, zero, zero)

    def run(dz: FloatArray, dx: FloatArray, u: FloatArray) -> tuple[FloatArray, FloatArray]:
        nl, nx, hat = loop.step(dz, base + dx, u[:n], u[n : 2 * n], u[2 * n :])
        return np.concatenate((nl - b_loop, nx - b_x)), hat - b_hat

    size = base.size
    # entries moved by no signal (nor by entries that signals move) stay at `base`
    moved = np.zeros(size, dtype=bool)
    frontier = [("loop", i) for i in range(3 * n)] + [("input", i) for i in range(3 * n)]
    while frontier:
        kind, i = frontier.pop()
        dz, dx, u = np.zeros(3 * n), np.zeros(size), np.zeros(3 * n)
        {"loop": dz, "input": u, "state": dx}[kind][i] = _EPS
        change, _ = run(dz, dx, u)
        hit = (change[3 * n :] != 0.0) & ~moved
        moved |= hit
        frontier.extend(("state", int(j)) for j in np.flatnonzero(hit))
    free = np.flatnonzero(moved)
    dim = 3 * n + free.size

    def columns(inputs: bool) -> tuple[FloatArray, FloatArray]:
        count = 3 * n if inputs else dim
        nxt, out = np.zeros((dim, count)), np.zeros((n, count))
        for c in range(count):
            dz, dx, u = np.zeros(3 * n), np.zeros(size), np.zeros(3 * n)
            if inputs:
                u[c] = _EPS
            elif c < 3 * n:
                dz[c] = _EPS
            else:
                dx[free[c - 3 * n]] = _EPS
            change, hat = run(dz, dx, u)
            nxt[:, c] = np.concatenate((change[: 3 * n], change[3 * n :][free])) / _EPS
            out[:, c] = hat / _EPS
        return nxt, out

    a, c = columns(False)
    b, d = columns(True)
    _check_linear(run, a, b, c, d, n, size, free, type(observer).__name__)
    return LoopMatrices(
        a, b[:, :n], b[:, n : 2 * n], b[:, 2 * n :], c, d[:, n : 2 * n], d[:, 2 * n :], point.period
    )


def _check_linear(
    run: Callable[..., Any],
    a: FloatArray,
    b: FloatArray,
    c: FloatArray,
    d: FloatArray,
    n: int,
    size: int,
    free: Any,
    name: str,
) -> None:
    """Superposition of a random perturbation: a kernel with |e|^{1/2} or sign(e) fails."""
    rng = np.random.default_rng(0)
    # ten times the columns' perturbation: a square root or a sign fails at any scale, a
    # saturation (the sliding-mode law's boundary layer) stays inside its linear part
    z = rng.standard_normal((a.shape[1],)) * (10 * _EPS)
    u = rng.standard_normal((3 * n,)) * (10 * _EPS)
    dx = np.zeros(size)
    dx[free] = z[3 * n :]
    change, hat = run(z[: 3 * n], dx, u)
    got = np.concatenate((change[: 3 * n], change[3 * n :][free], hat))
    want = np.concatenate((a @ z + b @ u, c @ z + d @ u))
    scale = max(float(np.max(np.abs(want))), 1e-300)
    if not np.all(np.isfinite(got)) or np.max(np.abs(got - want)) > _LINEAR_TOL * scale:
        raise ConfigError(
            f"{name}: its update is not linear at rest (superposition fails), so the sampled "
            "loop has no spectral radius; analyse its linear part (for the super-twisting "
            "observer, k1 = k2 = 0)"
        )


#: Spectral radii already computed, by the numbers that determine them (a sweep builds new
#: but equal objects for every sample); bounded, oldest dropped first.
_RADII: dict[bytes, float] = {}
_RADII_SIZE = 512


def _key(component: Any) -> bytes:
    packed = component._packed
    return type(component).__qualname__.encode() + packed.floats.tobytes() + packed.ints.tobytes()


def loop_radius(observer: Any, law: Any, point: RestPoint) -> float:
    """ρ(A) of `closed_loop`, remembered by value."""
    parts = [
        _key(law),
        point.mass.tobytes(),
        point.stiffness.tobytes(),
        repr(point.period).encode(),
    ]
    if observer is not None:
        parts.append(_key(observer))
    key = b"|".join(parts)
    hit = _RADII.get(key)
    if hit is None:
        hit = closed_loop(observer, law, point).radius()
        if len(_RADII) >= _RADII_SIZE:
            del _RADII[next(iter(_RADII))]
        _RADII[key] = hit
    return hit


def refuse_if_unstable(
    observer: Any,
    law: Any,
    point: RestPoint,
    what: str,
    key: str,
    bandwidth: float,
    rebuild: Callable[[float], Any],
    gains: Callable[[float], str],
) -> None:
    """An `UnstableSampledLoop` when ρ(A) ≥ 1 while the law's own loop (τ̂ = 0) is stable,
    naming the largest bandwidth (scanned down to 1e-3 of `bandwidth`) at which
    `rebuild(ω)` is stable and its `gains(ω)`."""
    radius = loop_radius(observer, law, point)
    if radius < 1.0:
        return
    if loop_radius(None, law, point) >= 1.0:
        return  # the law alone is unstable at this period: not the observer's doing
    stable = None
    for omega in np.geomspace(bandwidth, bandwidth * 1e-3, 121)[1:]:
        if loop_radius(rebuild(float(omega)), law, point) < 1.0:
            stable = float(omega)
            break
    fix = (
        f"{key} ≤ {stable:.4g} rad/s ({gains(stable)}) makes it stable"
        if stable is not None
        else f"no {key} down to {bandwidth * 1e-3:.3g} rad/s makes it stable"
    )
    raise UnstableSampledLoop(
        f"the {what} is unstable at control period {point.period:g} s with the control loop "
        f"closed: the sampled loop linearised at q(0) has spectral radius {radius:.4g} ≥ 1 at "
        f"{key} = {bandwidth:.4g} rad/s; {fix}, or shorten the control period "
        "(ndob.observers.sampled_loop; check_sampled=False runs it anyway)"
    )


__all__ = [
    "LoopMatrices",
    "RestPoint",
    "closed_loop",
    "loop_radius",
    "refuse_if_unstable",
    "rest_point",
    "unit_inertia",
]
