"""`supports` and `simulate_compiled`: the compiled path behind `simulate(..., path=...)`.

`simulate_compiled` returns the same `SimulationResult` as `ndob.simulation.loop.simulate`
(same arrays, the same metadata assembled by the same code, plus `"path": "compiled"` and
`"kernel"`: "specialized" when the loop ran in the kernel generated for its structure,
`ndob.fast.specialize`, else "generic") and raises the same `SimulationDiverged`, with the
partial result in `.partial`.
"""

from __future__ import annotations

import numpy as np

from ndob._validate import FloatArray
from ndob.errors import ConfigError
from ndob.fast import layout as L
from ndob.fast import specialize
from ndob.fast.kernel_run import run_loop
from ndob.fast.lower import LoweredLoop, Unsupported, lower
from ndob.references import Reference
from ndob.results import SimulationResult
from ndob.simulation.loop import _assemble, _Recorder, diverged
from ndob.simulation.plant import Plant
from ndob.simulation.settings import SimulationSettings


def supports(
    plant: Plant, controller: object, reference: Reference, settings: SimulationSettings
) -> tuple[bool, str]:
    """(True, "") when the compiled kernel can run this loop, else (False, the reason).

    An invalid configuration (joints that disagree, bad noise shapes) raises the same
    error as the Python loop would.
    """
    lowered = lower(plant, controller, reference, settings)
    if isinstance(lowered, Unsupported):
        return False, lowered.reason
    return True, ""


def failure_message(code: int, joint: int, value: float, t: float, names: tuple[str, ...]) -> str:
    """The Python loop's description of a divergence (see `ndob.simulation.loop._check`)."""
    if code == L.BAD_STATE:
        return f"observer state is non-finite at t = {t:.6g} s"
    label = "q" if code == L.BAD_Q else "dq"
    return f"{label}[{names[joint]}] = {value:.3g} at t = {t:.6g} s"


def choose_kernel(lowered: LoweredLoop, kernel: str) -> tuple[object, str]:
    """(the `run_loop` to use, its label) for `kernel` = "auto", "specialized" or "generic"."""
    module = specialize.select(lowered.ints, kernel)
    return (run_loop, "generic") if module is None else (module.run_loop, "specialized")


def run_lowered(
    lowered: LoweredLoop, kernel: str = "auto"
) -> tuple[np.ndarray, int, int, int, float, str]:
    """(record (7, N+1, n), count, code, joint, value, kernel label) of one lowered loop."""
    run, label = choose_kernel(lowered, kernel)
    record = np.zeros((len(L.RECORDED), lowered.steps + 1, lowered.n_joints))
    metrics = np.zeros((L.N_METRICS, lowered.n_joints))
    count, code, joint, value = run(  # type: ignore[operator]
        lowered.ints,
        lowered.floats,
        lowered.initial_position,
        lowered.initial_velocity,
        lowered.noise(),
        record,
        metrics,
        np.zeros(L.workspace_size(lowered.n_joints)),
    )
    return record, int(count), int(code), int(joint), float(value), label


def simulate_compiled(
    plant: Plant,
    controller: object,
    reference: Reference,
    settings: SimulationSettings,
    initial_position: FloatArray | None = None,
    initial_velocity: FloatArray | None = None,
    metadata: dict[str, object] | None = None,
    kernel: str = "auto",
) -> SimulationResult:
    """Run the sampled-data loop in the compiled kernel; same contract as `simulate`.

    `kernel`: "auto" (the specialised kernel when the structure has one, else the generic
    one), "specialized" or "generic". Raises `ConfigError` when the configuration has no
    compiled form (see `supports`).
    """
    lowered = lower(plant, controller, reference, settings, initial_position, initial_velocity)
    if isinstance(lowered, Unsupported):
        raise ConfigError(
            f"the compiled path does not support this configuration: {lowered.reason}"
        )
    record, count, code, joint, value, label = run_lowered(lowered, kernel)
    n, period = lowered.n_joints, settings.control_period
    rec = _Recorder(0, n)
    rec.t = np.arange(lowered.steps + 1) * period  # type: ignore[assignment]
    rec.arrays = dict(zip(L.RECORDED, record, strict=True))
    rec.count = count
    failure = None
    if code != L.OK:
        t_fail = (count - 1) * period + period
        failure = failure_message(code, joint, value, t_fail, plant.model.joint_names)
    meta = {**(metadata or {}), "path": "compiled", "kernel": label}
    result = _assemble(rec, plant, controller, settings, meta, failure)  # type: ignore[arg-type]
    if failure is not None:
        raise diverged(failure, float(rec.t[rec.count - 1] + period), result)
    return result
