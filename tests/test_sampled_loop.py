"""The sampled closed loop of an observer and its law (`ndob.observers.sampled_loop`) and the
checks built on it for the ESO, the Kalman filter, the second-order momentum and the
super-twisting observers: against closed forms (Jury's bounds, the observers' own error
recursions, block triangularity) and against the simulated loop on both sides of the
predicted boundary.

Reference case: one horizontal rod (M = 1/3 kg·m², C = G = 0), computed torque K_p = 100,
K_v = 20, T = 1 ms.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import brentq

import ndob
from ndob.controllers import ComputedTorque, DisturbanceCompensated
from ndob.disturbances import StepTorque
from ndob.errors import ConfigError, SimulationDiverged, UnstableSampledLoop
from ndob.models.planar import uniform_rods
from ndob.observers import (
    ExtendedStateObserver,
    KalmanDisturbanceObserver,
    MomentumObserver,
    SecondOrderMomentumObserver,
    SuperTwistingObserver,
)
from ndob.observers.kalman import steady_covariance
from ndob.observers.sampled_loop import closed_loop, rest_point
from ndob.references import Step
from ndob.simulation import RigidBodyPlant, SimulationSettings

T = 1e-3
KP, KV = 100.0, 20.0


def rod():  # type: ignore[no-untyped-def]
    return uniform_rods(1, 1.0, 1.0, gravity_in_plane=False)


ROD = rod()
LAW = ComputedTorque.create(ROD, KP, KV)
POINT = rest_point(ROD, [0.0], T)


def radius(observer) -> float:  # type: ignore[no-untyped-def]
    return closed_loop(observer, LAW, POINT).radius()


def boundary(make, low: float, high: float) -> float:  # type: ignore[no-untyped-def]
    """The bandwidth in [low, high] where the loop's spectral radius crosses 1 (the first)."""
    grid = np.geomspace(low, high, 120)
    values = [radius(make(w)) - 1.0 for w in grid]
    for a, b, fa, fb in zip(grid[:-1], grid[1:], values[:-1], values[1:], strict=True):
        if fa < 0.0 <= fb:
            return float(brentq(lambda w: radius(make(w)) - 1.0, a, b, xtol=1e-9))
    raise AssertionError("no crossing")


def law_radius() -> float:
    return closed_loop(None, LAW, POINT).radius()


# ---- closed forms ----


def test_the_law_alone_is_the_sampled_computed_torque_loop() -> None:
    """τ̂ = 0: with the inertia cancelled, e' = A e, A = [[1 − T²k_p/2, T − T²k_v/2],
    [−Tk_p, 1 − Tk_v]] (`ndob.analysis.sampled.computed_torque_radius`)."""
    from ndob.analysis.sampled import computed_torque_radius

    assert law_radius() == pytest.approx(computed_torque_radius(KP, KV, T), rel=1e-9)


@pytest.mark.parametrize("damping", [1.0, 0.5, 2.0])
def test_second_order_momentum_is_block_triangular_with_jury_s_bound(damping: float) -> None:
    """The momentum error does not see the law's torque, so eig(A) = eig(law loop) ∪
    eig([[1 − TK₁, T], [−TK₂, 1]]); the boundary is Jury's: ζ = 1 → ωT = 2, ζ = 1/2 →
    T K₂ = K₁ i.e. ωT = 1, ζ = 2 → 4 − 2TK₁ + T²K₂ = 0 i.e. ωT = 4 − 2√3."""
    w = 300.0
    obs = SecondOrderMomentumObserver(ROD, 2 * damping * w, w * w)
    own = np.array([[1 - T * 2 * damping * w, T], [-T * w * w, 1.0]])
    law = closed_loop(None, LAW, POINT).transition
    want = np.concatenate((np.linalg.eigvals(own), np.linalg.eigvals(law)))
    got = np.linalg.eigvals(closed_loop(obs, LAW, POINT).transition)
    # the stored q̇_(k−1), which neither reads, adds an eigenvalue 0 to both
    want, got = (np.sort_complex(v[np.abs(v) > 1e-12]) for v in (want, got))
    np.testing.assert_allclose(got, want, atol=1e-9)

    def make(x: float) -> SecondOrderMomentumObserver:
        return SecondOrderMomentumObserver(ROD, 2 * damping * x, x * x, check_sampled=False)

    expected = {1.0: 2.0, 0.5: 1.0, 2.0: 4.0 - 2.0 * math.sqrt(3.0)}[damping] / T
    assert boundary(make, 100.0, 5000.0) == pytest.approx(expected, rel=1e-7)


def test_first_order_momentum_boundary_is_two_over_t() -> None:
    assert boundary(lambda w: MomentumObserver.from_bandwidth(ROD, w), 100.0, 5000.0) == (
        pytest.approx(2.0 / T, rel=1e-7)
    )


def test_current_eso_has_its_three_poles_at_exp_minus_omega_t_for_every_omega() -> None:
    """The current form's error recursion (I − lH)Φ has the triple eigenvalue β = e^{−ωT}
    and does not see the law (its prediction is exact for a held torque)."""
    for w in (50.0, 800.0, 5000.0):
        eig = np.linalg.eigvals(closed_loop(ExtendedStateObserver(ROD, w), LAW, POINT).transition)
        beta = math.exp(-w * T)
        # a triple eigenvalue splits by ~ε^{1/3} in floating point
        assert np.sum(np.abs(eig - beta) < 1e-4) == 3
        assert radius(ExtendedStateObserver(ROD, w)) == pytest.approx(
            max(law_radius(), beta), rel=1e-9
        )


def test_kalman_radius_is_the_steady_filter_s_or_the_law_s() -> None:
    """Steady filter: a complex pole pair of modulus (1 + a)^{−1/2} = e^{−ωT}; never unstable
    (q_d, r > 0), so the check never refuses it."""
    for w in (20.0, 700.0, 2000.0):
        obs = KalmanDisturbanceObserver.from_bandwidth(ROD, w, sample_time=T)
        a, _, _ = steady_covariance(w, T)
        eig = np.abs(np.linalg.eigvals(closed_loop(obs, LAW, POINT).transition))
        assert np.sum(np.abs(eig - (1 + a) ** -0.5) < 1e-6) == 2
        assert obs.steady_bandwidth(T) == pytest.approx(w, rel=1e-6)
        obs.check_loop(LAW, SimulationSettings(duration=0.1, control_period=T), np.zeros(1))


def test_the_steady_prior_is_the_matched_closed_form() -> None:
    obs = KalmanDisturbanceObserver.from_bandwidth(ROD, 37.0, sample_time=T, measurement=2.0)
    np.testing.assert_allclose(
        obs.steady_prior(T)[:, 0], 2.0 * np.array(steady_covariance(37.0, T)), rtol=1e-8
    )


def test_the_sliding_terms_are_refused_as_not_linear() -> None:
    obs = SuperTwistingObserver.from_bandwidth(ROD, 50.0, derivative_bound=10.0)
    with pytest.raises(ConfigError, match="not linear"):
        closed_loop(obs, LAW, POINT)


# ---- the checks refuse, name a stable gain, and check_sampled=False runs anyway ----


def settings() -> SimulationSettings:
    return SimulationSettings(duration=0.1, control_period=T)


def test_euler_eso_is_refused_below_omega_t_two_once_the_loop_is_closed() -> None:
    """Its own recursion is stable to ωT = 2, but the loop closed through q̈ = b + f breaks at
    ωT ≈ 1.05 for these law gains."""
    edge = boundary(lambda w: ExtendedStateObserver(ROD, w, "euler"), 300.0, 3000.0)
    assert 1.0 / T < edge < 1.1 / T
    obs = ExtendedStateObserver(ROD, 1.03 * edge, "euler")
    with pytest.raises(UnstableSampledLoop, match=r"omega ≤ ([0-9.]+) rad/s") as info:
        obs.check_loop(LAW, settings(), np.zeros(1))
    suggested = float(str(info.value).split("omega ≤ ")[1].split(" rad/s")[0])
    assert suggested < edge and radius(ExtendedStateObserver(ROD, suggested, "euler")) < 1.0
    assert "check_sampled=False" in str(info.value)
    ExtendedStateObserver(ROD, 1.03 * edge, "euler", check_sampled=False).check_loop(
        LAW, settings(), np.zeros(1)
    )
    ExtendedStateObserver(ROD, 0.97 * edge, "euler").check_loop(LAW, settings(), np.zeros(1))


def test_second_order_and_super_twisting_name_the_stable_bandwidth() -> None:
    for make in (
        lambda w, c=True: SecondOrderMomentumObserver(ROD, 2 * w, w * w, check_sampled=c),
        lambda w, c=True: SuperTwistingObserver(ROD, 1.0, 1.0, 2 * w, w * w, check_sampled=c),
    ):
        with pytest.raises(UnstableSampledLoop, match="check_sampled=False"):
            make(2100.0).check_loop(LAW, settings(), np.zeros(1))
        make(2100.0, False).check_loop(LAW, settings(), np.zeros(1))
        make(1900.0).check_loop(LAW, settings(), np.zeros(1))


# ---- the simulated loop on both sides of the predicted boundary ----


def run(observer) -> tuple[float, bool, float]:  # type: ignore[no-untyped-def]
    """(|τ̂ − τ_d| over the last 0.1 s, diverged, growth rate per period of the error's
    envelope from [0.5, 0.7] s to [1.3, 1.5] s) after a 1 N·m step at 0.05 s, 1.5 s."""
    plant = RigidBodyPlant(ROD, StepTorque(0.05, (0.0,), (1.0,)), step=2.5e-4)
    loop = DisturbanceCompensated(LAW, observer)
    try:
        res = ndob.simulate(
            plant,
            loop,
            Step.create([0.0], [0.0], [1.0]),
            SimulationSettings(duration=1.5, control_period=T),
        )
    except SimulationDiverged:
        return math.inf, True, math.inf
    err = np.abs(res.tau_hat[:, 0] - res.tau_d[:, 0])
    early = np.max(err[(res.t >= 0.5) & (res.t <= 0.7)])
    late = np.max(err[(res.t >= 1.3) & (res.t <= 1.5)])
    return float(np.max(err[-100:])), False, math.log(late / early) / (0.8 / T)


@pytest.mark.parametrize(
    ("discretization", "low", "high"), [("euler", 300.0, 3000.0), ("exact", 100.0, 3000.0)]
)
def test_eso_boundary_against_the_simulated_loop(
    discretization: str, low: float, high: float
) -> None:
    """10 % inside the predicted boundary the loop settles; 10 % outside it diverges, its
    error growing at the predicted rate ln ρ per period (the exact form, stable alone for
    every ωT, breaks near ωT = 0.63 with these law gains)."""

    def make(w: float) -> ExtendedStateObserver:
        return ExtendedStateObserver(ROD, w, discretization, check_sampled=False)

    edge = boundary(make, low, high)
    inside, diverged, _ = run(make(0.9 * edge))
    assert not diverged and inside < 1e-2
    outside, diverged, growth = run(make(1.1 * edge))
    assert diverged or (
        outside > 1.0 and growth == pytest.approx(math.log(radius(make(1.1 * edge))), rel=0.1)
    )


def test_second_order_boundary_against_the_simulated_loop() -> None:
    inside, diverged, _ = run(SecondOrderMomentumObserver(ROD, 2 * 1900.0, 1900.0**2))
    assert not diverged and inside < 1e-3
    _, diverged, _ = run(
        SecondOrderMomentumObserver(ROD, 2 * 2100.0, 2100.0**2, check_sampled=False)
    )
    assert diverged


@pytest.mark.parametrize(("kp", "kv"), [(16.0, 6.0), (100.0, 20.0), (400.0, 40.0)])
def test_exact_eso_boundary_is_its_ramp_bias_against_the_damping(kp: float, kv: float) -> None:
    """The exact form's held q_k biases f̂ by −ω³T²q̇/12 (docs/observers.md), so τ̂ = M f̂
    feeds back −M ω³T²/12 q̇: the law's K_v is cut to K_v − ω³T²/12, and the loop breaks near
    ω = (12 K_v/T²)^{1/3} (to within the O(ωT) terms left out)."""
    law = ComputedTorque.create(ROD, kp, kv)

    def rho(w: float) -> float:
        obs = ExtendedStateObserver(ROD, w, "exact", check_sampled=False)
        return closed_loop(obs, law, POINT).radius() - 1.0

    grid = np.geomspace(100.0, 3000.0, 100)
    values = [rho(w) for w in grid]
    i = next(k for k in range(len(grid) - 1) if values[k] < 0.0 <= values[k + 1])
    edge = brentq(rho, grid[i], grid[i + 1])
    assert edge == pytest.approx((12.0 * kv / T**2) ** (1.0 / 3.0), rel=0.03)


def test_a_pure_super_twisting_joint_is_not_refused_and_flags_are_checked() -> None:
    """k₃ = k₄ = 0 (the pure algorithm): no linear part to check, the sampled algorithm
    chatters in a bounded band (docs/observers.md); the flag must be a bool."""
    SuperTwistingObserver(ROD, 5.0, 10.0, 0.0, 0.0).check_loop(LAW, settings(), np.zeros(1))
    assert SuperTwistingObserver(ROD, 5.0, 10.0, 0.0, 0.0).chattering_band(T)[0] == 10.0 * T
    for make in (
        lambda: ExtendedStateObserver(ROD, 10.0, check_sampled=1),  # type: ignore[arg-type]
        lambda: SecondOrderMomentumObserver(ROD, 2.0, 1.0, check_sampled="no"),  # type: ignore[arg-type]
        lambda: KalmanDisturbanceObserver.create(ROD, 1.0, 1.0, check_sampled=None),  # type: ignore[arg-type]
    ):
        with pytest.raises(ConfigError, match="check_sampled must be True or False"):
            make()


def test_the_modes_an_observer_adds_are_its_error_recursion_s() -> None:
    """`added_modes` against the closed forms above, where the loop is block triangular:
    first-order momentum 1 − ωT (forward Euler), second order (1 − ωT) twice (ζ = 1), the
    current ESO e^{−ωT} three times, the steady Kalman filter a pair of modulus
    (1 + a)^{−1/2}; each alongside the law's slower poles, which ρ(A) reports instead."""
    law = closed_loop(None, LAW, POINT)
    w = 40.0
    cases = [
        (MomentumObserver.from_bandwidth(ROD, w), [1.0 - w * T]),
        (SecondOrderMomentumObserver(ROD, 2 * w, w * w), [1.0 - w * T] * 2),
        (ExtendedStateObserver(ROD, w), [math.exp(-w * T)] * 3),
    ]
    a, _, _ = steady_covariance(w, T)
    kalman = KalmanDisturbanceObserver.from_bandwidth(ROD, w, sample_time=T)
    for observer, want in cases:
        got = closed_loop(observer, LAW, POINT).added_modes(law)
        got = got[np.abs(got) > 1e-12]  # a state neither reads adds 0 to both sides
        # a repeated eigenvalue splits by ~ε^{1/m} in floating point
        np.testing.assert_allclose(np.sort(np.abs(got)), want, atol=1e-4)
        assert np.max(np.abs(got)) < law.radius()  # what the whole loop's radius hides
    got = closed_loop(kalman, LAW, POINT).added_modes(law)
    got = got[np.abs(got) > 1e-12]
    np.testing.assert_allclose(np.abs(got), [(1 + a) ** -0.5] * 2, rtol=1e-6)
