"""Kernels of the observers (classes, equations and sources in the sibling modules).

Each observer has `initial`, `estimate`, `update` and, when it is a continuous-time
observer discretised by forward Euler, `derivative` (`update` then is x ← x + dt ẋ). The
sample rows and model slabs are those of `ndob.contracts`.
"""

from __future__ import annotations

from ndob.contracts import BIAS, CTDQ, DDQ, DQ, DQD, GRAV, MASS, MOM, QD, Q
from ndob.engine import linalg
from ndob.engine.jit import kernel

# ---- no observer: τ̂_d = 0, no state ----


@kernel
def none_initial(f, i, ws, t, dt, s, mats, x):  # type: ignore[no-untyped-def]
    pass


@kernel
def none_estimate(f, i, ws, t, dt, s, mats, x, out):  # type: ignore[no-untyped-def]
    for j in range(out.shape[0]):
        out[j] = 0.0


@kernel
def none_update(f, i, ws, t, dt, s, mats, tau, x):  # type: ignore[no-untyped-def]
    pass


@kernel
def none_derivative(f, i, ws, t, s, mats, tau, x, dx):  # type: ignore[no-untyped-def]
    pass


# ---- the paper's observer, eqs. (11), (13), (14); f = (α, γ, coupling sign, implicit) ----


@kernel
def paper_initial(f, i, ws, t, dt, s, mats, x):  # type: ignore[no-untyped-def]
    """z₀ = −α q̇₀, so that τ̂_d(0) = 0 (NOTES.md §6); no pending implicit correction."""
    n = s.shape[1]
    for j in range(n):
        x[j] = -f[0] * s[DQ, j]
    if f[3] == 1.0:
        for j in range(n, 2 * n + 1):
            x[j] = 0.0


@kernel
def paper_derivative(f, i, ws, t, s, mats, tau, x, dx):  # type: ignore[no-untyped-def]
    """ż = M⁻¹ [α (C q̇ + G − τ − α q̇ − z) ∓ (Δq̇ + γ Δq)] (one solve; ws: n × n)."""
    n = s.shape[1]
    alpha, gamma, sign = f[0], f[1], f[2]
    for j in range(n):
        coupling = (s[DQD, j] - s[DQ, j]) + gamma * (s[QD, j] - s[Q, j])
        inner = s[BIAS, j] - tau[j] - alpha * s[DQ, j] - x[j]
        dx[j] = alpha * inner + sign * coupling
    A = ws[: n * n].reshape((n, n))
    for r in range(n):
        for c in range(n):
            A[r, c] = mats[MASS, r, c]
    linalg.solve(A, dx)


@kernel
def paper_estimate(f, i, ws, t, dt, s, mats, x, out):  # type: ignore[no-untyped-def]
    """τ̂_d = z + α q̇, after the implicit correction when one is pending (see `paper_update`).

    Implicit: (M_k + dt α I) z_k = M_k z_{k−1} + c_{k−1} ∓ dt (Δq̇ + γ Δq)_k − dt α² q̇_k,
    with the carry c = dt α (C q̇ + G − τ) of the previous instant (ws: n × n + n).
    """
    n = s.shape[1]
    alpha, gamma, sign = f[0], f[1], f[2]
    if f[3] == 1.0 and x[2 * n] == 1.0:
        A = ws[: n * n].reshape((n, n))
        rhs = ws[n * n : n * n + n]
        for r in range(n):
            acc = 0.0
            for c in range(n):
                acc += mats[MASS, r, c] * x[c]
                A[r, c] = mats[MASS, r, c]
            A[r, r] += dt * alpha
            coupling = (s[DQD, r] - s[DQ, r]) + gamma * (s[QD, r] - s[Q, r])
            rhs[r] = acc + x[n + r] + dt * sign * coupling - dt * alpha * alpha * s[DQ, r]
        linalg.solve(A, rhs)
        for j in range(n):
            x[j] = rhs[j]
        x[2 * n] = 0.0
    for j in range(n):
        out[j] = x[j] + alpha * s[DQ, j]


@kernel
def paper_update(f, i, ws, t, dt, s, mats, tau, x):  # type: ignore[no-untyped-def]
    """Forward Euler z ← z + dt ż; or (implicit) store the carry for the next `estimate`."""
    n = s.shape[1]
    if f[3] == 1.0:
        alpha = f[0]
        for j in range(n):
            x[n + j] = dt * alpha * (s[BIAS, j] - tau[j])
        x[2 * n] = 1.0
        return
    dz = ws[n * n : n * n + n]
    paper_derivative(f, i, ws, t, s, mats, tau, x, dz)
    for j in range(n):
        x[j] = x[j] + dt * dz[j]


# ---- the acceleration observer, eq. (2); f = L (n²); x = (τ̂ (n), τ_{k−1} (n)) ----


@kernel
def acceleration_initial(f, i, ws, t, dt, s, mats, x):  # type: ignore[no-untyped-def]
    """τ̂₀ = 0 and τ_{−1} = M q̈₀ + C q̇₀ + G₀: the update at k = 0, which has no acceleration
    measured over a period yet, adds nothing."""
    n = s.shape[1]
    for a in range(n):
        acc = 0.0
        for b in range(n):
            acc += mats[MASS, a, b] * s[DDQ, b]
        x[a] = 0.0
        x[n + a] = acc + s[BIAS, a]


@kernel
def acceleration_estimate(f, i, ws, t, dt, s, mats, x, out):  # type: ignore[no-untyped-def]
    for j in range(out.shape[0]):
        out[j] = x[j]


@kernel
def acceleration_rate(f, ws, s, mats, tau, x, dx):  # type: ignore[no-untyped-def]
    """dx[:n] ← L (M q̈ + C q̇ + G − τ − τ̂), τ the torque that caused q̈ (ws: n)."""
    n = s.shape[1]
    r = ws[:n]
    for a in range(n):
        acc = 0.0
        for b in range(n):
            acc += mats[MASS, a, b] * s[DDQ, b]
        r[a] = acc + s[BIAS, a] - tau[a] - x[a]
    for a in range(n):
        acc = 0.0
        for b in range(n):
            acc += f[a * n + b] * r[b]
        dx[a] = acc


@kernel
def acceleration_derivative(f, i, ws, t, s, mats, tau, x, dx):  # type: ignore[no-untyped-def]
    """dτ̂/dt = L (M q̈ + C q̇ + G − τ − τ̂) with the true q̈ and the τ of the same instant
    (the continuous mode); the stored τ_{k−1} does not move."""
    n = s.shape[1]
    acceleration_rate(f, ws, s, mats, tau, x, dx)
    for j in range(n):
        dx[n + j] = 0.0


@kernel
def acceleration_update(f, i, ws, t, dt, s, mats, tau, x):  # type: ignore[no-untyped-def]
    """τ̂ ← τ̂ + dt L (M q̈_k + C q̇ + G − τ_{k−1} − τ̂), then τ_{k−1} ← τ_k (ws: 2n).

    q̈_k = (q̇_k − q̇_{k−1})/T is the mean acceleration over [t_{k−1}, t_k], which the held
    τ_{k−1} caused: paired with τ_k instead, the filter's input would be τ_d + τ_{k−1} − τ_k.
    """
    n = s.shape[1]
    dx = ws[n : 2 * n]
    acceleration_rate(f, ws, s, mats, x[n : 2 * n], x, dx)
    for j in range(n):
        x[j] = x[j] + dt * dx[j]
        x[n + j] = tau[j]


# ---- the generalized momentum, shared by every momentum-based observer ----


@kernel
def generalized_momentum(s, mats, a):  # type: ignore[no-untyped-def]
    """p_a = (M(q) q̇)_a of the sample (its row MOM: the observer needs "momentum")."""
    return s[MOM, a]


@kernel
def momentum_input(s, mats, tau, j):  # type: ignore[no-untyped-def]
    """u_j = (τ + Cᵀ(q, q̇) q̇ − G(q))_j, with ṗ = u + τ_d (Ṁ = C + Cᵀ; rows CTDQ, GRAV)."""
    return tau[j] + s[CTDQ, j] - s[GRAV, j]


# ---- the generalized-momentum observer; f = K_O (n²) ----


@kernel
def momentum_initial(f, i, ws, t, dt, s, mats, x):  # type: ignore[no-untyped-def]
    """x₀ = M(q₀) q̇₀ (so that r(0) = 0)."""
    for a in range(x.shape[0]):
        x[a] = generalized_momentum(s, mats, a)


@kernel
def momentum_estimate(f, i, ws, t, dt, s, mats, x, out):  # type: ignore[no-untyped-def]
    """r = K_O (M q̇ − x) (ws: n)."""
    n = x.shape[0]
    p = ws[:n]
    for a in range(n):
        p[a] = generalized_momentum(s, mats, a) - x[a]
    for a in range(n):
        acc = 0.0
        for b in range(n):
            acc += f[a * n + b] * p[b]
        out[a] = acc


@kernel
def momentum_derivative(f, i, ws, t, s, mats, tau, x, dx):  # type: ignore[no-untyped-def]
    """ẋ = τ + Cᵀ q̇ − G + r (ws: 2n)."""
    n = x.shape[0]
    r = ws[n : 2 * n]
    momentum_estimate(f, i, ws, t, 0.0, s, mats, x, r)
    for j in range(n):
        dx[j] = momentum_input(s, mats, tau, j) + r[j]


@kernel
def momentum_update(f, i, ws, t, dt, s, mats, tau, x):  # type: ignore[no-untyped-def]
    n = x.shape[0]
    dx = ws[2 * n : 3 * n]
    momentum_derivative(f, i, ws, t, s, mats, tau, x, dx)
    for j in range(n):
        x[j] = x[j] + dt * dx[j]
