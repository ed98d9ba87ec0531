"""`simulate` and `simulate_batch`: run closed loops, on the compiled path whenever possible.

    result = ndob.simulate(plant, controller, reference, settings)
    result.metadata["path"]            # "compiled", "python", or the MuJoCo variant

One loop definition (`ndob.engine.skeleton`) runs in every case; what changes is how it is
bound (`ndob.engine.compose`):

| plant                        | path                          | how                        |
|------------------------------|-------------------------------|----------------------------|
| `RigidBodyPlant`, RK4        | "compiled"                    | the composed numba module  |
| any, a component that cannot compile, or `path="python"` | "python" | the same source, interpreted |
| `RigidBodyPlant`, `solve_ivp`| "compiled controller, solve_ivp plant" | interpreted loop, compiled role functions, scipy for the plant |
| `MujocoPlant`                | "compiled controller, MuJoCo plant" | interpreted loop, compiled role functions, MuJoCo for the plant |

`path="compiled"` refuses, with the reason, a loop that cannot run compiled; `"auto"`
takes the compiled form when there is one and records why not otherwise
(`metadata["path_reason"]`). A loop that a component predicts unstable although its
continuous-time form is stable (the paper observer's sampled-data check) is refused with
`UnstableSampledLoop`; `unstable="run"` runs it anyway, records the prediction in
`metadata["sampled_check"]` and, when it diverges, in the divergence message (studies and
sweeps do this, so that such a case is reported diverged, with its reason). `mode="continuous"` integrates plant, controller and observer
as one ODE (`ndob.simulation.continuous`).
"""

from __future__ import annotations

import sys
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from ndob.engine import compose
from ndob.engine import layout as L
from ndob.engine.run import RunOutput, run_batch, run_single
from ndob.engine.spec import LoopSpec, pack_loop
from ndob.errors import ArgumentTypeError, ConfigError, SimulationDiverged
from ndob.results import SimulationResult
from ndob.simulation.checks import (
    check_loop_arguments,
    check_threads,
    non_finite_origin,
    warn_exact_sign,
)
from ndob.simulation.record import assemble
from ndob.simulation.settings import SimulationSettings, check_run_size

Path = Literal["auto", "compiled", "python"]


def _is_mujoco(plant: Any) -> bool:
    # A MuJoCo plant exists only once its module is loaded; not importing MuJoCo to ask
    # saves a quarter of a second on every run that does not use it.
    module = sys.modules.get("ndob.simulation.mujoco_plant")
    return module is not None and isinstance(plant, module.MujocoPlant)


def _reason_not_compiled(plant: Any, spec: LoopSpec) -> str | None:
    from ndob.simulation.plant import RigidBodyPlant

    if _is_mujoco(plant):
        return "the plant is MuJoCo (called from Python; the controller runs compiled)"
    if isinstance(plant, RigidBodyPlant) and plant.integrator != "rk4":
        return f"the plant integrator is {plant.integrator!r} (scipy, called from Python)"
    return spec.compiled_reason()


def failure_message(code: int, joint: int, value: float, t: float, names: Sequence[str]) -> str:
    """The description of a divergence: which variable, which joint, which value, when."""
    if code == L.BAD_STATE:
        return f"observer state is non-finite at t = {t:.6g} s"
    label = "q" if code == L.BAD_Q else "dq"
    return f"{label}[{names[joint]}] = {value:.3g} at t = {t:.6g} s"


def predicted(failure: str, warnings: Sequence[str]) -> str:
    """A divergence description with the stability predictions that foresaw it."""
    return "; ".join([failure, *(f"predicted: {w}" for w in warnings)])


def diverged_error(failure: str, time: float, partial: SimulationResult) -> SimulationDiverged:
    """The error a diverged sampled-data run raises, with its partial result."""
    return SimulationDiverged(
        f"simulation diverged: {failure}. Lower the gains, shorten the control period or "
        "check the model; the partial result is kept in .partial",
        time=time,
        variable=failure.split(" ")[0],
        partial=partial,
    )


def _host_bindings(plant: Any, spec: LoopSpec) -> dict[str, Any]:
    """Role functions that a Python-driven plant (MuJoCo, solve_ivp) takes over."""
    n = spec.n_joints
    period = float(spec.floats[int(spec.ints[L.H_FSET]) + L.S_PERIOD])
    bindings: dict[str, Any] = {}
    if _is_mujoco(plant):

        def disturbance(F, I, W, t, q, dq, z, out, w):  # type: ignore[no-untyped-def]
            out[:] = plant.disturbance_torque(t, np.array(q), np.array(dq))

        def plant_rhs(F, I, W, V, t, x, out, M, w, known):  # type: ignore[no-untyped-def]
            out[:n] = x[n : 2 * n]
            out[n : 2 * n] = plant.acceleration(t, np.array(x[:n]), np.array(x[n:]), V[L.V_TAU])

        def advance_plant(F, I, W, V, k, X, S, M, w):  # type: ignore[no-untyped-def]
            t = k * period
            q, dq = plant.advance(
                t, t + period, np.array(X[:n]), np.array(X[n : 2 * n]), V[L.V_TAU]
            )
            X[:n], X[n : 2 * n] = q, dq

        bindings.update(disturbance=disturbance, plant_rhs=plant_rhs, advance_plant=advance_plant)
    else:  # RigidBodyPlant with solve_ivp: the compiled right-hand side, scipy's integrator
        from scipy.integrate import solve_ivp

        module = compose.compiled(spec, exported=True) if spec.compiled_reason() is None else None

        def advance_plant(F, I, W, V, k, X, S, M, w):  # type: ignore[no-untyped-def]
            rhs_of = module.plant_rhs if module is not None else namespace_rhs[0]
            t0 = k * period
            breaks = F[I[L.H_FBREAK] : I[L.H_FBREAK] + I[L.H_NBREAK]]
            edges = [t0, *[b for b in breaks if t0 + 1e-12 < b < t0 + period - 1e-12], t0 + period]
            x = np.array(X)
            for a, b in zip(edges[:-1], edges[1:], strict=True):
                left = b - 1e-12 * max(1.0, abs(b))

                def rhs(t: float, y: np.ndarray, _left: float = left) -> np.ndarray:
                    out = np.zeros_like(y)
                    rhs_of(F, I, W, V, min(t, _left), np.ascontiguousarray(y), out, M, w, False)
                    return out

                sol = solve_ivp(
                    rhs, (a, b), x, method=plant.ivp_method, rtol=plant.rtol, atol=plant.atol
                )
                x = sol.y[:, -1]
            X[:] = x

        namespace_rhs: list[Any] = []
        bindings["advance_plant"] = advance_plant
        bindings["_rhs_slot"] = namespace_rhs
    return bindings


def _run(spec: LoopSpec, plant: Any, path: Path) -> tuple[RunOutput, str, str]:
    """Run `spec` the way `path` asks; (output, path label, reason)."""
    from ndob.simulation.plant import RigidBodyPlant

    python_plant = _is_mujoco(plant) or (
        isinstance(plant, RigidBodyPlant) and plant.integrator != "rk4"
    )
    component_reason = spec.compiled_reason()
    if path == "compiled" and (python_plant or component_reason):
        why = _reason_not_compiled(plant, spec)
        raise ConfigError(f"the compiled path cannot run this loop: {why}")
    if not python_plant:
        if path == "python" or component_reason is not None:
            reason = "requested" if path == "python" else component_reason
            return run_single(spec, "interpreted"), "python", str(reason)
        return run_single(spec, "compiled"), "compiled", "every component has a compiled form"
    # A Python-driven plant: the interpreted loop, the controller's role functions compiled.
    bindings = _host_bindings(plant, spec)
    slot = bindings.pop("_rhs_slot", None)
    compiled_roles = path != "python" and component_reason is None
    if compiled_roles:
        module = compose.compiled(spec, exported=True)
        # Not `slot_views`: compiled without reference counting, it must not hand views back
        # to Python (they would own no memory); the interpreted one slices the same arrays.
        for name in (*compose.ROLE_FUNCTIONS, "plant_rhs"):
            if name != "slot_views":
                bindings.setdefault(name, getattr(module, name))
    namespace = compose.interpreted(spec, bindings)
    if slot is not None:
        slot.append(namespace["plant_rhs"])
    kind = "MuJoCo plant" if _is_mujoco(plant) else f"{plant.integrator} plant"
    label = f"compiled controller, {kind}" if compiled_roles else f"python, {kind}"
    reason = _reason_not_compiled(plant, spec) or ""
    out = _run_namespace(spec, namespace)
    return out, label, reason


def _run_namespace(spec: LoopSpec, namespace: dict[str, Any]) -> RunOutput:
    from ndob.engine.run import _arrays

    q0, dq0, z0, randoms, work, buf = _arrays(spec, namespace["buffer_size"])
    n = spec.n_joints
    rec = np.zeros((len(L.RECORDED), spec.steps + 1, n))
    out = np.zeros((L.N_METRICS, n))
    count, code, joint, value = namespace["run_loop"](
        spec.ints, spec.floats, q0, dq0, z0, randoms, rec, out, work, buf
    )
    return RunOutput(rec, out, int(count), int(code), int(joint), float(value))


def simulate(
    plant: Any,
    controller: Any,
    reference: Any,
    settings: SimulationSettings | None = None,
    *,
    path: Path = "auto",
    mode: Literal["sampled", "continuous"] = "sampled",
    initial_position: Any = None,
    initial_velocity: Any = None,
    metadata: dict[str, Any] | None = None,
    unstable: Literal["refuse", "run"] = "refuse",
) -> SimulationResult:
    """Run the closed loop and return its labelled result (see module docs).

    Raises `SimulationDiverged` (with `.partial`, the result up to the last good sample)
    when the state turns non-finite or exceeds `settings.state_bound`.
    """
    settings = SimulationSettings() if settings is None else settings
    if not isinstance(settings, SimulationSettings):
        raise ConfigError(f"settings must be a SimulationSettings, got {settings!r:.80}")
    if path not in ("auto", "compiled", "python"):
        raise ConfigError(f"path must be 'auto', 'compiled' or 'python', got {path!r}")
    check_loop_arguments(plant, controller, reference)
    if metadata is not None and not isinstance(metadata, Mapping):
        raise ArgumentTypeError(
            f"metadata must be a dict (names to values recorded in result.metadata) or None, "
            f"got {metadata!r:.80}"
        )
    meta = dict(metadata or {})
    warn_exact_sign(plant, mode)
    if mode == "continuous":
        from ndob.simulation.continuous import simulate_continuous

        meta.update(path="python", path_reason="continuous mode (solve_ivp)")
        return simulate_continuous(plant, controller, reference, settings, metadata=meta)
    if mode != "sampled":
        raise ConfigError(f"mode must be 'sampled' or 'continuous', got {mode!r}")
    spec = pack_loop(
        plant,
        controller,
        reference,
        settings,
        initial_position,
        initial_velocity,
        unstable=unstable,
    )
    if spec.warnings:
        meta["sampled_check"] = "; ".join(spec.warnings)
    step_name = "MuJoCo timestep" if _is_mujoco(plant) else "plant_step"
    check_run_size(settings, spec.n_joints, getattr(plant, "step", None), step_name)
    if hasattr(plant, "prepare"):
        plant.prepare(settings.duration)
    out, label, reason = _run(spec, plant, path)
    meta.update(path=label, path_reason=reason)
    period = settings.control_period
    t = np.arange(spec.steps + 1) * period
    failure = None
    if out.code != L.OK:
        names = plant.model.joint_names
        failure = failure_message(out.code, out.joint, out.value, out.count * period, names)
        if not np.isfinite(out.value):
            origin = non_finite_origin(out.record, out.count, names, period)
            failure = f"{failure} ({origin})" if origin else failure
        failure = predicted(failure, spec.warnings)
    result = assemble(out.record, t, out.count, plant, controller, settings, meta, failure)
    if failure is not None:
        raise diverged_error(failure, float(out.count * period), result)
    return result


def compile_ahead(loops: Sequence[tuple[Any, Any, Any, SimulationSettings]]) -> int:
    """Compile, side by side on the machine's cores, the loops (plant, controller,
    reference, settings) that `simulate` would run on the compiled path and that are not
    compiled yet (`ndob.engine.precompile`). Returns how many structures were compiled.

    Loops that cannot be packed are skipped: `simulate` reports them when they run.
    """
    from ndob.engine.precompile import precompile
    from ndob.errors import NdobError

    specs = []
    for plant, controller, reference, settings in loops:
        try:
            spec = pack_loop(plant, controller, reference, settings, unstable="run")
        except NdobError:
            continue
        if _reason_not_compiled(plant, spec) is None:
            specs.append(spec)
    return precompile(specs)


@dataclass(frozen=True)
class BatchResult:
    """Per-sample metrics of a batch, each (S, n), with `diverged` (S,), `recorded` (S,),
    the divergence message of each diverged sample (None otherwise), and the names and kinds
    ("revolute", "prismatic") of the first loop's joints."""

    rms_error: np.ndarray
    max_error: np.ndarray
    steady_state_error: np.ndarray
    disturbance_rms_error: np.ndarray
    control_effort: np.ndarray
    diverged: np.ndarray
    recorded: np.ndarray
    errors: tuple[str | None, ...]
    joint_names: tuple[str, ...]
    joint_kinds: tuple[str, ...]
    path: str = "compiled"

    def plot(
        self,
        metric: str = "rms_error",
        joints: Sequence[int | str] | None = None,
        fig: Any = None,
    ) -> tuple[Any, np.ndarray]:
        """Histograms of one per-sample metric (`rms_error`, `max_error`,
        `steady_state_error`, `disturbance_rms_error`, `control_effort`), one panel per
        joint, the diverged samples left out. `joints`: names or 0-based indices; `fig`: an
        empty figure to draw into. Returns (figure, the panels as a 1-D array)."""
        from ndob.plots.histograms import METRIC_LABELS, metric_figure

        if metric not in METRIC_LABELS:
            raise ConfigError(
                f"metric: {metric!r} is not a per-sample metric of a batch; choose among "
                + ", ".join(METRIC_LABELS)
            )
        values = np.asarray(getattr(self, metric), dtype=float)[~self.diverged]
        if values.shape[0] == 0:
            raise ConfigError(
                f"every one of the {self.diverged.size} samples diverged: no {metric} to plot"
            )
        label = "finished samples" if self.diverged.any() else "samples"
        return metric_figure({label: values}, metric, self.joint_names, self.joint_kinds,
                             joints, fig)  # fmt: skip

    def to_dicts(self) -> list[dict[str, Any]]:
        """One dict per sample: the per-joint metric lists, `diverged`, `recorded`, `error`."""
        out = []
        for s in range(self.diverged.shape[0]):
            row: dict[str, Any] = {name: getattr(self, name)[s].tolist() for name in L.METRICS}
            row.update(
                diverged=bool(self.diverged[s]),
                recorded=int(self.recorded[s]),
                error=self.errors[s],
                path=self.path,
            )
            out.append(row)
        return out


def simulate_batch(
    loops: Sequence[tuple[Any, Any, Any, SimulationSettings]] | Sequence[LoopSpec],
    threads: int | None = None,
    unstable: Literal["refuse", "run"] = "refuse",
) -> BatchResult:
    """Metrics of many loops (plant, controller, reference, settings) compiled, in parallel.

    Every loop must compile (a `ConfigError` names the first that cannot) and all must share
    the number of joints and of control periods. Memory is O(samples × joints), plus the
    stages' random draws of one chunk of samples at a time. `unstable` as in `simulate`.
    """
    check_threads(threads)
    if isinstance(loops, str | bytes) or not isinstance(loops, Sequence | tuple | list):
        raise ArgumentTypeError(
            "loops must be a list of (plant, controller, reference, settings) tuples or of "
            f"LoopSpec, got {loops!r:.80}"
        )
    if len(loops) == 0:
        raise ConfigError("simulate_batch needs at least one loop; loops is empty")
    memo: dict[Any, Any] = {}  # samples that share a controller pack and check it once
    specs = []
    for k, item in enumerate(loops):
        if isinstance(item, LoopSpec):
            specs.append(item)
            continue
        if not isinstance(item, tuple | list) or len(item) != 4:
            raise ArgumentTypeError(
                f"loops[{k}] must be a (plant, controller, reference, settings) tuple or a "
                f"LoopSpec, got {item!r:.80}"
            )
        plant, controller, reference, settings = item
        check_loop_arguments(plant, controller, reference, where=f"loops[{k}]")
        specs.append(
            pack_loop(plant, controller, reference, settings, memo=memo, unstable=unstable)
        )
    for k, spec in enumerate(specs):
        why = spec.compiled_reason()
        if why is not None:
            raise ConfigError(f"batch sample {k} cannot be compiled: {why}")
    out = run_batch(specs, threads)
    errors: list[str | None] = []
    for k, spec in enumerate(specs):
        count, code, joint = (int(v) for v in out.status[k])
        if code == L.OK:
            errors.append(None)
            continue
        period = float(spec.floats[int(spec.ints[L.H_FSET]) + L.S_PERIOD])
        names = spec.slots[0].component.joint_names
        failure = failure_message(code, joint, float(out.values[k]), count * period, names)
        errors.append(predicted(failure, spec.warnings))
    metric = {name: out.metrics[:, m, :] for m, name in enumerate(L.METRICS)}
    model = specs[0].slots[0].component
    return BatchResult(
        rms_error=metric["rms_error"],
        max_error=metric["max_error"],
        steady_state_error=metric["steady_state_error"],
        disturbance_rms_error=metric["disturbance_rms_error"],
        control_effort=metric["control_effort"],
        diverged=out.status[:, 1] != L.OK,
        recorded=out.status[:, 0],
        errors=tuple(errors),
        joint_names=tuple(model.joint_names),
        joint_kinds=tuple(getattr(k, "value", k) for k in model.joint_kinds),
    )
