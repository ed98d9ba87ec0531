"""The momentum Kalman disturbance observer against the textbook filter, written here.

Reference case: one horizontal uniform rod, M = m = 1/3 kg·m², C = G = 0, so that
p = m q̇ and u = τ.
"""

from __future__ import annotations

import numpy as np
import pytest

from ndob import simulate
from ndob.controllers import ComputedTorque, DisturbanceCompensated
from ndob.disturbances import ConstantTorque, StepTorque
from ndob.errors import ConfigError
from ndob.models import load
from ndob.models.planar import uniform_rods
from ndob.observers.kalman import KALMAN, KalmanDisturbanceObserver
from ndob.references import Quintic, Sinusoid
from ndob.registry import BuildContext
from ndob.sample import Sample
from ndob.simulation import RigidBodyPlant, SimulationSettings

M = 1.0 / 3.0
TAU_D = 0.3  # N·m
T_STEP = 0.25  # s, a control instant
H = np.array([[1.0, 0.0]])


def rod():  # type: ignore[no-untyped-def]
    return uniform_rods(1, 1.0, 1.0, gravity_in_plane=False)


def textbook(period: float, qp: float, qd: float, r: float, p0: np.ndarray):  # type: ignore[no-untyped-def]
    """The filter's matrices and the two Riccati steps, as in any textbook."""
    a = np.array([[1.0, period], [0.0, 1.0]])
    q = np.diag([qp, qd])

    def correct(p):  # type: ignore[no-untyped-def]
        k = p @ H.T / (H @ p @ H.T + r)
        return k[:, 0], (np.eye(2) - k @ H) @ p

    def predict(p):  # type: ignore[no-untyped-def]
        return a @ p @ a.T + q

    return a, correct, predict


def covariance(state: np.ndarray) -> np.ndarray:
    """P of joint 0 from a one-joint state (p̂, d̂, P_pp, P_pd, P_dd)."""
    return np.array([[state[2], state[3]], [state[3], state[4]]])


def test_covariance_follows_the_riccati_recursion() -> None:
    """P after each `estimate` + `update` (Python API) equals the textbook
    P ← A (I − K H) P Aᵀ + Q, K = P Hᵀ (H P Hᵀ + r)⁻¹, from P₀."""
    period, qp, qd, r = 1e-3, 1e-6, 2e-3, 1e-4
    p0 = np.array([[2e-4, 1e-3], [1e-3, 0.5]])
    obs = KalmanDisturbanceObserver.create(
        rod(),
        qd,
        r,
        process_momentum=qp,
        initial_momentum=p0[0, 0],
        initial_cross=p0[0, 1],
        initial_disturbance=p0[1, 1],
    )
    _, correct, predict = textbook(period, qp, qd, r, p0)
    rng = np.random.default_rng(3)
    sample = Sample(
        0.0, np.zeros(1), np.zeros(1), np.zeros(1), np.zeros(1), np.zeros(1), np.zeros(1)
    )
    state = obs.initial_state(sample, period)
    np.testing.assert_array_equal(covariance(state), p0)
    p = p0
    for k in range(400):
        q, dq = rng.normal(size=1), rng.normal(size=1)
        sample = Sample(k * period, q, dq, np.zeros(1), q, dq, np.zeros(1))
        state = obs.step(state, sample, rng.normal(size=1), period)
        p = predict(correct(p)[1])
        np.testing.assert_allclose(covariance(state), p, rtol=1e-9, atol=0)


def test_step_disturbance_estimate_is_the_filter_recursion() -> None:
    """The compiled loop's τ̂_k = d̂_{k|k} equals the time-varying Kalman filter run here on
    the loop's own y_k = m q̇_k and u_k = τ_k, from x̂ = (m q̇₀, 0), P = P₀; and with the
    noise-free data it converges to the step disturbance."""
    period, qp, qd, r = 1e-3, 0.0, 1e-3, 1e-4
    p0 = np.diag([1e-4, 1.0])
    obs = KalmanDisturbanceObserver.create(rod(), qd, r, initial_disturbance=1.0)
    law = ComputedTorque.create(rod(), 25.0, 10.0)
    plant = RigidBodyPlant(rod(), StepTorque(T_STEP, (0.0,), (TAU_D,)), step=2.5e-4)
    settings = SimulationSettings(duration=1.5, control_period=period)
    res = simulate(plant, DisturbanceCompensated(law, obs), Sinusoid.create([0.2], [0.7]), settings)
    assert res.metadata["path"] == "compiled"
    a, correct, predict = textbook(period, qp, qd, r, p0)
    x, p = np.array([M * res.dq[0, 0], 0.0]), p0
    expected = np.zeros(len(res.t))
    for k in range(len(res.t)):
        gain, p = correct(p)
        x = x + gain * (M * res.dq[k, 0] - x[0])
        expected[k] = x[1]
        x = a @ x + np.array([period, 0.0]) * res.tau[k, 0]
        p = predict(p)
    np.testing.assert_allclose(res.tau_hat[:, 0], expected, rtol=0, atol=1e-9)
    assert np.abs(res.tau_hat[: int(T_STEP / period), 0]).max() < 1e-9  # before the step
    assert res.tau_hat[-1, 0] == pytest.approx(TAU_D, abs=1e-6)


@pytest.mark.parametrize(("omega", "period"), [(20.0, 1e-3), (300.0, 1e-3), (5.0, 0.1)])
def test_from_bandwidth_gives_that_bandwidth(omega: float, period: float) -> None:
    """The steady state of the textbook Riccati recursion (iterated here to its fixed point,
    no DARE) with the ratio q_d/r that `from_bandwidth` chose: both poles of (I − K̄ H) A
    have −ln|z|/T = ω, and P₀ is that steady state (so the covariance never moves)."""
    r = 2.5e-3
    obs = KalmanDisturbanceObserver.from_bandwidth(rod(), omega, sample_time=period, measurement=r)
    assert obs.sample_time == period and obs.process_momentum[0] == 0.0
    a, correct, predict = textbook(period, 0.0, obs.process_disturbance[0], r, np.eye(2))
    p = np.eye(2) * r
    for _ in range(200_000):
        new = predict(correct(p)[1])
        done = np.abs(new - p).max() <= 1e-15 * np.abs(p).max()
        p = new
        if done:
            break
    else:
        raise AssertionError("the Riccati recursion did not converge")
    gain, _ = correct(p)
    poles = np.linalg.eigvals((np.eye(2) - np.outer(gain, H[0])) @ a)
    np.testing.assert_allclose(-np.log(np.abs(poles)) / period, [omega, omega], rtol=1e-9)
    p0 = np.array(
        [
            [obs.initial_momentum[0], obs.initial_cross[0]],
            [obs.initial_cross[0], obs.initial_disturbance[0]],
        ]
    )
    np.testing.assert_allclose(p0, p, rtol=1e-9)


def test_matched_ratio_has_the_kalman_bucy_limit() -> None:
    """As ωT → 0 the filter tends to the Kalman–Bucy filter of ṗ = u + d, ḋ = w, whose
    poles −ω(1 ± j) need q_c/R = 4ω⁴; per period q_d = q_c T and r = R/T: q_d/r → 4ω⁴T²."""
    omega, period = 30.0, 1e-5
    obs = KalmanDisturbanceObserver.from_bandwidth(rod(), omega, sample_time=period)
    ratio = obs.process_disturbance[0] / obs.measurement[0]
    assert ratio == pytest.approx(4 * omega**4 * period**2, rel=1e-6)


def test_converges_on_the_panda() -> None:
    """Panda, computed torque, a quintic move over 1 s then a hold, constant τ_d, the filter
    matched to ω = 40 rad/s at T = 1 ms: once the arm holds, d̂ is within 1e-4 N·m of τ_d
    after 2.5 s."""
    model = load("panda")
    tau_d = (2.0, -1.5, 1.0, 0.8, -0.3, 0.2, 0.1)
    start = np.array([0.0, -0.5, 0.0, -2.0, 0.0, 1.5, 0.8])
    ref = Quintic.create(start, start + 0.3, 0.0, 1.0)
    plant = RigidBodyPlant(model, ConstantTorque(tau_d), step=5e-4)
    law = ComputedTorque.create(model, 100.0, 20.0)
    obs = KalmanDisturbanceObserver.from_bandwidth(model, 40.0, sample_time=1e-3)
    res = simulate(plant, DisturbanceCompensated(law, obs), ref, SimulationSettings(duration=2.5))
    assert res.metadata["path"] == "compiled"
    np.testing.assert_allclose(res.tau_hat[-1], tau_d, rtol=0, atol=1e-4)


def test_validation_and_scenario_keys() -> None:
    model = rod()
    assert KalmanDisturbanceObserver.error_order == 2
    for kwargs, name in (
        ({"measurement": 0.0}, "measurement"),
        ({"measurement": [1.0, 2.0]}, "measurement"),
        ({"process_disturbance": -1.0}, "process_disturbance"),
        ({"process_disturbance": float("nan")}, "process_disturbance"),
        ({"process_momentum": -1e-3}, "process_momentum"),
        ({"initial_disturbance": -1.0}, "initial_disturbance"),
        ({"initial_cross": 5.0}, "initial_cross"),
        ({"sample_time": 0.0}, "sample_time"),
    ):
        args = {"process_disturbance": 1e-3, "measurement": 1e-4, **kwargs}
        with pytest.raises(ConfigError, match=name):
            KalmanDisturbanceObserver.create(model, **args)  # type: ignore[arg-type]
    for bad in (0.0, -2.0, float("inf")):
        with pytest.raises(ConfigError, match="bandwidth"):
            KalmanDisturbanceObserver.from_bandwidth(model, bad)
    with pytest.raises(ConfigError, match="sample_time"):
        KalmanDisturbanceObserver.from_bandwidth(model, 10.0, sample_time=-1e-3)
    with pytest.raises(ConfigError, match="needs sample_time=T.*no default period"):
        KalmanDisturbanceObserver.from_bandwidth(model, 10.0)
    obs = KalmanDisturbanceObserver.from_bandwidth(model, 10.0, sample_time=2e-3)
    with pytest.raises(ConfigError, match="differs from the control period"):
        simulate(
            RigidBodyPlant(model),
            DisturbanceCompensated(ComputedTorque.create(model, 25.0, 10.0), obs),
            Sinusoid.create([0.1], [1.0]),
            SimulationSettings(duration=0.01, control_period=1e-3),
        )
    sample = Sample(
        0.0, np.zeros(1), np.zeros(1), np.zeros(1), np.zeros(1), np.zeros(1), np.zeros(1)
    )
    with pytest.raises(ConfigError, match="discrete-time"):
        obs.derivative(obs.initial_state(sample, 1e-3), sample, np.zeros(1))
    ctx = BuildContext(n=1, model=model, control_period=2e-3, where="here")
    spec = {name: field.default for name, field in KALMAN.fields.items()}
    own = KALMAN.build(spec, ctx)
    assert own.process_disturbance[0] == 1e-4 and own.sample_time is None
    matched = KALMAN.build({**spec, "bandwidth": 10.0}, ctx)
    assert matched.sample_time == 2e-3
    np.testing.assert_allclose(
        matched.process_disturbance, obs.process_disturbance * 1e-4, rtol=1e-15
    )
