"""The numba decorators of the kernels (fastmath stays off so results match Python).

- `helper`: a function called only from other kernels. No CPython or C wrapper is
  generated (each would be linked into, and re-optimised with, every caller). Helpers are
  not inlined by numba: `inline="always"` doubled the compile time for a few per cent of
  run time. LLVM inlines only the smallest of them.
- `entry`: a kernel called from Python; `parallel_entry` the same with `prange`.

All use numpy's error model: a division by zero gives inf or NaN, as in the Python loop,
instead of raising.
"""

from __future__ import annotations

from numba import njit

_OPTIONS = {"cache": True, "error_model": "numpy"}

helper = njit(**_OPTIONS, no_cpython_wrapper=True, no_cfunc_wrapper=True)
entry = njit(**_OPTIONS)
parallel_entry = njit(**_OPTIONS, parallel=True)
