"""Small dense linear algebra for kernels: no allocation, a fixed order of operations.

Every sum starts from 0.0 and runs in index order, so a kernel and its interpreted
`py_func` give the same bits, and so do two kernels that compose the same products.

- `matvec(A, x, out)`: out ← A x (row i summed over columns j = 0..n−1);
- `matvec_transposed(A, x, out)`: out ← Aᵀ x (column j summed over rows i = 0..n−1);
- `solve(A, b)`: b ← A⁻¹ b by LU with partial pivoting (the elimination of LAPACK's gesv:
  the largest |pivot| in the column, the first one on ties); A is destroyed. A zero pivot
  gives inf or NaN, which the loop's divergence check reports;
- `sign(v)`: numpy.sign of a scalar (±1, 0 for 0 with its sign kept, NaN for NaN).
"""

from __future__ import annotations

from ndob.engine.jit import kernel


@kernel
def sign(v):  # type: ignore[no-untyped-def]
    """numpy.sign: ±1, 0 for 0 (its sign kept), NaN for NaN."""
    if v > 0.0:
        return 1.0
    if v < 0.0:
        return -1.0
    return v


@kernel
def matvec(A, x, out):  # type: ignore[no-untyped-def]
    """out ← A x."""
    n = x.shape[0]
    for i in range(A.shape[0]):
        acc = 0.0
        for j in range(n):
            acc += A[i, j] * x[j]
        out[i] = acc


@kernel
def matvec_transposed(A, x, out):  # type: ignore[no-untyped-def]
    """out ← Aᵀ x."""
    n = x.shape[0]
    for j in range(A.shape[1]):
        acc = 0.0
        for i in range(n):
            acc += A[i, j] * x[i]
        out[j] = acc


@kernel
def solve(A, b):  # type: ignore[no-untyped-def]
    """b ← A⁻¹ b (LU with partial pivoting); destroys A."""
    n = b.shape[0]
    for k in range(n):
        p = k
        big = abs(A[k, k])
        for i in range(k + 1, n):
            if abs(A[i, k]) > big:
                big = abs(A[i, k])
                p = i
        if p != k:
            for j in range(n):
                tmp = A[k, j]
                A[k, j] = A[p, j]
                A[p, j] = tmp
            tmp = b[k]
            b[k] = b[p]
            b[p] = tmp
        inv = 1.0 / A[k, k]
        for i in range(k + 1, n):
            factor = A[i, k] * inv
            A[i, k] = factor
            for j in range(k + 1, n):
                A[i, j] -= factor * A[k, j]
            b[i] -= factor * b[k]
    for i in range(n - 1, -1, -1):
        acc = b[i]
        for j in range(i + 1, n):
            acc -= A[i, j] * b[j]
        b[i] = acc / A[i, i]
