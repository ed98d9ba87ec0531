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
    bias_forces,
    copy1,
    coriolis_matrix,
    fill1,
    gravity,
    mass_matrix,
    matvec,
    matvec_flat,
    solve_inplace,
)
from ndob.fast.layout import (
    DIST_CONSTANT,
    DIST_FRICTION,
    DIST_SINUSOID,
    DIST_STEP,
    DIST_WRENCH,
    LAW_COMPUTED_TORQUE,
    OBS_ACCELERATION,
    OBS_MOMENTUM,
    OBS_NONE,
    OBS_PAPER,
    REF_QUINTIC,
    REF_SINUSOID,
    REF_SQUARE,
    REF_STEP,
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
def disturbance(ints, floats, blk, plant, t, q, dq, jac, out):  # type: ignore[no-untyped-def]
    """out ← τ_d(t, q, q̇), the sum of the terms of the block at `blk` (plant model `plant`)."""
    n = q.shape[0]
    fill1(out, 0.0)
    for term in range(ints[blk]):
        kind = ints[blk + 1 + 3 * term]
        f = ints[blk + 2 + 3 * term]
        m = ints[blk + 3 + 3 * term]
        if kind == DIST_FRICTION:
            eps = floats[f]
            for j in range(n):
                v = dq[j]
                sgn = math.tanh(v / eps) if m == 1 else _sign(v)
                stribeck = math.exp(-(v * v) * floats[f + 1 + 3 * n + j])
                level = floats[f + 1 + j] * (1.0 - stribeck) + floats[f + 1 + n + j] * stribeck
                out[j] += -(sgn * level + floats[f + 1 + 2 * n + j] * v)
        elif kind == DIST_WRENCH:
            k = 0
            while k < m and floats[f + k] <= t:
                k += 1
            add_wrench_torque(ints, floats, plant, q, f + m + 6 * max(k - 1, 0), jac, out)
        elif kind == DIST_CONSTANT:
            for j in range(n):
                out[j] += floats[f + j]
        elif kind == DIST_STEP:
            base = f + 1 + n if t >= floats[f] else f + 1
            for j in range(n):
                out[j] += floats[base + j]
        elif kind == DIST_SINUSOID:
            for j in range(n):
                arg = TWO_PI * floats[f + n + j] * t + floats[f + 2 * n + j]
                out[j] += floats[f + 3 * n + j] + floats[f + j] * math.sin(arg)


@helper
def reference(ints, floats, blk, t, pos, vel, acc):  # type: ignore[no-untyped-def]
    """(pos, vel, acc) ← q_d(t), q̇_d(t), q̈_d(t)."""
    n = pos.shape[0]
    kind = ints[blk]
    f = ints[blk + 1]
    if kind == REF_SQUARE:
        for j in range(n):
            period = floats[f + n + j]
            phase = np.fmod(t, period)
            if phase != 0.0 and phase < 0.0:
                phase += period
            first = phase < 0.5 * period - 1e-12 * period
            first = first or abs(phase - period) <= 1e-12 * period
            sign = 1.0 if first else -1.0
            pos[j] = floats[f + 2 * n + j] + sign * floats[f + j]
            vel[j] = 0.0
            acc[j] = 0.0
    elif kind == REF_STEP:
        for j in range(n):
            pos[j] = floats[f + n + j] if t >= floats[f + 2 * n + j] else floats[f + j]
            vel[j] = 0.0
            acc[j] = 0.0
    elif kind == REF_SINUSOID:
        for j in range(n):
            w = TWO_PI * floats[f + n + j]
            arg = w * t + floats[f + 2 * n + j]
            amp = floats[f + j]
            pos[j] = floats[f + 3 * n + j] + amp * math.sin(arg)
            vel[j] = amp * w * math.cos(arg)
            acc[j] = -amp * w * w * math.sin(arg)
    elif kind == REF_QUINTIC:
        t_start, duration = floats[f + 2 * n], floats[f + 2 * n + 1]
        tau = min(max((t - t_start) / duration, 0.0), 1.0)
        s = tau**3.0 * (10.0 - 15.0 * tau + 6.0 * tau**2.0)
        ds = 30.0 * tau**2.0 * (1.0 - tau) ** 2.0 / duration
        dds = 60.0 * tau * (1.0 - tau) * (1.0 - 2.0 * tau) / duration**2.0
        for j in range(n):
            delta = floats[f + n + j] - floats[f + j]
            pos[j] = floats[f + j] + s * delta
            vel[j] = ds * delta
            acc[j] = dds * delta


@helper
def law_torque(ints, floats, blk, model, qm, dqm, qd, dqd, ddqd, t1, t2, t3, mat, out):  # type: ignore[no-untyped-def]
    """out ← the law's torque for the measured (qm, q̇m) and the reference; t1..t3 scratch."""
    n = qm.shape[0]
    f = ints[blk + 1]
    for j in range(n):
        t1[j] = qd[j] - qm[j]  # Δq
        t2[j] = dqd[j] - dqm[j]  # Δq̇
    if ints[blk] == LAW_COMPUTED_TORQUE:
        matvec_flat(floats, f + n * n, t2, t3)
        matvec_flat(floats, f, t1, out)
        for j in range(n):
            t1[j] = ddqd[j] + t3[j] + out[j]  # command q̈_d + K_v Δq̇ + K_p Δq
        mass_matrix(ints, floats, model, qm, mat)
        matvec(mat, t1, t3)
        bias_forces(ints, floats, model, qm, dqm, mat, out)
        for j in range(n):
            out[j] = t3[j] + out[j]
    else:
        matvec_flat(floats, f, t1, t3)
        matvec_flat(floats, f + n * n, t2, out)
        for j in range(n):
            t3[j] = t3[j] + out[j]
        gravity(ints, floats, model, qm, out)
        for j in range(n):
            out[j] = t3[j] + out[j]


@helper
def observer_initial(ints, floats, blk, model, qm, dqm, mat, state):  # type: ignore[no-untyped-def]
    """state ← x_0 from the first sample."""
    kind = ints[blk]
    if kind == OBS_PAPER:
        alpha = floats[ints[blk + 1]]
        for j in range(qm.shape[0]):
            state[j] = -alpha * dqm[j]
    elif kind == OBS_MOMENTUM:
        mass_matrix(ints, floats, model, qm, mat)
        matvec(mat, dqm, state)
    else:
        fill1(state, 0.0)


@helper
def observer_estimate(ints, floats, blk, model, qm, dqm, state, t1, mat, out):  # type: ignore[no-untyped-def]
    """out ← τ̂_d(x, sample); t1 scratch."""
    kind = ints[blk]
    n = qm.shape[0]
    if kind == OBS_NONE:
        fill1(out, 0.0)
    elif kind == OBS_PAPER:
        alpha = floats[ints[blk + 1]]
        for j in range(n):
            out[j] = state[j] + alpha * dqm[j]
    elif kind == OBS_ACCELERATION:
        copy1(state, out)
    else:
        mass_matrix(ints, floats, model, qm, mat)
        matvec(mat, dqm, t1)
        for j in range(n):
            t1[j] = t1[j] - state[j]
        matvec_flat(floats, ints[blk + 1], t1, out)


@helper
def observer_derivative(
    ints, floats, blk, model, qm, dqm, ddq, qd, dqd, tau, state, t1, t2, mat, pivots, out
):  # type: ignore[no-untyped-def]
    """out ← ẋ(x, sample, τ); t1, t2 scratch vectors."""
    kind = ints[blk]
    n = qm.shape[0]
    f = ints[blk + 1]
    if kind == OBS_NONE:
        return
    if kind == OBS_PAPER:
        alpha, gamma = floats[f], floats[f + 1]
        sign = float(ints[blk + 2])
        bias_forces(ints, floats, model, qm, dqm, mat, t1)
        for j in range(n):
            s = (dqd[j] - dqm[j]) + gamma * (qd[j] - qm[j])
            out[j] = alpha * (t1[j] - tau[j] - alpha * dqm[j] - state[j]) + sign * s
        mass_matrix(ints, floats, model, qm, mat)
        solve_inplace(mat, out, pivots)
    elif kind == OBS_ACCELERATION:
        mass_matrix(ints, floats, model, qm, mat)
        matvec(mat, ddq, t1)
        bias_forces(ints, floats, model, qm, dqm, mat, t2)
        for j in range(n):
            t1[j] = t1[j] + t2[j] - tau[j] - state[j]
        matvec_flat(floats, f, t1, out)
    else:
        observer_estimate(ints, floats, blk, model, qm, dqm, state, t1, mat, t2)  # residual r
        coriolis_matrix(ints, floats, model, qm, dqm, mat)
        for j in range(n):
            acc = 0.0
            for i in range(n):
                acc += mat[i, j] * dqm[i]
            out[j] = tau[j] + acc
        gravity(ints, floats, model, qm, t1)
        for j in range(n):
            out[j] = out[j] - t1[j] + t2[j]
