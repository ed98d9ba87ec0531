"""The sampled-data loop, written once: the source that every composed loop runs.

`ndob.engine.compose` generates, for one loop structure, a short prelude that binds the
names used below to the components' kernels (`reference`, `law_torque`, `obs_estimate`,
`disturbance`, `plant_mass_and_bias`, ...; see `compose.ROLE_FUNCTIONS`) and pastes this
file's source after it. Compiled, the result is one numba module per structure, cached on
disk; interpreted (the same text, with `kernel` the identity), it is the reference the
compiled loop is checked against. This module is never imported for its functions.

At every control instant t_k = k T (k = 0..N):

1. q_m, q̇_m ← the plant's q, q̇ through the sensor stages; q̈_m ← (q̇_m,k − q̇_m,k−1) / T
   (0 at k = 0); q_d, q̇_d, q̈_d ← the reference;
2. the law's and observer's models evaluate what they need at (q_m, q̇_m); at k = 0 the
   observer starts; τ̂_d ← observer estimate; τ ← law − τ̂_d through the command stages;
3. τ_d is recorded: the plant's disturbance at its true state, or, when the controller's
   model differs from the plant's, M̂(q) q̈ + Ĉ q̇ + Ĝ − τ with q̈ the plant's acceleration;
4. the observer updates with τ (the applied torque, after the command stages; with
   `settings.observer_torque = "commanded"`, the one commanded before them); the plant
   x = (q, q̇, z) is integrated over [t_k, t_k + T] with τ held, by classical RK4 with ⌈span / h − 10⁻⁹⌉ equal steps on each piece between
   breakpoints, stage times clamped to b − 10⁻¹² max(1, |b|) (the left limit of the terms
   that switch at b). The states of terms with a `step` kernel are held through the
   stages and advanced by `step` for h/2 before and after each RK4 step (Strang
   splitting); terms with a `hold` kernel add their constraint forces at every stage
   (`plant_hold`) and are part of the recorded τ_d;
5. the run stops when |q| or |q̇| exceeds the bound or turns non-finite, or the observer's
   state does.

Metrics (`ndob.analysis.metrics`) are summed on the fly over the recorded instants, so a
batch sample keeps nothing of its time series but the plateau windows of its reference.
"""

import math

import numpy as np

from ndob.contracts import DDQ, DDQD, DQ, DQD, QD, SAMPLE_ROWS, Q
from ndob.engine.layout import (
    BAD_DQ,
    BAD_Q,
    BAD_STATE,
    H_EXACT,
    H_FBREAK,
    H_FSET,
    H_MIN_STRETCH,
    H_N,
    H_NBREAK,
    H_NWS,
    H_NXO,
    H_NXS,
    H_NZ,
    H_OBS_COMMANDED,
    H_STEPS,
    N_METRICS,
    N_V,
    OK,
    S_BOUND,
    S_PERIOD,
    S_STEP,
    V_BIAS,
    V_DIST,
    V_DQ_PREV,
    V_HAT,
    V_T1,
    V_T2,
    V_TAU,
    V_TAUD,
    V_TCMD,
)


@kernel
def buffer_size(n, nz, nxo, nxs):  # type: ignore[no-untyped-def]
    """Floats of the per-run buffer `run_loop` carves its arrays from."""
    m = 2 * n + nz
    return N_V * n + 4 * SAMPLE_ROWS * n + 4 * 2 * n * n + 3 * n + 7 * m + nxo + nxs + 6


@inline_kernel
def plant_rhs(F, I, P, V, t, x, out, M, wbuf, known):  # type: ignore[no-untyped-def]
    """out ← ẋ = (q̇, M⁻¹(τ + τ_d − C q̇ − G), ż) of the plant at x; τ is row V_TAU.

    With `known`, τ_d(t, x) is already in row V_TAUD (the same function at the same
    arguments) and is not evaluated again.
    """
    n = N
    nz = I[H_NZ]
    q, dq, z = x[0:n], x[n : 2 * n], x[2 * n : 2 * n + nz]
    dist = V[V_TAUD] if known else V[V_DIST]
    if not known:
        disturbance(P, I, t, q, dq, z, dist, wbuf)
    tau = V[V_TAU]
    for j in range(n):
        out[j] = dq[j]
        out[n + j] = tau[j] + dist[j]
    acc = out[n : 2 * n]
    if STICKY_PLANT:
        plant_hold(P, I, V, t, q, dq, z, acc, dist, M)
    else:
        plant_forward_dynamics(P, q, dq, acc, acc, V[V_BIAS])
    if STATEFUL_PLANT:
        dz = out[2 * n : 2 * n + nz]
        if STEPPED_PLANT:
            for j in range(nz):
                dz[j] = 0.0  # states advanced by `step`: held through the stages
        disturbance_derivative(P, I, t, q, dq, z, dz)


@inline_kernel
def plant_hold(P, I, V, t, q, dq, z, force, dist, M):  # type: ignore[no-untyped-def]
    """force (τ + τ_d) ← q̈ with the `hold` terms' constraint forces, which are added to
    dist (τ_d); a joint they hold gets exactly the q̈ they impose. Rows V_T1 and V_T2: the
    net force, the imposed accelerations (NaN: none)."""
    n = N
    bias, net, accel = V[V_BIAS], V[V_T1], V[V_T2]
    plant_mass_and_bias(P, q, dq, M, bias)
    for j in range(n):
        net[j] = force[j] - bias[j]
        accel[j] = np.nan
    disturbance_hold(P, I, t, q, dq, z, M, net, dist, accel)
    tau = V[V_TAU]
    for j in range(n):
        force[j] = tau[j] + dist[j] - bias[j]
    plant_solve(P, M, force)
    for j in range(n):
        if not math.isnan(accel[j]):
            force[j] = accel[j]


@internal_kernel
def _bisect(F, lo, count, value, right):  # type: ignore[no-untyped-def]
    """Index of `value` in the sorted F[lo:lo+count] (bisect_right if `right`)."""
    a, b = 0, count
    while a < b:
        mid = (a + b) // 2
        v = F[lo + mid]
        if (v <= value) if right else (v < value):
            a = mid + 1
        else:
            b = mid
    return a


@inline_kernel
def control_instant(F, I, P, B, k, R, X, XO, XS, REF):  # type: ignore[no-untyped-def]
    """Steps 1–3 at t_k: V_TAU ← τ, V_HAT ← τ̂_d, V_TAUD ← τ_d (B: the run's buffers)."""
    V, SL, ML, SO, MO, M, M2, XDOT, wbuf = B
    n = N
    period = F[I[H_FSET] + S_PERIOD]
    t = k * period
    for j in range(n):
        SL[Q, j] = X[j]
        SL[DQ, j] = X[n + j]
    sense(P, I, k, t, period, XS, R, SL[Q], SL[DQ])
    for j in range(n):
        SL[DDQ, j] = 0.0 if k == 0 else (SL[DQ, j] - V[V_DQ_PREV, j]) / period
        V[V_DQ_PREV, j] = SL[DQ, j]
    reference(P, t, REF)
    for j in range(n):
        SL[QD, j] = REF[0, j]
        SL[DQD, j] = REF[1, j]
        SL[DDQD, j] = REF[2, j]
    controller_samples(P, SL, ML, SO, MO)
    if k == 0:
        obs_initial(P, t, period, SO, MO, XO)
    obs_estimate(P, t, period, SO, MO, XO, V[V_HAT])
    law_torque(P, t, SL, ML, V[V_TAU])
    for j in range(n):
        V[V_TAU, j] = V[V_TAU, j] - V[V_HAT, j]
        V[V_TCMD, j] = V[V_TAU, j]
    command(P, I, k, t, period, XS, R, V[V_TAU])
    nz = I[H_NZ]
    if I[H_EXACT] == 1:
        disturbance(P, I, t, X[0:n], X[n : 2 * n], X[2 * n : 2 * n + nz], V[V_TAUD], wbuf)
        if STICKY_PLANT:  # τ_d with the constraint forces at x_k under τ
            for j in range(n):
                XDOT[n + j] = V[V_TAU, j] + V[V_TAUD, j]
            plant_hold(
                P, I, V, t, X[0:n], X[n : 2 * n], X[2 * n : 2 * n + nz], XDOT[n : 2 * n],
                V[V_TAUD], M,
            )  # fmt: skip
    else:
        # What the controller's model cannot see: τ_d,eff = M̂ q̈ + Ĉq̇ + Ĝ − τ.
        plant_rhs(F, I, P, V, t, X, XDOT, M, wbuf, False)
        law_model_dynamics(P, X[0:n], X[n : 2 * n], M2, V[V_T1])
        for r in range(n):
            acc = 0.0
            for c in range(n):
                acc += M2[r, c] * XDOT[n + c]
            V[V_TAUD, r] = acc + V[V_T1, r] - V[V_TAU, r]


@inline_kernel
def advance_plant(F, I, P, V, k, X, S, M, wbuf):  # type: ignore[no-untyped-def]
    """Step 4's plant: x = (q, q̇, z) over [t_k, t_k + T] with τ (row V_TAU) held."""
    K, TMP = S
    n, m = N, NX
    fset = I[H_FSET]
    period = F[fset + S_PERIOD]
    t = k * period
    t_end = t + period
    nb, fb = I[H_NBREAK], I[H_FBREAK]
    # With the controller's model exact, control_instant left τ_d(t, x_k) in row V_TAUD:
    # the first stage of the first step is at that same point when it is not clamped (not
    # so when `step` moves z first, nor with constraint forces, which the stage recomputes).
    known = I[H_EXACT] == 1 and not STEPPED_PLANT and not STICKY_PLANT
    lo = _bisect(F, fb, nb, t + 1e-12, True)
    hi = _bisect(F, fb, nb, t_end - 1e-12, False)
    for piece in range(lo, hi + 1):
        a = t if piece == lo else F[fb + piece - 1]
        b = t_end if piece == hi else F[fb + piece]
        # Piecewise-constant terms take their value on the open piece: a stage at t = b is
        # evaluated a hair before b (its left limit).
        left = b - 1e-12 * max(1.0, abs(b))
        span = b - a
        count = max(1, int(math.ceil(span / F[fset + S_STEP] - 1e-9)))
        h = span / count
        for i in range(count):
            ti = a + i * h
            # Classical RK4: stages at ti, ti + h/2, ti + h/2, ti + h (clamped to `left`),
            # each from x + c h k_{stage−1}.
            ts = min(ti, left)
            half = 0.5 * h
            if STEPPED_PLANT:  # Strang: z over h/2 at (q, q̇) frozen, RK4, z over h/2
                disturbance_step(P, I, ts, half, X[0:n], X[n : 2 * n], X[2 * n : m])
            reuse = known and piece == lo and i == 0 and ts == t
            plant_rhs(F, I, P, V, ts, X, K[0], M, wbuf, reuse)
            for j in range(m):
                TMP[j] = X[j] + half * K[0, j]
            plant_rhs(F, I, P, V, min(ti + 0.5 * h, left), TMP, K[1], M, wbuf, False)
            for j in range(m):
                TMP[j] = X[j] + half * K[1, j]
            plant_rhs(F, I, P, V, min(ti + 0.5 * h, left), TMP, K[2], M, wbuf, False)
            for j in range(m):
                TMP[j] = X[j] + h * K[2, j]
            plant_rhs(F, I, P, V, min(ti + h, left), TMP, K[3], M, wbuf, False)
            for j in range(m):
                X[j] = X[j] + (h / 6.0) * (K[0, j] + 2.0 * (K[1, j] + K[2, j]) + K[3, j])
            if STEPPED_PLANT:
                disturbance_step(P, I, min(ti + h, left), half, X[0:n], X[n : 2 * n], X[2 * n : m])


@inline_kernel
def finish_instant(F, I, P, B, S, k, X, XO):  # type: ignore[no-untyped-def]
    """Steps 4–5 after t_k. Returns (code, joint, value) (S: the RK4 stage arrays)."""
    V, SO, MO, M, wbuf = B[0], B[3], B[4], B[5], B[8]
    n = N
    fset = I[H_FSET]
    period = F[fset + S_PERIOD]
    fed = V[V_TCMD] if I[H_OBS_COMMANDED] == 1 else V[V_TAU]  # settings.observer_torque
    obs_update(P, k * period, period, SO, MO, fed, XO)
    advance_plant(F, I, P, V, k, X, S, M, wbuf)
    bound = F[fset + S_BOUND]
    for j in range(2 * n):  # q then q̇, in joint order
        v = X[j]
        if not np.isfinite(v) or abs(v) > bound:
            return (BAD_Q if j < n else BAD_DQ), j % n, v
    for j in range(XO.shape[0]):
        if not np.isfinite(XO[j]):
            return BAD_STATE, j, XO[j]
    return OK, 0, 0.0


@internal_kernel
def scan_plateaus(F, I, P, count, starts, ends, counts, store, record, available, REF):  # type: ignore[no-untyped-def]
    """counts[j] ← the steady-state windows of joint j in the first `count` instants.

    With `store`, also starts[j, i], ends[j, i] ← window i of joint j: the last quarter of
    each stretch of `ndob.analysis.metrics.constant_stretches`. The reference is evaluated,
    or read from the record's rows q_d, q̇_d when its first `available` instants cover
    `count` (the same values: the loop records what `reference` wrote).
    """
    recorded = available >= count
    n = N
    period = F[I[H_FSET] + S_PERIOD]
    prev = np.zeros(n)
    begin = np.full(n, -1, dtype=np.int64)
    for j in range(n):
        counts[j] = 0
    for k in range(count + 1):
        if k < count:
            if recorded:
                for j in range(n):
                    REF[0, j] = record[2, k, j]
                    REF[1, j] = record[3, k, j]
            else:
                reference(P, k * period, REF)
        for j in range(n):
            if k < count:
                step = 0.0 if k == 0 else REF[0, j] - prev[j]
                new = k == 0 or step != 0.0
                still = (k == 0 or step == 0.0) and REF[1, j] == 0.0
                holding = still or (new and REF[1, j] == 0.0)
                close = begin[j] >= 0 and (not holding or new)
            else:
                holding, close = False, begin[j] >= 0
            if close:
                a, b = begin[j], k
                if b - a >= I[H_MIN_STRETCH]:
                    if store:
                        starts[j, counts[j]] = b - max(1, (b - a) // 4)
                        ends[j, counts[j]] = b
                    counts[j] += 1
                begin[j] = -1
            if k < count and begin[j] < 0 and holding:
                begin[j] = k
            if k < count:
                prev[j] = REF[0, j]


@internal_kernel
def _windows(F, I, P, count, record, available, REF):  # type: ignore[no-untyped-def]
    # Windows come from disjoint stretches of at least H_MIN_STRETCH instants, so a joint
    # has at most count // H_MIN_STRETCH + 1 of them.
    n = N
    counts = np.zeros(n, dtype=np.int64)
    width = count // max(1, I[H_MIN_STRETCH]) + 1
    starts = np.zeros((n, width), dtype=np.int64)
    ends = np.zeros((n, width), dtype=np.int64)
    scan_plateaus(F, I, P, count, starts, ends, counts, True, record, available, REF)
    return starts, ends, counts


@internal_kernel
def _carve(buf, n, nz, nxo, nxs):  # type: ignore[no-untyped-def]
    """The run's arrays, as views of one caller-owned buffer (see `buffer_size`)."""
    m = 2 * n + nz
    o = 0
    V = buf[o : o + N_V * n].reshape((N_V, n))
    o += N_V * n
    SL = buf[o : o + SAMPLE_ROWS * n].reshape((SAMPLE_ROWS, n))
    o += SAMPLE_ROWS * n
    SO = buf[o : o + SAMPLE_ROWS * n].reshape((SAMPLE_ROWS, n))
    o += SAMPLE_ROWS * n
    ML = buf[o : o + 2 * n * n].reshape((2, n, n))
    o += 2 * n * n
    MO = buf[o : o + 2 * n * n].reshape((2, n, n))
    o += 2 * n * n
    M = buf[o : o + n * n].reshape((n, n))
    o += 2 * n * n
    M2 = buf[o : o + n * n].reshape((n, n))
    o += 2 * n * n
    REF = buf[o : o + 3 * n].reshape((3, n))
    o += 3 * n
    XDOT = buf[o : o + m]
    o += m
    X = buf[o : o + m]
    o += m
    K = buf[o : o + 4 * m].reshape((4, m))
    o += 4 * m
    TMP = buf[o : o + m]
    o += m
    XO = buf[o : o + nxo]
    o += nxo
    XS = buf[o : o + nxs]
    o += nxs
    wbuf = buf[o : o + 6]
    o += 6
    # Unused rows stay allocated: SAMPLE_ROWS-sized blocks keep every offset fixed.
    return V, SL, SO, ML, MO, M, M2, REF, XDOT, X, K, TMP, XO, XS, wbuf, o


@inline_kernel
def _steps(
    F, I, P, B, S, R, X, XO, XS, REF, record, sums, window_sum, cursor, starts, ends, counts
):  # type: ignore[no-untyped-def]
    """The control instants k = 0..N of one attempt, recording and summing the metrics.

    Returns (code, joint, value, recorded instants). No allocation, no reference counting:
    this is the loop's hot path.
    """
    V, SL = B[0], B[1]
    n = N
    steps = I[H_STEPS]
    recording = record.shape[1] > 0
    code, joint, value = OK, 0, 0.0
    for k in range(steps + 1):
        control_instant(F, I, P, B, k, R, X, XO, XS, REF)
        if recording:
            for j in range(n):
                record[0, k, j] = X[j]
                record[1, k, j] = X[n + j]
                record[2, k, j] = SL[QD, j]
                record[3, k, j] = SL[DQD, j]
                record[4, k, j] = V[V_TAU, j]
                record[5, k, j] = V[V_TAUD, j]
                record[6, k, j] = V[V_HAT, j]
        for j in range(n):
            e = SL[QD, j] - X[j]
            sums[0, j] += e * e
            if abs(e) > sums[1, j] or math.isnan(e):
                sums[1, j] = abs(e)
            d = V[V_TAUD, j] - V[V_HAT, j]
            sums[3, j] += d * d
            sums[4, j] += V[V_TAU, j] * V[V_TAU, j]
            i = cursor[j]
            if i < counts[j] and starts[j, i] <= k < ends[j, i]:
                window_sum[j] += abs(e)
                if k == ends[j, i] - 1:
                    sums[2, j] += window_sum[j] / (ends[j, i] - starts[j, i])
                    window_sum[j] = 0.0
                    cursor[j] += 1
        if k == steps:
            break
        code, joint, value = finish_instant(F, I, P, B, S, k, X, XO)
        if code != OK:
            return code, joint, value, k + 1
    return code, joint, value, steps + 1


@kernel
def run_loop(ints, floats, q0, dq0, z0, R, record, out, work, buf):  # type: ignore[no-untyped-def]
    """One loop: record[r, k, :] for the series of `layout.RECORDED` (unless `record` has no
    instants) and out[m, j] for the metrics of `layout.METRICS`.

    `work` (H_NWS floats) and `buf` (`buffer_size` floats) are owned by the caller for the
    whole call, which is what lets the loop `borrow` them. Returns (count, code, joint,
    value): the recorded instants and, when the run diverged, which variable failed, at
    which joint, with what value. When not recording, a diverged run is run a second time
    with the plateau windows of its truncated reference, so the metrics are those of the
    partial result. When recording, the steady-state error is summed after the loop from
    the record, in the same order as the loop.
    """
    I, F, W = borrow(ints), borrow(floats), borrow(work)
    R = borrow(R)
    if STACK and F.shape[0] <= LOCAL_SPEC and I.shape[0] <= LOCAL_SPEC:
        # The spec's numbers in this frame as well: read next to the frame's own stores,
        # at a fixed distance from them, instead of at an address that partial (4 kB)
        # aliasing with those stores can make 1.5x slower to load from.
        FL, IL = local_array(1, LOCAL_SPEC)[0], local_ints(1, LOCAL_SPEC)[0]
        for j in range(F.shape[0]):
            FL[j] = F[j]
        for j in range(I.shape[0]):
            IL[j] = I[j]
        F, I = FL[0 : F.shape[0]], IL[0 : I.shape[0]]
    P = slot_views(F, I, W)
    n = N
    nz = I[H_NZ]
    steps = I[H_STEPS]
    if STACK:
        # The hot arrays in this frame (`ndob.engine.jit.local_array`): they cannot alias
        # the inputs, so their values stay in registers. The stages' state, whose size
        # their numbers set, stays in `buf`.
        V, SL, SO = local_array(N_V, N), local_array(SAMPLE_ROWS, N), local_array(SAMPLE_ROWS, N)
        ML, MO = local_array3(2, N, N), local_array3(2, N, N)
        M, M2, REF = local_array(N, N), local_array(N, N), local_array(3, N)
        XDOT, X, TMP = local_array(1, NX)[0], local_array(1, NX)[0], local_array(1, NX)[0]
        K, XO, wbuf = local_array(4, NX), local_array(1, NXO)[0], local_array(1, 6)[0]
        XS = borrow(buf)[0 : I[H_NXS]]
    else:
        parts = _carve(borrow(buf), n, nz, I[H_NXO], I[H_NXS])
        V, SL, SO, ML, MO, M, M2, REF, XDOT, X, K, TMP, XO, XS, wbuf, _ = parts
    if SHARED_MODEL:
        SO, MO = SL, ML
    B = (V, SL, ML, SO, MO, M, M2, XDOT, wbuf)
    S = (K, TMP)
    recording = record.shape[1] > 0
    # Σ Δq², max |Δq|, Σ of window means, Σ Δτ², Σ τ² (zeroed below, at each attempt)
    if STACK:
        sums, window_sum, cursor = (
            local_array(N_METRICS, N),
            local_array(1, N)[0],
            local_ints(1, N)[0],
        )
    else:
        sums, window_sum, cursor = (
            np.zeros((N_METRICS, n)),
            np.zeros(n),
            np.zeros(n, dtype=np.int64),
        )
    recorded, code, joint, value = steps + 1, OK, 0, 0.0
    for attempt in range(2):
        # A recorded run finds its windows afterwards, from the record (see below).
        zero = recorded - recorded  # an int64 0: one signature for both calls
        starts, ends, counts = _windows(F, I, P, zero if recording else recorded, record, zero, REF)
        for j in range(buf.shape[0]):
            buf[j] = 0.0
        if STACK:
            for flat in (V, SL, SO, M, M2, REF, K):
                for r in range(flat.shape[0]):
                    for c in range(flat.shape[1]):
                        flat[r, c] = 0.0
            for j in range(N):
                for c in range(N):
                    ML[0, j, c], ML[1, j, c], MO[0, j, c], MO[1, j, c] = 0.0, 0.0, 0.0, 0.0
            for j in range(NX):
                XDOT[j], X[j], TMP[j] = 0.0, 0.0, 0.0
            for j in range(NXO):
                XO[j] = 0.0
            for j in range(6):
                wbuf[j] = 0.0
        for j in range(W.shape[0]):
            W[j] = 0.0
        for j in range(n):
            X[j] = q0[j]
            X[n + j] = dq0[j]
        for j in range(nz):
            X[2 * n + j] = z0[j]
        for j in range(n):
            for mm in range(N_METRICS):
                sums[mm, j] = 0.0
            window_sum[j] = 0.0
            cursor[j] = 0
        code, joint, value, recorded = _steps(
            F, I, P, B, S, R, X, XO, XS, REF, record, sums, window_sum, cursor, starts, ends,
            counts,
        )  # fmt: skip
        if code == OK or recording or attempt == 1:
            break
    if recording:
        # The steady-state sums the loop above would have made with the windows of all
        # N + 1 instants: the same |Δq| in the same order, from the record. A diverged run
        # evaluates the reference for the windows past its record, which are not summed.
        starts, ends, counts = _windows(F, I, P, steps + 1, record, recorded, REF)
        for j in range(n):
            for i in range(counts[j]):
                if ends[j, i] > recorded:
                    break
                window = 0.0
                for k in range(starts[j, i], ends[j, i]):
                    window += abs(record[2, k, j] - record[0, k, j])
                sums[2, j] += window / (ends[j, i] - starts[j, i])
    for j in range(n):
        out[0, j] = math.sqrt(sums[0, j] / recorded)
        out[1, j] = sums[1, j]
        out[2, j] = sums[2, j] / counts[j] if counts[j] > 0 else np.nan
        out[3, j] = math.sqrt(sums[3, j] / recorded)
        out[4, j] = math.sqrt(sums[4, j] / recorded)
    return recorded, code, joint, value


@parallel_kernel
def run_many(ints, floats, q0, dq0, z0, R, record, metrics, status, values):  # type: ignore[no-untyped-def]
    """Samples s in parallel: metrics[s] (N_METRICS × n), status[s] = (count, code, joint).

    `record` is an empty (7, 0, n) array: a batch records nothing.
    """
    for s in prange(ints.shape[0]):
        I = ints[s]
        work = np.zeros(max(1, I[H_NWS]))
        buf = np.zeros(buffer_size(I[H_N], I[H_NZ], I[H_NXO], I[H_NXS]))
        count, code, joint, value = run_loop(
            I, floats[s], q0[s], dq0[s], z0[s], R[s], record, metrics[s], work, buf
        )
        status[s, 0] = count
        status[s, 1] = code
        status[s, 2] = joint
        values[s] = value
        work[0] = buf[0]  # keep both alive past run_loop, which borrowed them
