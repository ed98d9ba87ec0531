"""Simulated known answers for excitation and payload identification (issue 18).

A Panda plant whose links are ±20 % off the URDF's (masses and rotational inertias scaled
per link: still a physical body), with Stribeck or LuGre friction, tracks a
`design_excitation` trajectory under computed torque (the controller has the plain URDF
model and knows neither the payload nor the friction). The log holds what a Panda
reports: q, q̇ and τ_J, the torque its joints apply, which is the controller's command here
(no actuator stages): friction is then part of what τ_J does beyond the rigid bodies.

The payload is added to the plant's last link with Pinocchio's own `Inertia` algebra (not
with the code under test): a 1.5 kg box of 10 × 8 × 6 cm whose centre of mass sits 5 cm
from the tool point.
"""

from __future__ import annotations

import copy
import functools

import numpy as np
import pinocchio as pin

#: Panda acceleration limits (rad/s²), from Franka's published joint limits.
PANDA_ACCELERATION = (15.0, 7.5, 10.0, 12.5, 15.0, 20.0, 20.0)
PAYLOAD_MASS = 1.5
PAYLOAD_COM = np.array([0.03, 0.0, 0.04])  # in the tool frame, m
PAYLOAD_BOX = np.array([0.10, 0.08, 0.06])  # m
#: Sensor noise of the "noisy" logs: q (rad), q̇ (rad/s), τ (N·m), standard deviations.
NOISE = (1e-5, 2e-3, 0.1)
DURATION = 4.0  # one period of the test's excitation
CONTROL_PERIOD = 1e-3


def payload_inertia() -> pin.Inertia:
    m, (a, b, c) = PAYLOAD_MASS, PAYLOAD_BOX
    about_com = m / 12.0 * np.diag([b * b + c * c, a * a + c * c, a * a + b * b])
    return pin.Inertia(m, PAYLOAD_COM, about_com)


@functools.lru_cache(maxsize=1)
def excitation():  # type: ignore[no-untyped-def]
    """The test's excitation: 5 harmonics of 0.25 Hz on the Panda (one restart: seconds)."""
    from ndob.identify.excite import design_excitation
    from ndob.models import load

    return design_excitation(
        load("panda"),
        harmonics=5,
        base_frequency=0.25,
        acceleration_limits=PANDA_ACCELERATION,
        margin=0.2,
        offset="middle",
        seed=3,
        restarts=1,
        samples_per_period=40,
    )


@functools.lru_cache(maxsize=1)
def plants():  # type: ignore[no-untyped-def]
    """(unloaded plant, loaded plant): the perturbed Panda without and with the payload."""
    from ndob.models import load, scaled
    from ndob.models.pinocchio_model import PinocchioModel

    panda = load("panda")
    rng = np.random.default_rng(5)
    unloaded = scaled(panda, rng.uniform(0.8, 1.2, 7), rng.uniform(0.8, 1.2, 7))
    pm = copy.deepcopy(unloaded.pin_model)
    frame = pm.frames[unloaded.frame_id("tool")]
    pm.inertias[frame.parentJoint] = pm.inertias[frame.parentJoint] + frame.placement.act(
        payload_inertia()
    )
    return unloaded, PinocchioModel(pm, tool_frame=unloaded.tool_frame, name="panda+load")


def stribeck():  # type: ignore[no-untyped-def]
    from ndob.disturbances import StribeckFriction

    return StribeckFriction(
        coulomb=(0.5,) * 4 + (0.2,) * 3,
        static=(0.8,) * 4 + (0.3,) * 3,
        viscous=(0.2,) * 7,
        stribeck_velocity=(0.05,) * 7,
    )


def lugre():  # type: ignore[no-untyped-def]
    from ndob.disturbances import LuGreFriction

    return LuGreFriction.matching(stribeck(), bristle_stiffness=1e4, bristle_damping=20.0)


@functools.lru_cache(maxsize=8)
def simulated_log(loaded: bool, friction: str, noisy: bool, seed: int = 0):  # type: ignore[no-untyped-def]
    """The `RobotLog` of one period of the excitation on the plant (module docs)."""
    from ndob import simulate
    from ndob.controllers import ComputedTorque, DisturbanceCompensated
    from ndob.logs import RobotLog
    from ndob.models import load
    from ndob.observers.nonlinear import NoObserver
    from ndob.simulation import RigidBodyPlant, SimulationSettings

    panda = load("panda")
    model = plants()[1 if loaded else 0]
    term = stribeck() if friction == "stribeck" else lugre()
    law = ComputedTorque.create(panda, 2500.0, 100.0)
    result = simulate(
        RigidBodyPlant(model, term, step=5e-4),
        DisturbanceCompensated(law, NoObserver(7)),
        excitation().reference,
        SimulationSettings(duration=DURATION, control_period=CONTROL_PERIOD),
    )
    q, dq, tau = result.q.copy(), result.dq.copy(), result.tau.copy()
    if noisy:
        rng = np.random.default_rng(seed)
        for arr, std in zip((q, dq, tau), NOISE, strict=True):
            arr += rng.normal(0.0, std, arr.shape)
    return RobotLog(result.t, q, tau, panda.joint_names, dq=dq, source="simulation")


def pinocchio_log(
    model, trajectory, duration: float, rate: float = 1000.0, tau_noise: float = 0.0, seed: int = 0
):  # type: ignore[no-untyped-def]
    """A log whose torque is Pinocchio's inverse dynamics of `model` along `trajectory`
    (a function t → (q, q̇, q̈)), exactly, plus white noise of `tau_noise` N·m on τ."""
    from ndob.logs import RobotLog

    t = np.arange(int(round(duration * rate)) + 1) / rate
    pm, data = model.pin_model, model.pin_model.createData()
    q, dq, tau = (np.empty((t.size, model.n_joints)) for _ in range(3))
    for k, s in enumerate(t):
        q[k], dq[k], ddq = trajectory(s)
        tau[k] = pin.rnea(pm, data, q[k], dq[k], ddq)
    if tau_noise:
        tau += np.random.default_rng(seed).normal(0.0, tau_noise, tau.shape)
    return RobotLog(t, q, tau, model.joint_names, dq=dq, source="pinocchio")


def reference_trajectory(reference):  # type: ignore[no-untyped-def]
    """t → (q, q̇, q̈) of an ndob reference."""

    def at(t: float):  # type: ignore[no-untyped-def]
        r = reference.evaluate(t)
        return np.array(r.position), np.array(r.velocity), np.array(r.acceleration)

    return at
