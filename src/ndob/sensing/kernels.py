"""Kernels of the sensing and command stages (classes in `ndob.sensing`)."""

from __future__ import annotations

import math

import numpy as np

from ndob.engine.jit import kernel


@kernel
def gaussian_noise(f, i, ws, k, t, dt, x, rnd, q, dq):  # type: ignore[no-untyped-def]
    """q ← q + σ_q ξ, q̇ ← q̇ + σ_q̇ ζ; f = (σ_q (n), σ_q̇ (n)), rnd = (ξ (n), ζ (n))."""
    n = q.shape[0]
    for j in range(n):
        q[j] = q[j] + f[j] * rnd[j]
        dq[j] = dq[j] + f[n + j] * rnd[n + j]


@kernel
def torque_limit(f, i, ws, k, t, dt, x, rnd, tau):  # type: ignore[no-untyped-def]
    """τ ← clip(τ, −τ_max, τ_max) per joint; f = τ_max (n)."""
    for j in range(tau.shape[0]):
        lim = f[j]
        if tau[j] < -lim:
            tau[j] = -lim
        elif tau[j] > lim:
            tau[j] = lim


# --- shared pieces ---------------------------------------------------------------------------


@kernel
def low_pass_pole(cutoff, dt):  # type: ignore[no-untyped-def]
    """a = exp(−2π f_c T): the pole of the exact discretisation of ẏ = 2π f_c (u − y)."""
    return math.exp(-2.0 * math.pi * cutoff * dt)


@kernel
def first_order(a, previous, value):  # type: ignore[no-untyped-def]
    """y_k = a y_{k−1} + (1 − a) u_k: a first-order low-pass (an EMA) with pole a."""
    return a * previous + (1.0 - a) * value


# --- sensing ---------------------------------------------------------------------------------


@kernel
def encoder_quantise(f, i, ws, k, t, dt, x, rnd, q, dq):  # type: ignore[no-untyped-def]
    """q ← ⌊q / r + ½⌋ r per joint (r = f[j] in rad or m; r = 0 leaves the joint exact).
    The floor stays a float (`np.floor`): a non-finite q stays non-finite, for the loop's
    divergence check."""
    for j in range(q.shape[0]):
        r = f[j]
        if r > 0.0:
            q[j] = np.floor(q[j] / r + 0.5) * r


@kernel
def backward_difference(f, i, ws, k, t, dt, x, q, dq):  # type: ignore[no-untyped-def]
    """q̇ ← (q_k − q_{k−1}) / T; x = q_{k−1} (n). At k = 0, q_{−1} = q_0 (q̇ = 0)."""
    for j in range(q.shape[0]):
        if k == 0:
            x[j] = q[j]
        dq[j] = (q[j] - x[j]) / dt
        x[j] = q[j]


@kernel
def low_pass_velocity(f, i, ws, k, t, dt, x, q, dq):  # type: ignore[no-untyped-def]
    """q̇ ← y_k = a y_{k−1} + (1 − a)(q_k − q_{k−1}) / T, a = e^{−2π f_c T}; f[0] = f_c;
    x = (q_{k−1} (n), y_{k−1} (n)); at k = 0, q_{−1} = q_0 and y_{−1} = 0. The pole is
    that of this instant's T, so a log's uneven Δt keeps the filter's cut-off."""
    n = q.shape[0]
    a = low_pass_pole(f[0], dt)
    for j in range(n):
        if k == 0:
            x[j] = q[j]
            x[n + j] = 0.0
        u = (q[j] - x[j]) / dt
        x[n + j] = first_order(a, x[n + j], u)
        x[j] = q[j]
        dq[j] = x[n + j]


@kernel
def savitzky_golay(f, i, ws, k, t, dt, x, q, dq):  # type: ignore[no-untyped-def]
    """q̇ ← (1/T) Σ_m w_m q_{k−m}, m = 0..N−1 (N = i[1], w = f[3 : 3 + N], newest first):
    the slope at the newest sample of the least-squares polynomial through the last N,
    which assumes them evenly spaced at T (a replay refuses it on uneven Δt).
    x = the last N positions, newest first (N n, shifted by one each instant); before N
    samples exist, q_{−m} = q_0."""
    n = q.shape[0]
    size = i[1]
    for j in range(n):
        if k == 0:
            for m in range(size):
                x[m * n + j] = q[j]
        for m in range(size - 1, 0, -1):
            x[m * n + j] = x[(m - 1) * n + j]
        x[j] = q[j]
        acc = 0.0
        for m in range(size):
            acc += f[3 + m] * x[m * n + j]
        dq[j] = acc / dt


@kernel
def alpha_beta_step(alpha, beta, k, dt, x, q, dq):  # type: ignore[no-untyped-def]
    """α-β tracker: p = x̂ + T v̂, r = q − p, x̂ ← p + α r, v̂ ← v̂ + (β / T) r; q̇ ← v̂.
    x = (x̂ (n), v̂ (n)); at k = 0, x̂ = q_0 and v̂ = 0."""
    n = q.shape[0]
    for j in range(n):
        if k == 0:
            x[j] = q[j]
            x[n + j] = 0.0
        p = x[j] + dt * x[n + j]
        r = q[j] - p
        x[j] = p + alpha * r
        x[n + j] = x[n + j] + (beta / dt) * r
        dq[j] = x[n + j]


@kernel
def alpha_beta(f, i, ws, k, t, dt, x, q, dq):  # type: ignore[no-untyped-def]
    """The α-β tracker with f[1] = α, f[2] = β (`alpha_beta_step`)."""
    alpha_beta_step(f[1], f[2], k, dt, x, q, dq)


@kernel
def kalata_gains(sigma_a, sigma_q, dt):  # type: ignore[no-untyped-def]
    """(α, β) of the steady-state Kalman filter of a constant-velocity track with piecewise-
    constant white acceleration σ_a and position noise σ_q at period T, from the tracking
    index Λ = σ_a T² / σ_q (Kalata 1984):
    α = −(Λ² + 8Λ − (Λ + 4) √(Λ² + 8Λ)) / 8,  β = (Λ² + 4Λ − Λ √(Λ² + 8Λ)) / 4.

    Evaluated as α = 2r / (Λ + 4 + r), β = 4Λ / (Λ + 4 + r), r = √Λ √(Λ + 8): the same
    numbers (with r² = Λ² + 8Λ, (Λ + 4) − r = 16 / (Λ + 4 + r)), but Kalata's form
    subtracts terms of size Λ² to leave α ≈ 1, β ≈ 2 and loses every digit past Λ ≈ 10⁸
    (and overflows past 10¹⁵⁴); this one has no cancellation and no Λ²."""
    index = sigma_a * dt * dt / sigma_q
    root = math.sqrt(index) * math.sqrt(index + 8.0)
    total = index + 4.0 + root
    return 2.0 * root / total, 4.0 * index / total


@kernel
def kalman_tracker(f, i, ws, k, t, dt, x, q, dq):  # type: ignore[no-untyped-def]
    """The α-β tracker with the steady-state Kalman gains (`kalata_gains`) of σ_a = f[3]
    (the standard deviation of the acceleration, held over each period) and σ_q = f[4] (of
    the position measurement), at this instant's T (a log's Δt may vary)."""
    alpha, beta = kalata_gains(f[3], f[4], dt)
    alpha_beta_step(alpha, beta, k, dt, x, q, dq)


@kernel
def velocity_estimate(f, i, ws, k, t, dt, x, rnd, q, dq):  # type: ignore[no-untyped-def]
    """q̇ ← an estimate from the positions: i[0] = 0 backward difference, 1 low-pass,
    2 Savitzky–Golay, 3 α-β, 4 the Kalman tracker (the kernels above)."""
    method = i[0]
    if method == 0:
        backward_difference(f, i, ws, k, t, dt, x, q, dq)
    elif method == 1:
        low_pass_velocity(f, i, ws, k, t, dt, x, q, dq)
    elif method == 2:
        savitzky_golay(f, i, ws, k, t, dt, x, q, dq)
    elif method == 3:
        alpha_beta(f, i, ws, k, t, dt, x, q, dq)
    else:
        kalman_tracker(f, i, ws, k, t, dt, x, q, dq)


@kernel
def delay_slots(k, delay, x, at):  # type: ignore[no-untyped-def]
    """(write, read) slots of a ring of delay + 1 samples at instant k: sample k goes to
    slot k mod (delay + 1), kept as a float in x[at]; the read slot holds sample k − delay
    (slot 0, the first sample, before it exists)."""
    w = 0
    if k > 0:
        w = int(x[at]) + 1
        if w > delay:
            w = 0
    x[at] = w
    r = 0
    if k >= delay:
        r = w + 1
        if r > delay:
            r = 0
    return w, r


@kernel
def sensor_delay(f, i, ws, k, t, dt, x, rnd, q, dq):  # type: ignore[no-untyped-def]
    """(q, q̇)_k ← (q, q̇)_{k−d}, d = i[0]; before k = d, the first sample. x: d + 1 slots of
    (q, q̇) (2n each), then the slot last written."""
    n = q.shape[0]
    d = i[0]
    w, r = delay_slots(k, d, x, (d + 1) * 2 * n)
    w, r = w * 2 * n, r * 2 * n
    for j in range(n):
        x[w + j] = q[j]
        x[w + n + j] = dq[j]
    for j in range(n):
        q[j] = x[r + j]
        dq[j] = x[r + n + j]


@kernel
def packet_lost(f, k, rnd):  # type: ignore[no-untyped-def]
    """Whether the packet of instant k is lost: ξ_k < Φ⁻¹(p) (f[0]), never at k = 0."""
    return k > 0 and rnd[0] < f[0]


@kernel
def sensor_loss(f, i, ws, k, t, dt, x, rnd, q, dq):  # type: ignore[no-untyped-def]
    """A lost sample (`packet_lost`) holds the previous measurement: x = (q, q̇) last given."""
    n = q.shape[0]
    if packet_lost(f, k, rnd):
        for j in range(n):
            q[j] = x[j]
            dq[j] = x[n + j]
    else:
        for j in range(n):
            x[j] = q[j]
            x[n + j] = dq[j]


# --- actuation -------------------------------------------------------------------------------


@kernel
def command_low_pass(f, i, ws, k, t, dt, x, rnd, tau):  # type: ignore[no-untyped-def]
    """τ ← y_k = a y_{k−1} + (1 − a) τ_k; a = e^{−2π f_c T} (i[0] = 0, exact pole) or
    1 / (1 + 2π f_c T) = 1 − 2π f_c T / (1 + 2π f_c T) (i[0] = 1, backward Euler:
    libfranka's `lowpassFilter`; this form stays 0, not NaN, when 2π f_c T overflows);
    f[0] = f_c; x = (y_{k−1} (n), a); y_{−1} = τ_0 (starts at rest at the first command)."""
    n = tau.shape[0]
    if k == 0:
        if i[0] == 0:
            x[n] = low_pass_pole(f[0], dt)
        else:
            x[n] = 1.0 / (1.0 + 2.0 * math.pi * f[0] * dt)
    a = x[n]
    for j in range(n):
        if k == 0:
            x[j] = tau[j]
        else:
            x[j] = first_order(a, x[j], tau[j])
        tau[j] = x[j]


@kernel
def torque_rate_limit(f, i, ws, k, t, dt, x, rnd, tau):  # type: ignore[no-untyped-def]
    """τ_k ← τ_{k−1} + clip(τ_k − τ_{k−1}, −R T, R T) per joint (R = f[j], N·m/s); x = τ_{k−1}
    (n), τ_{−1} = τ_0 (libfranka's `limitRate` against the last command)."""
    for j in range(tau.shape[0]):
        if k == 0:
            x[j] = tau[j]
        step = f[j] * dt
        change = tau[j] - x[j]
        if change > step:
            change = step
        elif change < -step:
            change = -step
        x[j] = x[j] + change
        tau[j] = x[j]


@kernel
def command_delay(f, i, ws, k, t, dt, x, rnd, tau):  # type: ignore[no-untyped-def]
    """τ_k ← τ_{k−d}, d = i[0]; before k = d, the first command. x: d + 1 slots of n, then
    the slot last written."""
    n = tau.shape[0]
    d = i[0]
    w, r = delay_slots(k, d, x, (d + 1) * n)
    w, r = w * n, r * n
    for j in range(n):
        x[w + j] = tau[j]
    for j in range(n):
        tau[j] = x[r + j]


@kernel
def command_loss(f, i, ws, k, t, dt, x, rnd, tau):  # type: ignore[no-untyped-def]
    """A lost command (`packet_lost`) holds the previous command: x = τ last given (n)."""
    if packet_lost(f, k, rnd):
        for j in range(tau.shape[0]):
            tau[j] = x[j]
    else:
        for j in range(tau.shape[0]):
            x[j] = tau[j]
