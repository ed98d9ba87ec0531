"""The continuous-time reference mode: plant, controller and observer integrated together.

The closed loop is one ODE in X = (q, q̇, x_obs):

    q̇ = q̇,   M q̈ = τ + τ_d − C q̇ − G,   ẋ_obs = observer.derivative(x_obs, sample, τ)

with τ = law(sample) − τ̂_d(x_obs) evaluated continuously (no zero-order hold, no noise)
and the observer seeing the true acceleration. It is integrated by scipy's `solve_ivp`,
split at every breakpoint of the reference and the plant, and sampled at the control
instants. Use it to check the sampled-data loop: as T → 0 the two agree.
"""

from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp

from ndob._validate import FloatArray
from ndob.contracts import Reference
from ndob.controllers.compensated import DisturbanceCompensated
from ndob.engine.spec import initial_state, same_model
from ndob.errors import ConfigError, SimulationDiverged
from ndob.results import SERIES, SimulationResult
from ndob.sample import Sample
from ndob.simulation.plant import RigidBodyPlant
from ndob.simulation.record import assemble
from ndob.simulation.settings import SimulationSettings


def simulate_continuous(
    plant: RigidBodyPlant,
    controller: DisturbanceCompensated,
    reference: Reference,
    settings: SimulationSettings,
    rtol: float = 1e-9,
    atol: float = 1e-11,
    method: str = "DOP853",
    metadata: dict[str, object] | None = None,
) -> SimulationResult:
    """Integrate the continuous-time closed loop (see module docs); same result layout."""
    model = plant.model
    n = model.n_joints
    if controller.n_joints != n or reference.n_joints != n:
        raise ConfigError("plant, controller and reference must have the same number of joints")
    if settings.noise.enabled or settings.torque_limit is not None:
        raise ConfigError(
            "the continuous-time mode has no sensor noise or saturation; turn them off"
        )
    if settings.sensing or settings.actuation:
        raise ConfigError(
            "the continuous-time mode has no sensing or actuation stages (they act on samples); "
            "remove them or use the sampled-data mode"
        )
    if not isinstance(plant, RigidBodyPlant):
        raise ConfigError("the continuous-time mode needs ndob's RigidBodyPlant")
    exact_disturbance = same_model(plant.model, controller.model)

    def sample_at(t: float, x: FloatArray, ddq: FloatArray) -> Sample:
        ref = reference.evaluate(t)
        return Sample(t, x[:n], x[n : 2 * n], ddq, ref.position, ref.velocity, ref.acceleration)

    def closed_loop(t: float, x: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray, Sample]:
        sample = sample_at(t, x, np.zeros(n))
        obs = x[2 * n :]
        out = controller.continuous_output(obs, sample)
        ddq = plant.acceleration(t, x[:n], x[n : 2 * n], out.torque)
        sample = sample_at(t, x, ddq)
        return out.torque, out.disturbance_estimate, ddq, sample

    def rhs(t: float, x: FloatArray) -> FloatArray:
        tau, _, ddq, sample = closed_loop(t, x)
        return np.concatenate((x[n : 2 * n], ddq, controller.derivative(x[2 * n :], sample, tau)))

    ref0 = reference.evaluate(0.0)
    q0, dq0 = initial_state(reference, n)
    first = Sample(0.0, q0, dq0, np.zeros(n), ref0.position, ref0.velocity, ref0.acceleration)
    x = np.concatenate((q0, dq0, controller.continuous_initial_state(first)))
    grid = np.arange(settings.n_samples + 1) * settings.control_period
    breaks = sorted(
        {*plant.breakpoints(settings.duration), *reference.breakpoints(settings.duration)}
    )
    edges = [0.0, *[b for b in breaks if 0.0 < b < settings.duration], settings.duration]
    record = np.zeros((len(SERIES), len(grid), n))
    count = 0
    failure = None
    for a, b in zip(edges[:-1], edges[1:], strict=True):
        inside = grid[(grid >= a - 1e-12) & (grid < b - 1e-12)]
        if b == edges[-1]:
            inside = grid[grid >= a - 1e-12]
        sol = solve_ivp(rhs, (a, b), x, method=method, rtol=rtol, atol=atol, dense_output=True)
        if not sol.success:
            failure = f"solve_ivp failed on [{a:.6g}, {b:.6g}] s: {sol.message}"
            break
        for t in inside:
            xt = sol.sol(t) if t < b else sol.y[:, -1]
            tau, estimate, _, _ = closed_loop(float(t), xt)
            q, dq = xt[:n], xt[n : 2 * n]
            tau_d = plant.disturbance_torque(float(t), q, dq)
            if not exact_disturbance:
                ddq = plant.acceleration(float(t), q, dq, tau)
                tau_d = (
                    controller.model.mass_matrix(q) @ ddq
                    + controller.model.bias_forces(q, dq)
                    - tau
                )
            ref = reference.evaluate(float(t))
            row = (q, dq, ref.position, ref.velocity, tau, tau_d, estimate)
            for r, value in enumerate(row):
                record[r, count] = value
            count += 1
        x = sol.y[:, -1]
        if not np.all(np.isfinite(x)) or np.abs(x[: 2 * n]).max() > settings.state_bound:
            failure = f"state left the bound {settings.state_bound:g} by t = {b:.6g} s"
            break
    meta = {
        "mode": "continuous",
        "rtol": rtol,
        "atol": atol,
        "ivp_method": method,
        **(metadata or {}),
    }
    result = assemble(record, grid, count, plant, controller, settings, meta, failure)
    if failure is not None:
        raise SimulationDiverged(
            f"simulation diverged: {failure}",
            time=float(grid[max(count - 1, 0)]),
            variable="state",
            partial=result,
        )
    return result
