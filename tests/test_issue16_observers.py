"""Issue 16, the observers: eq. (2)'s torque pairing, no default period, the ESO's
current-estimator form, and gains whose sampled update is unstable or not finite refused up
front. Every expected value is a closed form derived here (the discrete first-order filter,
the ESO's error recursion), not a number produced by ndob."""

from __future__ import annotations

import math

import numpy as np
import pytest

import ndob
from ndob.controllers import ComputedTorque, DisturbanceCompensated
from ndob.disturbances import StepTorque
from ndob.models.planar import uniform_rods
from ndob.observers import AccelerationObserver
from ndob.references import Step
from ndob.simulation import RigidBodyPlant, SimulationSettings

T = 1e-3  # control period and plant step, s
STEP = 10.0  # N·m, the torque step
K_STEP = 100  # the disturbance steps at t = K_STEP T, a control instant


def rod():  # type: ignore[no-untyped-def]
    """One uniform rod about its end, no gravity in its plane: M = 1/3 kg·m², C q̇ + G = 0."""
    return uniform_rods(1, 1.0, 1.0, gravity_in_plane=False)


def run_rod(observer, period=T, duration=0.4, kp=16.0, kv=6.0):  # type: ignore[no-untyped-def]
    """Computed torque on the rod (a reference step at 0.05 s, so that the law's torque moves),
    τ_d stepping from 0 to STEP at K_STEP periods. RK4 at one step per period integrates the
    constant acceleration of each period exactly."""
    model = observer.model
    law = ComputedTorque.create(model, kp, kv)
    plant = RigidBodyPlant(model, StepTorque(K_STEP * period, (0.0,), (STEP,)), step=period)
    ref = Step.create([0.0], [0.2], [0.05])
    settings = SimulationSettings(duration=duration, control_period=period)
    return ndob.simulate(plant, DisturbanceCompensated(law, observer), ref, settings)


# ---- item 1: eq. (2) pairs the backward-difference acceleration with τ_{k−1} ----


def acceleration_closed_form(omega: float, period: float, k: np.ndarray) -> np.ndarray:
    """τ̂_k of eq. (2) under forward Euler on one joint of constant inertia m, n̂ exact.

    Under a zero-order-held τ and a τ_d constant over each period, m (q̇_k − q̇_{k−1})/T =
    τ_{k−1} + τ_d,k−1 exactly, so paired with τ_{k−1} the filter's input is τ_d,k−1 and
    τ̂_{k+1} = a τ̂_k + (1 − a) τ_d,k−1, a = 1 − ωT, whatever the law does (k ≥ 1; the update
    at k = 0 has no measured acceleration and adds nothing). With τ_d,k = STEP for k ≥ K_STEP:
    τ̂_k = (1 − a^{k − K_STEP − 1}) STEP for k > K_STEP, else 0.
    """
    a = 1.0 - omega * period
    j = k - K_STEP - 1
    return np.where(j > 0, (1.0 - a ** np.maximum(j, 0)) * STEP, 0.0)


def test_acceleration_observer_matches_the_first_order_filter_under_a_torque_step() -> None:
    omega = 50.0
    res = run_rod(AccelerationObserver.from_bandwidth(rod(), omega))
    k = np.rint(res.t / T).astype(int)
    expected = acceleration_closed_form(omega, T, k)
    assert np.abs(np.diff(res.tau[:, 0])).max() > 1.0  # the applied torque steps
    np.testing.assert_allclose(res.tau_hat[:, 0], expected, rtol=0, atol=1e-12)
    # The 90 % delay: the first instant with τ̂ ≥ 0.9 STEP, counted from the step. The
    # closed form reaches it after j = ⌈ln 0.1 / ln a⌉ periods of the filter plus the one
    # period the backward difference needs: 46 ms at ω = 50 rad/s, T = 1 ms (the continuous
    # filter's ln 10 / ω = 46.05 ms, within one period).
    j90 = math.ceil(math.log(0.1) / math.log(1.0 - omega * T)) + 1
    measured = (np.argmax(res.tau_hat[:, 0] >= 0.9 * STEP) - K_STEP) * T
    assert measured == pytest.approx(j90 * T, abs=1e-12)
    assert measured == pytest.approx(0.046, abs=1e-12)
    assert abs(measured - math.log(10.0) / omega) < T


def test_acceleration_observer_loop_is_stable_at_omega_t_1_2() -> None:
    """ωT = 1.2: the estimate error obeys e_{k+1} = (1 − ωT) e_k = −0.2 e_k (the recursion
    above), independent of the law, so the loop is stable; with τ_k in place of τ_{k−1} the
    filter's input held τ_{k−1} − τ_k, which the law feeds back, and the loop diverged."""
    omega, period = 120.0, 1e-2
    res = run_rod(AccelerationObserver.from_bandwidth(rod(), omega), period=period, duration=6.0)
    k = np.rint(res.t / period).astype(int)
    np.testing.assert_allclose(
        res.tau_hat[:, 0], acceleration_closed_form(omega, period, k), rtol=0, atol=1e-12
    )
    assert abs(res.q[-1, 0] - 0.2) < 1e-6  # the computed-torque loop settles on the reference


# ---- item 4: no default control period ----


def _rod_sample(t: float, q: float, dq: float):  # type: ignore[no-untyped-def]
    """A sample of the rod whose reference is its own state: the coupling term is zero."""
    from ndob.sample import Sample

    x, v = np.array([q]), np.array([dq])
    return Sample(t, x, v, np.zeros(1), x, v, np.zeros(1))


def test_the_period_is_required_and_checked() -> None:
    from ndob.errors import ConfigError
    from ndob.observers import PaperObserver

    obs = PaperObserver(rod(), 5.0, 1.0, discretization="implicit")
    ctrl = DisturbanceCompensated(ComputedTorque.create(obs.model, 16.0, 6.0), obs)
    sample = _rod_sample(0.0, 0.0, 0.0)
    x0 = obs.initial_state(sample, 0.01)
    for call in (
        lambda: obs.initial_state(sample),  # type: ignore[call-arg]
        lambda: obs.estimate(x0, sample),  # type: ignore[call-arg]
        lambda: obs.step(x0, sample, np.zeros(1)),  # type: ignore[call-arg]
        lambda: ctrl.initial_state(sample),  # type: ignore[call-arg]
        lambda: ctrl.output(x0, sample),  # type: ignore[call-arg]
    ):
        with pytest.raises(TypeError, match="dt"):
            call()
    for bad in (0.0, -1e-3, math.nan, math.inf, "1e-3", True):
        for call in (
            lambda b=bad: obs.initial_state(sample, b),
            lambda b=bad: obs.estimate(x0, sample, b),
            lambda b=bad: obs.step(x0, sample, np.zeros(1), b),
            lambda b=bad: ctrl.output(x0, sample, b),
        ):
            with pytest.raises(ConfigError, match=r"dt \(the control period"):
                call()


def test_the_implicit_paper_observer_at_100_hz_with_its_period() -> None:
    """One joint of inertia m, the model exact, a constant τ_d = d, any zero-order-held τ_k:
    the implicit update is (m + αT) τ̂_{k+1} = m τ̂_k + αT d (with the reference on the state,
    no coupling term), so τ̂_k = (1 − (m/(m + αT))^k) d. The joint is advanced here by the
    exact solution of m q̈ = τ_k + d over each period."""
    from ndob.observers import PaperObserver

    m, alpha, period, d = 1.0 / 3.0, 5.0, 0.01, 2.0
    obs = PaperObserver(rod(), alpha, 1.0, discretization="implicit")
    q, dq = 0.0, 0.0
    state, got = None, []
    for k in range(60):
        sample = _rod_sample(k * period, q, dq)
        if state is None:
            state = obs.initial_state(sample, period)
        got.append(obs.estimate(state, sample, period)[0])
        tau = 3.0 * math.sin(0.7 * k)
        state = obs.step(state, sample, [tau], period)
        q, dq = q + period * dq + period**2 / (2 * m) * (tau + d), dq + period / m * (tau + d)
    k = np.arange(60)
    expected = (1.0 - (m / (m + alpha * period)) ** k) * d
    np.testing.assert_allclose(got, expected, rtol=0, atol=1e-12)


def test_the_continuous_mode_uses_the_continuous_time_estimate() -> None:
    """The exact LinearDOB's estimate map depends on the period (g = (1 − e^{−ωT})/T); the
    continuous mode integrates the T → 0 observer, so its estimate must be that one:
    τ̂ = τ_d (1 − e^{−ωt}) for a constant τ_d, not the map at a default 1 ms."""
    from ndob.disturbances import ConstantTorque
    from ndob.observers import LinearDOB

    omega, tau_d = 20.0, 0.3
    model = rod()
    law = ComputedTorque.create(model, 16.0, 6.0)
    plant = RigidBodyPlant(model, ConstantTorque((tau_d,)), step=T)
    ctrl = DisturbanceCompensated(law, LinearDOB(model, omega, discretization="exact"))
    settings = SimulationSettings(duration=0.5, control_period=T)
    ref = Step.create([0.0], [0.2], [0.05])
    res = ndob.simulate(plant, ctrl, ref, settings, mode="continuous")
    expected = tau_d * (1.0 - np.exp(-omega * res.t))
    np.testing.assert_allclose(res.tau_hat[:, 0], expected, rtol=0, atol=1e-7)


# ---- item 5: the ESO's current-estimator form ----

M_ROD = 1.0 / 3.0  # the rod's inertia about its joint, m l² / 3


def current_gains(omega: float, period: float) -> np.ndarray:
    """Miklosovic, Radke and Gao (ACC 2006), the current estimator with every pole at
    β = e^{−ωT}: l = (1 − β³, 3(1 − β)²(1 + β)/(2T), (1 − β)³/T²), written from the paper."""
    beta = math.exp(-omega * period)
    return np.array(
        [
            1.0 - beta**3,
            1.5 * (1.0 - beta) ** 2 * (1.0 + beta) / period,
            (1.0 - beta) ** 3 / period**2,
        ]
    )


def current_error_matrix(omega: float, period: float) -> np.ndarray:
    """(I − l H) Φ: the current estimator's error recursion for the integrator chain."""
    phi = np.array([[1.0, period, period**2 / 2], [0.0, 1.0, period], [0.0, 0.0, 1.0]])
    gain = current_gains(omega, period)
    return (np.eye(3) - np.outer(gain, [1.0, 0.0, 0.0])) @ phi


@pytest.mark.parametrize(("omega", "period"), [(50.0, 1e-3), (20.0, 1e-2), (300.0, 1e-2)])
def test_the_current_gains_put_every_pole_at_exp_minus_omega_t(omega, period) -> None:  # type: ignore[no-untyped-def]
    """The kernel's gains against the paper's formulas, and the characteristic polynomial of
    (I − l H) Φ (its three coefficients, which are well conditioned even for a triple root)
    against (z − β)³."""
    from ndob.observers.eso import eso_current_gains

    np.testing.assert_allclose(
        eso_current_gains(omega, period), current_gains(omega, period), rtol=1e-13
    )
    a = current_error_matrix(omega, period)
    beta = math.exp(-omega * period)
    trace = np.trace(a)
    minors = sum(a[i, i] * a[j, j] - a[i, j] * a[j, i] for i, j in ((0, 1), (0, 2), (1, 2)))
    np.testing.assert_allclose(
        [trace, minors, np.linalg.det(a)], [3 * beta, 3 * beta**2, beta**3], rtol=0, atol=1e-12
    )


def _eso_along(form: str, omega: float, q_of, dq_of, tau_of, steps: int):  # type: ignore[no-untyped-def]
    """τ̂_k of the ESO on the rod fed the samples (q_k, q̇_k) and the applied τ_k."""
    from ndob.observers import ExtendedStateObserver
    from ndob.sample import Sample

    obs = ExtendedStateObserver(rod(), omega, form)  # type: ignore[arg-type]
    state, out = None, []
    for k in range(steps):
        q, dq = np.array([q_of(k)]), np.array([dq_of(k)])
        sample = Sample(k * T, q, dq, np.zeros(1), q, dq, np.zeros(1))
        if state is None:
            state = obs.initial_state(sample, T)
        out.append(obs.estimate(state, sample, T)[0])
        state = obs.step(state, sample, [tau_of(k)], T)
    return np.array(out)


def test_at_constant_velocity_only_the_held_q_form_is_biased() -> None:
    """No disturbance, τ = 0, the joint at constant q̇ (q = q̇ t). The held-q form sees a
    staircase: its sawtooth's integral at the sampling instants is −q̇T²/12, so f̂ → −ω³q̇T²/12
    and τ̂ → −M q̇ ω³T²/12 (to O(ωT)). A ramp is an exact trajectory of the current form's
    model, so it has no bias; forward Euler's steady state has none either."""
    omega, speed = 100.0, 1.5
    runs = {
        form: _eso_along(form, omega, lambda k: speed * k * T, lambda k: speed, lambda k: 0.0, 3000)
        for form in ("current", "exact", "euler")
    }
    derived = -M_ROD * speed * omega**3 * T**2 / 12  # −0.04167 N·m
    assert runs["exact"][-1] == pytest.approx(derived, rel=2 * omega * T * 0.1)
    assert abs(runs["current"]).max() < 1e-11
    assert abs(runs["euler"][-1]) < 1e-11


def test_a_known_torque_step_leaves_no_transient_in_the_current_form() -> None:
    """A 10 N·m applied (known) torque step on the resting rod, no disturbance: the joint's
    exact motion q = τ (t − t₀)²/(2M) is the current form's own prediction under the held b,
    so τ̂ stays 0; the held-q form's estimate moves by several 1e-2 N·m."""
    omega, k0 = 50.0, 10

    def q_of(k: int) -> float:
        return 0.5 * STEP / M_ROD * (max(k - k0, 0) * T) ** 2

    def dq_of(k: int) -> float:
        return STEP / M_ROD * max(k - k0, 0) * T

    def tau_of(k: int) -> float:
        return STEP if k >= k0 else 0.0

    current = _eso_along("current", omega, q_of, dq_of, tau_of, 110)
    exact = _eso_along("exact", omega, q_of, dq_of, tau_of, 110)
    assert abs(current).max() < 1e-11
    assert abs(exact).max() > 0.05


def test_the_current_form_in_the_loop_follows_its_error_recursion() -> None:
    """In the compiled loop, τ_d stepping by STEP at K_STEP: with the plant's exact motion
    χ_{k+1} = Φ χ_k + Γ b_k + e₃ Δf_{k+1} (χ = (q, q̇, f), f = τ_d/M over the period), the
    error ε = χ − x̂ obeys ε_{k+1} = (I − l H)(Φ ε_k + e₃ Δf_{k+1}), whatever the law. From
    ε = 0 that gives τ̂_k = STEP (1 − [((I − l H) Φ)^{k − K_STEP} e₃]₂) for k ≥ K_STEP."""
    from ndob.observers import ExtendedStateObserver

    omega = 50.0
    res = run_rod(ExtendedStateObserver(rod(), omega))
    assert res.metadata["path"] == "compiled"
    a = current_error_matrix(omega, T)
    expected, error = np.zeros(len(res.t)), np.array([0.0, 0.0, 1.0])
    for k in range(K_STEP, len(res.t)):
        expected[k] = STEP * (1.0 - error[2])
        error = a @ error
    np.testing.assert_allclose(res.tau_hat[:, 0], expected, rtol=0, atol=1e-10)


# ---- items 15 and 16: unstable or non-finite sampled updates refused up front ----


def _settings(period: float = T):  # type: ignore[no-untyped-def]
    return SimulationSettings(duration=0.05, control_period=period)


def test_an_eso_whose_euler_update_is_unstable_is_refused_naming_the_key_and_the_bound() -> None:
    """ω_o T = 5 with forward Euler: the error recursion's triple eigenvalue 1 − ω_o T = −4.
    Refused when the loop is packed, with the key and the bound 2/T; stable forms run."""
    from ndob.errors import UnstableSampledLoop
    from ndob.observers import ExtendedStateObserver

    model = rod()
    law = ComputedTorque.create(model, 16.0, 6.0)
    plant = RigidBodyPlant(model, StepTorque(0.01, (0.0,), (STEP,)), step=T)
    ref = Step.create([0.0], [0.2], [0.05])
    euler = DisturbanceCompensated(law, ExtendedStateObserver(model, 5000.0, "euler"))
    with pytest.raises(UnstableSampledLoop, match=r"omega.*bandwidth.*2/T = 2000 rad/s"):
        ndob.simulate(plant, euler, ref, _settings())
    q0 = np.zeros(1)
    with pytest.raises(UnstableSampledLoop, match="triple eigenvalue"):
        ExtendedStateObserver(model, 2000.0, "euler").check_loop(law, _settings(), q0)
    # Its own recursion is stable below ω_o T = 2, but with the loop closed (q̈ = b + f feeds
    # the law's torque back into the error) the bound is lower, and the exact form, stable
    # alone for every ω_o T, breaks too (tests/test_sampled_loop.py); the current form is
    # decoupled from the law and stays stable.
    for form in ("euler", "exact"):
        with pytest.raises(UnstableSampledLoop, match="with the control loop closed"):
            ExtendedStateObserver(model, 1999.0, form).check_loop(law, _settings(), q0)  # type: ignore[arg-type]
    ExtendedStateObserver(model, 5000.0, "current").check_loop(law, _settings(), q0)


@pytest.mark.parametrize("name", ["momentum", "acceleration"])
def test_first_order_observers_are_refused_from_omega_t_2(name: str) -> None:
    """ṙ = ω (τ_d − r) under forward Euler: e_{k+1} = (1 − ωT) e_k, stable iff ωT < 2."""
    from ndob.errors import UnstableSampledLoop
    from ndob.observers import AccelerationObserver, MomentumObserver

    cls = MomentumObserver if name == "momentum" else AccelerationObserver
    law = ComputedTorque.create(rod(), 16.0, 6.0)
    cls.from_bandwidth(rod(), 1999.0).check_loop(law, _settings(), np.zeros(1))
    with pytest.raises(UnstableSampledLoop, match=r"gain .*bandwidth.* 2/T = 2000"):
        cls.from_bandwidth(rod(), 2000.0).check_loop(law, _settings(), np.zeros(1))


@pytest.mark.parametrize(
    ("k3", "k4", "period"),
    [(40.0, 400.0, 1e-3), (4100.0, 4.2e6, 1e-3), (3000.0, 2.5e6, 1e-3), (1000.0, 1.0, 1e-2),
     (100.0, 2e4, 1e-2), (150.0, 1e4, 1e-2), (260.0, 1e4, 1e-2)],
)  # fmt: skip
def test_the_second_order_condition_is_the_spectral_radius(k3, k4, period) -> None:  # type: ignore[no-untyped-def]
    """Jury's conditions against the eigenvalues of [[1 − T k₃, T], [−T k₄, 1]]."""
    from ndob.observers.stability import second_order_stable

    step = np.array([[1.0 - period * k3, period], [-period * k4, 1.0]])
    radius = np.abs(np.linalg.eigvals(step)).max()
    assert abs(radius - 1.0) > 1e-6  # the cases are not on the boundary
    assert second_order_stable(k3, k4, period) == (radius < 1.0)


def _observer_kinds():  # type: ignore[no-untyped-def]
    from ndob.registry import default

    return [k for k in default().of_role("observer") if "bandwidth" in k.fields]


@pytest.mark.parametrize("kind", _observer_kinds(), ids=lambda k: k.name)
def test_an_extreme_bandwidth_is_refused_naming_it_or_runs_finite(kind) -> None:  # type: ignore[no-untyped-def]
    """bandwidth = 1e300 on the rod: either the observer's update is stable and finite at
    that gain (the exact DOB and the filtered TDE become deadbeat) and the loop runs with a
    finite estimate, or it is refused before the first step by a ConfigError that names a
    key; never a NaN state reported as a divergence, never an OverflowError."""
    from ndob.errors import ConfigError
    from ndob.registry import BuildContext

    model = rod()
    spec = {name: field.default for name, field in kind.fields.items()}
    spec["bandwidth"] = 1e300
    ctx = BuildContext(n=1, model=model, control_period=T, where="[observer]")
    law = ComputedTorque.create(model, 16.0, 6.0)
    plant = RigidBodyPlant(model, StepTorque(0.01, (0.0,), (STEP,)), step=T)
    ref = Step.create([0.0], [0.2], [0.05])
    try:
        ctrl = DisturbanceCompensated(law, kind.build(spec, ctx))
        res = ndob.simulate(plant, ctrl, ref, _settings(), path="python")
    except ConfigError as exc:
        assert any(key in str(exc) for key in ("bandwidth", "alpha", "omega", "gain", "cutoff"))
        return
    assert np.all(np.isfinite(res.tau_hat))


@pytest.mark.parametrize(
    "build",
    [
        lambda m: __import__("ndob.observers", fromlist=["x"]).ExtendedStateObserver(m, 1e300),
        lambda m: __import__("ndob.observers", fromlist=["x"]).PaperObserver(m, 1e300, 1.0),
        lambda m: __import__("ndob.observers", fromlist=["x"]).MomentumObserver.create(m, 1e300),
        lambda m: AccelerationObserver.create(m, 1e300),
    ],
    ids=["eso omega", "paper alpha", "momentum gain", "acceleration gain"],
)
def test_extreme_gains_given_directly_are_refused_naming_them(build) -> None:  # type: ignore[no-untyped-def]
    from ndob.errors import ConfigError

    model = rod()
    law = ComputedTorque.create(model, 16.0, 6.0)
    plant = RigidBodyPlant(model, StepTorque(0.01, (0.0,), (STEP,)), step=T)
    ref = Step.create([0.0], [0.2], [0.05])
    with pytest.raises(ConfigError, match="alpha|omega|gain"):
        ndob.simulate(plant, DisturbanceCompensated(law, build(model)), ref, _settings())
