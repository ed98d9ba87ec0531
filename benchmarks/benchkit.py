"""What the paired benchmarks share: the best of several timings, and a baseline commit's
checkout in a `git worktree` (imported by the `bench_*.py` scripts of this folder)."""

from __future__ import annotations

import os
import subprocess
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]


def best(fn: Callable[[], Any], repeat: int) -> float:
    """The least wall time of `repeat` calls of `fn`, in seconds."""
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return min(times)


def worktree(rev: str, where: Path) -> Path | None:
    """Check `rev` out at `where` (detached); None, saying why, when git cannot."""
    try:
        subprocess.run(
            ["git", "-C", str(ROOT), "worktree", "add", "--detach", str(where), rev],
            check=True,
            capture_output=True,
            text=True,
        )
    except (OSError, subprocess.CalledProcessError) as exc:
        detail = getattr(exc, "stderr", "") or str(exc)
        print(f"baseline {rev} not available ({detail.strip()}); printing new figures only")
        return None
    return where


def side_env(src: Path, kernels: Path, numba: Path, threads: str) -> dict[str, str]:
    """The environment of a child process running the ndob of `src`, with its own kernel
    and numba cache folders (so that each side of a pair compiles and caches on its own)."""
    env = dict(os.environ)
    env.update(
        PYTHONPATH=str(src),
        NDOB_KERNEL_DIR=str(kernels),
        NUMBA_CACHE_DIR=str(numba),
        NUMBA_NUM_THREADS=threads,
        MPLBACKEND="Agg",
    )
    return env
