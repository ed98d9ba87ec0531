"""The compiled sampled-data loop: the kernel counterpart of `ndob.simulation.loop.simulate`.

At every control instant t_k = k T (k = 0..N), exactly as the Python loop:

1. measure q_m = q + σ_q ξ_k, q̇_m = q̇ + σ_q̇ ζ_k (ξ, ζ pre-drawn by the caller) and the
   backward difference q̈_m = (q̇_m,k − q̇_m,k−1) / T (zero at k = 0);
2. τ_k = sat(law(sample) − τ̂_d(x_k)), recorded with the true τ_d: the disturbance itself, or
   M̂(q) q̈ + Ĉ q̇ + Ĝ − τ_k with q̈ the plant's acceleration under model mismatch;
3. x_{k+1} = x_k + T ẋ(x_k, sample_k, τ_k) (forward Euler);
4. the plant M(q) q̈ = τ_k + τ_d − C q̇ − G is integrated over [t_k, t_k + T] by classical RK4
   with ⌈span / h_max − 10⁻⁹⌉ equal steps on each piece [a, b] between breakpoints, stage
   times clamped to b − 10⁻¹² max(1, |b|) (the left limit of the terms that switch at b);
5. the run stops when |q| or |q̇| exceeds the bound or turns non-finite, or x does.

The step functions read and write the run's workspace `w` (`kernel_models.workspace`,
layout in `ndob.fast.layout`) and nothing else. The run itself (recording or metrics) is
`ndob.fast.kernel_run.run_loop`.
"""

from __future__ import annotations

import math

import numpy as np

from ndob.fast._jit import helper
from ndob.fast.kernel_models import (
    copy,
    dynamics,
    mat,
    matvec,
    solve,
    solve3,
    stage,
    vec,
)
from ndob.fast.kernel_terms import (
    disturbance,
    law_torque,
    observer_derivative,
    observer_estimate,
    observer_initial,
    reference,
)
from ndob.fast.layout import (
    BAD_DQ,
    BAD_Q,
    BAD_STATE,
    H_EXACT,
    H_FBREAK,
    H_FSET,
    H_LAW_MODEL,
    H_LIMITED,
    H_N,
    H_NBREAK,
    H_NOISY,
    H_OBS,
    H_PLANT,
    M_A,
    M_B,
    MODEL_SCARA,
    OBS_NONE,
    OK,
    S_BOUND,
    S_PERIOD,
    S_STEP,
    S_VECTORS,
    V_DDQ,
    V_DQ,
    V_DQ_PREV,
    V_DQM,
    V_DSTATE,
    V_HAT,
    V_Q,
    V_QM,
    V_STATE,
    V_T2,
    V_T3,
    V_T4,
    V_TAU,
    V_TAUD,
    X_K1,
    X_K2,
    X_K3,
    X_K4,
    X_TMP,
)


@helper
def plant_rhs(ints, floats, w, t, x, out, known):  # type: ignore[no-untyped-def]
    """w[out:out+2n] ← ẋ = (q̇, M⁻¹(q) (τ + τ_d − C q̇ − G)) of the plant at x = w[x:x+2n].

    τ is row TAU; uses rows T3, T4 and matrix B as scratch. With `known`, τ_d(t, q, q̇) is
    already in row TAUD (the same function at the same arguments) and is not re-evaluated.
    """
    n = ints[H_N]
    plant = ints[H_PLANT]
    q, dq, acc = x, x + n, out + n
    dist, bias, a, tau = vec(n, V_T3), vec(n, V_T4), mat(n, M_B), vec(n, V_TAU)
    if known:
        dist = vec(n, V_TAUD)
    else:
        disturbance(ints, floats, w, t, q, dq, dist)
    if ints[plant] == MODEL_SCARA:
        # `dynamics` and `solve` (its `_solve_decoupled4` branch) on local values: the
        # same operations, without the round trip of M and the bias through w.
        f = ints[plant + 1]
        p1, p2, p3, p4, p5 = floats[f], floats[f + 1], floats[f + 2], floats[f + 3], floats[f + 4]
        s2, c2 = math.sin(w[q + 1]), math.cos(w[q + 1])
        dq0, dq1 = w[dq], w[dq + 1]
        bias0 = -p2 * s2 * (dq0 * dq1 + 0.5 * dq1 * dq1)
        bias1 = 0.5 * p2 * s2 * (dq0 * dq0)
        bias2 = -p4 * floats[f + 7]
        m12 = p3 + 0.5 * p2 * c2
        for j in range(4):
            w[out + j] = w[dq + j]
        b0 = w[tau] + w[dist] - bias0
        b1 = w[tau + 1] + w[dist + 1] - bias1
        b2 = w[tau + 2] + w[dist + 2] - bias2
        b3 = w[tau + 3] + w[dist + 3] - 0.0
        x0, x1, x3 = solve3(p1 + p2 * c2, m12, -p5, m12, p3, -p5, -p5, -p5, p5, b0, b1, b3)
        w[acc] = x0
        w[acc + 1] = x1
        w[acc + 2] = b2 / p4
        w[acc + 3] = x3
        return
    dynamics(ints, floats, plant, w, q, dq, a, bias)
    for j in range(n):
        w[out + j] = w[dq + j]
        w[acc + j] = w[tau + j] + w[dist + j] - w[bias + j]
    solve(w, a, acc, n)


@helper
def _bisect(floats, lo, count, value, right):  # type: ignore[no-untyped-def]
    """Index of `value` in the sorted floats[lo:lo+count] (bisect_right if `right`)."""
    a, b = 0, count
    while a < b:
        mid = (a + b) // 2
        v = floats[lo + mid]
        if (v <= value) if right else (v < value):
            a = mid + 1
        else:
            b = mid
    return a


@helper
def control_instant(ints, floats, k, noise, w):  # type: ignore[no-untyped-def]
    """Steps 1–2 at t_k: the measured sample, τ (row TAU), τ̂_d (HAT) and τ_d (TAUD)."""
    n = ints[H_N]
    fset = ints[H_FSET]
    period = floats[fset + S_PERIOD]
    t = k * period
    q, dq, qm, dqm = vec(n, V_Q), vec(n, V_DQ), vec(n, V_QM), vec(n, V_DQM)
    if ints[H_NOISY] == 1:
        for j in range(n):
            w[qm + j] = w[q + j] + floats[fset + S_VECTORS + n + j] * noise[k, 0, j]
            w[dqm + j] = w[dq + j] + floats[fset + S_VECTORS + 2 * n + j] * noise[k, 1, j]
    else:
        copy(w, q, w, qm, 2 * n)  # q, q̇ → q_m, q̇_m (adjacent rows)
    ddq, prev = vec(n, V_DDQ), vec(n, V_DQ_PREV)
    for j in range(n):
        w[ddq + j] = 0.0 if k == 0 else (w[dqm + j] - w[prev + j]) / period
        w[prev + j] = w[dqm + j]
    reference(ints, floats, w, t)
    if k == 0:
        observer_initial(ints, floats, w)
    hat, tau = vec(n, V_HAT), vec(n, V_TAU)
    observer_estimate(ints, floats, w, hat)
    law_torque(ints, floats, w)
    limited = ints[H_LIMITED] == 1
    for j in range(n):
        value = w[tau + j] - w[hat + j]
        if limited:
            lim = floats[fset + S_VECTORS + j]
            if value < -lim:
                value = -lim
            elif value > lim:
                value = lim
        w[tau + j] = value
    taud = vec(n, V_TAUD)
    if ints[H_EXACT] == 1:
        disturbance(ints, floats, w, t, q, dq, taud)
    else:
        # What the controller's model cannot see: τ_d,eff = M̂ q̈ + Ĉq̇ + Ĝ − τ.
        law_model, xdot, a, t2 = ints[H_LAW_MODEL], stage(n, X_K1), mat(n, M_A), vec(n, V_T2)
        plant_rhs(ints, floats, w, t, q, xdot, False)
        dynamics(ints, floats, law_model, w, q, dq, a, taud)
        matvec(w, a, xdot + n, t2, n)
        for j in range(n):
            w[taud + j] = w[t2 + j] + w[taud + j] - w[tau + j]


@helper
def finish_instant(ints, floats, k, w):  # type: ignore[no-untyped-def]
    """Steps 3–5 after t_k: observer update, plant advance, check. Returns (code, joint, value)."""
    n = ints[H_N]
    fset = ints[H_FSET]
    period = floats[fset + S_PERIOD]
    t = k * period
    observed = ints[ints[H_OBS]] != OBS_NONE
    state = vec(n, V_STATE)
    if observed:
        observer_derivative(ints, floats, w)
        dstate = vec(n, V_DSTATE)
        for j in range(n):
            w[state + j] = w[state + j] + period * w[dstate + j]
    # The plant over [t, t + T] with τ held: RK4 on each piece between breakpoints, on the
    # state x = (q, q̇), which is w[0:2n].
    x = vec(n, V_Q)
    k1, k2, k3, k4 = stage(n, X_K1), stage(n, X_K2), stage(n, X_K3), stage(n, X_K4)
    tmp = stage(n, X_TMP)
    t_end = t + period
    nb, fb = ints[H_NBREAK], ints[H_FBREAK]
    # With the controller's model exact, control_instant left τ_d(t, q_k, q̇_k) in row TAUD:
    # the first stage of the first step is at that same point when it is not clamped.
    known = ints[H_EXACT] == 1
    lo = _bisect(floats, fb, nb, t + 1e-12, True)
    hi = _bisect(floats, fb, nb, t_end - 1e-12, False)
    for piece in range(lo, hi + 1):
        a = t if piece == lo else floats[fb + piece - 1]
        b = t_end if piece == hi else floats[fb + piece]
        # Piecewise-constant terms take their value on the open piece: a stage at t = b is
        # evaluated a hair before b (its left limit), as `RigidBodyPlant.advance` does.
        left = b - 1e-12 * max(1.0, abs(b))
        span = b - a
        count = max(1, int(math.ceil(span / floats[fset + S_STEP] - 1e-9)))
        h = span / count
        for i in range(count):
            ti = a + i * h
            t1 = min(ti, left)
            plant_rhs(ints, floats, w, t1, x, k1, known and piece == lo and i == 0 and t1 == t)
            for j in range(2 * n):
                w[tmp + j] = w[x + j] + (0.5 * h) * w[k1 + j]
            t_mid = min(ti + 0.5 * h, left)
            plant_rhs(ints, floats, w, t_mid, tmp, k2, False)
            for j in range(2 * n):
                w[tmp + j] = w[x + j] + (0.5 * h) * w[k2 + j]
            plant_rhs(ints, floats, w, t_mid, tmp, k3, False)
            for j in range(2 * n):
                w[tmp + j] = w[x + j] + h * w[k3 + j]
            plant_rhs(ints, floats, w, min(ti + h, left), tmp, k4, False)
            for j in range(2 * n):
                w[x + j] = w[x + j] + (h / 6.0) * (
                    w[k1 + j] + 2.0 * (w[k2 + j] + w[k3 + j]) + w[k4 + j]
                )
    bound = floats[fset + S_BOUND]
    for j in range(2 * n):  # q then q̇, in joint order
        v = w[x + j]
        if not np.isfinite(v) or abs(v) > bound:
            return (BAD_Q if j < n else BAD_DQ), j % n, v
    if observed:
        for j in range(n):
            if not np.isfinite(w[state + j]):
                return BAD_STATE, j, w[state + j]
    return OK, 0, 0.0
