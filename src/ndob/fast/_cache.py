"""Keep numba's on-disk cache of the kernels consistent with their sources.

numba invalidates a cached function only when *its own* source file changes: a kernel in
`kernel_loop.py` compiled against an older `kernel_models.py` or `layout.py` (whose
constants are frozen into it) would be loaded stale. So before any kernel is compiled we
hash every kernel source together and, when the hash differs from the one stored beside
the cache, delete this package's cache files.

Only numba's default cache location (`__pycache__` beside the sources) is managed; with
`NUMBA_CACHE_DIR` set, clear that directory yourself after editing a kernel.
"""

from __future__ import annotations

import hashlib
from pathlib import Path

_HERE = Path(__file__).resolve().parent
_SOURCES = (
    "_jit.py",
    "layout.py",
    "kernel_models.py",
    "kernel_terms.py",
    "kernel_loop.py",
    "kernel_run.py",
)


def sources_digest() -> str:
    """SHA-256 of the kernel sources, in a fixed order."""
    digest = hashlib.sha256()
    for name in _SOURCES:
        digest.update((_HERE / name).read_bytes())
    return digest.hexdigest()


def clear_stale_cache() -> None:
    """Delete the kernels' cache files when any kernel source changed since they were made."""
    cache = _HERE / "__pycache__"
    stamp = cache / "ndob_fast_kernels.sha256"
    try:
        digest = sources_digest()
        if stamp.is_file() and stamp.read_text().strip() == digest:
            return
        for pattern in ("kernel_*.nbi", "kernel_*.nbc"):
            for path in cache.glob(pattern):
                path.unlink(missing_ok=True)
        cache.mkdir(exist_ok=True)
        stamp.write_text(digest + "\n")
    except OSError:
        # A read-only install: numba falls back to its user cache directory, nothing to do.
        pass
