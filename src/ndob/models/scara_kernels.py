"""Kernels of the closed-form SCARA, eqs. (16)–(17) (conventions in `ndob.models.scara`).

`f` = (p1, p2, p3, p4, p5, a1, a2, g, printed), the last 1.0 for the Coriolis matrix as
printed in (16), 0.0 for the Christoffel one. No workspace. With h = −½ p2 sin q2:

    M = [[p1 + p2 c2, p3 + ½p2 c2, 0, −p5], [p3 + ½p2 c2, p3, 0, −p5], [0, 0, p4, 0],
         [−p5, −p5, 0, p5]]
    C q̇ + G = (−p2 s2 (q̇1 q̇2 + ½ q̇2²), ½ p2 s2 q̇1², −p4 g, 0)
    C (Christoffel) = [[h q̇2, h (q̇1 + q̇2), 0, 0], [−h q̇1, 0, 0, 0], 0, 0]
    J = rows 1–3 of (17), then ω = (0, 0, q̇1 + q̇2 − q̇4)

`solve_mass` is LU with partial pivoting on the 3 × 3 system of rows and columns (0, 1, 3)
and x₂ = b₂ / A₂₂: for a matrix with M's zeros that is exactly `ndob.engine.linalg.solve`
less the operations on exact zeros (row 2 is never a pivot of columns 0 and 1, its
factors are 0), so the two give the same bits up to the sign of a zero, in a third of the
time.
"""

from __future__ import annotations

import math

from ndob.engine.jit import kernel
from ndob.engine.linalg import matvec, matvec_transposed


@kernel
def _mass(f, q):  # type: ignore[no-untyped-def]
    """The distinct entries (m00, m01, p3, p4, p5) of M(q); m01 = m10, the rest 0 or ±p5."""
    p1, p2, p3, p4, p5 = f[0], f[1], f[2], f[3], f[4]
    c2 = math.cos(q[1])
    return p1 + p2 * c2, p3 + 0.5 * p2 * c2, p3, p4, p5


@kernel
def _bias(f, q, dq):  # type: ignore[no-untyped-def]
    """C q̇ + G as four numbers."""
    p2 = f[1]
    s2 = math.sin(q[1])
    dq0, dq1 = dq[0], dq[1]
    return (
        -p2 * s2 * (dq0 * dq1 + 0.5 * dq1 * dq1),
        0.5 * p2 * s2 * (dq0 * dq0),
        -f[3] * f[7],
        0.0,
    )


@kernel
def mass_matrix(f, i, ws, q, M):  # type: ignore[no-untyped-def]
    m00, m01, p3, p4, p5 = _mass(f, q)
    for r in range(4):
        for c in range(4):
            M[r, c] = 0.0
    M[0, 0] = m00
    M[0, 1] = m01
    M[0, 3] = -p5
    M[1, 0] = m01
    M[1, 1] = p3
    M[1, 3] = -p5
    M[2, 2] = p4
    M[3, 0] = -p5
    M[3, 1] = -p5
    M[3, 3] = p5


@kernel
def bias_forces(f, i, ws, q, dq, out):  # type: ignore[no-untyped-def]
    out[0], out[1], out[2], out[3] = _bias(f, q, dq)


@kernel
def forward_dynamics(f, i, ws, q, dq, force, acc, bias):  # type: ignore[no-untyped-def]
    """acc ← M⁻¹(q) (force − C q̇ − G), bias ← C q̇ + G: `mass_and_bias` then `solve_mass`,
    with M kept in registers (the same operations)."""
    m00, m01, p3, p4, p5 = _mass(f, q)
    b0, b1, b2, b3 = _bias(f, q, dq)
    bias[0], bias[1], bias[2], bias[3] = b0, b1, b2, b3
    x0, x1, x3 = _solve3(
        m00, m01, -p5, m01, p3, -p5, -p5, -p5, p5,
        force[0] - b0, force[1] - b1, force[3] - b3,
    )  # fmt: skip
    acc[0] = x0
    acc[1] = x1
    acc[2] = (force[2] - b2) / p4
    acc[3] = x3


@kernel
def mass_and_bias(f, i, ws, q, dq, M, out):  # type: ignore[no-untyped-def]
    mass_matrix(f, i, ws, q, M)
    bias_forces(f, i, ws, q, dq, out)


@kernel
def gravity(f, i, ws, q, out):  # type: ignore[no-untyped-def]
    out[0] = 0.0
    out[1] = 0.0
    out[2] = -f[3] * f[7]
    out[3] = 0.0


@kernel
def coriolis_matrix(f, i, ws, q, dq, C):  # type: ignore[no-untyped-def]
    p2 = f[1]
    s2 = math.sin(q[1])
    for r in range(4):
        for c in range(4):
            C[r, c] = 0.0
    if f[8] == 1.0:  # as printed in (16)
        C[0, 0] = -p2 * s2 * dq[1]
        C[0, 1] = -0.5 * p2 * s2 * dq[1]
        C[1, 0] = 0.5 * p2 * s2 * dq[0]
    else:
        h = -0.5 * p2 * s2
        C[0, 0] = h * dq[1]
        C[0, 1] = h * (dq[0] + dq[1])
        C[1, 0] = -h * dq[0]


@kernel
def _solve3(a00, a01, a02, a10, a11, a12, a20, a21, a22, b0, b1, b2):  # type: ignore[no-untyped-def]
    """A⁻¹ b for a 3 × 3 A given by its entries: `linalg.solve`'s elimination, unrolled."""
    p = 0
    big = abs(a00)
    if abs(a10) > big:
        big = abs(a10)
        p = 1
    if abs(a20) > big:
        p = 2
    if p == 1:
        a00, a01, a02, a10, a11, a12 = a10, a11, a12, a00, a01, a02
        b0, b1 = b1, b0
    elif p == 2:
        a00, a01, a02, a20, a21, a22 = a20, a21, a22, a00, a01, a02
        b0, b2 = b2, b0
    inv = 1.0 / a00
    f1 = a10 * inv
    a11 -= f1 * a01
    a12 -= f1 * a02
    b1 -= f1 * b0
    f2 = a20 * inv
    a21 -= f2 * a01
    a22 -= f2 * a02
    b2 -= f2 * b0
    if abs(a21) > abs(a11):
        a11, a12, a21, a22 = a21, a22, a11, a12
        b1, b2 = b2, b1
    inv = 1.0 / a11
    f2 = a21 * inv
    a22 -= f2 * a12
    b2 -= f2 * b1
    x2 = b2 / a22
    x1 = (b1 - a12 * x2) / a11
    x0 = (b0 - a01 * x1 - a02 * x2) / a00
    return x0, x1, x2


@kernel
def solve_mass(f, i, ws, A, b):  # type: ignore[no-untyped-def]
    x0, x1, x3 = _solve3(
        A[0, 0], A[0, 1], A[0, 3],
        A[1, 0], A[1, 1], A[1, 3],
        A[3, 0], A[3, 1], A[3, 3],
        b[0], b[1], b[3],
    )  # fmt: skip
    b[0] = x0
    b[1] = x1
    b[2] = b[2] / A[2, 2]
    b[3] = x3


@kernel
def frame_jacobian(f, i, ws, q, slot, J):  # type: ignore[no-untyped-def]
    a1, a2 = f[5], f[6]
    s1, c1 = math.sin(q[0]), math.cos(q[0])
    s12, c12 = math.sin(q[0] + q[1]), math.cos(q[0] + q[1])
    for r in range(6):
        for c in range(4):
            J[r, c] = 0.0
    J[0, 0] = -a1 * s1 - a2 * s12
    J[0, 1] = -a2 * s12
    J[1, 0] = a1 * c1 + a2 * c12
    J[1, 1] = a2 * c12
    J[2, 2] = -1.0
    J[5, 0] = 1.0
    J[5, 1] = 1.0
    J[5, 3] = -1.0


@kernel
def frame_placement(f, i, ws, q, slot, T):  # type: ignore[no-untyped-def]
    a1, a2 = f[5], f[6]
    phi = q[0] + q[1] - q[3]
    for r in range(4):
        for c in range(4):
            T[r, c] = 1.0 if r == c else 0.0
    T[0, 0] = math.cos(phi)
    T[0, 1] = -math.sin(phi)
    T[1, 0] = math.sin(phi)
    T[1, 1] = math.cos(phi)
    T[0, 3] = a1 * math.cos(q[0]) + a2 * math.cos(q[0] + q[1])
    T[1, 3] = a1 * math.sin(q[0]) + a2 * math.sin(q[0] + q[1])
    T[2, 3] = -q[2]


@kernel
def add_frame_wrench(f, i, ws, q, slot, w, out):  # type: ignore[no-untyped-def]
    """out += Jᵀ w. Without an in-plane force only J's constant rows matter (0 · J = 0 for a
    finite J), so the four sines and cosines are skipped: the same sums, term for term."""
    if w[0] != 0.0 or w[1] != 0.0:
        a1, a2 = f[5], f[6]
        s1, c1 = math.sin(q[0]), math.cos(q[0])
        s12, c12 = math.sin(q[0] + q[1]), math.cos(q[0] + q[1])
        j00, j01 = -a1 * s1 - a2 * s12, -a2 * s12
        j10, j11 = a1 * c1 + a2 * c12, a2 * c12
        out[0] += 0.0 + j00 * w[0] + j10 * w[1] + 0.0 * w[2] + 0.0 * w[3] + 0.0 * w[4] + w[5]
        out[1] += 0.0 + j01 * w[0] + j11 * w[1] + 0.0 * w[2] + 0.0 * w[3] + 0.0 * w[4] + w[5]
        out[2] += 0.0 + 0.0 * w[0] + 0.0 * w[1] - w[2] + 0.0 * w[3] + 0.0 * w[4] + 0.0 * w[5]
        out[3] += 0.0 + 0.0 * w[0] + 0.0 * w[1] + 0.0 * w[2] + 0.0 * w[3] + 0.0 * w[4] - w[5]
        return
    out[0] += w[5]
    out[1] += w[5]
    out[2] += -w[2]
    out[3] += -w[5]


@kernel
def momentum_terms(f, i, ws, q, dq, p, ctdq, g):  # type: ignore[no-untyped-def]
    """p ← M q̇, ctdq ← Cᵀ q̇ and g ← G from this model's own kernels (ws: 16)."""
    n = 4
    A = ws[: n * n].reshape((n, n))
    mass_matrix(f, i, ws, q, A)
    matvec(A, dq, p)
    coriolis_matrix(f, i, ws, q, dq, A)
    matvec_transposed(A, dq, ctdq)
    gravity(f, i, ws, q, g)
