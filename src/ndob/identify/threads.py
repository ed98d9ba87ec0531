"""One BLAS thread while a fit or an excitation search runs its many small products.

Identification and excitation design multiply and decompose small matrices (a few hundred
rows, p ≈ 70 columns) thousands of times. OpenBLAS's threads cost more than they give
there, and far more on a loaded machine: measured on this project's 2-core machine under
load, `eigh` of a 69 × 69 matrix took 29 ms with the default threads and 0.7 ms with one,
and the Panda log's identification 23.9 s against 2.1 s. `single_blas_thread()` limits every
BLAS the process has loaded to one thread and restores them on exit, through
`threadpoolctl` (the maintained library for exactly this); results do not change, only the
time.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator


@contextlib.contextmanager
def single_blas_thread() -> Iterator[None]:
    """The body with one BLAS thread (module docs)."""
    from threadpoolctl import threadpool_limits

    with threadpool_limits(limits=1, user_api="blas"):
        yield
