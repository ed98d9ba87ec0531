"""Compiled closed-form models (SCARA, planar n-R), the workspace and its linear algebra.

Every function reads the spec (`ints`, `floats`; `blk` is the int offset of a model block,
see `ndob.fast.layout`) and reads and writes the run's workspace `w` at integer offsets
(q, dq, out, ...): no allocation and no array views, whose reference counting would cost
more than these small bodies. Matrices are n × n row-major. The maths is that of
`ndob.models.scara` and `ndob.models.planar`:

- SCARA, eq. (16): M(q) with p1..p5, h = −½ p2 sin q2, C in the Christoffel form
  (C11 = h q̇2, C12 = h (q̇1 + q̇2), C21 = −h q̇1) or as printed, G = (0, 0, −p4 g, 0),
  and the Jacobian of (17) with yaw row (1, 1, 0, −1).
- Planar arm with θ = T q (T lower-triangular ones): M = Tᵀ (W ∘ cos Δθ + diag I) T,
  C = Tᵀ (W ∘ sin Δθ) diag(θ̇) T, G = g Tᵀ (μ ∘ cos θ). A product Tᵀ A T is the double
  suffix sum (Tᵀ A T)_ij = Σ_{a≥i} Σ_{b≥j} A_ab, done in place.
"""

from __future__ import annotations

import math

import numpy as np

from ndob.fast._jit import helper
from ndob.fast.layout import CORIOLIS_PRINTED, H_N, MODEL_SCARA, N_MAT, N_STAGE, N_VEC


@helper
def vec(n, row):  # type: ignore[no-untyped-def]
    """Offset of vector `row` (`layout.V_*`) in the workspace."""
    return row * n


@helper
def mat(n, slab):  # type: ignore[no-untyped-def]
    """Offset of matrix `slab` (`layout.M_*`)."""
    return N_VEC * n + slab * n * n


@helper
def stage(n, row):  # type: ignore[no-untyped-def]
    """Offset of RK4 stage vector `row` (`layout.X_*`, length 2n)."""
    return N_VEC * n + N_MAT * n * n + row * 2 * n


@helper
def jac(n):  # type: ignore[no-untyped-def]
    """Offset of the 6 × n Jacobian."""
    return N_VEC * n + N_MAT * n * n + N_STAGE * 2 * n


@helper
def workspace(n):  # type: ignore[no-untyped-def]
    """A zeroed workspace for n joints (see `ndob.fast.layout`)."""
    return np.zeros(jac(n) + 6 * n)


@helper
def fill(w, at, count, value):  # type: ignore[no-untyped-def]
    for i in range(count):
        w[at + i] = value


@helper
def copy(src, at_src, w, at, count):  # type: ignore[no-untyped-def]
    """w[at : at + count] ← src[at_src : at_src + count]."""
    for i in range(count):
        w[at + i] = src[at_src + i]


@helper
def _suffix_sums(w, a, n):  # type: ignore[no-untyped-def]
    """In place: A ← Tᵀ A T, i.e. suffix sums along rows, then along columns."""
    for i in range(n):
        for j in range(n - 2, -1, -1):
            w[a + i * n + j] += w[a + i * n + j + 1]
    for i in range(n - 2, -1, -1):
        for j in range(n):
            w[a + i * n + j] += w[a + (i + 1) * n + j]


@helper
def mass_matrix(ints, floats, blk, w, q, out):  # type: ignore[no-untyped-def]
    """w[out] ← M(w[q])."""
    n = ints[H_N]
    f = ints[blk + 1]
    if ints[blk] == MODEL_SCARA:
        p1, p2, p3, p4, p5 = floats[f], floats[f + 1], floats[f + 2], floats[f + 3], floats[f + 4]
        c2 = math.cos(w[q + 1])
        m12 = p3 + 0.5 * p2 * c2
        fill(w, out, 16, 0.0)
        w[out + 0] = p1 + p2 * c2
        w[out + 1] = m12
        w[out + 3] = -p5
        w[out + 4] = m12
        w[out + 5] = p3
        w[out + 7] = -p5
        w[out + 10] = p4
        w[out + 12] = -p5
        w[out + 13] = -p5
        w[out + 15] = p5
        return
    wf = f + 2 + 3 * n
    th_a = 0.0
    for a in range(n):
        th_a += w[q + a]
        th_b = 0.0
        for b in range(n):
            th_b += w[q + b]
            w[out + a * n + b] = floats[wf + a * n + b] * math.cos(th_a - th_b)
        w[out + a * n + a] += floats[f + 2 + a]
    _suffix_sums(w, out, n)


@helper
def coriolis_matrix(ints, floats, blk, w, q, dq, out):  # type: ignore[no-untyped-def]
    """w[out] ← C(q, q̇) (the model's own form)."""
    n = ints[H_N]
    f = ints[blk + 1]
    if ints[blk] == MODEL_SCARA:
        p2 = floats[f + 1]
        s2 = math.sin(w[q + 1])
        fill(w, out, 16, 0.0)
        if ints[blk + 2] == CORIOLIS_PRINTED:
            w[out + 0] = -p2 * s2 * w[dq + 1]
            w[out + 1] = -0.5 * p2 * s2 * w[dq + 1]
            w[out + 4] = 0.5 * p2 * s2 * w[dq + 0]
        else:
            h = -0.5 * p2 * s2
            w[out + 0] = h * w[dq + 1]
            w[out + 1] = h * (w[dq + 0] + w[dq + 1])
            w[out + 4] = -h * w[dq + 0]
        return
    wf = f + 2 + 3 * n
    th_a = 0.0
    for a in range(n):
        th_a += w[q + a]
        th_b = 0.0
        dth_b = 0.0
        for b in range(n):
            th_b += w[q + b]
            dth_b += w[dq + b]
            w[out + a * n + b] = floats[wf + a * n + b] * math.sin(th_a - th_b) * dth_b
    _suffix_sums(w, out, n)


@helper
def gravity(ints, floats, blk, w, q, out):  # type: ignore[no-untyped-def]
    """w[out] ← G(q)."""
    n = ints[H_N]
    f = ints[blk + 1]
    if ints[blk] == MODEL_SCARA:
        fill(w, out, 4, 0.0)
        w[out + 2] = -floats[f + 3] * floats[f + 7]
        return
    if floats[f] == 0.0:
        fill(w, out, n, 0.0)
        return
    mu = f + 2 + 2 * n
    th = 0.0
    for a in range(n):
        th += w[q + a]
        w[out + a] = floats[mu + a] * math.cos(th)
    for a in range(n - 2, -1, -1):
        w[out + a] += w[out + a + 1]
    g = floats[f + 1]
    for a in range(n):
        w[out + a] = g * w[out + a]


@helper
def bias_forces(ints, floats, blk, w, q, dq, scratch, out):  # type: ignore[no-untyped-def]
    """w[out] ← C(q, q̇) q̇ + G(q); `scratch` is an n × n work matrix."""
    if ints[blk] == MODEL_SCARA:
        f = ints[blk + 1]
        p2 = floats[f + 1]
        s2 = math.sin(w[q + 1])
        dq0, dq1 = w[dq], w[dq + 1]
        w[out + 0] = -p2 * s2 * (dq0 * dq1 + 0.5 * dq1 * dq1)
        w[out + 1] = 0.5 * p2 * s2 * (dq0 * dq0)
        w[out + 2] = -floats[f + 3] * floats[f + 7]
        w[out + 3] = 0.0
        return
    n = ints[H_N]
    coriolis_matrix(ints, floats, blk, w, q, dq, scratch)
    gravity(ints, floats, blk, w, q, out)
    for i in range(n):
        acc = 0.0
        for j in range(n):
            acc += w[scratch + i * n + j] * w[dq + j]
        w[out + i] = acc + w[out + i]


@helper
def dynamics(ints, floats, blk, w, q, dq, m_out, b_out):  # type: ignore[no-untyped-def]
    """w[m_out] ← M(q) and w[b_out] ← C(q, q̇) q̇ + G(q), in one call (one sin/cos for the SCARA).

    Same operations as `mass_matrix` and `bias_forces`; the planar arm uses w[m_out] as the
    scratch for C before M overwrites it.
    """
    if ints[blk] != MODEL_SCARA:
        bias_forces(ints, floats, blk, w, q, dq, m_out, b_out)
        mass_matrix(ints, floats, blk, w, q, m_out)
        return
    f = ints[blk + 1]
    p1, p2, p3, p4, p5 = floats[f], floats[f + 1], floats[f + 2], floats[f + 3], floats[f + 4]
    s2, c2 = math.sin(w[q + 1]), math.cos(w[q + 1])
    dq0, dq1 = w[dq], w[dq + 1]
    w[b_out + 0] = -p2 * s2 * (dq0 * dq1 + 0.5 * dq1 * dq1)
    w[b_out + 1] = 0.5 * p2 * s2 * (dq0 * dq0)
    w[b_out + 2] = -p4 * floats[f + 7]
    w[b_out + 3] = 0.0
    m12 = p3 + 0.5 * p2 * c2
    for i in range(16):
        w[m_out + i] = 0.0
    w[m_out + 0] = p1 + p2 * c2
    w[m_out + 1] = m12
    w[m_out + 3] = -p5
    w[m_out + 4] = m12
    w[m_out + 5] = p3
    w[m_out + 7] = -p5
    w[m_out + 10] = p4
    w[m_out + 12] = -p5
    w[m_out + 13] = -p5
    w[m_out + 15] = p5


@helper
def _jacobian_constant_rows(kind, w, out, n):  # type: ignore[no-untyped-def]
    """w[out] ← the rows of the Jacobian that do not depend on q (all others zero)."""
    fill(w, out, 6 * n, 0.0)
    if kind == MODEL_SCARA:
        w[out + 2 * n + 2] = -1.0
        w[out + 5 * n + 0] = 1.0
        w[out + 5 * n + 1] = 1.0
        w[out + 5 * n + 3] = -1.0
    else:
        fill(w, out + 5 * n, n, 1.0)


@helper
def jacobian(ints, floats, blk, w, q, out):  # type: ignore[no-untyped-def]
    """w[out] (6 × n) ← geometric Jacobian of the tool point, linear rows first."""
    n = ints[H_N]
    f = ints[blk + 1]
    _jacobian_constant_rows(ints[blk], w, out, n)
    if ints[blk] == MODEL_SCARA:
        a1, a2 = floats[f + 5], floats[f + 6]
        s1, c1 = math.sin(w[q]), math.cos(w[q])
        s12, c12 = math.sin(w[q] + w[q + 1]), math.cos(w[q] + w[q + 1])
        w[out + 0] = -a1 * s1 - a2 * s12
        w[out + 1] = -a2 * s12
        w[out + n] = a1 * c1 + a2 * c12
        w[out + n + 1] = a2 * c12
        return
    lengths = f + 2 + n
    th = 0.0
    for a in range(n):
        th += w[q + a]
        w[out + a] = floats[lengths + a] * math.sin(th)
        w[out + n + a] = floats[lengths + a] * math.cos(th)
    for a in range(n - 2, -1, -1):
        w[out + a] += w[out + a + 1]
        w[out + n + a] += w[out + n + a + 1]
    for a in range(n):
        w[out + a] = -w[out + a]


@helper
def add_wrench_torque(ints, floats, blk, w, q, wrench, jac_at, out):  # type: ignore[no-untyped-def]
    """w[out] += J(q)ᵀ ω for the wrench ω = floats[wrench : wrench + 6].

    Only rows 1–2 (in-plane force) of J depend on q for both models; without an in-plane
    force they are not evaluated, which changes nothing (0 · J = 0 for a finite J) and
    saves four transcendental functions per call for a vertical payload.
    """
    n = ints[H_N]
    if floats[wrench] != 0.0 or floats[wrench + 1] != 0.0:
        jacobian(ints, floats, blk, w, q, jac_at)
        for j in range(n):
            acc = 0.0
            for r in range(6):
                acc += w[jac_at + r * n + j] * floats[wrench + r]
            w[out + j] += acc
        return
    # Only the constant rows: the SCARA's −1 (row 3, the prismatic joint) and yaw row
    # (1, 1, 0, −1), the planar arm's yaw row of ones; each column has one such entry.
    fz, mz = floats[wrench + 2], floats[wrench + 5]
    if ints[blk] == MODEL_SCARA:
        w[out + 0] += mz
        w[out + 1] += mz
        w[out + 2] += -fz
        w[out + 3] += -mz
    else:
        for j in range(n):
            w[out + j] += mz


@helper
def matvec(w, a, x, out, n):  # type: ignore[no-untyped-def]
    """w[out] ← A w[x] for the n × n matrix A at w[a]."""
    if n == 4:  # unrolled, the same sums in the same order
        x0, x1, x2, x3 = w[x], w[x + 1], w[x + 2], w[x + 3]
        for i in range(4):
            r = a + 4 * i
            acc = 0.0
            acc += w[r] * x0
            acc += w[r + 1] * x1
            acc += w[r + 2] * x2
            acc += w[r + 3] * x3
            w[out + i] = acc
        return
    for i in range(n):
        acc = 0.0
        for j in range(n):
            acc += w[a + i * n + j] * w[x + j]
        w[out + i] = acc


@helper
def matvec_flat(floats, a, w, x, out, n):  # type: ignore[no-untyped-def]
    """w[out] ← A w[x] for the n × n matrix A stored in the spec at floats[a]."""
    if n == 4:  # unrolled, the same sums in the same order
        x0, x1, x2, x3 = w[x], w[x + 1], w[x + 2], w[x + 3]
        for i in range(4):
            r = a + 4 * i
            acc = 0.0
            acc += floats[r] * x0
            acc += floats[r + 1] * x1
            acc += floats[r + 2] * x2
            acc += floats[r + 3] * x3
            w[out + i] = acc
        return
    for i in range(n):
        acc = 0.0
        for j in range(n):
            acc += floats[a + i * n + j] * w[x + j]
        w[out + i] = acc


@helper
def solve3(a00, a01, a02, a10, a11, a12, a20, a21, a22, b0, b1, b2):  # type: ignore[no-untyped-def]
    """A⁻¹ b for a 3 × 3 A given by its entries: `solve`'s elimination, unrolled."""
    # column 0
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
    # column 1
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


@helper
def _solve_decoupled4(w, a, b):  # type: ignore[no-untyped-def]
    """`solve` for a 4 × 4 A whose row and column 2 are zero off the diagonal (the SCARA's M).

    The same operations as the general elimination in `solve`, less those that only add
    or subtract an exact zero: row 2 is never a pivot for columns 0, 1 (its entries there
    are 0 and the search is strict), its factors are 0, and x_2 = b_2 / a_22. So it is the
    partial-pivot LU of the 3 × 3 system on rows and columns (0, 1, 3), and the result is
    the same to the last bit (up to the sign of a zero). A is left unchanged.
    """
    x0, x1, x3 = solve3(
        w[a + 0], w[a + 1], w[a + 3],
        w[a + 4], w[a + 5], w[a + 7],
        w[a + 12], w[a + 13], w[a + 15],
        w[b + 0], w[b + 1], w[b + 3],
    )  # fmt: skip
    w[b + 0] = x0
    w[b + 1] = x1
    w[b + 2] = w[b + 2] / w[a + 10]
    w[b + 3] = x3


@helper
def solve(w, a, b, n):  # type: ignore[no-untyped-def]
    """w[b] ← A⁻¹ w[b] by LU with partial pivoting (as LAPACK's gesv); destroys A at w[a].

    A zero pivot gives inf/NaN (the Python path would raise `LinAlgError` instead); the
    divergence check then stops the run. A 4 × 4 A with row and column 2 decoupled (the
    SCARA's mass matrix) takes `_solve_decoupled4`, which gives the same result.
    """
    if (
        n == 4
        and w[a + 2] == 0.0
        and w[a + 6] == 0.0
        and w[a + 8] == 0.0
        and w[a + 9] == 0.0
        and w[a + 11] == 0.0
        and w[a + 14] == 0.0
    ):
        _solve_decoupled4(w, a, b)
        return
    for k in range(n):
        p = k
        big = abs(w[a + k * n + k])
        for i in range(k + 1, n):
            if abs(w[a + i * n + k]) > big:
                big = abs(w[a + i * n + k])
                p = i
        if p != k:
            for j in range(n):
                w[a + k * n + j], w[a + p * n + j] = w[a + p * n + j], w[a + k * n + j]
            w[b + k], w[b + p] = w[b + p], w[b + k]
        inv = 1.0 / w[a + k * n + k]
        for i in range(k + 1, n):
            factor = w[a + i * n + k] * inv
            w[a + i * n + k] = factor
            for j in range(k + 1, n):
                w[a + i * n + j] -= factor * w[a + k * n + j]
            w[b + i] -= factor * w[b + k]
    for i in range(n - 1, -1, -1):
        acc = w[b + i]
        for j in range(i + 1, n):
            acc -= w[a + i * n + j] * w[b + j]
        w[b + i] = acc / w[a + i * n + i]
