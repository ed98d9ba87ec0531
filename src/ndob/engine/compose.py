"""Compose a loop: generate the module that binds one structure's kernels to the skeleton.

For a `Structure` (`ndob.engine.spec`), `source(structure, kernel_names)` writes a prelude
of *role functions* — each a few calls of the components' kernels on their slices of the
loop's arrays, no arithmetic of their own beyond zeroing a sum — and appends the source of
`ndob.engine.skeleton`. Two ways to run it:

- `compiled(spec)`: written to `kernel_directory()` under a name that hashes the source
  and every file it depends on, imported, and compiled by numba (`cache=True`), so the
  next process loads the machine code instead of compiling;
- `interpreted(spec)`: the same text executed by Python with `kernel` the identity and
  each component's `host_kernels()` bound to the role names — the reference that the
  conformance checker compares the compiled loop against, and the path of components that
  cannot be compiled. `bindings` may replace role functions (a MuJoCo plant's advance).

The role functions, with the slots they call:

| role function                                   | calls                                    |
|-------------------------------------------------|------------------------------------------|
| `controller_samples(F, I, W, SL, ML, SO, MO)`   | law model (and observer model): the needs |
| `law_model_dynamics(F, I, W, q, dq, M, b)`      | law model `mass_and_bias` (mismatch τ_d) |
| `plant_mass_and_bias`, `plant_solve`            | plant model                              |
| `disturbance(F, I, W, t, q, dq, z, out, w)`     | each term, in order (wrenches via the plant's `add_frame_wrench`) |
| `disturbance_derivative(F, I, W, t, q, dq, z, dz)` | each stateful term without a `step`   |
| `disturbance_step(F, I, W, t, h, q, dq, z)`     | each term with a `step` kernel           |
| `disturbance_hold(F, I, W, t, q, dq, z, M, net, out, accel)` | each term with a `hold` kernel |
| `reference(F, I, W, t, out)`                    | the reference                            |
| `law_torque`, `obs_initial`, `obs_estimate`, `obs_update` | the law, the observer          |
| `sense(...)`, `command(...)`                    | each sensor, command stage, in order     |

The same machinery composes a second skeleton, `replay_skeleton.py` (`REPLAY`): a measured
log through one observer, and the online estimator's step, with the prelude of
`replay_prelude` (`observer_samples`, `obs_initial`, `obs_estimate`, `obs_update`, `sense`).
Each module text is hashed into its file name, so the two never share a compiled module.
"""

from __future__ import annotations

import hashlib
import importlib.util
import inspect
import os
import sys
import tempfile
import threading
from collections.abc import Callable
from pathlib import Path
from types import ModuleType
from typing import Any, NamedTuple, Protocol

from ndob.engine import layout as L
from ndob.engine.spec import Structure
from ndob.errors import ConfigError, OutputError

_HERE = Path(__file__).resolve().parent
_SKELETON = _HERE / "skeleton.py"
_REPLAY_SKELETON = _HERE / "replay_skeleton.py"
_LOCK = threading.Lock()
_LOADED: dict[str, ModuleType] = {}

#: Loops of up to this many joints keep their working arrays on the stack (at most ~60 kB).
STACK_MAX_JOINTS = 32
#: ... and copy the spec's arrays there when they are at most this long (16 kB each).
LOCAL_SPEC = 2048

ROLE_FUNCTIONS = (
    "slot_views",
    "controller_samples",
    "law_model_dynamics",
    "plant_mass_and_bias",
    "plant_solve",
    "plant_forward_dynamics",
    "disturbance",
    "disturbance_derivative",
    "disturbance_step",
    "disturbance_hold",
    "reference",
    "law_torque",
    "obs_initial",
    "obs_estimate",
    "obs_update",
    "sense",
    "command",
)


def _slice(index: int) -> str:
    """The (f, i, w) slices of slot `index` of the loop's arrays, as source."""
    d = L.HEADER + L.DESCRIPTOR * index
    f = f"F[I[{d + L.D_F}] : I[{d + L.D_F}] + I[{d + L.D_FN}]]"
    i = f"I[I[{d + L.D_I}] : I[{d + L.D_I}] + I[{d + L.D_IN}]]"
    w = f"W[I[{d + L.D_W}] : I[{d + L.D_W}] + I[{d + L.D_WN}]]"
    return f"({f}, {i}, {w})"


def _views(index: int) -> str:
    """Slot `index`'s (f, i, w), taken once per run by `slot_views`, as source. (Slicing
    them at each call instead compiled no faster once the inner functions were link-only,
    and made the SCARA loop 8 % slower: LLVM does not hoist the loads from I.)"""
    return f"P[{index}][0], P[{index}][1], P[{index}][2]"


def _function(out: list[str], header: str, body: list[str]) -> None:
    """Append role function `header` with `body` (its lines) to `out`."""
    out.extend(["", "@inline_kernel", f"def {header}:  # type: ignore[no-untyped-def]"])
    out.extend(body or ["    pass"])
    out.append("")


def _slot_views(count: int) -> tuple[str, list[str]]:
    """`slot_views(F, I, W)`: P, the (f, i, w) views of every slot, which the skeletons
    take once per run and pass to every role function."""
    slices = ", ".join(_slice(k) for k in range(count))
    return "slot_views(F, I, W)", [f"    return ({slices},)"]


def _state(index: int, array: str) -> str:
    d = L.HEADER + L.DESCRIPTOR * index
    return f"{array}[I[{d + L.D_X}] : I[{d + L.D_X}] + I[{d + L.D_XN}]]"


def _randoms(index: int) -> str:
    d = L.HEADER + L.DESCRIPTOR * index
    return f"R[k, I[{d + L.D_R}] : I[{d + L.D_R}] + I[{d + L.D_RN}]]"


def _alias(index: int, field: str) -> str:
    return f"k{index}_{field}"


def _model_block(lines: list[str], index: int, needs: frozenset[str], s: str, m: str) -> None:
    v = _views(index)
    if "mass_matrix" in needs and "bias" in needs:
        lines.append(
            f"    {_alias(index, 'mass_and_bias')}({v}, {s}[Q], {s}[DQ], {m}[MASS], {s}[BIAS])"
        )
    elif "mass_matrix" in needs:
        lines.append(f"    {_alias(index, 'mass_matrix')}({v}, {s}[Q], {m}[MASS])")
    elif "bias" in needs:
        lines.append(f"    {_alias(index, 'bias_forces')}({v}, {s}[Q], {s}[DQ], {s}[BIAS])")
    if "momentum" in needs:  # G comes with it: one placement of the bodies for both
        lines.append(
            f"    {_alias(index, 'momentum_terms')}({v}, {s}[Q], {s}[DQ], {s}[MOM], {s}[CTDQ], "
            f"{s}[GRAV])"
        )
    elif "gravity" in needs:
        lines.append(f"    {_alias(index, 'gravity')}({v}, {s}[Q], {s}[GRAV])")
    if "coriolis" in needs:
        lines.append(f"    {_alias(index, 'coriolis_matrix')}({v}, {s}[Q], {s}[DQ], {m}[CORIOLIS])")


def _observer_and_sensors(
    function: Callable[[str, list[str]], None], o: int, sensors: list[int]
) -> None:
    """The observer's three role functions and `sense` (both skeletons call them alike)."""
    v = _views(o)
    function(
        "obs_initial(P, t, dt, s, mats, x)",
        [f"    {_alias(o, 'initial')}({v}, t, dt, s, mats, x)"],
    )
    function(
        "obs_estimate(P, t, dt, s, mats, x, out)",
        [f"    {_alias(o, 'estimate')}({v}, t, dt, s, mats, x, out)"],
    )
    function(
        "obs_update(P, t, dt, s, mats, tau, x)",
        [f"    {_alias(o, 'update')}({v}, t, dt, s, mats, tau, x)"],
    )
    body = [
        f"    {_alias(k, 'measure')}({_views(k)}, k, t, dt, {_state(k, 'XS')}, {_randoms(k)}, q, dq)"
        for k in sensors
    ]
    function("sense(P, I, k, t, dt, XS, R, q, dq)", body)


def _has(kind: tuple[Any, ...], field: str) -> bool:
    """Whether a disturbance term's slot kind names a kernel for `field` of its kernels."""
    from ndob.contracts import DisturbanceKernels

    names = kind[2]
    index = DisturbanceKernels._fields.index(field)
    return len(names) > index and names[index] is not None


def prelude(structure: Structure) -> str:
    """The role functions of `structure` (see module docs), as source."""
    roles = [kind[0] for kind in structure.kinds]
    index = {role: roles.index(role) for role in set(roles)}
    terms = [k for k, r in enumerate(roles) if r == "term"]
    sensors = [k for k, r in enumerate(roles) if r == "sensor"]
    commands = [k for k, r in enumerate(roles) if r == "command"]
    stateful = {k for k, kind in enumerate(structure.kinds) if kind[3]}
    stepped = {k for k in terms if _has(structure.kinds[k], "step")}
    holding = [k for k in terms if _has(structure.kinds[k], "hold")]
    out: list[str] = [
        f"N = {structure.n}",
        f"NZ = {structure.nz}",
        f"NX = {2 * structure.n + structure.nz}",
        f"NXO = {structure.nxo}",
        f"STACK = {structure.n <= STACK_MAX_JOINTS}",
        f"LOCAL_SPEC = {LOCAL_SPEC}",
        f"SHARED_MODEL = {structure.shared_model}",
        f"STATEFUL_PLANT = {bool(stateful & set(terms))}",
        f"STEPPED_PLANT = {bool(stepped)}",
        f"STICKY_PLANT = {bool(holding)}",
        "",
    ]

    def function(header: str, body: list[str]) -> None:
        _function(out, header, body)

    function(*_slot_views(len(roles)))
    body: list[str] = []
    _model_block(body, index["law_model"], structure.law_needs, "SL", "ML")
    if not structure.shared_model:
        body += [
            "    for r in range(6):",
            "        for j in range(SL.shape[1]):",
            "            SO[r, j] = SL[r, j]",
        ]
        _model_block(body, index["obs_model"], structure.obs_needs, "SO", "MO")
    function("controller_samples(P, SL, ML, SO, MO)", body)
    lm = index["law_model"]
    function(
        "law_model_dynamics(P, q, dq, M, b)",
        [f"    {_alias(lm, 'mass_and_bias')}({_views(lm)}, q, dq, M, b)"],
    )
    pm = index["plant_model"]
    function(
        "plant_mass_and_bias(P, q, dq, M, b)",
        [f"    {_alias(pm, 'mass_and_bias')}({_views(pm)}, q, dq, M, b)"],
    )
    function("plant_solve(P, A, b)", [f"    {_alias(pm, 'solve_mass')}({_views(pm)}, A, b)"])
    function(
        "plant_forward_dynamics(P, q, dq, force, acc, bias)",
        [f"    {_alias(pm, 'forward_dynamics')}({_views(pm)}, q, dq, force, acc, bias)"],
    )
    body = ["    for j in range(out.shape[0]):", "        out[j] = 0.0"]
    for k in terms:
        output = structure.kinds[k][2][0]
        z = _state(k, "z")
        if output == "torque":
            body.append(f"    {_alias(k, 'evaluate')}({_views(k)}, t, q, dq, {z}, out)")
        else:
            body.append(f"    {_alias(k, 'evaluate')}({_views(k)}, t, q, dq, {z}, w)")
            body.append(
                f"    {_alias(pm, 'add_frame_wrench')}({_views(pm)}, q, P[{k}][1][0], w, out)"
            )
    function("disturbance(P, I, t, q, dq, z, out, w)", body)
    body = [
        f"    {_alias(k, 'derivative')}({_views(k)}, t, q, dq, {_state(k, 'z')}, {_state(k, 'dz')})"
        for k in terms
        if k in stateful and k not in stepped
    ]
    function("disturbance_derivative(P, I, t, q, dq, z, dz)", body)
    body = [
        f"    {_alias(k, 'step')}({_views(k)}, t, h, q, dq, {_state(k, 'z')})"
        for k in terms
        if k in stepped
    ]
    function("disturbance_step(P, I, t, h, q, dq, z)", body)
    body = [
        f"    {_alias(k, 'hold')}({_views(k)}, t, q, dq, {_state(k, 'z')}, M, net, out, accel)"
        for k in holding
    ]
    function("disturbance_hold(P, I, t, q, dq, z, M, net, out, accel)", body)
    r = index["reference"]
    function("reference(P, t, out)", [f"    {_alias(r, 'evaluate')}({_views(r)}, t, out)"])
    law = index["law"]
    function(
        "law_torque(P, t, s, mats, out)",
        [f"    {_alias(law, 'torque')}({_views(law)}, t, s, mats, out)"],
    )
    _observer_and_sensors(function, index["observer"], sensors)
    body = [
        f"    {_alias(k, 'command')}({_views(k)}, k, t, dt, {_state(k, 'XS')}, {_randoms(k)}, tau)"
        for k in commands
    ]
    function("command(P, I, k, t, dt, XS, R, tau)", body)
    return "\n".join(out)


def replay_prelude(structure: Any) -> str:
    """The role functions of a replay structure (`ndob.replay.spec.ReplayStructure`): the
    observer's model evaluations, the observer's kernels, and the velocity estimator when
    the log has no q̇ (slots: model, observer, then at most one sensor)."""
    roles = [kind[0] for kind in structure.kinds]
    index = {role: roles.index(role) for role in set(roles)}
    sensors = [k for k, r in enumerate(roles) if r == "sensor"]
    out: list[str] = [
        f"N = {structure.n}",
        f"NXO = {structure.nxo}",
        f"NXS = {structure.nxs}",
        f"ESTIMATE_VELOCITY = {bool(sensors)}",
        "",
    ]

    def function(header: str, body: list[str]) -> None:
        _function(out, header, body)

    function(*_slot_views(len(roles)))
    body: list[str] = []
    _model_block(body, index["obs_model"], structure.obs_needs, "S", "MS")
    function("observer_samples(P, S, MS)", body)
    _observer_and_sensors(function, index["observer"], sensors)
    return "\n".join(out)


class Skeleton(NamedTuple):
    """A loop text written once (`path`) and the prelude that binds a structure to it."""

    name: str
    path: Path
    prelude: Callable[[Any], str]


#: The closed loop (`skeleton.py`) and the replay of a log through one observer
#: (`replay_skeleton.py`, also the online estimator's step).
CLOSED_LOOP = Skeleton("loop", _SKELETON, prelude)
REPLAY = Skeleton("replay", _REPLAY_SKELETON, replay_prelude)


class Composable(Protocol):
    """What the composer reads of a spec: a closed loop's `LoopSpec`, or a replay's."""

    @property
    def structure(self) -> Any: ...

    @property
    def slots(self) -> Any: ...

    def compiled_reason(self) -> str | None: ...


def _kernel_fields(spec: Composable) -> list[tuple[int, str, Any]]:
    """(slot, field, kernel) of every kernel the composed module binds."""
    fields = []
    for k, slot in enumerate(spec.slots):
        kernels = slot.component.kernels
        for name, fn in zip(type(kernels)._fields, kernels, strict=True):
            if fn is not None and not isinstance(fn, str):
                fields.append((k, name, fn))
    return fields


_HEAD = """# ---- generated by ndob.engine.compose for one loop structure; do not edit ----
from ndob.contracts import BIAS, CORIOLIS, CTDQ, DQ, GRAV, MASS, MOM, Q
"""


def source(
    spec: Composable, compiled: bool, skeleton: Skeleton = CLOSED_LOOP, exported: bool = False
) -> str:
    """The whole module text for `spec`'s structure (imports only when `compiled`).

    `exported`: the role functions callable from Python too (a Python-driven plant's loop
    calls them), so compiled as kernels with their wrappers, not link-only (`jit.inner_kernel`)."""
    lines = [_HEAD]
    if compiled:
        inline, internal = (
            ("kernel", "loop_kernel") if exported else ("inner_kernel", "inner_loop_kernel")
        )
        lines.append("from numba import njit, prange")
        lines.append("from ndob.engine.jit import borrow, local_array, local_array3, local_ints")
        lines.append("from ndob.engine.jit import loop_kernel as kernel")
        lines.append(f"from ndob.engine.jit import {inline} as inline_kernel")
        lines.append(f"from ndob.engine.jit import {internal} as internal_kernel")
        lines.append("from numba import njit")
        lines.append("parallel_kernel = njit(cache=True, error_model='numpy', parallel=True)")
        lines.append("from ndob.engine.jit import called")
        lines.append("CALLS = __file__ + '.calls'  # the large kernels called (jit.called)")
        for k, name, fn in _kernel_fields(spec):
            module, qualname = _importable(fn, spec.slots[k].component)
            alias = _alias(k, name)
            if getattr(fn, "ndob_called", False):
                lines.append(f"from {module} import {qualname} as _{alias}")
                lines.append(f"{alias} = called(_{alias}, CALLS)")
            else:
                lines.append(f"from {module} import {qualname} as {alias}")
    lines.append(skeleton.prelude(spec.structure))
    lines.append(f"# ---- the skeleton (ndob/engine/{skeleton.path.name}) ----")
    text = skeleton.path.read_text()
    lines.append(text.split('"""', 2)[2] if text.count('"""') >= 2 else text)
    return "\n".join(lines)


def _importable(fn: Any, component: Any) -> tuple[str, str]:
    """(module, name) from which a kernel can be imported, or a `ConfigError` saying why not."""
    func = getattr(fn, "py_func", None)
    owner = type(component).__name__
    if func is None:
        raise ConfigError(
            f"{owner}'s kernel {getattr(fn, '__name__', fn)!r} is not a numba function; "
            "decorate it with ndob.engine.jit.kernel"
        )
    module, name = func.__module__, func.__qualname__
    loaded = sys.modules.get(module)
    if "<locals>" in name or loaded is None or getattr(loaded, name, None) is not fn:
        raise ConfigError(
            f"{owner}'s kernel {name!r} must be a module-level function of an importable "
            "module (the composed loop imports it by name)"
        )
    return module, name


def _digest(spec: Composable, text: str) -> str:
    """A hash of the module text and of every source file its kernels come from."""
    digest = hashlib.sha256(text.encode())
    files = set()
    for _, _, fn in _kernel_fields(spec):
        func = getattr(fn, "py_func", fn)
        try:
            files.add(inspect.getfile(func))
        except TypeError:
            continue
    from ndob.engine.freshness import kernel_sources

    files |= {str(p) for p in kernel_sources()}
    for path in sorted(files):
        try:
            digest.update(Path(path).read_bytes())
        except OSError:
            digest.update(path.encode())
    return digest.hexdigest()[:20]


def kernel_directory() -> Path:
    """Where composed loops are written: `$NDOB_KERNEL_DIR` or the user cache directory."""
    configured = os.environ.get("NDOB_KERNEL_DIR")
    if configured:
        return Path(configured)
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "ndob" / "kernels"


def _write_once(path: Path, text: str) -> None:
    """Write `text` to `path` unless it exists (a rewrite would make numba recompile)."""
    if path.is_file():
        return
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, suffix=".tmp")
    try:
        with os.fdopen(fd, "w") as handle:
            handle.write(text)
        os.chmod(tmp, 0o644)
        try:
            os.link(tmp, path)  # atomic, and fails if another process got there first
        except FileExistsError:
            pass
    finally:
        os.unlink(tmp)


_BY_KEY: dict[Any, ModuleType] = {}
_FELL_BACK: set[Path] = set()


def compiled(
    spec: Composable, skeleton: Skeleton = CLOSED_LOOP, exported: bool = False
) -> ModuleType:
    """The compiled module of `spec`'s structure (written, imported and cached once);
    `exported`: its role functions callable from Python (see `source`)."""
    key = (skeleton.name, spec.structure.key(), exported)
    module = _BY_KEY.get(key)
    if module is not None:
        return module
    reason = spec.compiled_reason()
    if reason is not None:
        raise ConfigError(f"this loop cannot be compiled: {reason}")
    module = load_file(module_file(spec, skeleton, exported))
    _BY_KEY[key] = module
    return module


def module_file(spec: Composable, skeleton: Skeleton = CLOSED_LOOP, exported: bool = False) -> Path:
    """The file of `spec`'s composed module, written if it is not there yet."""
    text = source(spec, compiled=True, skeleton=skeleton, exported=exported)
    name = f"ndob_loop_{_digest(spec, text)}"
    directory = kernel_directory()
    try:
        _write_once(directory / f"{name}.py", text)
    except OSError:
        from ndob.io.files import private_folder

        fallback = Path(tempfile.gettempdir()) / f"ndob-kernels-{os.getuid()}"
        try:
            unwritable = directory
            directory = private_folder(fallback)
            _write_once(directory / f"{name}.py", text)
            if unwritable not in _FELL_BACK:
                _FELL_BACK.add(unwritable)
                print(
                    f"ndob: cannot write compiled loops to {unwritable}; writing them to "
                    f"{directory} (set NDOB_KERNEL_DIR to a writable private folder to keep "
                    "them across reboots)",
                    file=sys.stderr,
                )
        except OSError as exc:
            raise OutputError(
                f"cannot write the compiled loop to {directory} or {fallback}: {exc}; set "
                "NDOB_KERNEL_DIR to a writable private folder"
            ) from exc
    return directory / f"{name}.py"


def load_file(path: Path) -> ModuleType:
    """Import a composed module by its file (once per process)."""
    name = path.stem
    with _LOCK:
        if name in _LOADED:
            return _LOADED[name]
        spec_ = importlib.util.spec_from_file_location(name, path)
        assert spec_ is not None and spec_.loader is not None
        module = importlib.util.module_from_spec(spec_)
        sys.modules[name] = module
        spec_.loader.exec_module(module)
        from ndob.engine.jit import preload_calls

        preload_calls(module)  # before numba may load the module's cached code
        _LOADED[name] = module
        return module


def is_loaded(spec: Composable, skeleton: Skeleton = CLOSED_LOOP) -> bool:
    """Whether this process has `spec`'s compiled module already."""
    return (skeleton.name, spec.structure.key(), False) in _BY_KEY


def interpreted(
    spec: Composable,
    bindings: dict[str, Any] | None = None,
    skeleton: Skeleton = CLOSED_LOOP,
) -> dict[str, Any]:
    """The same loop as plain Python functions (a namespace dict; see module docs)."""
    from ndob.engine.jit import host_borrow, host_local_array, host_local_ints

    namespace: dict[str, Any] = {
        "kernel": lambda f: f,
        "inline_kernel": lambda f: f,
        "internal_kernel": lambda f: f,
        "parallel_kernel": lambda f: f,
        "prange": range,
        "borrow": host_borrow,
        "local_array": host_local_array,
        "local_array3": host_local_array,
        "local_ints": host_local_ints,
        "__name__": "ndob_loop_interpreted",
    }
    for k, slot in enumerate(spec.slots):
        host = slot.component.host_kernels()
        for name, fn in zip(type(host)._fields, host, strict=True):
            if fn is not None and not isinstance(fn, str):
                namespace[_alias(k, name)] = fn
    text = source(spec, compiled=False, skeleton=skeleton)
    exec(compile(text, f"<ndob interpreted {skeleton.name}>", "exec"), namespace)
    namespace.update(bindings or {})
    return namespace
