"""The two numba decorators of the kernels (fastmath stays off so results match Python).

- `helper`: a function called only from other kernels. No CPython or C wrapper is
  generated: each wrapper would otherwise be linked into, and re-optimised with, every
  caller, which made the first compilation several times slower.
- `entry`: a kernel called from Python.

Both use numpy's error model: a division by zero gives inf or NaN, as in the Python loop,
instead of raising.
"""

from __future__ import annotations

from numba import njit

helper = njit(cache=True, error_model="numpy", no_cpython_wrapper=True, no_cfunc_wrapper=True)
entry = njit(cache=True, error_model="numpy")
parallel_entry = njit(cache=True, error_model="numpy", parallel=True)
