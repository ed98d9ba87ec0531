"""Kernels of the disturbance terms (classes and equations in the sibling modules).

Every term adds its contribution to `out` (joint torques) or writes a wrench `w` (6), in
the operation order of its docstring, so a sum of terms is the same bits on every path.
"""

from __future__ import annotations

import math

from ndob.engine import linalg
from ndob.engine.jit import kernel, large_kernel
from ndob.engine.linalg import sign

TWO_PI = 2.0 * math.pi


@kernel
def stribeck_level(coulomb, static, inverse_velocity_squared, v):  # type: ignore[no-untyped-def]
    """The Stribeck curve's level F_c (1 − e) + F_s e, e = exp(−v² / v_s²) (eq. 18; the
    g(v) = F_c + (F_s − F_c) e of the LuGre model)."""
    stribeck_factor = math.exp(-(v * v) * inverse_velocity_squared)
    return coulomb * (1.0 - stribeck_factor) + static * stribeck_factor


@kernel
def stribeck(f, i, ws, t, q, dq, z, out):  # type: ignore[no-untyped-def]
    """out −= sgn(v) (F_c (1 − e) + F_s e) + F_v v, e = exp(−v² / v_s²) (eq. 18).

    f = (ε, F_c (n), F_s (n), F_v (n), 1/v_s² (n)); i = (1 for tanh(v/ε) instead of sgn).
    """
    n = dq.shape[0]
    eps = f[0]
    for j in range(n):
        v = dq[j]
        sgn = math.tanh(v / eps) if i[0] == 1 else sign(v)
        level = stribeck_level(f[1 + j], f[1 + n + j], f[1 + 3 * n + j], v)
        out[j] += -(sgn * level + f[1 + 2 * n + j] * v)


@kernel
def sigmoid_friction(f, i, ws, t, q, dq, z, out):  # type: ignore[no-untyped-def]
    """out −= φ₁ / (1 + e^{−φ₂ (v + φ₃)}) − φ₁ / (1 + e^{−φ₂ φ₃}) + F_v v, v = q̇_j.

    f = (φ₁, φ₂, φ₃, F_v), n each (`ndob.disturbances.sigmoid`). For a large −φ₂ (v + φ₃)
    the exponential overflows to inf and its term to 0, the limit.
    """
    n = dq.shape[0]
    for j in range(n):
        v = dq[j]
        amplitude, steepness, shift = f[j], f[n + j], f[2 * n + j]
        moving = amplitude / (1.0 + math.exp(-steepness * (v + shift)))
        rest = amplitude / (1.0 + math.exp(-steepness * shift))
        out[j] += -((moving - rest) + f[3 * n + j] * v)


@kernel
def constant(f, i, ws, t, q, dq, z, out):  # type: ignore[no-untyped-def]
    """out += value; f = value (n)."""
    for j in range(dq.shape[0]):
        out[j] += f[j]


@kernel
def step(f, i, ws, t, q, dq, z, out):  # type: ignore[no-untyped-def]
    """out += before for t < time, after for t ≥ time; f = (time, before (n), after (n))."""
    n = dq.shape[0]
    base = 1 + n if t >= f[0] else 1
    for j in range(n):
        out[j] += f[base + j]


@kernel
def ramp(f, i, ws, t, q, dq, z, out):  # type: ignore[no-untyped-def]
    """out += slope (min(t, stop) − start) for t ≥ start; f = (start, stop, slope (n))."""
    n = dq.shape[0]
    if t < f[0]:
        return
    span = (t if t < f[1] else f[1]) - f[0]
    for j in range(n):
        out[j] += f[2 + j] * span


@kernel
def sinusoid(f, i, ws, t, q, dq, z, out):  # type: ignore[no-untyped-def]
    """out += offset + amplitude sin(2π frequency t + phase); f = (a, ν, φ, offset) (n each)."""
    n = dq.shape[0]
    for j in range(n):
        arg = TWO_PI * f[n + j] * t + f[2 * n + j]
        out[j] += f[3 * n + j] + f[j] * math.sin(arg)


@kernel
def wrench_schedule(f, i, ws, t, q, dq, z, w):  # type: ignore[no-untyped-def]
    """w ← wrenches[k] for times[k] ≤ t < times[k+1]; f = (times (m), wrenches (m × 6)),
    i = (frame slot, m)."""
    m = i[1]
    k = 0
    while k < m and f[k] <= t:
        k += 1
    row = m + 6 * max(k - 1, 0)
    for r in range(6):
        w[r] = f[row + r]


@kernel
def stribeck_residual(f, i, ws, t, q, dq, z, out):  # type: ignore[no-untyped-def]
    """out += (F_s − F_c)(1 − e) sgn(v): what MuJoCo's damping and frictionloss(F_s) miss of
    eq. (18) while sliding (`ndob.simulation.mujoco_plant`); f, i as `stribeck`."""
    n = dq.shape[0]
    eps = f[0]
    for j in range(n):
        v = dq[j]
        sgn = math.tanh(v / eps) if i[0] == 1 else sign(v)
        e = math.exp(-(v * v) * f[1 + 3 * n + j])
        out[j] += (f[1 + n + j] - f[1 + j]) * (1.0 - e) * sgn


# --- friction with memory: LuGre and Dahl (docs/friction.md) ---------------------------------
#
# Both share one layout: f = (σ₀, σ₁, σ₂, F_c, F_s, 1/v_s²), n entries each, z = the bristle
# deflection of every joint (n). Dahl is the LuGre model with σ₁ = 0, F_s = F_c and 1/v_s² = 0.


@kernel
def bristle_rate(sigma0, g, v, z):  # type: ignore[no-untyped-def]
    """ż = v − σ₀ |v| z / g(v): the bristle equation of the LuGre (and Dahl) model."""
    return v - sigma0 * abs(v) * z / g


@kernel
def bristle_advance(sigma0, g, v, z, h):  # type: ignore[no-untyped-def]
    """z after a time h at the frozen velocity v, exactly: with x = σ₀ |v| h / g,

        z e^{−x} + v h (1 − e^{−x}) / x   (= z_ss + (z − z_ss) e^{−x}, z_ss = g sgn(v) / σ₀),

    and z + v h at x = 0 (v = 0 or σ₀ = 0). Unconditionally stable: |z − z_ss| never grows.
    """
    x = sigma0 * abs(v) * h / g
    if x == 0.0:
        return z + v * h
    return z * math.exp(-x) + v * h * (-math.expm1(-x) / x)


@kernel
def lugre(f, i, ws, t, q, dq, z, out):  # type: ignore[no-untyped-def]
    """out −= σ₀ z + σ₁ ż + σ₂ v per joint, ż from `bristle_rate` at (v, z) and
    g(v) = `stribeck_level`(F_c, F_s, 1/v_s², v) (Canudas de Wit et al. 1995)."""
    n = dq.shape[0]
    for j in range(n):
        v = dq[j]
        g = stribeck_level(f[3 * n + j], f[4 * n + j], f[5 * n + j], v)
        rate = bristle_rate(f[j], g, v, z[j])
        out[j] += -(f[j] * z[j] + f[n + j] * rate + f[2 * n + j] * v)


@kernel
def lugre_derivative(f, i, ws, t, q, dq, z, dz):  # type: ignore[no-untyped-def]
    """dz ← ż of `bristle_rate` (the ODE; the RK4 loop advances z with `lugre_step`)."""
    n = dq.shape[0]
    for j in range(n):
        v = dq[j]
        g = stribeck_level(f[3 * n + j], f[4 * n + j], f[5 * n + j], v)
        dz[j] = bristle_rate(f[j], g, v, z[j])


@kernel
def lugre_step(f, i, ws, t, h, q, dq, z):  # type: ignore[no-untyped-def]
    """z ← `bristle_advance` over h at the frozen velocity q̇, every joint."""
    n = dq.shape[0]
    for j in range(n):
        v = dq[j]
        g = stribeck_level(f[3 * n + j], f[4 * n + j], f[5 * n + j], v)
        z[j] = bristle_advance(f[j], g, v, z[j], h)


# --- Karnopp's stick-slip for eq. (18) --------------------------------------------------------


@large_kernel
def karnopp_hold(f, i, ws, t, q, dq, z, M, net, out, accel):  # type: ignore[no-untyped-def]
    """Karnopp's stick: the joints with |q̇_j| < window (and F_s,j > 0) are held.

    f = `stribeck`'s floats, then (window, 1/T) (1/T = 0: Karnopp's q̈ = 0; > 0: a held
    joint's q̈ = −q̇ / T); ws: 5n + n² floats. `net` (n) is τ + τ_d − C q̇ − G with this
    term's eq. (18) torque (what `stribeck` added) in τ_d; M the plant's mass matrix (read
    only). For the set S of held joints the holding torques are those that give q̈_S = a_S
    (a_s = −q̇_s / T): with the rows and columns of S of M replaced by the identity, the
    right-hand side r (this term's torque removed at S) with r_F − M_FS a_S on the others
    and a_S on S, x = A⁻¹ r is the acceleration and joint s needs Σ_c M[s, c] x_c − r_s.
    While some joint needs more than F_s, the one that exceeds it most (relative to F_s)
    slips, with the torque F_s sgn(need), and the rest are solved again. At the end, for
    every joint in the window, out and net += (its torque − its eq. (18) torque), and
    accel[j] ← a_j for the joints held (the plant gives them exactly that q̈). One joint
    with T = 0: the torque is −(net without friction) clipped to ±F_s, Karnopp's (1985).
    """
    n = dq.shape[0]
    window = f[1 + 4 * n]
    rate = f[2 + 4 * n]
    own = ws[0:n]
    base = ws[n : 2 * n]
    x = ws[2 * n : 3 * n]
    flag = ws[3 * n : 4 * n]  # 0: sliding, 1: held, 2: slipping in the window
    force = ws[4 * n : 5 * n]
    A = ws[5 * n : 5 * n + n * n].reshape((n, n))
    for j in range(n):
        own[j] = 0.0
    stribeck(f, i, ws, t, q, dq, z, own)
    count = 0
    for j in range(n):
        force[j] = 0.0
        if abs(dq[j]) < window and f[1 + n + j] > 0.0:
            flag[j] = 1.0
            base[j] = net[j] - own[j]
            count += 1
        else:
            flag[j] = 0.0
            base[j] = net[j]
    if count == 0:
        return
    for _ in range(count + 1):
        for r in range(n):
            if flag[r] == 1.0:
                x[r] = -rate * dq[r]
            else:
                x[r] = base[r]
                for c in range(n):
                    if flag[c] == 1.0:
                        x[r] -= M[r, c] * (-rate * dq[c])
            for c in range(n):
                if flag[r] == 1.0 or flag[c] == 1.0:
                    A[r, c] = 1.0 if r == c else 0.0
                else:
                    A[r, c] = M[r, c]
        linalg.solve(A, x)
        worst = -1
        excess = 1.0
        for s in range(n):
            if flag[s] == 1.0:
                acc = 0.0
                for c in range(n):
                    acc += M[s, c] * x[c]
                force[s] = acc - base[s]
                ratio = abs(force[s]) / f[1 + n + s]
                if ratio > excess:
                    excess = ratio
                    worst = s
        if worst < 0:
            break
        flag[worst] = 2.0
        force[worst] = f[1 + n + worst] * sign(force[worst])
        base[worst] += force[worst]
    for j in range(n):
        if flag[j] != 0.0:
            change = force[j] - own[j]
            out[j] += change
            net[j] += change
            if flag[j] == 1.0:
                accel[j] = -rate * dq[j]
