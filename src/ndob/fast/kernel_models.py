"""Compiled closed-form models (SCARA, planar n-R) and the small linear algebra they need.

Each function takes the spec arrays and the int offset `blk` of a model block (see
`ndob.fast.layout`) and writes into a preallocated `out`; nothing allocates. The maths is
that of `ndob.models.scara` and `ndob.models.planar`:

- SCARA, eq. (16): M(q) with p1..p5, h = −½ p2 sin q2, C in the Christoffel form
  (C11 = h q̇2, C12 = h (q̇1 + q̇2), C21 = −h q̇1) or as printed, G = (0, 0, −p4 g, 0),
  and the Jacobian of (17) with yaw row (1, 1, 0, −1).
- Planar arm with θ = T q (T lower-triangular ones): M = Tᵀ (W ∘ cos Δθ + diag I) T,
  C = Tᵀ (W ∘ sin Δθ) diag(θ̇) T, G = g Tᵀ (μ ∘ cos θ). A product Tᵀ A T is the double
  suffix sum (Tᵀ A T)_ij = Σ_{a≥i} Σ_{b≥j} A_ab, done in place.
"""

from __future__ import annotations

import math

from ndob.fast._jit import helper
from ndob.fast.layout import CORIOLIS_PRINTED, MODEL_SCARA


@helper
def fill1(a, value):  # type: ignore[no-untyped-def]
    """a[:] ← value (explicit loops: slice assignment costs seconds of compile time)."""
    for i in range(a.shape[0]):
        a[i] = value


@helper
def fill2(a, value):  # type: ignore[no-untyped-def]
    """a[:, :] ← value."""
    for i in range(a.shape[0]):
        for j in range(a.shape[1]):
            a[i, j] = value


@helper
def copy1(src, dst):  # type: ignore[no-untyped-def]
    """dst[:] ← src."""
    for i in range(dst.shape[0]):
        dst[i] = src[i]


@helper
def _suffix_sums(a):  # type: ignore[no-untyped-def]
    """In place: a ← Tᵀ a T, i.e. suffix sums along rows, then along columns."""
    n = a.shape[0]
    for i in range(n):
        for j in range(n - 2, -1, -1):
            a[i, j] += a[i, j + 1]
    for i in range(n - 2, -1, -1):
        for j in range(n):
            a[i, j] += a[i + 1, j]


@helper
def mass_matrix(ints, floats, blk, q, out):  # type: ignore[no-untyped-def]
    """out ← M(q)."""
    f = ints[blk + 1]
    if ints[blk] == MODEL_SCARA:
        p1, p2, p3, p4, p5 = floats[f], floats[f + 1], floats[f + 2], floats[f + 3], floats[f + 4]
        c2 = math.cos(q[1])
        m12 = p3 + 0.5 * p2 * c2
        fill2(out, 0.0)
        out[0, 0] = p1 + p2 * c2
        out[0, 1] = m12
        out[1, 0] = m12
        out[1, 1] = p3
        out[2, 2] = p4
        out[0, 3] = -p5
        out[1, 3] = -p5
        out[3, 0] = -p5
        out[3, 1] = -p5
        out[3, 3] = p5
        return
    n = q.shape[0]
    w = f + 2 + 3 * n
    th_a = 0.0
    for a in range(n):
        th_a += q[a]
        th_b = 0.0
        for b in range(n):
            th_b += q[b]
            out[a, b] = floats[w + a * n + b] * math.cos(th_a - th_b)
        out[a, a] += floats[f + 2 + a]
    _suffix_sums(out)


@helper
def coriolis_matrix(ints, floats, blk, q, dq, out):  # type: ignore[no-untyped-def]
    """out ← C(q, q̇) (the model's own form)."""
    f = ints[blk + 1]
    if ints[blk] == MODEL_SCARA:
        p2 = floats[f + 1]
        s2 = math.sin(q[1])
        fill2(out, 0.0)
        if ints[blk + 2] == CORIOLIS_PRINTED:
            out[0, 0] = -p2 * s2 * dq[1]
            out[0, 1] = -0.5 * p2 * s2 * dq[1]
            out[1, 0] = 0.5 * p2 * s2 * dq[0]
        else:
            h = -0.5 * p2 * s2
            out[0, 0] = h * dq[1]
            out[0, 1] = h * (dq[0] + dq[1])
            out[1, 0] = -h * dq[0]
        return
    n = q.shape[0]
    w = f + 2 + 3 * n
    th_a = 0.0
    for a in range(n):
        th_a += q[a]
        th_b = 0.0
        dth_b = 0.0
        for b in range(n):
            th_b += q[b]
            dth_b += dq[b]
            out[a, b] = floats[w + a * n + b] * math.sin(th_a - th_b) * dth_b
    _suffix_sums(out)


@helper
def gravity(ints, floats, blk, q, out):  # type: ignore[no-untyped-def]
    """out ← G(q)."""
    f = ints[blk + 1]
    n = q.shape[0]
    if ints[blk] == MODEL_SCARA:
        fill1(out, 0.0)
        out[2] = -floats[f + 3] * floats[f + 7]
        return
    if floats[f] == 0.0:
        fill1(out, 0.0)
        return
    mu = f + 2 + 2 * n
    th = 0.0
    for a in range(n):
        th += q[a]
        out[a] = floats[mu + a] * math.cos(th)
    for a in range(n - 2, -1, -1):
        out[a] += out[a + 1]
    g = floats[f + 1]
    for a in range(n):
        out[a] = g * out[a]


@helper
def bias_forces(ints, floats, blk, q, dq, scratch, out):  # type: ignore[no-untyped-def]
    """out ← C(q, q̇) q̇ + G(q); `scratch` is an n × n work matrix."""
    if ints[blk] == MODEL_SCARA:
        f = ints[blk + 1]
        p2 = floats[f + 1]
        s2 = math.sin(q[1])
        out[0] = -p2 * s2 * (dq[0] * dq[1] + 0.5 * dq[1] * dq[1])
        out[1] = 0.5 * p2 * s2 * (dq[0] * dq[0])
        out[2] = -floats[f + 3] * floats[f + 7]
        out[3] = 0.0
        return
    n = q.shape[0]
    coriolis_matrix(ints, floats, blk, q, dq, scratch)
    gravity(ints, floats, blk, q, out)
    for i in range(n):
        acc = 0.0
        for j in range(n):
            acc += scratch[i, j] * dq[j]
        out[i] = acc + out[i]


@helper
def _jacobian_constant_rows(kind, out):  # type: ignore[no-untyped-def]
    """out ← the rows of the Jacobian that do not depend on q (all others zero)."""
    fill2(out, 0.0)
    if kind == MODEL_SCARA:
        out[2, 2] = -1.0
        out[5, 0] = 1.0
        out[5, 1] = 1.0
        out[5, 3] = -1.0
    else:
        for a in range(out.shape[1]):
            out[5, a] = 1.0


@helper
def jacobian(ints, floats, blk, q, out):  # type: ignore[no-untyped-def]
    """out (6 × n) ← geometric Jacobian of the tool point, linear rows first."""
    f = ints[blk + 1]
    _jacobian_constant_rows(ints[blk], out)
    if ints[blk] == MODEL_SCARA:
        a1, a2 = floats[f + 5], floats[f + 6]
        s1, c1 = math.sin(q[0]), math.cos(q[0])
        s12, c12 = math.sin(q[0] + q[1]), math.cos(q[0] + q[1])
        out[0, 0] = -a1 * s1 - a2 * s12
        out[0, 1] = -a2 * s12
        out[1, 0] = a1 * c1 + a2 * c12
        out[1, 1] = a2 * c12
        return
    n = q.shape[0]
    lengths = f + 2 + n
    th = 0.0
    for a in range(n):
        th += q[a]
        out[0, a] = floats[lengths + a] * math.sin(th)
        out[1, a] = floats[lengths + a] * math.cos(th)
    for a in range(n - 2, -1, -1):
        out[0, a] += out[0, a + 1]
        out[1, a] += out[1, a + 1]
    for a in range(n):
        out[0, a] = -out[0, a]


@helper
def add_wrench_torque(ints, floats, blk, q, w, jac, out):  # type: ignore[no-untyped-def]
    """out += J(q)ᵀ w for the wrench w = floats[w:w+6].

    Only rows 1–2 (in-plane force) of J depend on q for both models; without an in-plane
    force they are not evaluated, which changes nothing (0 · J = 0 for a finite J) and
    saves four transcendental functions per call for a vertical payload.
    """
    if floats[w] != 0.0 or floats[w + 1] != 0.0:
        jacobian(ints, floats, blk, q, jac)
    else:
        _jacobian_constant_rows(ints[blk], jac)
    for j in range(q.shape[0]):
        acc = 0.0
        for r in range(6):
            acc += jac[r, j] * floats[w + r]
        out[j] += acc


@helper
def matvec(a, x, out):  # type: ignore[no-untyped-def]
    """out ← a x."""
    n = a.shape[0]
    for i in range(n):
        acc = 0.0
        for j in range(a.shape[1]):
            acc += a[i, j] * x[j]
        out[i] = acc


@helper
def matvec_flat(floats, offset, x, out):  # type: ignore[no-untyped-def]
    """out ← A x for the row-major n × n matrix A stored at floats[offset:]."""
    n = x.shape[0]
    for i in range(n):
        acc = 0.0
        for j in range(n):
            acc += floats[offset + i * n + j] * x[j]
        out[i] = acc


@helper
def solve_inplace(a, b, pivots):  # type: ignore[no-untyped-def]
    """b ← a⁻¹ b by LU with partial pivoting (as LAPACK's gesv); destroys a.

    A zero pivot gives inf/NaN (the Python path would raise `LinAlgError` instead); the
    divergence check then stops the run.
    """
    n = a.shape[0]
    for k in range(n):
        p = k
        big = abs(a[k, k])
        for i in range(k + 1, n):
            if abs(a[i, k]) > big:
                big = abs(a[i, k])
                p = i
        pivots[k] = p
        if p != k:
            for j in range(n):
                a[k, j], a[p, j] = a[p, j], a[k, j]
            b[k], b[p] = b[p], b[k]
        inv = 1.0 / a[k, k]
        for i in range(k + 1, n):
            a[i, k] *= inv
            factor = a[i, k]
            for j in range(k + 1, n):
                a[i, j] -= factor * a[k, j]
            b[i] -= factor * b[k]
    for i in range(n - 1, -1, -1):
        acc = b[i]
        for j in range(i + 1, n):
            acc -= a[i, j] * b[j]
        b[i] = acc / a[i, i]
