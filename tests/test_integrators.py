"""RK4's global error shrinks at order 4 on a smooth case (fit of the error-vs-step slope)."""

from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp

from ndob.models import Scara
from ndob.simulation import RigidBodyPlant, rk4_interval


def test_rk4_order_on_harmonic_oscillator():
    f = lambda t, x: np.array([x[1], -4.0 * x[0]])  # noqa: E731
    exact = np.array([np.cos(2.0 * 1.0), -2.0 * np.sin(2.0)])  # x(0) = (1, 0), ω = 2, t = 1
    steps = np.array([0.1, 0.05, 0.025, 0.0125])
    errors = [
        np.abs(rk4_interval(f, 0.0, 1.0, np.array([1.0, 0.0]), h) - exact).max() for h in steps
    ]
    slope = np.polyfit(np.log(steps), np.log(errors), 1)[0]
    assert 3.8 < slope < 4.2


def test_rk4_order_on_scara_plant():
    """The free SCARA (constant torque, no friction) against a tight DOP853 solution."""
    plant = RigidBodyPlant(Scara(), step=1.0)
    torque = np.array([2.0, -1.0, 0.0, 0.05])
    q0, dq0 = np.array([0.1, 0.5, 0.0, 0.0]), np.array([0.5, -0.3, 0.0, 0.2])

    def rhs(t, x):
        return np.concatenate((x[4:], plant.acceleration(t, x[:4], x[4:], torque)))

    ref = solve_ivp(
        rhs, (0, 1.0), np.concatenate((q0, dq0)), method="DOP853", rtol=1e-13, atol=1e-13
    ).y[:, -1]
    steps = np.array([0.04, 0.02, 0.01, 0.005])
    errors = []
    for h in steps:
        p = RigidBodyPlant(Scara(), step=float(h))
        p.prepare(1.0)
        q, dq = p.advance(0.0, 1.0, q0, dq0, torque)
        errors.append(np.abs(np.concatenate((q, dq)) - ref).max())
    slope = np.polyfit(np.log(steps), np.log(errors), 1)[0]
    assert 3.7 < slope < 4.3, (slope, errors)
