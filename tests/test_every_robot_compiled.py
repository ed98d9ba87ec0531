"""Every bundled robot, and a robot loaded from a user's URDF, runs the paper's observer on
the compiled path with both of its discretisations, and the compiled run equals the
interpreted run of the same composed loop (the Python path is the reference here: it runs
the same kernels as plain Python, the model's dynamics through Pinocchio-tested code).

α (and, for forward Euler, the control period) is chosen per robot from its own mass
matrix so that the sampled-data check of the observer (`ndob.analysis.sampled`) accepts the
loop: forward Euler needs α λ_max(M⁻¹) T and the coupling term's T λ_max(M⁻¹) well below 2
(the PUMA's rigid wrist, 4e-5 kg·m², needs T of a few µs); backward Euler runs at 1 kHz
with any α large enough for the coupling term on that wrist. The loops are compiled side by side first (`compile_ahead`), as a study does.
"""

from __future__ import annotations

import numpy as np
import pytest

from loop_cases import ATOL
from ndob import simulate
from ndob.controllers import ComputedTorque, DisturbanceCompensated
from ndob.disturbances import ConstantTorque
from ndob.models import available, from_urdf, load
from ndob.observers import PaperObserver
from ndob.references import Sinusoid
from ndob.simulation import RigidBodyPlant, SimulationSettings
from ndob.simulation.run import compile_ahead

PERIOD = 1e-3
STEPS = 20
ROBOTS = [*sorted(available()), "user_urdf"]
SCHEMES = ("euler", "implicit")
ARM3_URDF = """<?xml version="1.0"?>
<robot name="arm3">
  <link name="base"/>
  <link name="l1"><inertial><origin xyz="0 0 0.1"/><mass value="2.0"/>
    <inertia ixx="0.02" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.01"/></inertial></link>
  <link name="l2"><inertial><origin xyz="0.2 0 0"/><mass value="1.5"/>
    <inertia ixx="0.005" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.02"/></inertial></link>
  <link name="slide"><inertial><origin xyz="0.1 0 0"/><mass value="1.0"/>
    <inertia ixx="0.003" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>
  <link name="tool"/>
  <joint name="yaw" type="revolute"><parent link="base"/><child link="l1"/>
    <origin xyz="0 0 0.2"/><axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="50" velocity="5"/></joint>
  <joint name="pitch" type="revolute"><parent link="l1"/><child link="l2"/>
    <origin xyz="0 0 0.2"/><axis xyz="0 1 0"/><limit lower="-3" upper="3" effort="50" velocity="5"/></joint>
  <joint name="reach" type="prismatic"><parent link="l2"/><child link="slide"/>
    <origin xyz="0.4 0 0"/><axis xyz="1 0 0"/><limit lower="-0.2" upper="0.2" effort="50" velocity="1"/></joint>
  <joint name="tool_joint" type="fixed"><parent link="slide"/><child link="tool"/>
    <origin xyz="0.2 0 0"/></joint>
</robot>
"""


def _robot(name: str, folder):  # type: ignore[no-untyped-def]
    if name == "user_urdf":
        path = folder / "arm3.urdf"
        path.write_text(ARM3_URDF)
        return from_urdf(path, tool_frame="tool")
    return load(name)


def _loop(model, discretization: str):  # type: ignore[no-untyped-def]
    n = model.n_joints
    q0 = np.full(n, 0.1)
    smallest = float(np.linalg.eigvalsh(model.mass_matrix(q0))[0])
    if discretization == "euler":  # T λ_max(M⁻¹) ≤ 0.1 and α T λ_max(M⁻¹) = 0.05
        period = min(PERIOD, 0.1 * smallest)
        alpha = 0.05 * smallest / period
    else:  # an α at which forward Euler at 1 kHz is unstable, and ≥ 2T/λ_min for the coupling
        period = PERIOD
        alpha = 20.0 * smallest / period + 2.0 * period / smallest
    torque = ConstantTorque(tuple(0.1 * (j + 1) for j in range(n)))
    plant = RigidBodyPlant(model, torque, step=period / 4)
    law = ComputedTorque.create(model, 25.0, 10.0)
    observer = PaperObserver(model, alpha, 4.0, discretization=discretization)
    reference = Sinusoid.create(np.full(n, 0.05), np.full(n, 2.0), offset=q0)
    settings = SimulationSettings(duration=STEPS * period, control_period=period)
    return plant, DisturbanceCompensated(law, observer), reference, settings, q0


@pytest.fixture(scope="module")
def loops(tmp_path_factory):  # type: ignore[no-untyped-def]
    folder = tmp_path_factory.mktemp("urdf")
    out = {(name, s): _loop(_robot(name, folder), s) for name in ROBOTS for s in SCHEMES}
    compile_ahead([parts[:4] for parts in out.values()])
    return out


@pytest.mark.parametrize("discretization", SCHEMES)
@pytest.mark.parametrize("name", ROBOTS)
def test_every_robot_runs_the_paper_observer_compiled(loops, name, discretization) -> None:  # type: ignore[no-untyped-def]
    plant, ctrl, ref, settings, q0 = loops[name, discretization]
    compiled = simulate(plant, ctrl, ref, settings, initial_position=q0)
    assert compiled.metadata["path"] == "compiled", compiled.metadata["path_reason"]
    assert not compiled.diverged
    python = simulate(plant, ctrl, ref, settings, initial_position=q0, path="python")
    assert python.metadata["path"] == "python"
    for series in ("q", "dq", "tau", "tau_hat"):
        a, b = getattr(compiled, series), getattr(python, series)
        scale = max(1.0, float(np.abs(b).max()))
        np.testing.assert_allclose(a, b, rtol=0, atol=1e3 * ATOL * scale, err_msg=series)


# --- every sensing and actuation stage, friction with memory, Karnopp and a collision --------


def _realistic(model):  # type: ignore[no-untyped-def]
    """The paper's observer (implicit) with every stage of `ndob.sensing` on, LuGre friction
    (σ₀, σ₁ from the robot's lightest mode so that `LuGreFriction.check_plant` accepts the
    0.25 ms plant step), Karnopp's stick and a tool collision; 1 kHz, 20 control periods."""
    from ndob.disturbances import Collision, DisturbanceSum, KarnoppFriction, LuGreFriction
    from ndob.sensing import (
        CommandDelay,
        CommandLoss,
        CommandLowPass,
        EncoderQuantisation,
        SensorDelay,
        SensorLoss,
        TorqueRateLimit,
        VelocityEstimator,
    )
    from ndob.simulation import SensorNoise

    n = model.n_joints
    q0 = np.full(n, 0.1)
    step = PERIOD / 4
    light = float(np.linalg.eigvalsh(np.linalg.inv(model.mass_matrix(q0)))[-1])
    lugre = LuGreFriction(
        bristle_stiffness=(min(1e4, 0.25 * (2.0 / step) ** 2 / light),),
        bristle_damping=(min(15.0, 1.0 / (step * light)),),
        viscous=(0.0,),
        coulomb=(0.2,),
        static=(0.3,),
        stribeck_velocity=(0.01,),
    )
    stick = KarnoppFriction((0.1,), (0.2,), (0.01,), (0.05,), stick_window=1e-3)
    collision = Collision(times=(0.005,), durations=(0.005,), wrenches=((5.0, 0.0, -5.0),))
    plant = RigidBodyPlant(model, DisturbanceSum((lugre, stick, collision)), step=step)
    smallest = 1.0 / light
    law = ComputedTorque.create(model, 25.0, 10.0)
    alpha = 20.0 * smallest / PERIOD + 2.0 * PERIOD / smallest
    observer = PaperObserver(model, alpha, 4.0, discretization="implicit")
    reference = Sinusoid.create(np.full(n, 0.05), np.full(n, 2.0), offset=q0)
    settings = SimulationSettings(
        duration=STEPS * PERIOD,
        control_period=PERIOD,
        noise=SensorNoise(1e-5, 1e-3, seed=3),
        torque_limit=50.0,
        sensing=(
            EncoderQuantisation.from_counts(model, 2**18),
            VelocityEstimator("savitzky_golay", window=5, order=2),
            SensorDelay(1),
            SensorLoss(0.05, seed=4),
        ),
        actuation=(
            CommandLowPass(100.0),
            TorqueRateLimit(1000.0),
            CommandDelay(1),
            CommandLoss(0.05, seed=5),
        ),
    )
    return plant, DisturbanceCompensated(law, observer), reference, settings, q0


@pytest.fixture(scope="module")
def realistic_loops(tmp_path_factory):  # type: ignore[no-untyped-def]
    folder = tmp_path_factory.mktemp("urdf_realistic")
    out = {name: _realistic(_robot(name, folder)) for name in ROBOTS}
    compile_ahead([parts[:4] for parts in out.values()])
    return out


@pytest.mark.parametrize("name", ROBOTS)
def test_every_robot_runs_every_stage_and_friction_with_memory_compiled(
    realistic_loops, name
) -> None:  # type: ignore[no-untyped-def]
    plant, ctrl, ref, settings, q0 = realistic_loops[name]
    compiled = simulate(plant, ctrl, ref, settings, initial_position=q0)
    assert compiled.metadata["path"] == "compiled", compiled.metadata["path_reason"]
    assert not compiled.diverged
    assert [s["stage"] for s in compiled.metadata["sensing"]] == [
        "EncoderQuantisation",
        "VelocityEstimator",
        "SensorDelay",
        "SensorLoss",
    ]
    python = simulate(plant, ctrl, ref, settings, initial_position=q0, path="python")
    for series in ("q", "dq", "tau", "tau_d", "tau_hat"):
        a, b = getattr(compiled, series), getattr(python, series)
        scale = max(1.0, float(np.abs(b).max()))
        np.testing.assert_allclose(a, b, rtol=0, atol=1e3 * ATOL * scale, err_msg=series)
