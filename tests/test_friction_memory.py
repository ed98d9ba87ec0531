"""Friction with memory (LuGre, Dahl) and Karnopp's stick-slip, against closed forms.

The one-joint cases run compiled on the reference joint `uniform_rods(1, 1.0, 1.0,
gravity_in_plane=False)` (M = 1/3 kg·m², C = G = 0), open loop: the law below commands
nothing and a `ConstantTorque` u acts on the plant. Every one-joint run shares one compiled
structure: the plant carries a LuGre, a Dahl and a Karnopp term (in that order, then u) and
each test makes the ones it does not study neutral. The formulas the tests compare with
are written here, from the papers (docs/friction.md), not taken from ndob.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from ndob import simulate
from ndob.contracts import ControlLaw, DisturbanceKernels, LawKernels, Packed
from ndob.controllers import DisturbanceCompensated
from ndob.disturbances import ConstantTorque, DisturbanceSum, StribeckFriction
from ndob.disturbances import kernels as dk
from ndob.disturbances.friction import (
    DAHL,
    LUGRE,
    LUGRE_TABLE_I,
    STRIBECK,
    DahlFriction,
    KarnoppFriction,
    LuGreFriction,
)
from ndob.engine.jit import kernel
from ndob.errors import ConfigError, SimulationDiverged, UnstableSampledLoop
from ndob.models.planar import uniform_rods
from ndob.observers import NoObserver
from ndob.references import Step
from ndob.registry import BuildContext
from ndob.scenario import bundled_scenario, load_scenario
from ndob.scenario.build import build_case, run_built
from ndob.scenario.spec import KindSpec
from ndob.simulation import RigidBodyPlant, SimulationSettings

ROD = uniform_rods(1, 1.0, 1.0, gravity_in_plane=False)
INERTIA = 1.0 / 3.0
STEPS = (2.5e-4, 5e-4, 1e-3)  # the bundled scenarios' plant steps
S0 = LUGRE_TABLE_I["bristle_stiffness"]


@kernel
def zero_torque(f, i, ws, t, s, mats, out):  # type: ignore[no-untyped-def]
    """τ = 0: the plant is driven by its disturbance terms only (open loop)."""
    for j in range(out.shape[0]):
        out[j] = 0.0


@dataclass(frozen=True, eq=False)
class NoTorque(ControlLaw):
    """A law that commands nothing (a test component)."""

    model: object

    kernels = LawKernels(zero_torque)

    def pack(self) -> Packed:
        return Packed()


def karnopp(window: float, time: float = 0.0) -> KarnoppFriction:
    """F_c = 0.5, F_s = 1, F_v = 0.1 N·m, v_s = 0.05 rad/s on one joint."""
    return KarnoppFriction((0.5,), (1.0,), (0.1,), (0.05,), stick_window=window, stick_time=time)


def one_joint(  # type: ignore[no-untyped-def]
    u: float,
    lugre: LuGreFriction | None = None,
    dahl: DahlFriction | None = None,
    stick: KarnoppFriction | None = None,
    step: float = 2.5e-4,
    duration: float = 1.0,
    dq0: float = 0.0,
    path: str = "compiled",
):
    """The open-loop joint from rest at q = 0 under u and the given terms (others neutral)."""
    terms = (
        lugre or LUGRE.neutral(ROD),  # type: ignore[misc]
        dahl or DAHL.neutral(ROD),  # type: ignore[misc]
        stick or KarnoppFriction((0.0,), (0.0,), (0.0,), (1.0,), stick_window=0.0),
        ConstantTorque((u,)),
    )
    plant = RigidBodyPlant(ROD, DisturbanceSum(terms), step=step)
    ctrl = DisturbanceCompensated(NoTorque(ROD), NoObserver(1))
    ref = Step.create([0.0], [0.0], [1e9])  # q_d ≡ 0 (the law does not read it)
    settings = SimulationSettings(duration=duration, control_period=1e-3)
    return simulate(plant, ctrl, ref, settings, path=path, initial_velocity=[dq0])  # type: ignore[arg-type]


def stribeck_curve(v, coulomb, static, viscous, vs):  # type: ignore[no-untyped-def]
    """Eq. (18): sgn(v) (F_c + (F_s − F_c) e^{−(v/v_s)²}) + F_v v."""
    v = np.asarray(v, dtype=float)
    return np.sign(v) * (coulomb + (static - coulomb) * np.exp(-((v / vs) ** 2))) + viscous * v


def lugre_ode(u, s0, s1, s2, fc, fs, vs):  # type: ignore[no-untyped-def]
    """The joint under u with LuGre friction (Canudas de Wit et al. 1995), x = (q, v, z)."""

    def rhs(t, x):  # type: ignore[no-untyped-def]
        _, v, z = x
        g = fc + (fs - fc) * math.exp(-((v / vs) ** 2))
        dz = v - s0 * abs(v) * z / g
        return [v, (u - (s0 * z + s1 * dz + s2 * v)) / INERTIA, dz]

    return rhs


TABLE_I = tuple(LUGRE_TABLE_I[k] for k in ("bristle_stiffness", "bristle_damping", "viscous"))
CURVE_I = tuple(LUGRE_TABLE_I[k] for k in ("coulomb", "static", "viscous", "stribeck_velocity"))


# --- the kernels against the papers' formulas -----------------------------------------------


def test_lugre_steady_state_is_its_stribeck_curve() -> None:
    """At constant v the bristles settle (ż = 0) and F = g(v) sgn(v) + σ₂ v: eq. (18) with
    F_v = σ₂, on a sweep of velocities of both signs, to 1e-6 N·m."""
    f = LuGreFriction()
    v = np.concatenate((-np.logspace(1, -4, 26), np.logspace(-4, 1, 26)))
    z = f.advance(np.zeros(v.size), v, 1e3)  # x = σ₀|v|h/g ≥ 6e3: settled
    assert np.abs(f.bristle_rate(v, z)).max() < 1e-12
    np.testing.assert_allclose(f.friction_torque(v, z), stribeck_curve(v, *CURVE_I), atol=1e-6)
    fc, fs, _, vs = CURVE_I
    g = fc + (fs - fc) * np.exp(-((v / vs) ** 2))
    np.testing.assert_allclose(z, g * np.sign(v) / S0, rtol=1e-12)


def test_dahl_steady_state_is_coulomb_and_its_rate_is_dahls() -> None:
    """Dahl (exponent 1): ż = v (1 − σ₀ z sgn(v) / F_c); at constant v, F = F_c sgn(v) + σ₂ v."""
    f = DahlFriction(bristle_stiffness=(2e4,), coulomb=(0.7,), viscous=(0.3,))
    rng = np.random.default_rng(3)
    v, z = rng.normal(size=40), rng.uniform(-1.5, 1.5, 40) * 0.7 / 2e4
    np.testing.assert_allclose(
        f.bristle_rate(v, z), v * (1 - 2e4 * z * np.sign(v) / 0.7), rtol=1e-12, atol=1e-15
    )
    settled = f.advance(np.zeros(v.size), v, 1e3)
    np.testing.assert_allclose(f.friction_torque(v, settled), 0.7 * np.sign(v) + 0.3 * v, atol=1e-9)


@pytest.mark.parametrize("cls", [LuGreFriction, DahlFriction])
def test_the_exact_update_is_the_closed_form_at_constant_velocity(cls) -> None:  # type: ignore[no-untyped-def]
    """z(h) = z_ss + (z₀ − z_ss) exp(−σ₀|v|h/g(v)), z_ss = g(v) sgn(v)/σ₀, for stiff and mild
    rates; two steps compose to one; z is unchanged at v = 0."""
    f = cls()
    fc, fs = f.coulomb[0], getattr(f, "static", f.coulomb)[0]
    vs = getattr(f, "stribeck_velocity", (1.0,))[0]
    v = np.array([-3.0, -0.2, -1e-3, -1e-7, 1e-7, 2e-4, 1e-3, 0.05, 2.0])
    z0 = np.array([1.2, -0.4, 0.0, 2.0, -1.0, 0.3, -1.1, 0.9, -1.3]) * fc / S0
    g = fc + (fs - fc) * np.exp(-((v / vs) ** 2)) if cls is LuGreFriction else np.full(v.size, fc)
    zss = g * np.sign(v) / S0
    for h in (1e-7, 2.5e-4, 1e-3, 0.1):
        expected = zss + (z0 - zss) * np.exp(-S0 * np.abs(v) * h / g)
        np.testing.assert_allclose(f.advance(z0, v, h), expected, rtol=1e-12, atol=1e-20)
        np.testing.assert_allclose(
            f.advance(f.advance(z0, v, 0.4 * h), v, 0.6 * h),
            f.advance(z0, v, h),
            rtol=1e-12,
            atol=1e-20,
        )
    assert np.array_equal(f.advance(z0, np.zeros(v.size), 1e-3), z0)


def test_neutral_instances_add_nothing() -> None:
    rng = np.random.default_rng(0)
    v, z = rng.normal(size=5), rng.normal(size=5)
    for kind in (LUGRE, DAHL):
        term = kind.neutral(ROD)  # type: ignore[misc]
        assert np.array_equal(term.friction_torque(v, z), np.zeros(5))
        assert np.all(np.isfinite(term.advance(z, v, 1e-3)))
    torque, accel = karnopp(0.0).holding([0.0], [[INERTIA]], [0.3])
    assert torque[0] == 0.0 and np.isnan(accel[0])


# --- the LuGre joint in the compiled loop -----------------------------------------------------


@pytest.mark.parametrize("step", STEPS)
def test_lugre_sliding_at_2_rad_s_is_bounded_and_reaches_its_stribeck_velocity(step) -> None:  # type: ignore[no-untyped-def]
    """Under u = F_ss(2) = 1.8 N·m the joint breaks away (u > F_s) and slides to v = 2 rad/s,
    where the bristles relax at σ₀|v|/g = 2·10⁵ /s (λh = 50 to 200: explicit RK4 of z would
    be unstable). v approaches the root of u = F_ss(v) from below (e^{−t·σ₂/M}), so after
    15 s it is within 1e-6 of it, and never above it."""
    u = float(stribeck_curve(2.0, *CURVE_I))
    res = one_joint(u, lugre=LuGreFriction(), step=step, duration=15.0)
    root = brentq(lambda v: stribeck_curve(v, *CURVE_I) - u, 0.5, 5.0, xtol=1e-14)
    assert root == pytest.approx(2.0, abs=1e-12)
    assert np.all(np.isfinite(res.dq)) and res.dq.max() <= root + 1e-9
    assert abs(res.dq[-1, 0] - root) < 1e-6
    assert abs(res.tau_d[-1, 0]) < 1e-6  # u − F: F = u at the steady state


@dataclass(frozen=True)
class ExplicitLuGre(LuGreFriction):
    """The same model with z integrated by the plant's RK4 (no `step` kernel)."""

    kernels = DisturbanceKernels(output="torque", evaluate=dk.lugre, derivative=dk.lugre_derivative)


def test_explicit_rk4_of_the_bristles_fails_where_the_exact_update_does_not() -> None:
    """Why z has its own update: integrated by RK4 with the plant (λh = σ₀|v|h/g ≫ 2.8 while
    sliding), the same run never reaches 2 rad/s (it stalls where λh ≈ 2.8, or diverges)."""
    u = float(stribeck_curve(2.0, *CURVE_I))
    for step in (2.5e-4, 1e-3):
        plant = RigidBodyPlant(
            ROD, DisturbanceSum((ExplicitLuGre(), ConstantTorque((u,)))), step=step
        )
        ctrl = DisturbanceCompensated(NoTorque(ROD), NoObserver(1))
        settings = SimulationSettings(duration=3.0, control_period=1e-3)
        try:
            res = simulate(plant, ctrl, Step.create([0.0], [0.0], [1e9]), settings)  # type: ignore[arg-type]
        except SimulationDiverged:
            continue
        stall = 2.8 * LUGRE_TABLE_I["static"] / (S0 * step)  # λh = 2.8 at g ≤ F_s
        assert np.abs(res.dq).max() < 2 * stall < 1.0


def test_the_splitting_is_second_order_against_a_stiff_solver() -> None:
    """Breakaway and sliding under u = 1.8 N·m from rest, against scipy's Radau on the LuGre
    ODE (written above): the error of q and q̇ over 0.5 s falls 4× per halving of h."""
    u, duration = 1.8, 0.5
    errors = []
    for step in (5e-4, 2.5e-4, 1.25e-4):
        res = one_joint(u, lugre=LuGreFriction(), step=step, duration=duration)
        ref = solve_ivp(
            lugre_ode(u, *TABLE_I, *CURVE_I[:2], CURVE_I[3]),
            (0.0, duration),
            [0.0, 0.0, 0.0],
            method="Radau",
            rtol=1e-12,
            atol=1e-14,
            t_eval=res.t,
            max_step=1e-3,
        )
        errors.append((np.abs(res.q[:, 0] - ref.y[0]).max(), np.abs(res.dq[:, 0] - ref.y[1]).max()))
    e = np.array(errors)
    assert np.all(e[:-1] / e[1:] > 3.5) and np.all(e[:-1] / e[1:] < 4.5), e
    assert e[1, 1] < 2e-5  # rad/s at the paper's 0.25 ms


def test_presliding_deflection_under_a_small_torque_is_u_over_sigma0() -> None:
    """Below breakaway (u = 0.5 < F_c = F_s = 1, so g ≡ 1; σ₁ = 800 overdamps the bristle
    spring) the joint creeps monotonically and stops with σ₀ z = u. Along a monotone creep
    dz/dq = 1 − σ₀ z / F_c, so z = (F_c/σ₀)(1 − e^{−σ₀ q/F_c}) and z = u/σ₀ is reached at
    q = −(F_c/σ₀) ln(1 − u/F_c). The loop's q converges to that at second order in h."""
    f = LuGreFriction(bristle_damping=(800.0,), coulomb=(1.0,), static=(1.0,))
    u = 0.5
    q_end = -(1.0 / S0) * math.log(1.0 - u / 1.0)
    errors = []
    for step in (2.5e-4, 1.25e-4):
        res = one_joint(u, lugre=f, step=step, duration=1.0)
        assert res.dq.min() >= 0.0 and abs(res.dq[-1, 0]) < 1e-12
        assert abs(res.tau_d[-1, 0]) < 1e-12  # F = σ₀ z (ż = v = 0) = u
        errors.append(abs(res.q[-1, 0] - q_end) / q_end)
    assert errors[0] < 1e-3 and 3.5 < errors[0] / errors[1] < 4.5


@pytest.mark.parametrize("step", STEPS)
def test_dahl_joint_slides_at_its_coulomb_velocity(step) -> None:  # type: ignore[no-untyped-def]
    """Dahl has no stiction: u = 1.5 > F_c = 1 slides to v = (u − F_c)/σ₂ = 1.25 rad/s."""
    res = one_joint(1.5, dahl=DahlFriction(viscous=(0.4,)), step=step, duration=15.0)
    assert np.all(np.isfinite(res.dq)) and res.dq.max() <= 1.25 + 1e-9
    assert abs(res.dq[-1, 0] - 1.25) < 1e-6


def test_the_compiled_and_interpreted_loops_agree_to_the_bit() -> None:
    """Every new kernel (`step`, `hold`) and the loop's handling of them, both paths."""
    cases = (
        dict(u=1.8, lugre=LuGreFriction(), dahl=DahlFriction(viscous=(0.4,))),
        dict(u=0.3, stick=karnopp(0.01, 1e-3), dq0=0.4),
        dict(u=0.8, stick=karnopp(0.01)),
    )
    for case in cases:
        runs = [one_joint(**case, duration=0.05, path=p) for p in ("compiled", "python")]  # type: ignore[arg-type]
        assert runs[1].metadata["path"] == "python"
        for name in ("q", "dq", "tau_d"):
            assert np.array_equal(getattr(runs[0], name), getattr(runs[1], name)), name


# --- Karnopp ----------------------------------------------------------------------------------


def test_karnopp_on_one_joint_is_its_force_balance() -> None:
    """Inside the window the friction is −(everything else), clipped to ±F_s (Karnopp)."""
    k = karnopp(0.01)
    for net in (0.3, -0.99, 1.0, 1.7, -30.0):
        torque, accel = k.holding([0.0], [[INERTIA]], [net])  # eq. (18) at v = 0 adds 0
        assert torque[0] == -np.clip(net, -1.0, 1.0)
        assert (accel[0] == 0.0) if abs(net) <= 1.0 else np.isnan(accel[0])
    torque, accel = k.holding([0.5], [[INERTIA]], [0.3])  # outside the window: eq. (18)
    assert torque[0] == -stribeck_curve(0.5, 0.5, 1.0, 0.1, 0.05) and np.isnan(accel[0])


def test_karnopp_on_coupled_joints_makes_the_held_accelerations_zero() -> None:
    """Two coupled joints: the holding torques solve M q̈ = net + f with q̈_held = 0."""
    M = np.array([[2.0, 0.5], [0.5, 1.0]])
    k = KarnoppFriction((0.5, 0.5), (1.0, 1.0), (0.1, 0.1), (0.05, 0.05), stick_window=0.01)
    net = np.array([0.3, -0.2])
    torque, accel = k.holding([0.0, 0.0], M, net)  # both held: f = −net
    np.testing.assert_allclose(torque, -net, rtol=0, atol=0)
    assert np.array_equal(accel, [0.0, 0.0])
    # joint 2 slides at 1 rad/s: q̈₂ = (net₂ + its friction)/M₂₂, f₁ = M₁₂ q̈₂ − net₁
    sliding = -stribeck_curve(1.0, 0.5, 1.0, 0.1, 0.05)
    torque, accel = k.holding([0.0, 1.0], M, net)
    acc2 = net[1] / M[1, 1]  # net includes joint 2's eq. (18) friction already
    assert torque[0] == pytest.approx(M[0, 1] * acc2 - net[0], abs=1e-15)
    assert torque[1] == sliding and accel[0] == 0.0 and np.isnan(accel[1])
    # more than F_s needed: joint 1 slips with F_s against the push
    torque, accel = k.holding([0.0, 1.0], M, [3.0, -0.2])
    assert torque[0] == -1.0 and np.all(np.isnan(accel))
    assert np.allclose(M @ np.linalg.solve(M, [3.0 - 1.0, -0.2]), [2.0, -0.2])


@pytest.mark.parametrize("step", STEPS)
def test_karnopp_holds_a_joint_at_rest_where_eq18_chatters(step) -> None:  # type: ignore[no-untyped-def]
    """|u| = 0.8 < F_s = 1 from rest: held, q̇ and q exactly 0 and τ_d = u − u = 0. The same
    term with no window is eq. (18): sgn(0) = 0, so the joint starts, the friction flips to
    ±F_s at the next stage and the joint creeps in a saw-tooth (the chatter of Fig. 3)."""
    res = one_joint(0.8, stick=karnopp(0.01), step=step)
    assert np.all(res.dq == 0.0) and np.all(res.q == 0.0) and np.all(res.tau_d == 0.0)
    res = one_joint(0.8, stick=karnopp(0.0), step=step)
    assert res.q[-1, 0] > 1e-5 and np.count_nonzero(np.diff(res.dq[:, 0]) < 0) > 50


def test_karnopp_lets_go_above_static_friction() -> None:
    """u = 1.2 > F_s: while in the window the friction is F_s, so q̈ = (u − F_s)/M exactly."""
    res = one_joint(1.2, stick=karnopp(0.01), duration=0.02)
    inside = res.dq[:, 0] < 0.01 - 0.2 / INERTIA * 1e-3
    np.testing.assert_allclose(res.dq[inside, 0], res.t[inside] * 0.2 / INERTIA, rtol=1e-12)
    assert res.dq[-1, 0] > 0.01


def test_karnopp_joint_slowing_into_the_window() -> None:
    """From 0.4 rad/s under u = 0.3 < F_c the joint slows and sticks. Karnopp's model keeps
    the velocity it entered the window with (≤ the window: a drift, no chatter); with
    stick_time T the held joint is braked to rest (q̈ = −q̇/T)."""
    res = one_joint(0.3, stick=karnopp(0.01), dq0=0.4, duration=2.0)
    held = np.flatnonzero(res.dq[:, 0] < 0.01)
    assert held.size > 1000 and np.all(res.dq[held[0] :, 0] == res.dq[held[0], 0])
    assert 0.0 < res.dq[-1, 0] < 0.01
    res = one_joint(0.3, stick=karnopp(0.01, 1e-3), dq0=0.4, duration=2.0)
    assert np.all(res.dq[:, 0] >= 0.0) and res.dq[-1, 0] < 1e-100
    assert np.ptp(res.q[-1000:, 0]) == 0.0


def paper_case(**stick: float):  # type: ignore[no-untyped-def]
    """The paper's SCARA case "ctc" (computed torque, no observer) with `stick` given to its
    Stribeck term (scenarios/paper_scara.toml)."""
    scenario = load_scenario(bundled_scenario("paper_scara"))
    first, *rest = scenario.disturbance
    term = KindSpec(first.kind, {**first.keys, **stick})
    scenario = replace(scenario, disturbance=(term, *rest))
    return scenario, build_case(scenario, "ctc")


def test_karnopp_removes_the_chatter_of_the_paper_case() -> None:
    """The paper's SCARA, computed torque without observer: with eq. (18) the joints at
    rest on the plateaus after the payload switch chatter (q̇₄ of Fig. 3 changes sign
    hundreds of times); with stick_window = 0.01 rad/s they are held, |q̇| within the
    window: Karnopp's model keeps a held joint's velocity until a slip (at most one sign
    change per joint, a stick-slip event, not chatter); with stick_time = 1 ms the joints
    are at rest, no sign change at all. (Eq. (18) runs as the Karnopp term with no window,
    which holds nothing, so the three runs share one compiled loop.)"""
    _, case = paper_case(stick_window=0.01)
    first, *rest = case.plant.disturbance.terms
    assert isinstance(first, KarnoppFriction)
    runs = {}
    for window, stick_time in ((0.0, 0.0), (0.01, 0.0), (0.01, 1e-3)):
        term = replace(first, stick_window=window, stick_time=stick_time)
        plant = replace(case.plant, disturbance=DisturbanceSum((term, *rest)))
        runs[(window, stick_time)] = run_built(replace(case, plant=plant))
    plateaus = [(8.0, 10.0), (13.0, 15.0), (18.0, 20.0)]

    def flips(res, j):  # type: ignore[no-untyped-def]
        total = 0
        for lo, hi in plateaus:
            w = (res.t > lo) & (res.t < hi)
            total += np.count_nonzero(np.diff(np.sign(res.dq[w, j])) != 0)
        return total

    assert flips(runs[(0.0, 0.0)], 3) > 100  # q4 chatters with eq. (18)
    for key in ((0.01, 0.0), (0.01, 1e-3)):
        res = runs[key]
        assert all(flips(res, j) <= (1 if key[1] == 0.0 else 0) for j in range(4)), key
        for lo, hi in plateaus:
            w = (res.t > lo) & (res.t < hi)
            assert np.abs(res.dq[w]).max() < (0.01 if key[1] == 0.0 else 1e-20)


def test_the_karnopp_scara_loop_compiled_equals_interpreted() -> None:
    """Coupled holding on the SCARA, both paths to the bit (0.3 s with joints held)."""
    _, case = paper_case(stick_window=0.01, stick_time=1e-3)
    settings = replace(case.settings, duration=0.3)
    runs = [
        simulate(case.plant, case.controller, case.reference, settings, path=path)
        for path in ("compiled", "python")
    ]
    assert runs[1].metadata["path"] == "python"
    for name in ("q", "dq", "tau", "tau_d"):
        assert np.array_equal(getattr(runs[0], name), getattr(runs[1], name)), name


# --- scenario keys and refusals ---------------------------------------------------------------


def _filled(kind, **given):  # type: ignore[no-untyped-def]
    spec = {k: f.default for k, f in kind.fields.items()}
    spec.update(given)
    return spec


def test_scenario_keys_build_the_terms() -> None:
    ctx = BuildContext(n=2, model=None, control_period=1e-3, where="test")
    lugre = LUGRE.build(_filled(LUGRE, coulomb=[0.8, 0.9]), ctx)
    assert isinstance(lugre, LuGreFriction) and lugre.coulomb == (0.8, 0.9)
    assert lugre.bristle_damping == (math.sqrt(1e5),) * 2
    dahl = DAHL.build(_filled(DAHL, viscous=0.2), ctx)
    assert isinstance(dahl, DahlFriction) and dahl.viscous == (0.2, 0.2)
    curve = dict(coulomb=0.5, static=1.0, viscous=0.1, stribeck_velocity=0.05)
    plain = STRIBECK.build(_filled(STRIBECK, **curve), ctx)
    assert type(plain) is StribeckFriction
    held = STRIBECK.build(_filled(STRIBECK, **curve, stick_window=0.02, stick_time=1e-3), ctx)
    assert isinstance(held, KarnoppFriction)
    assert (held.stick_window, held.stick_time) == (0.02, 1e-3)


@pytest.mark.parametrize(
    "make",
    [
        lambda: LuGreFriction(bristle_stiffness=(-1.0,)),
        lambda: LuGreFriction(coulomb=(0.0,)),
        lambda: LuGreFriction(static=(1.0, 2.0), coulomb=(1.0, 2.0, 3.0)),
        lambda: DahlFriction(coulomb=(-0.1,)),
        lambda: karnopp(-0.01),
        lambda: karnopp(0.01, math.inf),
    ],
)
def test_bad_parameters_are_refused(make) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(ConfigError):
        make()


def test_a_plant_that_cannot_run_the_update_refuses_the_term() -> None:
    plant = RigidBodyPlant(ROD, LuGreFriction(), integrator="solve_ivp")
    ctrl = DisturbanceCompensated(NoTorque(ROD), NoObserver(1))
    with pytest.raises(ConfigError, match="integrator='rk4'"):
        simulate(plant, ctrl, Step.create([0.0], [0.0], [1e9]), SimulationSettings(duration=0.01))  # type: ignore[arg-type]


def test_the_continuous_mode_refuses_a_stateful_term_instead_of_freezing_it() -> None:
    """The continuous mode evaluates τ_d from Python without disturbance states."""
    plant = RigidBodyPlant(ROD, LuGreFriction())
    ctrl = DisturbanceCompensated(NoTorque(ROD), NoObserver(1))
    settings = SimulationSettings(duration=0.01)
    with pytest.raises(ConfigError, match="internal states"):
        simulate(plant, ctrl, Step.create([0.0], [0.0], [1e9]), settings, mode="continuous")  # type: ignore[arg-type]


# --- the plant step RK4 can carry (LuGreFriction.check_plant) ---------------------------------


def _open_loop(lugre: LuGreFriction, u: float, step: float, unstable: str = "refuse"):  # type: ignore[no-untyped-def]
    """The one-joint rig's open loop with only `lugre` and u acting (`unstable` as simulate's)."""
    terms = (
        lugre,
        DAHL.neutral(ROD),  # type: ignore[misc]
        KarnoppFriction((0.0,), (0.0,), (0.0,), (1.0,), stick_window=0.0),
        ConstantTorque((u,)),
    )
    plant = RigidBodyPlant(ROD, DisturbanceSum(terms), step=step)
    ctrl = DisturbanceCompensated(NoTorque(ROD), NoObserver(1))
    settings = SimulationSettings(duration=1.0, control_period=1e-3)
    ref = Step.create([0.0], [0.0], [1e9])
    return simulate(plant, ctrl, ref, settings, unstable=unstable)  # type: ignore[arg-type]


def test_a_plant_step_rk4_cannot_carry_is_refused_and_would_be_wrong() -> None:
    """σ₁ = 2000 on the rod (M⁻¹ = 3): h (σ₁ + σ₂) M⁻¹ = 3.0 > 2.785 at 0.5 ms, 1.5 at
    0.25 ms. Under u = 0.5 N·m < F_s the joint must rest in presliding (stiff solver:
    q = 6.09e-6 rad at 1 s); past the bound it slips instead, while below it it agrees."""
    lugre = LuGreFriction(bristle_damping=(2000.0,))
    with pytest.raises(UnstableSampledLoop, match=r"h ρ\(D M⁻¹\) = 3,.*plant_step ≤ 0.00046 s"):
        _open_loop(lugre, 0.5, 5e-4)
    rhs = lugre_ode(0.5, S0, 2000.0, 0.4, 1.0, 1.5, 1e-3)
    exact = solve_ivp(rhs, (0.0, 1.0), [0.0, 0.0, 0.0], method="Radau", rtol=1e-10, atol=1e-13)
    q_exact = exact.y[0, -1]
    wrong = _open_loop(lugre, 0.5, 5e-4, unstable="run")
    assert "plant_step" in wrong.metadata["sampled_check"]
    assert abs(wrong.q[-1, 0] - q_exact) > 10 * abs(q_exact)  # a spurious slip
    right = _open_loop(lugre, 0.5, 2.5e-4)
    assert right.q[-1, 0] == pytest.approx(q_exact, rel=2e-3)


def test_the_check_uses_the_lightest_mode_of_a_coupled_arm() -> None:
    """On the Panda at its compare posture λ_max(M⁻¹(q0)) ≈ 154 (the wrist): σ₁ = 100 at
    0.25 ms breaks the damping bound (h (σ₁ + σ₂) λ_max ≈ 3.9), σ₁ = 15 does not (0.58)."""
    from ndob.models import load

    panda = load("panda")
    q0 = np.array([0.0, -0.5, 0.0, -2.0, 0.0, 1.6, 0.8])
    light = float(np.linalg.eigvalsh(np.linalg.inv(panda.mass_matrix(q0)))[-1])
    assert 2.5e-4 * 15.1 * light < 2.785 < 2.5e-4 * 100.1 * light
    heavy = LuGreFriction(bristle_stiffness=(1e4,), bristle_damping=(100.0,), viscous=(0.1,))
    with pytest.raises(UnstableSampledLoop, match="presliding damping"):
        heavy.check_plant(panda, 2.5e-4, q0)
    LuGreFriction(bristle_stiffness=(1e4,), bristle_damping=(15.0,), viscous=(0.1,)).check_plant(
        panda, 2.5e-4, q0
    )


def test_lugre_matching_a_stribeck_term_has_its_curve_at_steady_state() -> None:
    """`LuGreFriction.matching(curve, σ₀, σ₁)` slides with the friction of `curve`'s eq. (18)
    (the paper's SCARA defaults) once z has settled, against eq. (18) written here."""
    from ndob.models import Scara

    curve = StribeckFriction()
    lugre = LuGreFriction.matching(curve, bristle_stiffness=1e4, bristle_damping=20.0)
    v = np.array([0.05, -0.3, 1.0, -2.0])
    settled = lugre.advance(np.zeros(4), v, 10.0)
    expected = stribeck_curve(
        v, np.array(curve.coulomb), np.array(curve.static), np.array(curve.viscous),
        np.array(curve.stribeck_velocity),
    )  # fmt: skip
    np.testing.assert_allclose(lugre.friction_torque(v, settled), expected, rtol=1e-12)
    np.testing.assert_allclose(-curve.torque(0.0, np.zeros(4), v, Scara()), expected, rtol=1e-12)
