"""The one decorator every compiled piece of ndob's maths uses, `local_array` and `borrow`.

- `kernel`, `large_kernel`, `loop_kernel`: `numba.njit(cache=True, error_model="numpy")`
  with the options below. fastmath stays off, so a kernel
  called from Python, from another kernel, or interpreted (its `py_func`) gives the same
  numbers; numpy's error model gives inf/NaN for a division by zero instead of raising,
  which the loop's divergence check then reports. Kernels must be module-level functions
  (the loop composer imports them by module and name).
- `local_array(rows, cols)`, `local_array3(a, b, c)` (compiled code only; the sizes must be
  compile-time constants): a float array in the calling function's stack frame,
  uninitialised. Such arrays cannot alias the loop's inputs, so LLVM keeps their values in
  registers across the stores to the others. `host_local_array` is the interpreted loop's.
- `borrow(array)` (compiled code only): the same array without its reference count, for
  the loop's hot calls.
  Every numba call that passes an array increfs and decrefs it (an atomic operation each);
  a borrowed array has a null meminfo, for which numba's reference counting is a no-op. The
  caller must keep the original alive for as long as the borrowed one is used. The interpreted
  loop uses `host_borrow`, which returns the array itself.
"""

from __future__ import annotations

import hashlib
from pathlib import Path
from typing import Any

import llvmlite.binding as llvm
from numba import njit, types
from numba.core import cgutils
from numba.core.codegen import JITCodeLibrary
from numba.core.compiler import Compiler
from numba.extending import intrinsic

from ndob.engine.freshness import clear_stale_caches

#: Component kernels: small formulas that allocate nothing. `forceinline` asks LLVM to
#: inline them into the composed loop (a call passes every array as seven scalars, which
#: costs more than these bodies), and without numba's reference counting (`_nrt=False`)
#: the views they take cost nothing either. Numba's own inliner (`inline="always"`) gives
#: the same code but compiles three times slower.
clear_stale_caches()  # before any kernel below is compiled or loaded

_NO_NRT: dict[str, Any] = {"_nrt": False}  # a private numba option, absent from its stubs
#: No kernel is handed to C as a function pointer, so numba builds no C wrapper for any
#: (`no_cfunc_wrapper`, absent from the stubs too: each was lowered, optimised and emitted).
_NO_C: dict[str, Any] = {"no_cfunc_wrapper": True}
kernel = njit(cache=True, error_model="numpy", forceinline=True, **_NO_C, **_NO_NRT)
_large = njit(cache=True, error_model="numpy", **_NO_C, **_NO_NRT)


def large_kernel(fn: Any) -> Any:
    """Large kernels (a whole rigid-body algorithm): compiled and cached once per machine,
    on their own, and called by the composed loops through `called`, never linked into
    them. No allocation."""
    dispatcher = _large(fn)
    dispatcher.ndob_called = True
    return dispatcher


#: The loop's own functions that allocate (its start, the batch): called.
loop_kernel = njit(cache=True, error_model="numpy")


class _LinkOnlyLibrary(JITCodeLibrary):  # type: ignore[misc]
    """A code library whose IR is only linked into its callers' libraries.

    numba finalises the library of every compiled function on its own: the module with
    everything it links is optimised (LLVM's -O3, inlining included) and turned into
    machine code. A composed loop nests its functions four deep (`run_loop` → `_steps` →
    `finish_instant` → `advance_plant` → `plant_rhs` → a role function → a kernel), so
    every kernel was optimised and emitted once per level. This library skips both: its
    functions keep their function-level passes, and `run_loop`'s library optimises and
    emits the whole loop once. It defines no symbol of its own for the execution engine
    except numba's environment variables, which `get_executable` writes to."""

    def _optimize_final_module(self) -> None:
        return  # the caller's library optimises the linked whole

    def _finalize_final_module(self) -> None:
        self._finalize_dynamic_globals()
        self._verify_declare_only_symbols()
        envs = [g.name for g in self._final_module.global_variables if "NumbaEnv" in g.name]
        stub = llvm.parse_assembly("\n".join(f'@"{name}" = global i8* null' for name in envs))
        stub.triple = self._final_module.triple
        stub.data_layout = self._final_module.data_layout
        self._codegen._engine.add_module(stub)
        self._codegen._engine.finalize_object()
        self._finalized = True


class _LinkOnlyCompiler(Compiler):  # type: ignore[misc]
    """numba's default pipeline, lowering into a `_LinkOnlyLibrary`."""

    def __init__(self, typingctx, targetctx, library, args, return_type, flags, locals):  # type: ignore[no-untyped-def]
        if library is None:
            library = _LinkOnlyLibrary(targetctx.codegen(), "ndob_inner")
            library.enable_object_caching()
        super().__init__(typingctx, targetctx, library, args, return_type, flags, locals)


#: The composed loop's inner functions (its role functions and the skeleton's steps): never
#: called from Python (no CPython or C wrapper: for a function taking the loop's tuple of
#: slot views, the wrappers were larger than the function), never cached on their own (the
#: loop's entry points are, with everything they link), and compiled into a link-only
#: library (see `_LinkOnlyLibrary`). `inner_kernel` is inlined by LLVM like `kernel`;
#: `inner_loop_kernel` may allocate and is called.
_INNER: dict[str, Any] = {
    "error_model": "numpy",
    "cache": False,
    "no_cpython_wrapper": True,
    "no_cfunc_wrapper": True,
    "pipeline_class": _LinkOnlyCompiler,
}
inner_kernel = njit(forceinline=True, **_INNER, **_NO_NRT)
inner_loop_kernel = njit(**_INNER)


@intrinsic
def borrow(typingctx, array):  # type: ignore[no-untyped-def]
    if not isinstance(array, types.Array):
        return None

    def codegen(context, builder, signature, args):  # type: ignore[no-untyped-def]
        src = context.make_array(array)(context, builder, value=args[0])
        dst = context.make_array(array)(context, builder)
        for name in ("nitems", "itemsize", "data", "shape", "strides"):
            setattr(dst, name, getattr(src, name))
        dst.meminfo = cgutils.get_null_value(dst.meminfo.type)
        dst.parent = cgutils.get_null_value(dst.parent.type)
        return dst._getvalue()

    return array(array), codegen


def host_borrow(array: Any) -> Any:
    """`borrow` for the interpreted loop: nothing to do."""
    return array


def _stack_codegen(dims: tuple[int, ...], dtype: Any = types.float64):  # type: ignore[no-untyped-def]
    array = types.Array(dtype, len(dims), "C")
    size = 1
    for d in dims:
        size *= d
    strides: list[int] = []
    step = 8
    for d in reversed(dims):
        strides.insert(0, step)
        step *= d

    def codegen(context, builder, signature, args):  # type: ignore[no-untyped-def]
        data = cgutils.alloca_once(builder, context.get_value_type(dtype), size=max(1, size))
        out = context.make_array(array)(context, builder)
        intp = context.get_value_type(types.intp)
        context.populate_array(
            out,
            data=data,
            shape=cgutils.pack_array(builder, [intp(d) for d in dims]),
            strides=cgutils.pack_array(builder, [intp(s) for s in strides]),
            itemsize=intp(8),
            meminfo=None,
        )
        return out._getvalue()

    return array, codegen


def _literal_dims(*args: Any) -> tuple[int, ...] | None:
    if all(isinstance(a, types.IntegerLiteral) for a in args):
        return tuple(int(a.literal_value) for a in args)
    return None  # numba then says which argument is not a constant


@intrinsic
def local_array(typingctx, rows, cols):  # type: ignore[no-untyped-def]
    """A (rows, cols) C-contiguous float64 array in the caller's stack frame (module docs)."""
    dims = _literal_dims(rows, cols)
    if dims is None:
        return None
    array, codegen = _stack_codegen(dims)
    return array(rows, cols), codegen


@intrinsic
def local_ints(typingctx, rows, cols):  # type: ignore[no-untyped-def]
    """`local_array` of int64."""
    dims = _literal_dims(rows, cols)
    if dims is None:
        return None
    array, codegen = _stack_codegen(dims, types.int64)
    return array(rows, cols), codegen


@intrinsic
def local_array3(typingctx, a, b, c):  # type: ignore[no-untyped-def]
    """`local_array` of three dimensions."""
    dims = _literal_dims(a, b, c)
    if dims is None:
        return None
    array, codegen = _stack_codegen(dims)
    return array(a, b, c), codegen


def host_local_array(*dims: int) -> Any:
    """`local_array` and `local_array3` for the interpreted loop."""
    import numpy as np

    return np.zeros(dims)


def host_local_ints(*dims: int) -> Any:
    """`local_ints` for the interpreted loop."""
    import numpy as np

    return np.zeros(dims, dtype=np.int64)


# ---- calls to large kernels without linking them (see `called`) ----

#: (module, qualname, argument types) of every large kernel a composed module has called,
#: per composed module name: written beside the module (`CALLS_SUFFIX`) as they are typed.
_CALLS: dict[str, list[tuple[str, str, tuple[Any, ...]]]] = {}
CALLS_SUFFIX = ".calls"


def _symbol(module: str, qualname: str, args: tuple[Any, ...]) -> str:
    """The name a composed module calls a large kernel by. Not numba's mangled name: that
    carries a counter of the compiling process (`B3v46`), so a loop compiled in one process
    would name a function that a process loading the kernel from its cache defines as
    `B3v94`, and LLVM resolves a name nobody defines to address 0."""
    text = f"{module}.{qualname}{args}"
    return "ndob_called_" + hashlib.sha256(text.encode()).hexdigest()[:24]


def _resolve(dispatcher: Any, args: tuple[Any, ...]) -> Any:
    """Compile (or load from its cache) `dispatcher` for `args`, register its entry point in
    LLVM's symbol table under `_symbol`, and return (compile result, that name)."""
    dispatcher.compile(args)
    cres = dispatcher.overloads[args]
    address = cres.library.get_pointer_to_function(cres.fndesc.llvm_func_name)
    py = dispatcher.py_func
    if not address:  # pragma: no cover - numba always defines a compiled function's symbol
        raise RuntimeError(f"numba defined no symbol for {py.__qualname__}{args}")
    name = _symbol(py.__module__, py.__qualname__, args)
    llvm.add_symbol(name, address)
    return cres, name


def preload_calls(module: Any) -> None:
    """Before a composed module runs: resolve every large kernel it calls (read from its
    file's `.calls`), so that its cached machine code finds them. `called` appends to that
    file while typing, before numba writes the module's cache; if the file is missing or
    unreadable while the module calls large kernels, the module's numba caches are emptied
    (the loop compiles again and writes the file anew) rather than run code whose calls
    would resolve to nothing."""
    import importlib
    import pickle

    calls_file = getattr(module, "CALLS", None)
    if calls_file is None:
        return
    calls = Path(calls_file)
    entries: list[tuple[str, str, tuple[Any, ...]]] = []
    try:
        with calls.open("rb") as handle:
            while True:
                try:
                    entries.append(pickle.load(handle))
                except EOFError:
                    break
        for module_name, qualname, args in entries:
            _resolve(getattr(importlib.import_module(module_name), qualname), args)
    except FileNotFoundError:
        # a loop never compiled has no list yet (typing writes it) and no cache to forget
        if calls_file in _CALLERS and _has_cache(module):
            _forget(module, f"{calls} is missing")
    except Exception as exc:  # an unreadable or stale file: compile again
        calls.unlink(missing_ok=True)
        _forget(module, f"{calls} could not be read ({type(exc).__name__}: {exc})")


def _entry_caches(module: Any) -> list[Any]:
    """The numba caches of the composed module's own entry points (not of the kernels it
    imports, which are cached and valid on their own)."""
    caches = []
    for value in vars(module).values():
        cache = getattr(value, "_cache", None)
        py_func = getattr(value, "py_func", None)
        if cache is not None and getattr(py_func, "__module__", None) == module.__name__:
            caches.append(cache)
    return caches


def _has_cache(module: Any) -> bool:
    """Whether numba holds cached machine code of one of the module's entry points (its
    index file is on disk)."""
    for cache in _entry_caches(module):
        index = getattr(getattr(cache, "_cache_file", None), "_index_path", None)
        if index is not None and Path(index).exists():
            return True
    return False


def _forget(module: Any, why: str) -> None:
    """Empty the numba caches of a composed module's entry points, saying so on stderr
    (the next call compiles the loop again: seconds the user should not wonder about)."""
    import sys

    print(
        f"ndob: {why}: the list of the kernels this loop calls; compiling the loop again",
        file=sys.stderr,
        flush=True,
    )
    for cache in _entry_caches(module):
        if hasattr(cache, "flush"):
            cache.flush()


#: The `.calls` files of the composed modules that call large kernels (see `called`).
_CALLERS: set[str] = set()


def called(dispatcher: Any, calls_file: str) -> Any:
    """An intrinsic that calls large kernel `dispatcher` by its symbol (numba's calling
    convention) instead of linking its code into the caller.

    numba links a callee's LLVM module into every library that calls it, and optimises and
    emits the linked whole again in each: a Panda loop compiled the rigid-body algorithms
    once per structure and per nesting level. Called by symbol, each is compiled once per
    machine and cached on its own; the loop's cached code refers to it by name, which
    `preload_calls` resolves in each process from `calls_file` (appended here while the
    call is typed, so before numba writes the caller's cache)."""
    import pickle

    from numba.extending import intrinsic

    _CALLERS.add(calls_file)
    py = dispatcher.py_func
    count = py.__code__.co_argcount
    names = ", ".join(f"a{k}" for k in range(count))

    def typer(typingctx: Any, args: tuple[Any, ...]) -> Any:
        args = tuple(types.unliteral(a) for a in args)
        cres, name = _resolve(dispatcher, args)
        entry = (py.__module__, py.__qualname__, args)
        seen = _CALLS.setdefault(calls_file, [])
        if entry not in seen:
            seen.append(entry)
            with open(calls_file, "ab") as handle:
                pickle.dump(entry, handle)
        restype = cres.signature.return_type

        def codegen(context, builder, signature, llargs):  # type: ignore[no-untyped-def]
            fnty = context.call_conv.get_function_type(restype, args)
            fn = cgutils.get_or_insert_function(builder.module, fnty, name)
            status, result = context.call_conv.call_function(builder, fn, restype, args, llargs)
            with cgutils.if_unlikely(builder, status.is_error):
                context.call_conv.return_status_propagate(builder, status)
            return result

        return restype(*args), codegen

    namespace: dict[str, Any] = {"typer": typer}
    exec(
        f"def call_{py.__name__}(typingctx, {names}):\n    return typer(typingctx, ({names},))",
        namespace,
    )
    return intrinsic(namespace[f"call_{py.__name__}"])
