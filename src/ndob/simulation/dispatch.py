"""One entry point that picks how a closed loop is run and records the choice.

- `mode="sampled"`: the digital loop of `ndob.simulation.loop`, run either by the compiled
  kernel of `ndob.fast` (closed-form models only) or by the Python loop. `path="auto"`
  takes the compiled kernel whenever it supports the configuration.
- `mode="continuous"`: the `solve_ivp` reference mode of `ndob.simulation.continuous`.

The path taken and the reason are stored in `result.metadata["path"]` / `["path_reason"]`;
a compiled run also records which kernel ran it in `["kernel"]` ("specialized": generated
for the loop's structure, or "generic"; see `ndob.fast.specialize`).
"""

from __future__ import annotations

from typing import Literal

from ndob.controllers.compensated import DisturbanceCompensated
from ndob.errors import ConfigError
from ndob.references import Reference
from ndob.results import SimulationResult
from ndob.simulation.continuous import simulate_continuous
from ndob.simulation.loop import simulate
from ndob.simulation.plant import Plant, RigidBodyPlant
from ndob.simulation.settings import SimulationSettings

Path = Literal["auto", "python", "compiled"]


def choose_path(
    plant: Plant,
    controller: DisturbanceCompensated,
    reference: Reference,
    settings: SimulationSettings,
    path: Path,
) -> tuple[str, str]:
    """("compiled" | "python", reason)."""
    if path == "python":
        return "python", "requested"
    try:
        from ndob import fast
    except ImportError as exc:  # numba missing or the kernel failed to import
        if path == "compiled":
            raise ConfigError(f"the compiled path is unavailable: {exc}") from exc
        return "python", f"compiled path unavailable: {exc}"
    ok, reason = fast.supports(plant, controller, reference, settings)
    if ok:
        return "compiled", reason or "supported"
    if path == "compiled":
        raise ConfigError(f"the compiled path does not support this configuration: {reason}")
    return "python", reason


def run_closed_loop(
    plant: Plant,
    controller: DisturbanceCompensated,
    reference: Reference,
    settings: SimulationSettings,
    mode: Literal["sampled", "continuous"] = "sampled",
    path: Path = "auto",
    metadata: dict[str, object] | None = None,
) -> SimulationResult:
    """Run the closed loop in `mode` through `path` (see module docs)."""
    meta = dict(metadata or {})
    if mode == "continuous":
        if not isinstance(plant, RigidBodyPlant):
            raise ConfigError("the continuous-time mode needs ndob's rigid-body plant")
        meta.update(path="python", path_reason="continuous mode")
        return simulate_continuous(plant, controller, reference, settings, metadata=meta)
    chosen, reason = choose_path(plant, controller, reference, settings, path)
    meta.update(path=chosen, path_reason=reason)
    if chosen == "compiled":
        from ndob import fast

        return fast.simulate_compiled(plant, controller, reference, settings, metadata=meta)
    return simulate(plant, controller, reference, settings, metadata=meta)
