"""One BLAS thread while an excitation is searched for.

The search multiplies and decomposes small matrices (a few hundred rows, p ≈ 70 columns)
thousands of times. OpenBLAS's threads cost more than they give there: on this project's
2-core machine, loaded by other work, `eigh` of a 69 × 69 matrix took 29 ms with the
default threads and 0.7 ms with one. `single_blas_thread()` sets the thread count of every
OpenBLAS the process has loaded (numpy's, scipy's) to 1 and restores it on exit, through
OpenBLAS's own `*_set_num_threads` (what `threadpoolctl` does); where none is found (another
BLAS, another OS) it does nothing.
"""

from __future__ import annotations

import contextlib
import ctypes
from collections.abc import Iterator

_PREFIXES = ("scipy_openblas", "openblas")
_SUFFIXES = ("64_", "")


def _loaded_openblas() -> list[tuple[object, object]]:
    """(get, set) thread-count functions of each OpenBLAS mapped into this process."""
    try:
        with open("/proc/self/maps", encoding="utf-8") as maps:
            paths = {line.split()[-1] for line in maps if "openblas" in line.lower()}
    except OSError:
        return []
    found = []
    for path in sorted(p for p in paths if p.startswith("/")):
        try:
            lib = ctypes.CDLL(path)
        except OSError:
            continue
        for prefix in _PREFIXES:
            for suffix in _SUFFIXES:
                get = getattr(lib, f"{prefix}_get_num_threads{suffix}", None)
                put = getattr(lib, f"{prefix}_set_num_threads{suffix}", None)
                if get is not None and put is not None:
                    found.append((get, put))
                    break
            else:
                continue
            break
    return found


@contextlib.contextmanager
def single_blas_thread() -> Iterator[None]:
    """Run the block with one OpenBLAS thread (module docs)."""
    libraries = _loaded_openblas()
    before = []
    for get, put in libraries:
        before.append(int(get()))  # type: ignore[operator]
        put(1)  # type: ignore[operator]
    try:
        yield
    finally:
        for (_, put), count in zip(libraries, before, strict=True):
            put(count)  # type: ignore[operator]
