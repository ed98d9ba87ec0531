"""Kernels of the closed-form planar arm (equations in `ndob.models.planar`).

`f` = (in-plane gravity flag, g, I (n), l (n), μ (n), W (n², row-major)); `ws` holds one
n × n scratch matrix for `bias_forces`. With θ = T q (cumulative sums) the products
Tᵀ A T are double suffix sums, (Tᵀ A T)_ij = Σ_{a≥i} Σ_{b≥j} A_ab, done in place.
"""

from __future__ import annotations

import math

from ndob.engine import linalg
from ndob.engine.jit import kernel


@kernel
def _suffix_sums(A):  # type: ignore[no-untyped-def]
    """In place: A ← Tᵀ A T (suffix sums along rows, then along columns)."""
    n = A.shape[0]
    for i in range(n):
        for j in range(n - 2, -1, -1):
            A[i, j] += A[i, j + 1]
    for i in range(n - 2, -1, -1):
        for j in range(n):
            A[i, j] += A[i + 1, j]


@kernel
def mass_matrix(f, i, ws, q, M):  # type: ignore[no-untyped-def]
    """M = Tᵀ (W ∘ cos Δθ + diag I) T."""
    n = q.shape[0]
    wf = 2 + 3 * n
    th_a = 0.0
    for a in range(n):
        th_a += q[a]
        th_b = 0.0
        for b in range(n):
            th_b += q[b]
            M[a, b] = f[wf + a * n + b] * math.cos(th_a - th_b)
        M[a, a] += f[2 + a]
    _suffix_sums(M)


@kernel
def coriolis_matrix(f, i, ws, q, dq, C):  # type: ignore[no-untyped-def]
    """C = Tᵀ (W ∘ sin Δθ) diag(θ̇) T."""
    n = q.shape[0]
    wf = 2 + 3 * n
    th_a = 0.0
    for a in range(n):
        th_a += q[a]
        th_b = 0.0
        dth_b = 0.0
        for b in range(n):
            th_b += q[b]
            dth_b += dq[b]
            C[a, b] = f[wf + a * n + b] * math.sin(th_a - th_b) * dth_b
    _suffix_sums(C)


@kernel
def gravity(f, i, ws, q, out):  # type: ignore[no-untyped-def]
    """G = g Tᵀ (μ ∘ cos θ) in a vertical plane, 0 in a horizontal one."""
    n = q.shape[0]
    if f[0] == 0.0:
        for a in range(n):
            out[a] = 0.0
        return
    mu = 2 + 2 * n
    th = 0.0
    for a in range(n):
        th += q[a]
        out[a] = f[mu + a] * math.cos(th)
    for a in range(n - 2, -1, -1):
        out[a] += out[a + 1]
    g = f[1]
    for a in range(n):
        out[a] = g * out[a]


@kernel
def bias_forces(f, i, ws, q, dq, out):  # type: ignore[no-untyped-def]
    """C q̇ + G, with C in the workspace."""
    n = q.shape[0]
    C = ws[: n * n].reshape((n, n))
    coriolis_matrix(f, i, ws, q, dq, C)
    gravity(f, i, ws, q, out)
    for r in range(n):
        acc = 0.0
        for c in range(n):
            acc += C[r, c] * dq[c]
        out[r] = acc + out[r]


@kernel
def mass_and_bias(f, i, ws, q, dq, M, out):  # type: ignore[no-untyped-def]
    bias_forces(f, i, ws, q, dq, out)
    mass_matrix(f, i, ws, q, M)


@kernel
def solve_mass(f, i, ws, A, b):  # type: ignore[no-untyped-def]
    linalg.solve(A, b)


@kernel
def frame_jacobian(f, i, ws, q, slot, J):  # type: ignore[no-untyped-def]
    """Tip: ∂p/∂q_k = Σ_{a≥k} l_a (−sin θ_a, cos θ_a); the ω_z row is ones."""
    n = q.shape[0]
    for r in range(6):
        for c in range(n):
            J[r, c] = 0.0
    th = 0.0
    for a in range(n):
        th += q[a]
        J[0, a] = f[2 + n + a] * math.sin(th)
        J[1, a] = f[2 + n + a] * math.cos(th)
        J[5, a] = 1.0
    for a in range(n - 2, -1, -1):
        J[0, a] += J[0, a + 1]
        J[1, a] += J[1, a + 1]
    for a in range(n):
        J[0, a] = -J[0, a]


@kernel
def frame_placement(f, i, ws, q, slot, T):  # type: ignore[no-untyped-def]
    """The tip of the last link, rotated by θ_n about z."""
    n = q.shape[0]
    for r in range(4):
        for c in range(4):
            T[r, c] = 1.0 if r == c else 0.0
    th = 0.0
    x = 0.0
    y = 0.0
    for a in range(n):
        th += q[a]
        x += f[2 + n + a] * math.cos(th)
        y += f[2 + n + a] * math.sin(th)
    c, s = math.cos(th), math.sin(th)
    T[0, 0] = c
    T[0, 1] = -s
    T[1, 0] = s
    T[1, 1] = c
    T[0, 3] = x
    T[1, 3] = y


@kernel
def add_frame_wrench(f, i, ws, q, slot, w, out):  # type: ignore[no-untyped-def]
    """out += Jᵀ w; without an in-plane force only the ω_z row of ones matters."""
    n = q.shape[0]
    if w[0] != 0.0 or w[1] != 0.0:
        J = ws[: 6 * n].reshape((6, n))
        frame_jacobian(f, i, ws, q, slot, J)
        for c in range(n):
            acc = 0.0
            for r in range(6):
                acc += J[r, c] * w[r]
            out[c] += acc
        return
    for c in range(n):
        out[c] += w[5]


@kernel
def forward_dynamics(f, i, ws, q, dq, force, acc, bias):  # type: ignore[no-untyped-def]
    """acc ← M⁻¹ (force − C q̇ − G), bias ← C q̇ + G (M in the workspace after n²)."""
    n = q.shape[0]
    M = ws[n * n : 2 * n * n].reshape((n, n))
    mass_and_bias(f, i, ws, q, dq, M, bias)
    for j in range(n):
        acc[j] = force[j] - bias[j]
    linalg.solve(M, acc)


@kernel
def momentum_terms(f, i, ws, q, dq, p, ctdq, g):  # type: ignore[no-untyped-def]
    """p ← M q̇, ctdq ← Cᵀ q̇ and g ← G from this model's own kernels (ws: n²)."""
    n = q.shape[0]
    A = ws[: n * n].reshape((n, n))
    mass_matrix(f, i, ws, q, A)
    linalg.matvec(A, dq, p)
    coriolis_matrix(f, i, ws, q, dq, A)
    linalg.matvec_transposed(A, dq, ctdq)
    gravity(f, i, ws, q, g)
