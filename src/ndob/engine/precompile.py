"""Compile several loop structures at once, one process per core.

Numba compiles one function at a time in a process, and a composed loop takes 10–20 s to
compile the first time. A study with several structures (the paper's: computed torque
alone, and with the observer) would compile them one after the other; `precompile(specs)`
compiles those not yet compiled side by side instead — this process takes one, a child
process (`python -m ndob.engine.precompile <module> <entry>`) each of the others — and
every process then loads them from numba's cache. A structure is marked compiled by a file
`<module>.<entry>.ok` beside its module, written after the compile succeeded, so a warm run
starts no process.

Nothing here changes what runs: a child that fails leaves no mark, and the structure is
then compiled where it is first used, which raises the error there.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from types import ModuleType
from typing import Any

from ndob.engine import compose
from ndob.engine.spec import LoopSpec

#: The argument types of `run_loop` (every array C-contiguous; see `ndob.engine.run`).
RUN_LOOP_SIGNATURE = (
    "(int64[::1], float64[::1], float64[::1], float64[::1], float64[::1], float64[:, ::1], "
    "float64[:, :, ::1], float64[:, ::1], float64[::1], float64[::1])"
)
#: ... and of the batch's `run_many`.
RUN_MANY_SIGNATURE = (
    "(int64[:, ::1], float64[:, ::1], float64[:, ::1], float64[:, ::1], float64[:, ::1], "
    "float64[:, :, ::1], float64[:, :, ::1], float64[:, :, ::1], int64[:, ::1], float64[::1])"
)
ENTRIES = {"run_loop": RUN_LOOP_SIGNATURE, "run_many": RUN_MANY_SIGNATURE}
#: Where the compile times of this machine are kept (in the kernel directory), to say how
#: long the next compile of the same kind of loop will take.
TIMES_FILE = "compile_seconds.json"


def _mark(module: Path, entry: str) -> Path:
    return module.with_name(f"{module.stem}.{entry}.ok")


def _cores() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        return os.cpu_count() or 1


def compile_module(module: Path, entry: str = "run_loop") -> float:
    """Import the composed module at `module`, compile `entry` and mark it compiled.
    Returns the seconds it took."""
    from numba.core import sigutils

    start = time.perf_counter()
    loaded = compose.load_file(module)
    # A tuple of types, as a call passes: numba's disk cache keys entries by the signature
    # object it was given, so a string would be stored under a key no call looks up.
    args, _ = sigutils.normalize_signature(ENTRIES[entry])
    getattr(loaded, entry).compile(tuple(args))
    _mark(module, entry).touch()
    return time.perf_counter() - start


def family(spec: LoopSpec) -> str:
    """What a loop's compile time depends on most: its plant model's kernels and joints."""
    for slot in spec.slots:
        if slot.role == "plant_model":
            for fn in slot.component.kernels:
                module = getattr(getattr(fn, "py_func", None), "__module__", None)
                if module:
                    return f"{module.rsplit('.', 1)[-1]}/{spec.n_joints}"
    return f"other/{spec.n_joints}"


#: How an entry is named in the compile message.
_FOR = {"run_loop": "", "run_many": " for batches"}


def _kind(spec: LoopSpec, entry: str) -> str:
    """The key of `compile_seconds.json` for `entry` of `spec`'s loop."""
    return family(spec) + ("" if entry == "run_loop" else f" {entry}")


def describe(spec: LoopSpec) -> str:
    """The components of a loop, for a person: 'a 4-joint Scara loop (ComputedTorque, ...)'."""
    names: list[str] = []
    model = "model"
    for slot in spec.slots:
        name = type(slot.component).__name__
        if slot.role == "plant_model":
            model = name
        elif slot.role not in ("law_model", "obs_model") and name not in names:
            names.append(name)
    return f"a {spec.n_joints}-joint {model} loop ({', '.join(names)})"


def _times() -> dict[str, float]:
    try:
        data = json.loads((compose.kernel_directory() / TIMES_FILE).read_text())
    except (OSError, ValueError):
        return {}
    return {str(k): float(v) for k, v in data.items()} if isinstance(data, dict) else {}


def _record(kind: str, seconds: float) -> None:
    times = _times()
    times[kind] = round(seconds, 1)
    try:
        (compose.kernel_directory() / TIMES_FILE).write_text(json.dumps(times, indent=1) + "\n")
    except OSError:
        pass  # the estimate of the next message only: the compiled loop is already cached


def _about(kinds: Sequence[str]) -> str:
    """'about N s' from this machine's last compile of the same kinds, else what to expect."""
    times = _times()
    known = [times[k] for k in kinds if k in times]
    if known:
        return f"about {max(known):.0f} s"
    return "the first time on this machine: 10–30 s on two cores"


def announce(what: str, kinds: Sequence[str], stream: Any = None) -> None:
    """The one line a compile starts with, on stderr (`NDOB_QUIET=1` silences it)."""
    if os.environ.get("NDOB_QUIET"):
        return
    print(
        f"ndob: compiling {what}, once per machine, {_about(kinds)} ...",
        file=stream if stream is not None else sys.stderr,
        flush=True,
    )


def ensure_compiled(spec: LoopSpec, module: ModuleType, entry: str) -> None:
    """Compile `entry` of `spec`'s composed module unless it is marked compiled, saying so
    first (`announce`) and recording how long it took for the next estimate."""
    path = Path(module.__file__ or "")
    if _mark(path, entry).exists():
        return
    kind = _kind(spec, entry)
    announce(describe(spec) + _FOR[entry], [kind])
    _record(kind, compile_module(path, entry))


def precompile(
    specs: Sequence[LoopSpec], workers: int | None = None, entry: str = "run_loop"
) -> int:
    """Compile `entry` ("run_loop", or "run_many" for batches) of the structures of `specs`
    that are not compiled yet, in parallel (module docs). Returns how many were compiled
    here or in child processes."""
    pending: dict[object, Path] = {}
    chosen: list[LoopSpec] = []
    for spec in specs:
        if spec.compiled_reason() is not None:
            continue
        key = spec.structure.key()
        if key in pending or (entry == "run_loop" and compose.is_loaded(spec)):
            continue
        module = compose.module_file(spec)
        if not _mark(module, entry).exists():
            pending[key] = module
            chosen.append(spec)
    files = list(pending.values())
    if len(files) < 2:
        return 0  # one structure compiles where it is first used: no process to start
    count = max(1, min(len(files), workers or _cores()))

    def child(module: Path) -> None:
        subprocess.run(
            [sys.executable, "-m", "ndob.engine.precompile", str(module), entry],
            check=False,
            capture_output=True,
        )

    kinds = [_kind(spec, entry) for spec in chosen]
    announce(f"{len(files)} loop structures{_FOR[entry]} side by side on {count} cores", kinds)
    start = time.perf_counter()
    with ThreadPoolExecutor(max_workers=max(1, count - 1)) as pool:
        others = [pool.submit(child, module) for module in files[1:]]
        compile_module(files[0], entry)
        for job in others:
            job.result()
    per_core = (time.perf_counter() - start) / max(1.0, len(files) / count)
    for kind in set(kinds):
        _record(kind, per_core)
    return len(files)


def main(argv: Sequence[str]) -> int:
    if len(argv) != 2 or argv[1] not in ENTRIES:
        print(
            "usage: python -m ndob.engine.precompile <module.py> run_loop|run_many",
            file=sys.stderr,
        )
        return 2
    compile_module(Path(argv[0]), argv[1])
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
