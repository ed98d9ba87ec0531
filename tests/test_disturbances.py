"""Eq. (18) against hand-computed values, and the other disturbance terms."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ndob.disturbances import (
    ConstantTorque,
    DisturbanceSum,
    EndEffectorWrench,
    SinusoidalTorque,
    StepTorque,
    StribeckFriction,
)
from ndob.errors import ConfigError
from ndob.models import Scara


def test_stribeck_hand_values():
    f = StribeckFriction(coulomb=(0.49,), static=(3.5,), viscous=(0.15,), stribeck_velocity=(0.19,))
    # v = 0.19: exp(-1) = 0.36788; 0.49(1 - 0.36788) + 3.5·0.36788 + 0.15·0.19
    expected = 0.49 * (1 - math.exp(-1)) + 3.5 * math.exp(-1) + 0.15 * 0.19
    assert f.friction_torque(np.array([0.19]))[0] == pytest.approx(expected, rel=1e-12)
    assert expected == pytest.approx(1.6258, abs=1e-4)  # by hand: 0.3097 + 1.2876 + 0.0285
    # v = -0.5: exp(-(0.5/0.19)^2) = 9.8e-4
    e = math.exp(-((0.5 / 0.19) ** 2))
    assert f.friction_torque(np.array([-0.5]))[0] == pytest.approx(
        -(0.49 * (1 - e) + 3.5 * e) - 0.075, rel=1e-12
    )
    # far above the Stribeck velocity, Coulomb plus viscous: 0.49 + 0.15·2
    assert f.friction_torque(np.array([2.0]))[0] == pytest.approx(0.79, rel=1e-9)
    assert f.friction_torque(np.array([0.0]))[0] == 0.0


def test_friction_opposes_motion():
    f = StribeckFriction()
    dq = np.array([0.3, -0.2, 0.05, -1.0])
    tau_d = f.torque(0.0, np.zeros(4), dq, Scara())
    assert np.all(np.sign(tau_d) == -np.sign(dq))
    assert np.all(tau_d * dq < 0)  # dissipative


def test_smooth_sign_approximates_sign():
    exact = StribeckFriction()
    smooth = StribeckFriction(smooth_epsilon=1e-3)
    dq = np.array([0.1, -0.2, 0.05, -0.3])
    np.testing.assert_allclose(smooth.friction_torque(dq), exact.friction_torque(dq), rtol=1e-6)
    assert (
        smooth.friction_torque(np.array([1e-4, 0, 0, 0]))[0]
        < exact.friction_torque(np.array([1e-4, 0, 0, 0]))[0]
    )


def test_payload_schedule_and_breakpoints():
    w = EndEffectorWrench.payload((10.0, 5.0), (7.0,))
    scara = Scara()
    q = np.zeros(4)
    assert w.torque(6.999, q, q, scara)[2] == pytest.approx(10.0)
    assert w.torque(7.0, q, q, scara)[2] == pytest.approx(5.0)
    assert w.breakpoints(20.0) == (7.0,)
    assert w.breakpoints(5.0) == ()


def test_joint_torques_and_sum():
    scara = Scara()
    z = np.zeros(4)
    c = ConstantTorque((1.0, 2.0, 3.0, 4.0))
    s = StepTorque(1.0, (0.0,) * 4, (1.0,) * 4)
    sin = SinusoidalTorque((2.0,) * 4, (0.5,) * 4)
    total = DisturbanceSum((c, s, sin))
    t = 1.5
    expected = np.array([1, 2, 3, 4]) + 1.0 + 2.0 * math.sin(2 * math.pi * 0.5 * t)
    np.testing.assert_allclose(total.torque(t, z, z, scara), expected)
    assert total.breakpoints(10.0) == (1.0,)


def test_bad_disturbances():
    with pytest.raises(ConfigError, match="same length"):
        StribeckFriction(
            coulomb=(1.0,), static=(1.0, 2.0), viscous=(0.0,), stribeck_velocity=(1.0,)
        )
    with pytest.raises(ConfigError, match="non-negative"):
        StribeckFriction(coulomb=(-1.0,), static=(1.0,), viscous=(0.0,), stribeck_velocity=(1.0,))
    with pytest.raises(ConfigError, match="start at 0"):
        EndEffectorWrench((1.0,), ((0, 0, 1),))
