"""The compiled sampled-data loop: the kernel counterpart of `ndob.simulation.loop.simulate`.

At every control instant t_k = k T (k = 0..N), exactly as the Python loop:

1. measure q_m = q + σ_q ξ_k, q̇_m = q̇ + σ_q̇ ζ_k (ξ, ζ pre-drawn by the caller) and the
   backward difference q̈_m = (q̇_m,k − q̇_m,k−1) / T (zero at k = 0);
2. τ_k = sat(law(sample) − τ̂_d(x_k)), recorded with the true τ_d: the disturbance itself, or
   M̂(q) q̈ + Ĉ q̇ + Ĝ − τ_k with q̈ the plant's acceleration under model mismatch;
3. x_{k+1} = x_k + T ẋ(x_k, sample_k, τ_k) (forward Euler);
4. the plant M(q) q̈ = τ_k + τ_d − C q̇ − G is integrated over [t_k, t_k + T] by classical RK4
   with ⌈span / h_max − 10⁻⁹⌉ equal steps on each piece between breakpoints;
5. the run stops when |q| or |q̇| exceeds the bound or turns non-finite, or x does.

The workspaces (`vec`, `mat`, `jac`, `pivots`, `stage`) are allocated once per run by
`workspace`; the step functions only write into them. The run itself (recording or
metrics) is `ndob.fast.kernel_run.run_loop`.
"""

from __future__ import annotations

import math

import numpy as np

from ndob.fast._jit import helper
from ndob.fast.kernel_models import bias_forces, copy1, mass_matrix, matvec, solve_inplace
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
    H_DIST,
    H_EXACT,
    H_FBREAK,
    H_FSET,
    H_LAW,
    H_LAW_MODEL,
    H_LIMITED,
    H_N,
    H_NBREAK,
    H_NOISY,
    H_OBS,
    H_OBS_MODEL,
    H_PLANT,
    H_REF,
    M_A,
    M_B,
    N_MAT,
    N_STAGE,
    N_VEC,
    OBS_NONE,
    OK,
    S_BOUND,
    S_PERIOD,
    S_STEP,
    S_VECTORS,
    V_DDQ,
    V_DDQD,
    V_DQ,
    V_DQ_PREV,
    V_DQD,
    V_DQM,
    V_DSTATE,
    V_HAT,
    V_Q,
    V_QD,
    V_QM,
    V_STATE,
    V_T1,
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
    X_X,
)


@helper
def workspace(n):  # type: ignore[no-untyped-def]
    """(vec, mat, jac, pivots, stage): every array a run writes, allocated once."""
    vec = np.zeros((N_VEC, n))
    mat = np.zeros((N_MAT, n, n))
    jac = np.zeros((6, n))
    pivots = np.zeros(n, dtype=np.int64)
    stage = np.zeros((N_STAGE, 2 * n))
    return vec, mat, jac, pivots, stage


@helper
def plant_rhs(ints, floats, t, x, tau, vec, mat, jac, pivots, out):  # type: ignore[no-untyped-def]
    """out ← ẋ = (q̇, M⁻¹(q) (τ + τ_d − C q̇ − G)) of the plant at x = (q, q̇).

    Uses rows T3, T4 of `vec` and mat[B] as scratch.
    """
    n = tau.shape[0]
    q, dq, acc = x[:n], x[n:], out[n:]
    plant = ints[H_PLANT]
    dist, bias = vec[V_T3], vec[V_T4]
    a = mat[M_B]
    disturbance(ints, floats, ints[H_DIST], plant, t, q, dq, jac, dist)
    bias_forces(ints, floats, plant, q, dq, a, bias)
    for j in range(n):
        out[j] = dq[j]
        acc[j] = tau[j] + dist[j] - bias[j]
    mass_matrix(ints, floats, plant, q, a)
    solve_inplace(a, acc, pivots)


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
def control_instant(ints, floats, k, noise, vec, mat, jac, pivots, stage):  # type: ignore[no-untyped-def]
    """Steps 1–2 at t_k: fills the measured sample, τ, τ̂_d and the recorded τ_d."""
    n = ints[H_N]
    fset = ints[H_FSET]
    period = floats[fset + S_PERIOD]
    t = k * period
    q, dq, qm, dqm = vec[V_Q], vec[V_DQ], vec[V_QM], vec[V_DQM]
    if ints[H_NOISY] == 1:
        for j in range(n):
            qm[j] = q[j] + floats[fset + S_VECTORS + n + j] * noise[k, 0, j]
            dqm[j] = dq[j] + floats[fset + S_VECTORS + 2 * n + j] * noise[k, 1, j]
    else:
        copy1(q, qm)
        copy1(dq, dqm)
    ddq = vec[V_DDQ]
    for j in range(n):
        ddq[j] = 0.0 if k == 0 else (dqm[j] - vec[V_DQ_PREV, j]) / period
        vec[V_DQ_PREV, j] = dqm[j]
    qd, dqd, ddqd = vec[V_QD], vec[V_DQD], vec[V_DDQD]
    reference(ints, floats, ints[H_REF], t, qd, dqd, ddqd)
    obs, obs_model, law_model = ints[H_OBS], ints[H_OBS_MODEL], ints[H_LAW_MODEL]
    state, hat, tau = vec[V_STATE], vec[V_HAT], vec[V_TAU]
    if k == 0:
        observer_initial(ints, floats, obs, obs_model, qm, dqm, mat[M_A], state)
    observer_estimate(ints, floats, obs, obs_model, qm, dqm, state, vec[V_T1], mat[M_A], hat)
    law_torque(
        ints, floats, ints[H_LAW], law_model, qm, dqm, qd, dqd, ddqd,
        vec[V_T1], vec[V_T2], vec[V_T3], mat[M_A], tau,
    )  # fmt: skip
    limited = ints[H_LIMITED] == 1
    for j in range(n):
        value = tau[j] - hat[j]
        if limited:
            lim = floats[fset + S_VECTORS + j]
            if value < -lim:
                value = -lim
            elif value > lim:
                value = lim
        tau[j] = value
    taud = vec[V_TAUD]
    if ints[H_EXACT] == 1:
        disturbance(ints, floats, ints[H_DIST], ints[H_PLANT], t, q, dq, jac, taud)
    else:
        # What the controller's model cannot see: τ_d,eff = M̂ q̈ + Ĉq̇ + Ĝ − τ.
        x, xdot = stage[X_TMP], stage[X_K1]
        for j in range(n):
            x[j] = q[j]
            x[n + j] = dq[j]
        plant_rhs(ints, floats, t, x, tau, vec, mat, jac, pivots, xdot)
        acc = xdot[n:]
        mass_matrix(ints, floats, law_model, q, mat[M_A])
        matvec(mat[M_A], acc, vec[V_T2])
        bias_forces(ints, floats, law_model, q, dq, mat[M_A], taud)
        for j in range(n):
            taud[j] = vec[V_T2, j] + taud[j] - tau[j]


@helper
def finish_instant(ints, floats, k, vec, mat, jac, pivots, stage):  # type: ignore[no-untyped-def]
    """Steps 3–5 after t_k: observer update, plant advance, check. Returns (code, joint, value)."""
    n = ints[H_N]
    fset = ints[H_FSET]
    period = floats[fset + S_PERIOD]
    t = k * period
    obs = ints[H_OBS]
    state = vec[V_STATE]
    if ints[obs] != OBS_NONE:
        dstate = vec[V_DSTATE]
        observer_derivative(
            ints, floats, obs, ints[H_OBS_MODEL], vec[V_QM], vec[V_DQM], vec[V_DDQ],
            vec[V_QD], vec[V_DQD], vec[V_TAU], state, vec[V_T1], vec[V_T2], mat[M_A], pivots,
            dstate,
        )  # fmt: skip
        for j in range(n):
            state[j] = state[j] + period * dstate[j]
    # The plant over [t, t + T] with τ held: RK4 on each piece between breakpoints.
    t_end = t + period
    x, k1, k2, k3, k4, tmp = (
        stage[X_X],
        stage[X_K1],
        stage[X_K2],
        stage[X_K3],
        stage[X_K4],
        stage[X_TMP],
    )
    for j in range(n):
        x[j] = vec[V_Q, j]
        x[n + j] = vec[V_DQ, j]
    nb, fb = ints[H_NBREAK], ints[H_FBREAK]
    lo = _bisect(floats, fb, nb, t + 1e-12, True)
    hi = _bisect(floats, fb, nb, t_end - 1e-12, False)
    tau = vec[V_TAU]
    for piece in range(lo, hi + 1):
        a = t if piece == lo else floats[fb + piece - 1]
        b = t_end if piece == hi else floats[fb + piece]
        span = b - a
        count = max(1, int(math.ceil(span / floats[fset + S_STEP] - 1e-9)))
        h = span / count
        for i in range(count):
            ti = a + i * h
            plant_rhs(ints, floats, ti, x, tau, vec, mat, jac, pivots, k1)
            for j in range(2 * n):
                tmp[j] = x[j] + (0.5 * h) * k1[j]
            plant_rhs(ints, floats, ti + 0.5 * h, tmp, tau, vec, mat, jac, pivots, k2)
            for j in range(2 * n):
                tmp[j] = x[j] + (0.5 * h) * k2[j]
            plant_rhs(ints, floats, ti + 0.5 * h, tmp, tau, vec, mat, jac, pivots, k3)
            for j in range(2 * n):
                tmp[j] = x[j] + h * k3[j]
            plant_rhs(ints, floats, ti + h, tmp, tau, vec, mat, jac, pivots, k4)
            for j in range(2 * n):
                x[j] = x[j] + (h / 6.0) * (k1[j] + 2.0 * (k2[j] + k3[j]) + k4[j])
    for j in range(n):
        vec[V_Q, j] = x[j]
        vec[V_DQ, j] = x[n + j]
    bound = floats[fset + S_BOUND]
    for code, row in ((BAD_Q, V_Q), (BAD_DQ, V_DQ)):
        for j in range(n):
            v = vec[row, j]
            if not np.isfinite(v) or abs(v) > bound:
                return code, j, v
    if ints[obs] != OBS_NONE:
        for j in range(n):
            if not np.isfinite(state[j]):
                return BAD_STATE, j, state[j]
    return OK, 0, 0.0
