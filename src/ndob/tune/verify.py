"""Measure a recommendation in the simulated closed loop (docs/tuning.md, "Verification").

For one observer in a `Setup` (the plant equal to the model, computed torque holding q₀):

- **delay**: noise off, a step Δ of τ_d at `step_time` (a control instant); the time until
  τ̂_j first reaches 63 % of Δ_j (`ndob.tune.predict.crossing_time`, the prediction's own
  definition), the slowest joint;
- **noise**: the sensor noise on, τ_d = 0; the standard deviation of τ̂_j − τ_d,j per joint
  from `settle` s on.

Both runs share one compiled structure (the noise stage is kept with zero deviations in the
first, the step term is there with a zero step in the second).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ndob._validate import FloatArray
from ndob.controllers import DisturbanceCompensated
from ndob.disturbances import StepTorque
from ndob.references import Step
from ndob.simulation import RigidBodyPlant, SimulationSettings, simulate
from ndob.simulation.settings import SensorNoise
from ndob.tune.predict import FRACTION, PerJoint, Setup, crossing_time


@dataclass(frozen=True)
class Measurement(PerJoint):
    """The measured delays (s, per joint) and τ̂ noise (per joint)."""

    delays: FloatArray
    noise: FloatArray


def _run(
    setup: Setup,
    observer: Any,
    step: FloatArray,
    noise: bool,
    duration: float,
    step_time: float,
    seed: int,
) -> Any:
    n = setup.n_joints
    model = setup.model
    disturbance = StepTorque(step_time, tuple([0.0] * n), tuple(float(v) for v in step))
    plant = RigidBodyPlant(model, disturbance, step=setup.control_period / 4.0)
    q0 = tuple(float(v) for v in setup.q0)
    reference = Step.create(q0, q0, [duration] * n)
    sensed = SensorNoise(
        tuple(setup.position_std) if noise else 0.0,
        tuple(setup.velocity_std) if noise else 0.0,
        seed=seed,
        keep_stage=True,
    )
    settings = SimulationSettings(
        duration=duration, control_period=setup.control_period, noise=sensed
    )
    return simulate(plant, DisturbanceCompensated(setup.law, observer), reference, settings)


def measure(
    setup: Setup,
    observer: Any,
    step: FloatArray,
    delay_duration: float,
    noise_duration: float,
    settle: float = 0.5,
    step_time: float = 0.1,
    seed: int = 0,
) -> Measurement:
    """Simulate `observer` in `setup` twice (module docs) and measure delay and noise."""
    step = np.asarray(step, dtype=float)
    quiet = _run(setup, observer, step, False, step_time + delay_duration, step_time, seed)
    after = quiet.t >= step_time - 0.5 * setup.control_period
    delays = crossing_time(quiet.tau_hat[after], FRACTION * step, setup.control_period)
    noisy = _run(setup, observer, np.zeros_like(step), True, noise_duration, noise_duration, seed)
    window = noisy.t >= settle
    noise = np.std(noisy.tau_hat[window] - noisy.tau_d[window], axis=0)
    return Measurement(delays, noise)


@dataclass(frozen=True)
class Check:
    """One family's prediction against its measurement: the slowest joint's delay, the
    noisiest joint's σ, and the largest relative error over the joints of each."""

    family: str
    bandwidth: float
    predicted_delay: float
    measured_delay: float
    predicted_noise: float
    measured_noise: float
    delay_error: float
    noise_error: float


def verify(
    result: Any, delay_duration: float = 0.5, noise_duration: float = 20.0, seed: int = 0
) -> list[Check]:
    """`measure` every recommendation of a `TuningResult` against its prediction."""
    setup = result.setup
    step = result.requirement.steps(setup.n_joints)
    out = []
    for rec in result.recommendations:
        if not rec.found:
            continue
        p = rec.prediction
        m = measure(
            setup,
            rec.family.build(setup, rec.bandwidth),
            step,
            delay_duration,
            noise_duration,
            seed=seed,
        )
        moved = step != 0.0
        j = int(np.argmax(p.noise))
        out.append(
            Check(
                rec.family.kind,
                float(rec.bandwidth),
                p.delay,
                m.delay,
                float(p.noise[j]),
                float(m.noise[j]),
                float(np.max(np.abs(m.delays[moved] / p.delays[moved] - 1.0))),
                float(np.max(np.abs(m.noise / p.noise - 1.0))),
            )
        )
    return out


def markdown(rows: dict[str, list[Check]]) -> str:
    """The predicted-against-measured table, robot × family."""
    lines = [
        "| robot | family | ω (rad/s) | delay predicted | delay measured | τ̂ σ predicted "
        "(noisiest joint) | τ̂ σ measured | largest error, delay / σ (over joints) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for robot, checks in rows.items():
        for c in checks:
            lines.append(
                f"| {robot} | {c.family} | {c.bandwidth:.4g} | {c.predicted_delay * 1e3:.2f} ms "
                f"| {c.measured_delay * 1e3:.2f} ms | {c.predicted_noise:.4g} "
                f"| {c.measured_noise:.4g} | {100 * c.delay_error:.1f} % / "
                f"{100 * c.noise_error:.1f} % |"
            )
    return "\n".join(lines)
