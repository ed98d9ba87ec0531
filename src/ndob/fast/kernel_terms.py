"""Compiled disturbances, references, control laws and observers (see `ndob.fast.layout`).

Each mirrors its Python counterpart term by term, in the same order of operations:

- disturbances (`ndob.disturbances`): τ_d = Σ terms, with Stribeck friction (18)
  −[sgn(v)(F_c (1 − e) + F_s e) + F_v v], e = exp(−v² / v_s²), sgn optionally tanh(v/ε);
  an end-effector wrench schedule Jᵀ(q) w(t); constant, step and sinusoidal torques;
- references (`ndob.references`): square wave, step, sinusoid, quintic;
- laws (`ndob.controllers.laws`): computed torque M(q)(q̈_d + K_v Δq̇ + K_p Δq) + C q̇ + G
  and PD plus gravity K_p Δq + K_v Δq̇ + G(q);
- observers (`ndob.observers`): none; the paper's (11)–(14),
  ż = M⁻¹[α (C q̇ + G − τ − α q̇ − z) ∓ (Δq̇ + γ Δq)], τ̂_d = z + α q̇; the acceleration
  observer (2), dτ̂/dt = L (M q̈ + C q̇ + G − τ − τ̂); the momentum observer,
  r = K_O (M q̇ − x), ẋ = τ + Cᵀ q̇ − G + r.
"""

from __future__ import annotations

import math

import numpy as np

from ndob.fast._jit import helper
from ndob.fast.kernel_models import (
    add_wrench_torque,
    copy,
    coriolis_matrix,
    dynamics,
    fill,
    gravity,
    jac,
    mass_matrix,
    mat,
    matvec,
    matvec_flat,
    solve,
    vec,
)
from ndob.fast.layout import (
    DIST_CONSTANT,
    DIST_FRICTION,
    DIST_SINUSOID,
    DIST_STEP,
    DIST_WRENCH,
    H_DIST,
    H_LAW,
    H_LAW_MODEL,
    H_N,
    H_OBS,
    H_OBS_MODEL,
    H_PLANT,
    H_REF,
    LAW_COMPUTED_TORQUE,
    M_A,
    OBS_ACCELERATION,
    OBS_MOMENTUM,
    OBS_NONE,
    OBS_PAPER,
    REF_QUINTIC,
    REF_SINUSOID,
    REF_SQUARE,
    REF_STEP,
    V_DDQ,
    V_DDQD,
    V_DQD,
    V_DQM,
    V_DSTATE,
    V_QD,
    V_QM,
    V_STATE,
    V_T1,
    V_T2,
    V_T3,
    V_TAU,
)

TWO_PI = 2.0 * math.pi


@helper
def _sign(v):  # type: ignore[no-untyped-def]
    if v > 0.0:
        return 1.0
    if v < 0.0:
        return -1.0
    return v  # 0 → 0, NaN → NaN, like numpy.sign


@helper
def floor_mod(t, period):  # type: ignore[no-untyped-def]
    """t mod period in [0, period) for period > 0: numpy.mod's value, to the last bit.

    For 0 ≤ t < 2 period that value is t or t − period, and the subtraction is exact
    (Sterbenz: period ≤ t ≤ 2 period), so the slow `fmod` call is needed only beyond.
    """
    if 0.0 <= t < period:
        return t
    if period <= t < 2.0 * period:
        return t - period
    phase = np.fmod(t, period)
    if phase < 0.0:
        phase += period
    return phase


@helper
def disturbance(ints, floats, w, t, q, dq, out):  # type: ignore[no-untyped-def]
    """w[out] ← τ_d(t, q, q̇) of the plant: the sum of its terms, in order."""
    n = ints[H_N]
    blk = ints[H_DIST]
    fill(w, out, n, 0.0)
    for term in range(ints[blk]):
        kind = ints[blk + 1 + 3 * term]
        f = ints[blk + 2 + 3 * term]
        m = ints[blk + 3 + 3 * term]
        if kind == DIST_FRICTION:
            eps = floats[f]
            for j in range(n):
                v = w[dq + j]
                sgn = math.tanh(v / eps) if m == 1 else _sign(v)
                stribeck = math.exp(-(v * v) * floats[f + 1 + 3 * n + j])
                level = floats[f + 1 + j] * (1.0 - stribeck) + floats[f + 1 + n + j] * stribeck
                w[out + j] += -(sgn * level + floats[f + 1 + 2 * n + j] * v)
        elif kind == DIST_WRENCH:
            k = 0
            while k < m and floats[f + k] <= t:
                k += 1
            wrench = f + m + 6 * max(k - 1, 0)
            add_wrench_torque(ints, floats, ints[H_PLANT], w, q, wrench, jac(n), out)
        elif kind == DIST_CONSTANT:
            for j in range(n):
                w[out + j] += floats[f + j]
        elif kind == DIST_STEP:
            base = f + 1 + n if t >= floats[f] else f + 1
            for j in range(n):
                w[out + j] += floats[base + j]
        elif kind == DIST_SINUSOID:
            for j in range(n):
                arg = TWO_PI * floats[f + n + j] * t + floats[f + 2 * n + j]
                w[out + j] += floats[f + 3 * n + j] + floats[f + j] * math.sin(arg)


@helper
def reference(ints, floats, w, t):  # type: ignore[no-untyped-def]
    """Rows QD, DQD, DDQD ← q_d(t), q̇_d(t), q̈_d(t)."""
    n = ints[H_N]
    blk = ints[H_REF]
    kind = ints[blk]
    f = ints[blk + 1]
    pos, vel, acc = vec(n, V_QD), vec(n, V_DQD), vec(n, V_DDQD)
    fill(w, vel, n, 0.0)
    fill(w, acc, n, 0.0)
    if kind == REF_SQUARE:
        for j in range(n):
            period = floats[f + n + j]
            phase = floor_mod(t, period)
            first = phase < 0.5 * period - 1e-12 * period
            first = first or abs(phase - period) <= 1e-12 * period
            sign = 1.0 if first else -1.0
            w[pos + j] = floats[f + 2 * n + j] + sign * floats[f + j]
    elif kind == REF_STEP:
        for j in range(n):
            w[pos + j] = floats[f + n + j] if t >= floats[f + 2 * n + j] else floats[f + j]
    elif kind == REF_SINUSOID:
        for j in range(n):
            omega = TWO_PI * floats[f + n + j]
            arg = omega * t + floats[f + 2 * n + j]
            amp = floats[f + j]
            w[pos + j] = floats[f + 3 * n + j] + amp * math.sin(arg)
            w[vel + j] = amp * omega * math.cos(arg)
            w[acc + j] = -amp * omega * omega * math.sin(arg)
    elif kind == REF_QUINTIC:
        t_start, duration = floats[f + 2 * n], floats[f + 2 * n + 1]
        tau = min(max((t - t_start) / duration, 0.0), 1.0)
        s = tau**3.0 * (10.0 - 15.0 * tau + 6.0 * tau**2.0)
        ds = 30.0 * tau**2.0 * (1.0 - tau) ** 2.0 / duration
        dds = 60.0 * tau * (1.0 - tau) * (1.0 - 2.0 * tau) / duration**2.0
        for j in range(n):
            delta = floats[f + n + j] - floats[f + j]
            w[pos + j] = floats[f + j] + s * delta
            w[vel + j] = ds * delta
            w[acc + j] = dds * delta


@helper
def law_torque(ints, floats, w):  # type: ignore[no-untyped-def]
    """Row TAU ← the law's torque for the measured sample and the reference."""
    n = ints[H_N]
    blk, model = ints[H_LAW], ints[H_LAW_MODEL]
    f = ints[blk + 1]
    qm, dqm, out = vec(n, V_QM), vec(n, V_DQM), vec(n, V_TAU)
    e, de, t3, a = vec(n, V_T1), vec(n, V_T2), vec(n, V_T3), mat(n, M_A)
    for j in range(n):
        w[e + j] = w[vec(n, V_QD) + j] - w[qm + j]  # Δq
        w[de + j] = w[vec(n, V_DQD) + j] - w[dqm + j]  # Δq̇
    if ints[blk] == LAW_COMPUTED_TORQUE:
        matvec_flat(floats, f + n * n, w, de, t3, n)
        matvec_flat(floats, f, w, e, out, n)
        for j in range(n):
            # the command q̈_d + K_v Δq̇ + K_p Δq
            w[e + j] = w[vec(n, V_DDQD) + j] + w[t3 + j] + w[out + j]
        dynamics(ints, floats, model, w, qm, dqm, a, out)
        matvec(w, a, e, t3, n)
        for j in range(n):
            w[out + j] = w[t3 + j] + w[out + j]
    else:
        matvec_flat(floats, f, w, e, t3, n)
        matvec_flat(floats, f + n * n, w, de, out, n)
        for j in range(n):
            w[t3 + j] = w[t3 + j] + w[out + j]
        gravity(ints, floats, model, w, qm, out)
        for j in range(n):
            w[out + j] = w[t3 + j] + w[out + j]


@helper
def observer_initial(ints, floats, w):  # type: ignore[no-untyped-def]
    """Row STATE ← x_0 from the first sample."""
    n = ints[H_N]
    blk = ints[H_OBS]
    kind = ints[blk]
    state, dqm = vec(n, V_STATE), vec(n, V_DQM)
    if kind == OBS_PAPER:
        alpha = floats[ints[blk + 1]]
        for j in range(n):
            w[state + j] = -alpha * w[dqm + j]
    elif kind == OBS_MOMENTUM:
        a = mat(n, M_A)
        mass_matrix(ints, floats, ints[H_OBS_MODEL], w, vec(n, V_QM), a)
        matvec(w, a, dqm, state, n)
    else:
        fill(w, state, n, 0.0)


@helper
def observer_estimate(ints, floats, w, out):  # type: ignore[no-untyped-def]
    """w[out] ← τ̂_d(x, sample); uses row T1 and matrix A."""
    n = ints[H_N]
    blk = ints[H_OBS]
    kind = ints[blk]
    state, dqm = vec(n, V_STATE), vec(n, V_DQM)
    if kind == OBS_NONE:
        fill(w, out, n, 0.0)
    elif kind == OBS_PAPER:
        alpha = floats[ints[blk + 1]]
        for j in range(n):
            w[out + j] = w[state + j] + alpha * w[dqm + j]
    elif kind == OBS_ACCELERATION:
        copy(w, state, w, out, n)
    else:
        a, t1 = mat(n, M_A), vec(n, V_T1)
        mass_matrix(ints, floats, ints[H_OBS_MODEL], w, vec(n, V_QM), a)
        matvec(w, a, dqm, t1, n)
        for j in range(n):
            w[t1 + j] = w[t1 + j] - w[state + j]
        matvec_flat(floats, ints[blk + 1], w, t1, out, n)


@helper
def observer_derivative(ints, floats, w):  # type: ignore[no-untyped-def]
    """Row DSTATE ← ẋ(x, sample, τ); uses rows T1, T2 and matrix A."""
    n = ints[H_N]
    blk, model = ints[H_OBS], ints[H_OBS_MODEL]
    kind = ints[blk]
    f = ints[blk + 1]
    qm, dqm, tau, state = vec(n, V_QM), vec(n, V_DQM), vec(n, V_TAU), vec(n, V_STATE)
    t1, t2, a, out = vec(n, V_T1), vec(n, V_T2), mat(n, M_A), vec(n, V_DSTATE)
    if kind == OBS_PAPER:
        alpha, gamma = floats[f], floats[f + 1]
        sign = float(ints[blk + 2])
        dynamics(ints, floats, model, w, qm, dqm, a, t1)
        qd, dqd = vec(n, V_QD), vec(n, V_DQD)
        for j in range(n):
            s = (w[dqd + j] - w[dqm + j]) + gamma * (w[qd + j] - w[qm + j])
            inner = w[t1 + j] - w[tau + j] - alpha * w[dqm + j] - w[state + j]
            w[out + j] = alpha * inner + sign * s
        solve(w, a, out, n)
    elif kind == OBS_ACCELERATION:
        dynamics(ints, floats, model, w, qm, dqm, a, t2)
        matvec(w, a, vec(n, V_DDQ), t1, n)
        for j in range(n):
            w[t1 + j] = w[t1 + j] + w[t2 + j] - w[tau + j] - w[state + j]
        matvec_flat(floats, f, w, t1, out, n)
    elif kind == OBS_MOMENTUM:
        observer_estimate(ints, floats, w, t2)  # the residual r
        coriolis_matrix(ints, floats, model, w, qm, dqm, a)
        for j in range(n):
            acc = 0.0
            for i in range(n):
                acc += w[a + i * n + j] * w[dqm + i]  # (Cᵀ q̇)_j
            w[out + j] = w[tau + j] + acc
        gravity(ints, floats, model, w, qm, t1)
        for j in range(n):
            w[out + j] = w[out + j] - w[t1 + j] + w[t2 + j]
