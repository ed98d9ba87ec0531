"""Kernels of the disturbance terms (classes and equations in the sibling modules).

Every term adds its contribution to `out` (joint torques) or writes a wrench `w` (6), in
the operation order of its docstring, so a sum of terms is the same bits on every path.
"""

from __future__ import annotations

import math

from ndob.engine.jit import kernel
from ndob.engine.linalg import sign

TWO_PI = 2.0 * math.pi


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
        stribeck_factor = math.exp(-(v * v) * f[1 + 3 * n + j])
        level = f[1 + j] * (1.0 - stribeck_factor) + f[1 + n + j] * stribeck_factor
        out[j] += -(sgn * level + f[1 + 2 * n + j] * v)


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
