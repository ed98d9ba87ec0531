"""The sensing and actuation stages of a real robot against closed forms, compiled.

The measured signals are seen through two probe components written here: a law and an
observer that both output one row of the sample (τ = s[row] − s[row] = 0 exactly), so the
plant moves exactly as its disturbance makes it (a ramp, a sinusoid) and the recorded τ̂
is the measured q or q̇ after every sensor stage. The command stages are seen in the
recorded τ, with the same probe law reading the reference (a step) and no observer.

Four loop structures are compiled (the probes with every sensor stage, the probe with
every command stage, PD with a sensing delay, and the paper's two with an encoder); every
test varies numbers only.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from statistics import NormalDist
from typing import ClassVar

import numpy as np
import pytest

import ndob
from ndob.contracts import DQ, QD, ControlLaw, LawKernels, Observer, ObserverKernels, Packed, Q
from ndob.controllers import DisturbanceCompensated, PDGravity
from ndob.disturbances import SinusoidalTorque
from ndob.engine.jit import kernel
from ndob.errors import ConfigError
from ndob.models import load
from ndob.models.planar import uniform_rods
from ndob.observers import NoObserver
from ndob.references import Sinusoid, Step
from ndob.scenario import bundled_scenario, load_scenario
from ndob.sensing import (
    CommandDelay,
    CommandLoss,
    CommandLowPass,
    EncoderQuantisation,
    GaussianNoise,
    SensorDelay,
    SensorLoss,
    TorqueLimit,
    TorqueRateLimit,
    VelocityEstimator,
    stages_of,
)
from ndob.sensing.presets import PRESETS, preset
from ndob.simulation import RigidBodyPlant, SimulationSettings
from ndob.simulation.settings import SensorNoise

T = 1e-3  # the control period of every test
ROD = uniform_rods(1, 1.0, 1.0, gravity_in_plane=False)  # M = 1/3 kg·m², C = G = 0
M = 1.0 / 3.0


# --- the probes -------------------------------------------------------------------------------


@kernel
def probe_torque(f, i, ws, t, s, mats, out):  # type: ignore[no-untyped-def]
    """out ← s[i[0]]: one row of the sample."""
    for j in range(out.shape[0]):
        out[j] = s[i[0], j]


@kernel
def probe_nothing(f, i, ws, t, dt, s, mats, x):  # type: ignore[no-untyped-def]
    pass


@kernel
def probe_estimate(f, i, ws, t, dt, s, mats, x, out):  # type: ignore[no-untyped-def]
    """τ̂ ← s[i[0]], the same row as the probe law: the applied τ is exactly 0."""
    for j in range(out.shape[0]):
        out[j] = s[i[0], j]


@kernel
def probe_update(f, i, ws, t, dt, s, mats, tau, x):  # type: ignore[no-untyped-def]
    pass


@dataclass(frozen=True, eq=False)
class ProbeLaw(ControlLaw):
    model: object
    row: int

    kernels = LawKernels(probe_torque)

    def pack(self) -> Packed:
        return Packed(ints=np.array([self.row]))


@dataclass(frozen=True)
class ProbeObserver(Observer):
    n_joints: int
    row: int

    kernels = ObserverKernels(probe_nothing, probe_estimate, probe_update)
    error_order: ClassVar[int] = 0

    def pack(self) -> Packed:
        return Packed(ints=np.array([self.row]))


def sensed(
    row: int,
    *,
    resolution: float = 0.0,
    velocity: VelocityEstimator | None = None,
    delay: int = 0,
    loss: float = 0.0,
    seed: int = 1,
    motion: str = "ramp",
    duration: float = 0.5,
    path: str = "compiled",
) -> tuple[np.ndarray, ndob.SimulationResult]:
    """(measured row after every sensor stage, the run) on the rod moving as `motion`:
    "ramp" q = 0.3 + 0.7 t; "sine" q = A sin(2π ν t), A = 0.5, ν = 2 Hz."""
    amp, nu = 0.5, 2.0
    w = 2 * math.pi * nu
    if motion == "ramp":
        torque, q0, dq0 = 0.0, 0.3, 0.7
    else:
        torque, q0, dq0 = -M * amp * w * w, 0.0, amp * w
    plant = RigidBodyPlant(ROD, SinusoidalTorque((torque,), (nu,)), step=1e-4)
    controller = DisturbanceCompensated(ProbeLaw(ROD, row), ProbeObserver(1, row))
    stages = (
        EncoderQuantisation(resolution),
        velocity or VelocityEstimator("backward_difference"),
        SensorDelay(delay),
        SensorLoss(loss, seed),
    )
    settings = SimulationSettings(duration=duration, control_period=T, sensing=stages)
    result = ndob.simulate(
        plant, controller, Sinusoid.create([0.0], 1.0), settings, path=path,  # type: ignore[arg-type]
        initial_position=[q0], initial_velocity=[dq0],
    )  # fmt: skip
    assert result.metadata["path"] == path
    np.testing.assert_array_equal(result.tau, 0.0)  # the probes apply no torque
    return result.tau_hat[:, 0].copy(), result


def sine(t: np.ndarray) -> np.ndarray:
    return 0.5 * np.sin(2 * math.pi * 2.0 * t)


# --- encoder ----------------------------------------------------------------------------------


def test_an_18_bit_encoder_gives_velocities_in_whole_counts_per_period():
    """2¹⁸ counts per revolution at 1 kHz: q_m is a whole number of counts r = 2π / 2¹⁸ and
    the backward-difference velocity a whole multiple of r / T."""
    encoder = EncoderQuantisation.from_counts(ROD, 2**18)
    r = 2 * math.pi / 2**18
    np.testing.assert_allclose(encoder.resolution, [r], rtol=1e-15)
    q_m, res = sensed(Q, resolution=r, motion="sine")
    counts = q_m / r
    np.testing.assert_allclose(counts, np.round(counts), rtol=0, atol=1e-6)
    assert np.max(np.abs(q_m - res.q[:, 0])) <= r / 2 * (1 + 1e-9)  # rounding to nearest
    v, _ = sensed(DQ, resolution=r, motion="sine")
    steps = v / (r / T)
    np.testing.assert_allclose(steps, np.round(steps), rtol=0, atol=1e-6)
    assert len(np.unique(np.round(steps))) > 5  # a real signal, not a constant


def test_from_counts_uses_linear_resolution_on_prismatic_joints():
    scara = ndob.models.Scara()
    enc = EncoderQuantisation.from_counts(scara, [4096, 8192, 0, 1024], 1e-5)
    kinds = [getattr(k, "value", k) for k in scara.joint_kinds]
    expected = [
        1e-5 if kind == "prismatic" else (0.0 if c == 0 else 2 * math.pi / c)
        for kind, c in zip(kinds, [4096, 8192, 0, 1024], strict=True)
    ]
    assert kinds[2] == "prismatic"
    np.testing.assert_allclose(enc.resolution, expected, rtol=1e-15)


# --- velocity estimators: closed forms on a ramp and a sinusoid -------------------------------


def test_backward_difference_on_a_ramp_and_a_sinusoid():
    v, res = sensed(DQ, motion="ramp")
    assert v[0] == 0.0  # the position is taken to have rested at q_0 before t = 0
    np.testing.assert_allclose(v[1:], 0.7, rtol=1e-9)
    v, res = sensed(DQ, motion="sine")
    t = res.t
    w = 2 * math.pi * 2.0
    # (A sin ωt_k − A sin ωt_{k−1}) / T = A (2/T) sin(ωT/2) cos(ω (t_k − T/2)): gain
    # sin(ωT/2) / (ωT/2), phase lag ωT/2.
    closed = 0.5 * (2 / T) * math.sin(w * T / 2) * np.cos(w * (t - T / 2))
    np.testing.assert_allclose(v[1:], closed[1:], rtol=0, atol=1e-6 * 0.5 * w)


def test_low_pass_velocity_on_a_ramp():
    """y_k = a y_{k−1} + (1 − a) u_k with u_0 = 0, u_k = v: y_k = v (1 − a^k)."""
    fc = 20.0
    a = math.exp(-2 * math.pi * fc * T)
    v, _ = sensed(DQ, velocity=VelocityEstimator("low_pass", cutoff=fc), motion="ramp")
    k = np.arange(v.size)
    np.testing.assert_allclose(v, 0.7 * (1 - a**k), rtol=0, atol=1e-9)


def test_low_pass_velocity_gain_and_phase_lag_on_a_sinusoid():
    """In steady state the estimate of A sin ωt is A|G| sin(ωt_k + ∠G), G = D H at
    z = e^{jωT}: D = (1 − z⁻¹)/T (the backward difference), H = (1 − a)/(1 − a z⁻¹); its
    gain |G|/ω and phase lag π/2 − ∠G against the true derivative A ω cos ωt, to 1e-6."""
    fc, w, amp = 20.0, 2 * math.pi * 2.0, 0.5
    a = math.exp(-2 * math.pi * fc * T)
    z = np.exp(1j * w * T)
    g = (1 - 1 / z) / T * (1 - a) / (1 - a / z)
    gain, lag = abs(g) / w, math.pi / 2 - np.angle(g)
    v, res = sensed(
        DQ, velocity=VelocityEstimator("low_pass", cutoff=fc), motion="sine", duration=1.0
    )
    t = res.t
    late = t >= 0.5  # a^500 ≈ 4e-28: the start transient is gone
    np.testing.assert_allclose(
        v[late], amp * abs(g) * np.sin(w * t[late] + np.angle(g)), rtol=0, atol=1e-6 * amp * w
    )
    # The same numbers as a gain and a lag, fitted over the last half second (one period).
    basis = np.column_stack((np.cos(w * t[late]), np.sin(w * t[late])))
    c, s = np.linalg.lstsq(basis, v[late] / (amp * w), rcond=None)[0]
    assert math.hypot(c, s) == pytest.approx(gain, abs=1e-6)
    assert math.atan2(s, c) == pytest.approx(lag, abs=1e-6)
    assert 0 < lag < 0.5 and 0.9 < gain < 1.0  # 2 Hz through 20 Hz: a little late and low


def _savgol(q: np.ndarray, window: int, order: int) -> np.ndarray:
    """The causal Savitzky–Golay slope by np.polyfit on every window (q_{−m} = q_0)."""
    padded = np.concatenate((np.full(window - 1, q[0]), q))
    tau = -np.arange(window)[::-1] * T  # the window's times relative to its newest sample
    out = np.empty(q.size)
    for k in range(q.size):
        coeffs = np.polyfit(tau, padded[k : k + window], order)
        out[k] = np.polyval(np.polyder(coeffs), 0.0)
    return out


@pytest.mark.parametrize(("window", "order"), [(5, 2), (9, 3)])
def test_savitzky_golay_fits_a_polynomial_through_the_last_samples(window, order):
    est = VelocityEstimator("savitzky_golay", window=window, order=order)
    v, res = sensed(DQ, velocity=est, motion="ramp")
    np.testing.assert_allclose(v[window - 1 :], 0.7, rtol=1e-9)  # exact on a ramp
    np.testing.assert_allclose(v, _savgol(res.q[:, 0], window, order), rtol=0, atol=1e-7)
    v, res = sensed(DQ, velocity=est, motion="sine")
    np.testing.assert_allclose(v, _savgol(sine(res.t), window, order), rtol=0, atol=1e-6 * 3.2)


def test_alpha_beta_on_a_ramp_follows_its_error_recursion():
    """On q = q_0 + v t the error e_k = v − v̂_k has e_0 = v, e_1 = v (1 − β) and the
    characteristic polynomial z² − (2 − α − β) z + (1 − α): e_k = Σ c_i λ_i^k."""
    alpha, beta, vel = 0.5, 0.1, 0.7
    v, _ = sensed(DQ, velocity=VelocityEstimator("alpha_beta", alpha=alpha, beta=beta))
    lam = np.roots([1.0, -(2 - alpha - beta), 1 - alpha])
    c = np.linalg.solve(np.vander(lam, 2, increasing=True).T, [vel, vel * (1 - beta)])
    k = np.arange(v.size)
    closed = np.real(c[0] * lam[0] ** k + c[1] * lam[1] ** k)
    np.testing.assert_allclose(vel - v, closed, rtol=0, atol=1e-9)
    assert abs(v[-1] - vel) < 1e-9  # no steady-state error on a ramp


def test_alpha_beta_frequency_response_on_a_sinusoid():
    """Steady state: v̂ = A |H| sin(ωt + ∠H), H solving at z = e^{jωT}
    X − (1 − α) z⁻¹ (X + T V) = α Q and V − z⁻¹ V + (β/T) z⁻¹ (X + T V) = (β/T) Q, Q = 1."""
    alpha, beta, w, amp = 0.5, 0.1, 2 * math.pi * 2.0, 0.5
    zi = np.exp(-1j * w * T)
    a = np.array(
        [[1 - (1 - alpha) * zi, -(1 - alpha) * zi * T], [beta / T * zi, 1 - zi + beta * zi]]
    )
    h = np.linalg.solve(a, [alpha, beta / T])[1]
    est = VelocityEstimator("alpha_beta", alpha=alpha, beta=beta)
    v, res = sensed(DQ, velocity=est, motion="sine")
    late = res.t >= 0.2  # |λ| = 0.707: 0.707^200 ≈ 1e-30
    np.testing.assert_allclose(
        v[late], amp * abs(h) * np.sin(w * res.t[late] + np.angle(h)), rtol=0,
        atol=1e-6 * amp * w,
    )  # fmt: skip


@pytest.mark.parametrize(
    ("sigma_a", "sigma_q", "period"),
    [(10.0, 1e-4, 1e-3), (1000.0, 2 * math.pi / 2**18 / math.sqrt(12), 1e-3), (0.5, 0.01, 0.01)],
)
def test_kalman_tracker_gains_are_the_riccati_equations(sigma_a, sigma_q, period) -> None:  # type: ignore[no-untyped-def]
    """Kalata's closed form against scipy's discrete algebraic Riccati equation for
    x = (q, q̇), F = [[1, T], [0, 1]], Q = G Gᵀ σ_a², G = (T²/2, T), H = (1, 0), R = σ_q²:
    the steady-state gain is (α, β/T)."""
    from scipy.linalg import solve_discrete_are

    f = np.array([[1.0, period], [0.0, 1.0]])
    g = np.array([[period**2 / 2], [period]])
    h = np.array([[1.0, 0.0]])
    p = solve_discrete_are(f.T, h.T, g @ g.T * sigma_a**2, np.array([[sigma_q**2]]))
    gain = (p @ h.T / (h @ p @ h.T + sigma_q**2)).ravel()
    est = VelocityEstimator("kalman", acceleration_std=sigma_a, position_std=sigma_q)
    alpha, beta = est.tracker_gains(period)
    assert alpha == pytest.approx(gain[0], rel=1e-9)
    assert beta == pytest.approx(gain[1] * period, rel=1e-9)


def test_kalman_tracker_runs_the_alpha_beta_recursion_with_its_gains() -> None:
    """In the loop, method "kalman" is the α-β tracker with the Riccati gains at T: on the
    sinusoid its output equals that of "alpha_beta" given the same (α, β)."""
    est = VelocityEstimator("kalman", acceleration_std=200.0, position_std=1e-4)
    alpha, beta = est.tracker_gains(T)
    v, _ = sensed(DQ, velocity=est, motion="sine")
    same, _ = sensed(
        DQ, velocity=VelocityEstimator("alpha_beta", alpha=alpha, beta=beta), motion="sine"
    )
    np.testing.assert_allclose(v, same, rtol=0, atol=1e-12)


# --- delay and loss ---------------------------------------------------------------------------


def test_a_sensing_delay_shifts_the_measurement_by_whole_samples():
    d = 7
    q_m, res = sensed(Q, delay=d, motion="sine")
    q = res.q[:, 0]
    np.testing.assert_array_equal(q_m[d:], q[:-d])
    np.testing.assert_array_equal(q_m[:d], q[0])  # the first sample held
    v0, _ = sensed(DQ, motion="sine")
    v, _ = sensed(DQ, delay=d, motion="sine")
    np.testing.assert_array_equal(v[d:], v0[:-d])
    np.testing.assert_array_equal(v[:d], v0[0])


def lost_instants(seed: int, p: float, count: int) -> np.ndarray:
    """k ≥ 1 with ξ_k < Φ⁻¹(p), ξ the stage's draws (`numpy.random.default_rng(seed)`)."""
    xi = np.random.default_rng(seed).standard_normal((count, 1))[:, 0]
    lost = xi < NormalDist().inv_cdf(p)
    lost[0] = False
    return lost


def test_a_lost_sensor_sample_holds_the_previous_measurement():
    p, seed = 0.3, 11
    q_m, res = sensed(Q, loss=p, seed=seed, motion="sine")
    q = res.q[:, 0]
    lost = lost_instants(seed, p, q.size)
    held = q.copy()
    for k in range(1, q.size):
        if lost[k]:
            held[k] = held[k - 1]
    np.testing.assert_array_equal(q_m, held)
    count = q.size - 1
    assert abs(lost.sum() - p * count) < 4 * math.sqrt(count * p * (1 - p))


# --- actuation: the probe law reads a step reference ------------------------------------------


def commanded(
    *,
    cutoff: float = 1e6,
    discretization: str = "exact",
    rate: float = 1e300,
    limit: float = 1e6,
    delay: int = 0,
    loss: float = 0.0,
    seed: int = 2,
    step: float = 2.0,
    at: float = 0.1,
    path: str = "compiled",
) -> np.ndarray:
    """The applied torque when the law commands a step 0 → `step` at t = `at` (from the
    reference q_d; no observer). cutoff 1e6 Hz (a = e^{−6283} = 0) and rate 1e300 are exact
    identities, so one compiled structure serves every test."""
    plant = RigidBodyPlant(ROD, SinusoidalTorque((0.0,), (1.0,)), step=5e-4)
    controller = DisturbanceCompensated(ProbeLaw(ROD, QD), NoObserver(1))
    stages = (
        CommandLowPass(cutoff, discretization),
        TorqueRateLimit(rate),
        CommandDelay(delay),
        CommandLoss(loss, seed),
    )
    settings = SimulationSettings(
        duration=0.4, control_period=T, torque_limit=limit, actuation=stages
    )
    result = ndob.simulate(
        plant,
        controller,
        Step.create([0.0], [step], [at]),
        settings,
        path=path,  # type: ignore[arg-type]
    )
    assert result.metadata["path"] == path
    return result.tau[:, 0].copy()


K_STEP = 100  # the instant of the step (t = 0.1 s)


def test_command_low_pass_step_response():
    """Exact pole: τ_k = S (1 − a^{k − k_s + 1}), a = e^{−2π f_c T}; backward Euler
    (libfranka): the same with a = 1 / (1 + 2π f_c T)."""
    fc, s = 100.0, 2.0
    j = np.arange(401) - K_STEP
    for disc, a in (
        ("exact", math.exp(-2 * math.pi * fc * T)),
        ("backward_euler", 1 / (1 + 2 * math.pi * fc * T)),
    ):
        tau = commanded(cutoff=fc, discretization=disc)
        closed = np.where(j >= 0, s * (1 - a ** (j + 1.0)), 0.0)
        np.testing.assert_allclose(tau, closed, rtol=0, atol=1e-12)


def test_torque_rate_limit_step_response():
    """τ_k = min(S, R T (k − k_s + 1)) for k ≥ k_s: a ramp at the limit, then the step."""
    rate, s = 150.0, 2.0
    tau = commanded(rate=rate)
    j = np.arange(tau.size) - K_STEP
    closed = np.where(j >= 0, np.minimum(s, rate * T * (j + 1.0)), 0.0)
    np.testing.assert_allclose(tau, closed, rtol=0, atol=1e-12)
    assert np.max(np.abs(np.diff(tau))) <= rate * T * (1 + 1e-12)


def test_low_pass_then_rate_limit_then_saturation_keeps_both_bounds():
    """The documented order (libfranka's): the low-pass output is rate limited, then
    saturated; the applied torque keeps |Δτ| ≤ R T and |τ| ≤ τ_max."""
    rate, limit = 300.0, 1.5
    tau = commanded(cutoff=30.0, rate=rate, limit=limit)
    assert np.max(np.abs(np.diff(tau))) <= rate * T * (1 + 1e-12)
    assert np.max(np.abs(tau)) == pytest.approx(limit, rel=1e-15)


def test_command_delay_and_loss():
    d = 4
    tau = commanded(delay=d)
    j = np.arange(tau.size) - K_STEP
    np.testing.assert_array_equal(tau, np.where(j >= d, 2.0, 0.0))
    p, seed = 0.4, 5
    base = commanded()
    tau = commanded(loss=p, seed=seed)
    lost = lost_instants(seed, p, tau.size)
    held = base.copy()
    for k in range(1, tau.size):
        if lost[k]:
            held[k] = held[k - 1]
    np.testing.assert_array_equal(tau, held)


def test_compiled_stages_equal_their_interpreted_kernels_to_the_bit():
    """Every stage at once, compiled and interpreted (the kernels' py_func): the same bits."""
    est = VelocityEstimator("savitzky_golay", window=5, order=2)
    options = {"resolution": 1e-4, "velocity": est, "delay": 3, "loss": 0.2, "motion": "sine"}
    for row in (Q, DQ):
        a, _ = sensed(row, **options)  # type: ignore[arg-type]
        b, _ = sensed(row, path="python", **options)  # type: ignore[arg-type]
        np.testing.assert_array_equal(a, b)
    options = {"cutoff": 40.0, "rate": 300.0, "limit": 1.5, "delay": 2, "loss": 0.2}
    np.testing.assert_array_equal(commanded(**options), commanded(path="python", **options))  # type: ignore[arg-type]


# --- stability margin with a sensing delay ----------------------------------------------------


def characteristic_roots(d: int, kp: float, kv: float) -> np.ndarray:
    """Roots of M z^d (z − 1)² + (K_p T²/2)(z + 1) + K_v T (z − 1): the rod (a double
    integrator under zero-order hold) with τ_k = −K_p q_{k−d} − K_v q̇_{k−d}."""
    p = np.zeros(d + 3)
    p[:3] = M * np.array([1.0, -2.0, 1.0])
    p[-2] += kp * T * T / 2 + kv * T
    p[-1] += kp * T * T / 2 - kv * T
    return np.roots(p)


def delayed_pd(d: int, kp: float, kv: float, duration: float) -> np.ndarray:
    plant = RigidBodyPlant(ROD, SinusoidalTorque((0.0,), (1.0,)), step=T / 4)
    law = PDGravity.create(ROD, kp, kv)
    settings = SimulationSettings(
        duration=duration, control_period=T, sensing=(SensorDelay(d),), state_bound=1e6
    )
    result = ndob.simulate(
        plant, DisturbanceCompensated(law, NoObserver(1)), Step.create([0.0], [0.0], [1.0]),
        settings, initial_position=[0.1], initial_velocity=[0.0],
    )  # fmt: skip
    assert result.metadata["path"] == "compiled" and not result.diverged
    return result.q[:, 0].copy()


def dominant_modulus(q: np.ndarray) -> float:
    """ρ of the dominant complex pair: the least-squares fit q_{k+2} = a₁ q_{k+1} + a₀ q_k
    over samples where every other mode has died out; ρ² = −a₀ (the pair's product)."""
    a = np.column_stack((q[1:-1], q[:-2]))
    a1, a0 = np.linalg.lstsq(a, q[2:], rcond=None)[0]
    assert a1 * a1 + 4 * a0 < 0  # complex pair
    return math.sqrt(-a0)


def test_stability_margin_with_a_sensing_delay_matches_the_characteristic_polynomial():
    """d = 5 samples of delay on q and q̇, PD K_p = 400, K_v = 20: the largest root modulus
    from the simulated error decay equals the closed form's to 1e-6; the critical K_p
    (modulus 1) found from the polynomial separates decaying and growing runs."""
    d, kp, kv = 5, 400.0, 20.0
    roots = characteristic_roots(d, kp, kv)
    rho = np.sort(np.abs(roots))[::-1]
    assert rho[0] - rho[2] > 0.2  # a dominant pair, well separated
    q = delayed_pd(d, kp, kv, 0.5)
    coeffs = np.real(np.poly(roots))  # the recursion Σ c_i q_{k+D−i} = 0, past the start-up
    resid = np.convolve(q, coeffs, mode="valid")[d + 2 :]
    assert np.max(np.abs(resid)) < 1e-13
    assert dominant_modulus(q[150:400]) == pytest.approx(rho[0], abs=1e-6)

    lo, hi = kp, 10 * kp  # the critical gain, by bisection on the closed form
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if np.max(np.abs(characteristic_roots(d, mid, kv))) < 1 else (lo, mid)
    for factor in (0.99, 1.01):
        gain = lo * factor
        expected = np.max(np.abs(characteristic_roots(d, gain, kv)))
        fitted = dominant_modulus(delayed_pd(d, gain, kv, 1.0)[400:1000])
        assert fitted == pytest.approx(expected, abs=1e-6)
        assert (fitted < 1) == (factor < 1)


# --- ordering, settings, presets, scenarios ---------------------------------------------------


def test_stages_are_chained_in_the_documented_order_and_default_is_unchanged():
    plain = SimulationSettings(noise=SensorNoise(0.1, 0.2, 3), torque_limit=5.0)
    sensors, commands = stages_of(plain, 2)
    assert sensors == (GaussianNoise(0.1, 0.2, 3),) and commands == (TorqueLimit(5.0),)
    assert stages_of(SimulationSettings(), 2) == ((), ())
    shuffled = SimulationSettings(
        noise=SensorNoise(0.1, 0.2, 3),
        torque_limit=5.0,
        sensing=(SensorLoss(0.1), SensorDelay(2), VelocityEstimator(), EncoderQuantisation(1e-3)),
        actuation=(CommandLoss(0.1), CommandDelay(1), TorqueRateLimit(10.0), CommandLowPass()),
    )
    sensors, commands = stages_of(shuffled, 2)
    assert [type(s).__name__ for s in sensors] == [
        "EncoderQuantisation", "VelocityEstimator", "GaussianNoise", "SensorDelay", "SensorLoss",
    ]  # fmt: skip
    assert [type(c).__name__ for c in commands] == [
        "CommandLowPass", "TorqueRateLimit", "TorqueLimit", "CommandDelay", "CommandLoss",
    ]  # fmt: skip


def test_settings_and_stages_refuse_bad_arguments_by_name():
    with pytest.raises(ConfigError, match=r"sensing\[0\] must be a SensorStage"):
        SimulationSettings(sensing=(CommandDelay(1),))
    with pytest.raises(ConfigError, match="actuation must be a tuple"):
        SimulationSettings(actuation=CommandDelay(1))  # type: ignore[arg-type]
    for build, match in (
        (lambda: VelocityEstimator("median"), "method must be one of"),
        (lambda: VelocityEstimator("savitzky_golay", window=3, order=3), "window"),
        (lambda: VelocityEstimator("alpha_beta", alpha=1.5, beta=1.5), "stability region"),
        (lambda: VelocityEstimator("low_pass", cutoff=0.0), "cutoff"),
        (
            lambda: VelocityEstimator("kalman", acceleration_std=0.0),
            "acceleration_std must be positive",
        ),
        (lambda: VelocityEstimator("kalman", position_std=-1e-6), "position_std must be positive"),
        (lambda: VelocityEstimator("kalman", position_std=math.nan), "position_std"),
        (lambda: SensorDelay(-1), "samples"),
        (lambda: SensorDelay(1.5), "samples"),  # type: ignore[arg-type]
        (lambda: SensorLoss(1.2), "probability"),
        (lambda: CommandLoss(0.1, seed=-1), "seed"),
        (lambda: TorqueRateLimit(0.0), "rate"),
        (lambda: CommandLowPass(10.0, "tustin"), "discretization"),
        (lambda: EncoderQuantisation(-1e-3), "resolution"),
    ):
        with pytest.raises(ConfigError, match=match):
            build()


def test_presets_carry_their_sources_and_build_settings():
    assert set(PRESETS) == {"franka_panda", "ur_e_series", "ur_cb3", "kuka_iiwa_fri"}
    assert all(p.source for p in PRESETS.values())
    periods = {name: p.control_period for name, p in PRESETS.items()}
    assert periods == {
        "franka_panda": 1e-3, "ur_e_series": 2e-3, "ur_cb3": 8e-3, "kuka_iiwa_fri": 2e-3,
    }  # fmt: skip
    panda = load("panda")
    settings = preset("franka_panda").settings(panda, duration=1.0)
    assert settings.torque_limit == (87.0,) * 4 + (12.0,) * 3
    assert settings.actuation == (
        CommandLowPass(100.0, "backward_euler"),
        TorqueRateLimit((1000.0 - 1e-3,) * 7),
    )
    over = preset("franka_panda").settings(
        panda, actuation={"low_pass": {"cutoff": 50.0}, "rate_limit": False}, duration=1.0
    )
    assert over.actuation == (CommandLowPass(50.0, "backward_euler"),)
    with pytest.raises(ConfigError, match="torque limits for 7 joints but the robot has 4"):
        preset("franka_panda").settings(ndob.models.Scara())
    with pytest.raises(ConfigError, match="preset 'ur5' is not one of franka_panda"):
        preset("ur5")


def write(tmp_path: Path, text: str) -> Path:
    base = """
[scenario]
name = "stages"
[simulation]
duration = 0.1
[plant]
model = "panda"
[controller]
model = "panda"
[reference]
kind = "step"
initial = 0.0
final = 0.1
time = 0.05
[cases.ctc]
observer = "none"
"""
    path = tmp_path / "s.toml"
    path.write_text(base + text)
    return path


def test_scenario_sections_with_a_preset_and_overrides(tmp_path):
    from ndob.scenario import build_case, load_scenario
    from ndob.sweep.design import revalidate

    text = """
[sensing.encoder]
counts_per_revolution = 65536
[sensing.velocity]
method = "savitzky_golay"
window = 7
[actuation]
preset = "franka_panda"
[actuation.low_pass]
cutoff = 50.0
[actuation.delay]
samples = 2
[actuation.rate_limit]
enabled = false
"""
    sc = load_scenario(write(tmp_path, text))
    assert revalidate(sc.to_dict()) == sc  # validates again to itself
    case = build_case(sc, "ctc")
    s = case.settings
    assert s.control_period == 1e-3 and s.torque_limit == (87.0,) * 4 + (12.0,) * 3
    assert s.sensing == (
        EncoderQuantisation.from_counts(case.plant.model, 65536),
        VelocityEstimator("savitzky_golay", window=7),
    )
    assert s.actuation == (CommandLowPass(50.0, "backward_euler"), CommandDelay(2))
    ur = load_scenario(write(tmp_path, '[sensing]\npreset = "ur_cb3"\n'))
    assert ur.simulation.control_period == 8e-3


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("[sensing.encoders]\n", r"s\.toml \[sensing\]: sensor kind 'encoders' is not one of"),
        (
            "[sensing.velocity]\nmethod = 'kalman_smoother'\n",
            r"s\.toml \[sensing\.velocity\]: method",
        ),
        ("[actuation.delay]\nsamples = -1\n", r"s\.toml \[actuation\.delay\]: 'samples'"),
        ("[actuation.low_pass]\ncutof = 5.0\n", r"\[actuation\.low_pass\]: unknown key 'cutof'"),
        ("[actuation]\npreset = 'ur5'\n", r"s\.toml \[actuation\]: preset 'ur5' is not one of"),
        ("[sensing.loss]\nenabled = 1\n", r"\[sensing\].*'enabled' must be true or false"),
        ("[sensing]\ndelay = 3\n", r"s\.toml \[sensing\]: 'delay' must be a table"),
        (
            "[sensing]\npreset = 'ur_cb3'\n[actuation]\npreset = 'franka_panda'\n",
            r"different control periods",
        ),
    ],
)
def test_scenario_errors_name_the_file_and_the_key(tmp_path, text, match):
    from ndob.scenario import load_scenario

    with pytest.raises(ConfigError, match=match):
        load_scenario(write(tmp_path, text))


def test_a_preset_torque_limit_that_does_not_fit_names_the_preset(tmp_path):
    from ndob.scenario import build_case, load_scenario

    text = '[actuation]\npreset = "franka_panda"\n'
    path = write(tmp_path, text.replace("panda", "panda"))
    path.write_text(path.read_text().replace('model = "panda"', 'model = "scara"'))
    sc = load_scenario(path)
    with pytest.raises(ConfigError, match=r"\[actuation\] preset 'franka_panda'.*7 entries"):
        build_case(sc, "ctc")


def test_continuous_mode_refuses_stages():
    from ndob.simulation import simulate_continuous

    plant = RigidBodyPlant(ROD, SinusoidalTorque((0.0,), (1.0,)))
    settings = SimulationSettings(duration=0.1, sensing=(SensorDelay(1),))
    with pytest.raises(ConfigError, match="no sensing or actuation stages"):
        simulate_continuous(
            plant, DisturbanceCompensated(PDGravity.create(ROD, 1.0, 1.0), NoObserver(1)),
            Step.create([0.0], [0.0], [1.0]), settings,
        )  # fmt: skip


def test_the_paper_study_runs_with_an_encoder(tmp_path):
    """scenarios/paper_encoder.toml: the paper's study with an 18-bit encoder on every joint
    (1 µm on the prismatic one) and the backward-difference velocity, shortened: both cases
    run compiled with those stages, which the results and the report record."""
    from ndob.io.study import run_study
    from ndob.scenario import build_case

    text = bundled_scenario("paper_encoder").read_text()
    text = text.replace("duration = 10.0", "duration = 8.0", 1)
    path = tmp_path / "paper_encoder.toml"
    path.write_text(text)
    scenario = load_scenario(path)
    case = build_case(scenario, "dob")
    encoder = EncoderQuantisation.from_counts(case.plant.model, 2**18)
    assert case.settings.sensing == (encoder, VelocityEstimator("backward_difference"))
    metrics = run_study(scenario, tmp_path / "out", quiet=True)
    for name in ("ctc", "dob"):
        entry = metrics["cases"][name]
        assert not entry["diverged"]
        assert all(np.isfinite(entry["rms_error"]))
    # The observer still removes most of the tracking error (quantisation is 24 µrad).
    assert sum(metrics["cases"]["dob"]["rms_error"]) < sum(metrics["cases"]["ctc"]["rms_error"])
    report = (tmp_path / "out" / "report.md").read_text()
    assert "Sensing stages, in order: EncoderQuantisation" in report
    assert "method backward\\_difference" in report


# --- a comparison case with its own stages (ndob compare) -------------------------------------


def test_a_compare_case_replaces_the_scenarios_stages() -> None:
    """paper_encoder.toml: the base [sensing] has the encoder and the backward difference;
    its `ideal` case drops every stage, its `encoder_low_pass` case swaps the estimator."""
    from ndob.compare.design import parse_design
    from ndob.compare.run import build_run
    from ndob.sensing import EncoderQuantisation, VelocityEstimator

    scenario = load_scenario(bundled_scenario("paper_encoder"))
    design = parse_design(scenario)
    firsts = {s.case: s for s in reversed(design.samples())}
    method = design.methods[1]
    kinds = {}
    for name, sample in firsts.items():
        _, case = build_run(scenario, design, sample, method)
        kinds[name] = [type(s).__name__ for s in case.settings.sensing]
        velocity = [s for s in case.settings.sensing if isinstance(s, VelocityEstimator)]
        if velocity:
            kinds[name].append(velocity[0].method)
        encoder = [s for s in case.settings.sensing if isinstance(s, EncoderQuantisation)]
        if encoder:
            assert encoder[0].resolution[0] == pytest.approx(2 * math.pi / 2**18)
    assert kinds == {
        "ideal": [],
        "encoder": ["EncoderQuantisation", "VelocityEstimator", "backward_difference"],
        "encoder_low_pass": ["EncoderQuantisation", "VelocityEstimator", "low_pass"],
    }


def test_a_compare_case_stage_error_names_the_case_and_key(tmp_path) -> None:  # type: ignore[no-untyped-def]
    from ndob.compare.design import parse_design

    text = (
        bundled_scenario("paper_encoder")
        .read_text()
        .replace(
            'velocity = { method = "low_pass", cutoff = 100.0 }',
            'velocity = { method = "low_pass", cutof = 100.0 }',
        )
    )
    path = tmp_path / "s.toml"
    path.write_text(text)
    with pytest.raises(
        ConfigError, match=r"cases\.encoder_low_pass \[sensing\.velocity\]: unknown key 'cutof'"
    ):
        parse_design(load_scenario(path))


def test_a_sweep_varies_a_stage_key_and_refuses_a_frozen_one(tmp_path) -> None:  # type: ignore[no-untyped-def]
    from ndob.scenario import build_case
    from ndob.sweep.design import parse_design
    from ndob.sweep.samples import sample_scenario

    text = bundled_scenario("paper_encoder").read_text()
    grid = '\n[sweep.grid]\n"sensing.encoder.counts_per_revolution" = [4096, 65536]\n'
    path = tmp_path / "s.toml"
    path.write_text(text + grid)
    scenario = load_scenario(path)
    design = parse_design(scenario)
    for i, counts in enumerate((4096, 65536)):
        case = build_case(sample_scenario(scenario, design, i), "dob")
        encoder = case.settings.sensing[0]
        assert encoder.resolution[0] == pytest.approx(2 * math.pi / counts)
        assert encoder.resolution[2] == pytest.approx(1e-6)  # the prismatic joint's
    path.write_text(text + '\n[sweep.grid]\n"sensing.velocity.method" = ["low_pass"]\n')
    with pytest.raises(ConfigError, match="cannot be swept"):
        parse_design(load_scenario(path))
    path.write_text(text + '\n[sweep.grid]\n"actuation.delay.samples" = [0, 1]\n')
    with pytest.raises(ConfigError, match=r"no \[actuation\.delay\] stage.*none"):
        parse_design(load_scenario(path))


def test_check_component_closes_the_loop_around_a_stage(monkeypatch) -> None:  # type: ignore[no-untyped-def]
    """`check_component(loop=True)` puts a sensing or command stage in its short loop (and
    runs it compiled and interpreted)."""
    import ndob.simulation.run as run
    from ndob.engine.check import check_component
    from ndob.models import Scara

    seen = []
    real = run.simulate

    def spy(plant, controller, reference, settings, **kw):  # type: ignore[no-untyped-def]
        seen.append((settings.sensing, settings.actuation, kw.get("path")))
        return real(plant, controller, reference, settings, **kw)

    monkeypatch.setattr(run, "simulate", spy)
    model = Scara()
    alpha_beta, rate = VelocityEstimator("alpha_beta"), TorqueRateLimit(500.0)
    for stage in (alpha_beta, rate):
        report = check_component(stage, model, loop=True)
        assert report.ok, report.problems
    assert seen == [
        ((alpha_beta,), (), "compiled"),
        ((alpha_beta,), (), "python"),
        ((), (rate,), "compiled"),
        ((), (rate,), "python"),
    ]


# --- which torque the observer is fed -------------------------------------------------------


@pytest.mark.parametrize("fed", ["applied", "commanded"])
def test_the_observer_is_fed_the_applied_or_the_commanded_torque(fed) -> None:  # type: ignore[no-untyped-def]
    """The rod under a constant τ_d = c, a law commanding 0 and the momentum observer
    (K_O = ω, forward Euler), behind a command delay longer than the run: the plant only
    ever receives the first command, τ_0 = 0 − τ̂_0 = 0, while the controller commands
    τ_k = −τ̂_k. Fed the applied torque (0), the residual is the observer's step response,
    r_k = c (1 − (1 − ωT)^k); fed the commanded one, the observer reads τ_k − 0 = −r_k as a
    torque the plant did not get, so p − p̂ gains T c every period and r_k = ω T c k."""
    from ndob.observers import MomentumObserver
    from ndob.sensing import CommandDelay

    c, omega, steps = 0.4, 30.0, 200
    plant = RigidBodyPlant(ROD, ndob.disturbances.ConstantTorque((c,)), step=2.5e-4)
    controller = DisturbanceCompensated(ProbeLaw(ROD, QD), MomentumObserver.create(ROD, omega))
    settings = SimulationSettings(
        duration=steps * T,
        control_period=T,
        actuation=(CommandDelay(steps + 10),),
        observer_torque=fed,
    )
    result = ndob.simulate(plant, controller, Sinusoid.create([0.0], 1.0), settings)  # type: ignore[arg-type]
    assert result.metadata["observer_torque"] == fed
    np.testing.assert_array_equal(result.tau, 0.0)  # the delayed first command
    k = np.arange(steps + 1)
    expected = c * (1 - (1 - omega * T) ** k) if fed == "applied" else omega * T * c * k
    np.testing.assert_allclose(result.tau_hat[:, 0], expected, rtol=1e-9, atol=1e-12)


def test_observer_torque_is_checked_by_name(tmp_path) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(ConfigError, match="observer_torque must be one of applied, commanded"):
        SimulationSettings(observer_torque="measured")
    text = (
        bundled_scenario("paper_scara")
        .read_text()
        .replace('observer_torque = "applied"', 'observer_torque = "measured"')
    )
    path = tmp_path / "s.toml"
    path.write_text(text)
    with pytest.raises(ConfigError, match=r"s\.toml \[simulation\]: observer_torque"):
        load_scenario(path)


def test_the_compare_report_and_the_run_record_say_which_stages_ran() -> None:
    """compare.md's header lists the scenario's stages, what the observer reads and every
    case's own stages; a run's metadata keeps only the fields its estimator reads."""
    from ndob.compare.design import parse_design
    from ndob.compare.report import stage_lines
    from ndob.simulation.record import _stage_record

    scenario = load_scenario(bundled_scenario("panda_realistic"))
    text = "\n".join(stage_lines(scenario, parse_design(scenario)))
    assert "preset franka\\_panda: low\\_pass (cutoff 100" in text
    assert "rate\\_limit (rate 999.999)" in text and "The observer reads the applied torque" in text
    scenario = load_scenario(bundled_scenario("paper_encoder"))
    lines = stage_lines(scenario, parse_design(scenario))
    assert "- case `ideal`, sensing: none" in lines
    assert any("`encoder_low_pass`" in line and "cutoff 100" in line for line in lines)
    record = _stage_record(VelocityEstimator("low_pass", cutoff=50.0))
    assert record == {"stage": "VelocityEstimator", "method": "low_pass", "cutoff": 50.0}
    assert _stage_record(SensorDelay(2)) == {"stage": "SensorDelay", "samples": 2}


def test_a_compare_case_preset_brings_its_stages_not_its_rate_or_limits(tmp_path) -> None:  # type: ignore[no-untyped-def]
    """A case's `actuation = { preset = "franka_panda" }` adds the preset's low-pass and
    rate limit to that case only; the control period and torque limits stay the
    scenario's (1 ms, none), as `ur_e_series` (2 ms) in another case leaves the period."""
    from ndob.compare.design import parse_design
    from ndob.compare.run import build_run
    from ndob.sensing import CommandLowPass, TorqueRateLimit

    text = (
        bundled_scenario("paper_encoder")
        .read_text()
        .replace(
            'label = "18-bit encoder, backward-difference velocity"',
            'label = "18-bit encoder, backward-difference velocity"\nactuation = { preset = "franka_panda" }',
        )
        .replace(
            'label = "the paper\'s sensors (exact q and dq)"',
            'label = "the paper\'s sensors (exact q and dq)"\nactuation = { preset = "ur_e_series" }',
        )
    )
    path = tmp_path / "s.toml"
    path.write_text(text)
    scenario = load_scenario(path)
    design = parse_design(scenario)
    firsts = {s.case: s for s in reversed(design.samples())}
    built = {
        name: build_run(scenario, design, s, design.methods[1])[1] for name, s in firsts.items()
    }
    low_pass, rate = built["encoder"].settings.actuation
    assert low_pass == CommandLowPass(100.0, "backward_euler")
    assert isinstance(rate, TorqueRateLimit) and set(np.atleast_1d(rate.rate)) == {999.999}
    assert built["ideal"].settings.actuation == ()
    for case in built.values():
        assert case.settings.control_period == 1e-3
        assert case.settings.torque_limit is None
