"""The paper's SCARA closed loop written by hand as one single-purpose numba function.

This is a *benchmark reference*, not part of ndob: it is what the composed loop of
`ndob.simulate` would cost if someone wrote this one loop by hand, with no engine, no packed
arrays, no role functions and no metrics. `bench_issue19.py` times it beside ndob. The
formulas and parameter values are written again here on purpose (a reference must not share
code with what it measures); ndob's own are in `ndob.models.scara`,
`ndob.models.scara_kernels`, `ndob.disturbances` and `ndob.observers.kernels`.
`tests/test_handwritten_scara.py` checks that both give the same trajectory.

The loop (Mohammadi, Marquez, Tavakoli; NOTES.md §4–§6), 4 joints, q3 prismatic:

- plant, eq. (16) with the Christoffel Coriolis matrix, h = −½ p₂ sin q₂:

      M = [[p₁ + p₂ c₂, p₃ + ½ p₂ c₂, 0, −p₅], [p₃ + ½ p₂ c₂, p₃, 0, −p₅],
           [0, 0, p₄, 0], [−p₅, −p₅, 0, p₅]]
      C q̇ + G = (−p₂ s₂ (q̇₁ q̇₂ + ½ q̇₂²), ½ p₂ s₂ q̇₁², −p₄ g, 0)

  with p₁..p₅ from the physical constants (`scara_parameters`);
- τ_d = −τ_friction(q̇) + Jᵀ w: Stribeck friction, eq. (18),
  τ_friction,j = sgn(v) (F_c (1 − e) + F_s e) + F_v v, e = exp(−v²/v_s²), and the payload, a
  downward force W = 10 N before 7 s and 5 N after at the tool: row 3 of the Jacobian (17)
  is (0, 0, −1, 0) and the force has no in-plane part, so Jᵀ w = (0, 0, W, 0);
- computed torque, eq. (9): τ = M (q̈_d + K_v Δq̇ + K_p Δq) + C q̇ + G − τ̂_d, K_p = 16,
  K_v = 6, Δq = q_d − q;
- the paper's observer, eqs. (11), (13), (14) with L = α M⁻¹, p = α q̇ (α = γ = 10, the
  coupling sign corrected), forward Euler at the control period T:

      z_{k+1} = z_k + T M⁻¹ [α (C q̇ + G − τ − α q̇ − z) − (Δq̇ + γ Δq)],  τ̂_d = z + α q̇,

  z₀ = −α q̇₀ so that τ̂_d(0) = 0;
- square-wave reference ±(0.5, 0.5, 0.1, 0.5), period 10 s; q(0) = q_d(0), q̇(0) = 0;
- sampled data: controller and observer at t_k = k T (T = 1 ms), τ held over each period,
  the plant integrated by classical RK4 at the plant step h (1 ms or 0.25 ms).

To give ndob's numbers to the last bit, the operations are ndob's, in its order: M⁻¹ b is
LU with partial pivoting on rows and columns (1, 2, 4) and x₃ = b₃ / p₄ (which is LU on
all of M less the operations on M's exact zeros); each period's RK4 steps are
⌈(t_{k+1} − t_k) / h − 10⁻⁹⌉ equal ones; a stage time is clamped to a hair before the end
of the period, t_{k+1} − 10⁻¹² max(1, t_{k+1}), so the payload in force over a period is
the one of the period (integration stops exactly at the switch, which falls on a control
instant; `simulate` refuses one that does not).

    PYTHONPATH=src python benchmarks/handwritten_scara.py   # one run, and its time
"""

from __future__ import annotations

import math
import time
from typing import NamedTuple

import numpy as np
from numba import njit

#: Divergence codes, as ndob's (`ndob.engine.layout`).
OK, BAD_Q, BAD_DQ, BAD_STATE = 0, 1, 2, 3


def scara_parameters(
    m: tuple[float, float, float, float] = (15.0, 12.0, 3.0, 3.0),
    a1: float = 0.5,
    a2: float = 0.4,
    x1: float = 0.25,
    x2: float = 0.2,
    inertia: tuple[float, float, float, float] = (0.02087 * 15.0, 0.08 * 12.0, 0.05, 0.02 * 3.0),
) -> tuple[float, float, float, float, float]:
    """p₁..p₅ of eq. (16) from the constants of NOTES.md §4 (masses kg, lengths m, kg·m²):

    p₁ = I₁+I₂+I₃+I₄ + m₁ x₁² + m₂ (x₂² + a₁²) + (m₃+m₄)(a₁² + a₂²)
    p₂ = 2 a₁ (m₂ x₂ + a₂ (m₃+m₄)),  p₃ = I₂+I₃+I₄ + m₂ x₂² + a₂² (m₃+m₄),
    p₄ = m₃ + m₄,  p₅ = I₄
    """
    m1, m2, m3, m4 = m
    i1, i2, i3, i4 = inertia
    mt = m3 + m4
    p1 = i1 + i2 + i3 + i4 + m1 * x1**2 + m2 * (x2**2 + a1**2) + mt * (a1**2 + a2**2)
    p2 = 2.0 * a1 * (m2 * x2 + a2 * mt)
    p3 = i2 + i3 + i4 + m2 * x2**2 + a2**2 * mt
    return (p1, p2, p3, mt, i4)


GRAVITY = 9.8
#: Stribeck friction of eq. (18), NOTES.md §5: rows F_c, F_s, F_v, v_s (N·m or N, per joint).
FRICTION = np.array(
    [
        [0.49, 0.31, 0.1, 0.1],
        [3.5, 2.8, 0.7, 0.7],
        [0.15, 0.12, 0.03, 0.03],
        [0.19, 0.15, 0.03, 0.03],
    ]
)
AMPLITUDE = np.array([0.5, 0.5, 0.1, 0.5])


@njit(cache=True, error_model="numpy")
def closed_loop(
    p: np.ndarray,
    friction: np.ndarray,
    weights: np.ndarray,
    switch_time: float,
    gains: np.ndarray,
    amplitude: np.ndarray,
    wave_period: float,
    period: float,
    plant_step: float,
    bound: float,
    record: np.ndarray,
) -> tuple[int, int]:
    """Run the loop of the module docs for record.shape[1] − 1 control periods.

    p = (p₁..p₅, g); friction = rows (F_c, F_s, F_v, 1/v_s²); weights = (W before, W after
    switch_time); gains = (K_p, K_v, α, γ). record[r, k, j] ← q, q̇, q_d, q̇_d, τ, τ_d, τ̂_d
    at t_k. Returns (recorded instants, divergence code): the run stops when |q| or |q̇|
    exceeds `bound` or turns non-finite, or z does. The inner functions are inlined by
    numba: this is one compiled function.
    """
    p1, p2, p3, p4, p5, g = p[0], p[1], p[2], p[3], p[4], p[5]
    kp, kv, alpha, gamma = gains[0], gains[1], gains[2], gains[3]
    b2 = -p4 * g  # G₃; G₁ = G₂ = G₄ = 0

    def mass(q1):  # type: ignore[no-untyped-def]
        """The entries M₁₁, M₁₂ (= M₂₁) of M(q); the others are p₃, p₄, ±p₅ or 0."""
        c2 = math.cos(q1)
        return p1 + p2 * c2, p3 + 0.5 * p2 * c2

    def bias(q1, dq0, dq1):  # type: ignore[no-untyped-def]
        """(C q̇ + G)₁, (C q̇ + G)₂; the third is b2, the fourth 0."""
        s2 = math.sin(q1)
        return -p2 * s2 * (dq0 * dq1 + 0.5 * dq1 * dq1), 0.5 * p2 * s2 * (dq0 * dq0)

    def solve(m00, m01, y0, y1, y2):  # type: ignore[no-untyped-def]
        """x = A⁻¹ y for rows and columns (1, 2, 4) of M, LU with partial pivoting."""
        a00, a01, a02, a10, a11, a12, a20, a21, a22 = m00, m01, -p5, m01, p3, -p5, -p5, -p5, p5
        pivot = 0
        big = abs(a00)
        if abs(a10) > big:
            big = abs(a10)
            pivot = 1
        if abs(a20) > big:
            pivot = 2
        if pivot == 1:
            a00, a01, a02, a10, a11, a12 = a10, a11, a12, a00, a01, a02
            y0, y1 = y1, y0
        elif pivot == 2:
            a00, a01, a02, a20, a21, a22 = a20, a21, a22, a00, a01, a02
            y0, y2 = y2, y0
        inv = 1.0 / a00
        f = a10 * inv
        a11 -= f * a01
        a12 -= f * a02
        y1 -= f * y0
        f = a20 * inv
        a21 -= f * a01
        a22 -= f * a02
        y2 -= f * y0
        if abs(a21) > abs(a11):
            a11, a12, a21, a22 = a21, a22, a11, a12
            y1, y2 = y2, y1
        f = a21 * (1.0 / a11)
        a22 -= f * a12
        y2 -= f * y1
        x2 = y2 / a22
        x1 = (y1 - a12 * x2) / a11
        return (y0 - a01 * x1 - a02 * x2) / a00, x1, x2

    def disturbance(t, v, j):  # type: ignore[no-untyped-def]
        """τ_d,j: −τ_friction(v) of eq. (18), plus the payload's W on joint 3."""
        sgn = 1.0 if v > 0.0 else (-1.0 if v < 0.0 else v)
        e = math.exp(-(v * v) * friction[3, j])
        d = 0.0 + -(sgn * (friction[0, j] * (1.0 - e) + friction[1, j] * e) + friction[2, j] * v)
        if j == 2:
            d += weights[0] if t < switch_time else weights[1]
        return d

    def derivative(t, s, tau, out):  # type: ignore[no-untyped-def]
        """out ← ẋ = (q̇, M⁻¹ (τ + τ_d − C q̇ − G)) at (t, s)."""
        m00, m01 = mass(s[1])
        c0, c1 = bias(s[1], s[4], s[5])
        f0 = tau[0] + disturbance(t, s[4], 0)
        f1 = tau[1] + disturbance(t, s[5], 1)
        f2 = tau[2] + disturbance(t, s[6], 2)
        f3 = tau[3] + disturbance(t, s[7], 3)
        a0, a1, a3 = solve(m00, m01, f0 - c0, f1 - c1, f3 - 0.0)
        for j in range(4):
            out[j] = s[4 + j]
        out[4], out[5], out[6], out[7] = a0, a1, (f2 - b2) / p4, a3

    steps = record.shape[1] - 1
    x = np.empty(8)  # q, q̇
    k1, k2, k3, k4, tmp = np.empty(8), np.empty(8), np.empty(8), np.empty(8), np.empty(8)
    z, qd, tau, hat = np.empty(4), np.empty(4), np.empty(4), np.empty(4)
    bk, r = np.empty(4), np.empty(4)  # C q̇ + G at t_k; the observer's M ż
    for j in range(4):
        x[j] = amplitude[j]  # q(0) = q_d(0): the first half of the square wave
        x[4 + j] = 0.0

    for k in range(steps + 1):
        t = k * period
        # The square wave, right-continuous at its edges (within 1e-12 periods).
        if 0.0 <= t < wave_period:
            phase = t + 0.0
        elif wave_period <= t < 2.0 * wave_period:
            phase = t - wave_period
        else:
            phase = np.fmod(t, wave_period)
            if phase < 0.0:
                phase += wave_period
        first = phase < 0.5 * wave_period - 1e-12 * wave_period
        first = first or abs(phase - wave_period) <= 1e-12 * wave_period
        level = 1.0 if first else -1.0
        for j in range(4):
            qd[j] = 0.0 + level * amplitude[j]

        # Controller and observer at the measured state (no sensor noise: the plant's).
        m00, m01 = mass(x[1])
        b0, b1 = bias(x[1], x[4], x[5])
        bk[0], bk[1], bk[2], bk[3] = b0, b1, b2, 0.0
        if k == 0:
            for j in range(4):
                z[j] = -alpha * x[4 + j]
        for j in range(4):
            hat[j] = z[j] + alpha * x[4 + j]
        c0 = kv * (0.0 - x[4]) + kp * (qd[0] - x[0])
        c1 = kv * (0.0 - x[5]) + kp * (qd[1] - x[1])
        c2 = kv * (0.0 - x[6]) + kp * (qd[2] - x[2])
        c3 = kv * (0.0 - x[7]) + kp * (qd[3] - x[3])
        tau[0] = (m00 * c0 + m01 * c1 + -p5 * c3 + b0) - hat[0]
        tau[1] = (m01 * c0 + p3 * c1 + -p5 * c3 + b1) - hat[1]
        tau[2] = (p4 * c2 + b2) - hat[2]
        tau[3] = (-p5 * c0 + -p5 * c1 + p5 * c3 + 0.0) - hat[3]
        for j in range(4):
            record[0, k, j] = x[j]
            record[1, k, j] = x[4 + j]
            record[2, k, j] = qd[j]
            record[3, k, j] = 0.0
            record[4, k, j] = tau[j]
            record[5, k, j] = disturbance(t, x[4 + j], j)
            record[6, k, j] = hat[j]
        if k == steps:
            break

        # The observer: z ← z + T M⁻¹ [α (C q̇ + G − τ − α q̇ − z) − (Δq̇ + γ Δq)].
        for j in range(4):
            coupling = (0.0 - x[4 + j]) + gamma * (qd[j] - x[j])
            r[j] = alpha * (((bk[j] - tau[j]) - alpha * x[4 + j]) - z[j]) - coupling
        v0, v1, v3 = solve(m00, m01, r[0], r[1], r[3])
        z[0] += period * v0
        z[1] += period * v1
        z[2] += period * (r[2] / p4)
        z[3] += period * v3

        # The plant over [t_k, t_k+1] with τ held: classical RK4 in equal steps, a stage
        # at the end of the period taken a hair before it (the payload's left limit).
        t_end = t + period
        span = t_end - t
        count = max(1, int(math.ceil(span / plant_step - 1e-9)))
        h = span / count
        left = t_end - 1e-12 * max(1.0, abs(t_end))
        for i in range(count):
            ti = t + i * h
            derivative(min(ti, left), x, tau, k1)
            for j in range(8):
                tmp[j] = x[j] + 0.5 * h * k1[j]
            derivative(min(ti + 0.5 * h, left), tmp, tau, k2)
            for j in range(8):
                tmp[j] = x[j] + 0.5 * h * k2[j]
            derivative(min(ti + 0.5 * h, left), tmp, tau, k3)
            for j in range(8):
                tmp[j] = x[j] + h * k3[j]
            derivative(min(ti + h, left), tmp, tau, k4)
            for j in range(8):
                x[j] = x[j] + (h / 6.0) * (k1[j] + 2.0 * (k2[j] + k3[j]) + k4[j])

        for j in range(8):
            if not np.isfinite(x[j]) or abs(x[j]) > bound:
                return k + 1, BAD_Q if j < 4 else BAD_DQ
        for j in range(4):
            if not np.isfinite(z[j]):
                return k + 1, BAD_STATE
    return steps + 1, OK


class HandwrittenRun(NamedTuple):
    """The recorded series (K, 4) of one run, as `ndob.SimulationResult` names them."""

    t: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    q_d: np.ndarray
    dq_d: np.ndarray
    tau: np.ndarray
    tau_d: np.ndarray
    tau_hat: np.ndarray
    code: int


_P = np.array([*scara_parameters(), GRAVITY])
_FRICTION = np.vstack((FRICTION[:3], 1.0 / FRICTION[3] ** 2))
_WEIGHTS = np.array([10.0, 5.0])
_GAINS = np.array([16.0, 6.0, 10.0, 10.0])  # K_p, K_v, α, γ


def simulate(plant_step: float = 1e-3, duration: float = 10.0) -> HandwrittenRun:
    """One run of the paper's loop (module docs) at `plant_step`, control period 1 ms."""
    period, switch = 1e-3, 7.0
    steps = int(round(duration / period))
    record = np.empty((7, steps + 1, 4))
    count, code = closed_loop(
        _P, _FRICTION, _WEIGHTS, switch, _GAINS, AMPLITUDE, 10.0, period, plant_step, 1e4, record
    )
    t = np.arange(count) * period
    return HandwrittenRun(t, *(record[r, :count] for r in range(7)), code=int(code))


def main() -> None:
    for step in (1e-3, 2.5e-4):
        simulate(step, 0.01)  # compile or load
        best = math.inf
        for _ in range(10):
            start = time.perf_counter()
            run = simulate(step)
            best = min(best, time.perf_counter() - start)
        print(f"plant step {step:g} s: {1e3 * best:.2f} ms per 10 s run (best of 10), "
              f"q(10 s) = {np.round(run.q[-1], 6)}")  # fmt: skip


if __name__ == "__main__":
    main()
