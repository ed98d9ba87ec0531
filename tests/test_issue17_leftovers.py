"""Issue 17's last items: the O(n) momentum terms in the observers' path, velocity estimators
on uneven Δt, no default time base or tuning period; and the two components issue 18 needs
in every path (the `fourier` reference, sigmoid friction).

Each expected value is computed here from its own formula (a closed form, a finite
difference, a loop written out in the test), never read from the code under test.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from ndob.contracts import CTDQ, GRAV, MOM, SAMPLE_ROWS, fill_model_rows
from ndob.disturbances import SigmoidFriction
from ndob.errors import ConfigError, ShapeError
from ndob.logs import RobotLog
from ndob.logs.replay import replay
from ndob.models import load
from ndob.observers import KalmanDisturbanceObserver, MomentumObserver
from ndob.references import Fourier
from ndob.registry import BuildContext, with_plugins
from ndob.scenario.load import fill
from ndob.scenario.schema import kind_spec
from ndob.sensing import VelocityEstimator

# ---- M q̇, Cᵀ q̇ and G: every model family, against its own M, C and G ----


@pytest.mark.parametrize("name", ["scara", "planar2r", "panda", "ur5"])
def test_momentum_rows_equal_m_dq_c_transposed_dq_and_g(name):
    model = load(name)
    rng = np.random.default_rng(5)
    n = model.n_joints
    for _ in range(5):
        q, dq = rng.uniform(-2.0, 2.0, n), rng.uniform(-1.5, 1.5, n)
        s, mats = np.zeros((SAMPLE_ROWS, n)), np.zeros((2, n, n))
        s[0], s[1] = q, dq
        fill_model_rows(model, frozenset({"momentum"}), s, mats)
        mass, coriolis = model.mass_matrix(q), model.coriolis_matrix(q, dq)
        scale = max(1.0, float(np.abs(mass).max()) * float(np.abs(dq).max()))
        np.testing.assert_allclose(s[MOM], mass @ dq, rtol=0, atol=1e-12 * scale)
        np.testing.assert_allclose(s[CTDQ], coriolis.T @ dq, rtol=0, atol=1e-12 * scale)
        np.testing.assert_array_equal(s[GRAV], model.gravity(q))
        p, c, g = model.momentum_terms(q, dq)
        np.testing.assert_array_equal(p, s[MOM])
        np.testing.assert_array_equal(c, s[CTDQ])
        np.testing.assert_array_equal(g, s[GRAV])


def test_momentum_observers_ask_for_the_momentum_rows_not_the_matrices():
    for cls in (MomentumObserver, KalmanDisturbanceObserver):
        assert cls.needs == frozenset({"momentum"})


def test_the_momentum_observer_step_matches_its_equation_written_with_matrices():
    """x_{k+1} = x_k + T (τ + Cᵀ q̇ − G + r), r = K (M q̇ − x): the update from M and C."""
    from ndob.sample import Sample

    model = load("panda")
    n, period, gain = model.n_joints, 1e-3, 25.0
    obs = MomentumObserver.from_bandwidth(model, gain)
    rng = np.random.default_rng(2)
    q, dq, tau = rng.uniform(-1, 1, n), rng.uniform(-1, 1, n), rng.normal(size=n)
    zero = np.zeros(n)
    sample = Sample(t=0.0, q=q, dq=dq, ddq=zero, q_d=zero, dq_d=zero, ddq_d=zero)
    x = obs.initial_state(sample, dt=period)
    np.testing.assert_allclose(x, model.mass_matrix(q) @ dq, rtol=0, atol=1e-12)
    x = x - 0.3  # a state away from x₀, so that r ≠ 0
    r = gain * (model.mass_matrix(q) @ dq - x)
    np.testing.assert_allclose(obs.estimate(x, sample, dt=period), r, rtol=0, atol=1e-11)
    expected = x + period * (tau + model.coriolis_matrix(q, dq).T @ dq - model.gravity(q) + r)
    stepped = obs.step(x, sample, tau, dt=period)
    np.testing.assert_allclose(stepped, expected, rtol=0, atol=1e-12)


# ---- velocity estimators on uneven Δt ----


def _uneven_times(count: int, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return np.concatenate(([0.0], np.cumsum(rng.choice([1e-3, 2e-3, 7e-4], count - 1))))


def _run_estimator(est: VelocityEstimator, times: np.ndarray, positions: np.ndarray) -> np.ndarray:
    packed = est.pack(1)
    x = np.zeros(max(packed.state, 1))
    ws = np.zeros(max(packed.workspace, 1))
    out = np.zeros(len(times))
    for k, t in enumerate(times):
        dt = times[1] - times[0] if k == 0 else times[k] - times[k - 1]
        q, dq = np.array([positions[k]]), np.zeros(1)
        est.kernels.measure(packed.floats, packed.ints, ws, k, t, dt, x, np.zeros(0), q, dq)
        out[k] = dq[0]
    return out


def test_low_pass_velocity_uses_each_instants_pole_on_uneven_dt():
    fc = 40.0
    times = _uneven_times(400)
    positions = np.sin(3.0 * times)
    got = _run_estimator(VelocityEstimator("low_pass", cutoff=fc), times, positions)
    y, expected = 0.0, np.zeros(len(times))
    for k in range(1, len(times)):
        dt = times[k] - times[k - 1]
        a = math.exp(-2.0 * math.pi * fc * dt)
        y = a * y + (1.0 - a) * (positions[k] - positions[k - 1]) / dt
        expected[k] = y
    np.testing.assert_allclose(got, expected, rtol=0, atol=1e-13)


def test_kalman_tracker_uses_each_instants_gains_on_uneven_dt():
    sigma_a, sigma_q = 50.0, 1e-4
    times = _uneven_times(300, seed=1)
    positions = 0.4 * times
    got = _run_estimator(
        VelocityEstimator("kalman", acceleration_std=sigma_a, position_std=sigma_q),
        times,
        positions,
    )
    xh, vh, expected = positions[0], 0.0, np.zeros(len(times))
    for k in range(1, len(times)):
        dt = times[k] - times[k - 1]
        lam = sigma_a * dt * dt / sigma_q  # Kalata's tracking index, his closed form
        root = math.sqrt(lam * lam + 8.0 * lam)
        alpha = -(lam * lam + 8.0 * lam - (lam + 4.0) * root) / 8.0
        beta = (lam * lam + 4.0 * lam - lam * root) / 4.0
        p = xh + dt * vh
        r = positions[k] - p
        xh, vh = p + alpha * r, vh + beta / dt * r
        expected[k] = vh
    np.testing.assert_allclose(got, expected, rtol=0, atol=1e-9)


def _log(times: np.ndarray, n: int, period: float | None, with_dq: bool = False) -> RobotLog:
    q = 0.1 * np.sin(np.outer(times, np.arange(1, n + 1)))
    return RobotLog(
        time=times,
        q=q,
        dq=np.gradient(q, times, axis=0) if with_dq else None,
        tau=np.zeros_like(q),
        joint_names=tuple(f"j{i}" for i in range(n)),
        period=period,
        source="test log",
    )


def test_replay_refuses_savitzky_golay_on_uneven_dt():
    model = load("planar2r")
    log = _log(_uneven_times(200), 2, 1e-3)
    with pytest.raises(ConfigError, match="Savitzky–Golay .* evenly spaced"):
        replay(
            log,
            model,
            ["momentum"],
            bandwidth=10.0,
            velocity=VelocityEstimator("savitzky_golay", window=7, order=2),
            path="interpreted",
        )


# ---- no default period or time base ----


def test_replay_needs_a_period_for_observers_by_kind_when_the_log_has_none():
    model = load("planar2r")
    log = _log(_uneven_times(100), 2, None, with_dq=True)
    with pytest.raises(ConfigError, match=r"no nominal period.*period=\.\.\..*median Δt"):
        replay(log, model, ["momentum"], bandwidth=10.0, path="interpreted")
    given = replay(log, model, ["momentum"], bandwidth=10.0, period=1e-3, path="interpreted")
    assert given.metadata["tuning_period"] == 1e-3
    assert given.metadata["tuning_period_source"] == "given"
    instance = MomentumObserver.from_bandwidth(model, 10.0)
    built = replay(log, model, {"m": instance}, path="interpreted")
    assert built.metadata["tuning_period"] is None
    np.testing.assert_array_equal(built.tau_hat["m"], given.tau_hat["momentum"])


def test_kalman_from_bandwidth_has_no_default_period():
    with pytest.raises(ConfigError, match="needs sample_time=T"):
        KalmanDisturbanceObserver.from_bandwidth(load("planar2r"), 10.0)


def test_the_data_set_loaders_and_mappings_need_a_time_base(tmp_path):
    from ndob.logs import bundled_ur10, load_ur10_ext_observer
    from ndob.logs.mapping import parse_mapping

    with pytest.raises(ConfigError, match="time_base must be 'stamps'.*no default"):
        load_ur10_ext_observer(bundled_ur10("no_torque"))
    raw = {
        "log": {"file": "x.csv", "format": "csv", "model": "planar2r"},
        "time": {"column": 0, "unit": "s"},
        "q": {"columns": [1, 2], "unit": "rad"},
        "tau": {"columns": [3, 4], "unit": "N*m"},
    }
    with pytest.raises(ConfigError, match="base"):
        parse_mapping(raw, "m.toml", tmp_path)
    raw["time"]["base"] = "stamps"
    assert parse_mapping(raw, "m.toml", tmp_path).time_base == "stamps"


# ---- the `fourier` reference ----


def _fourier() -> Fourier:
    a = [[0.3, -0.2, 0.1], [0.05, 0.2, -0.15]]
    b = [[-0.1, 0.25, 0.05], [0.2, -0.05, 0.1]]
    return Fourier.create(0.2, a, b, [0.4, -0.3])


def test_fourier_reference_is_its_series_and_its_derivatives():
    ref = _fourier()
    w = 2.0 * math.pi * 0.2
    a, b = np.array(ref.a), np.array(ref.b)
    harmonic = np.arange(1, 4) * w
    for t in (0.0, 0.37, 2.5, 11.0):
        s = ref.evaluate(t)
        sin, cos = np.sin(harmonic * t), np.cos(harmonic * t)
        q = np.array([0.4, -0.3]) + (a * sin - b * cos) @ (1.0 / harmonic)
        np.testing.assert_allclose(s.position, q, rtol=0, atol=1e-14)
        h = 1e-5
        fd_q = (ref.evaluate(t + h).position - ref.evaluate(t - h).position) / (2 * h)
        fd_v = (ref.evaluate(t + h).velocity - ref.evaluate(t - h).velocity) / (2 * h)
        np.testing.assert_allclose(s.velocity, fd_q, rtol=0, atol=1e-9)
        np.testing.assert_allclose(s.acceleration, fd_v, rtol=0, atol=1e-9)
    later = ref.evaluate(1.3 + ref.period)
    np.testing.assert_allclose(later.position, ref.evaluate(1.3).position, rtol=0, atol=1e-12)
    assert ref.breakpoints(100.0) == ()


def test_fourier_reference_from_a_scenario_table_and_bad_tables():
    reg = with_plugins()
    kind = reg.get_kind("reference", "fourier", "test")
    spec = kind_spec(reg, "reference", "fourier", "kind", "test")
    ctx = BuildContext(n=2, model=load("planar2r"), control_period=1e-3, where="test")
    table = {"kind": "fourier", "base_frequency": 0.2, **{k: [list(r) for r in getattr(_fourier(), k)] for k in ("a", "b")}, "offset": [0.4, -0.3]}  # fmt: skip
    built = kind.build(fill("test", table, {**spec}), ctx)
    np.testing.assert_array_equal(built.evaluate(0.8).position, _fourier().evaluate(0.8).position)
    with pytest.raises(ConfigError, match="'a' has 1 rows but the robot has 2 joints"):
        kind.build(fill("test", {**table, "a": [[0.1, 0.2, 0.3]]}, {**spec}), ctx)
    with pytest.raises(ShapeError, match="a has shape .* but b has"):
        Fourier.create(0.2, [[0.1, 0.2]], [[0.1]])
    with pytest.raises(ConfigError, match="base_frequency"):
        Fourier.create(0.0, [[0.1]], [[0.1]])
    with pytest.raises(ConfigError, match="unknown"):
        fill("test", {**table, "harmonics": 3}, {**spec})


# ---- sigmoid friction ----


def test_sigmoid_friction_is_gaz_et_al_form_and_opposes_motion():
    phi1, phi2, phi3, fv = [0.5, 1.2], [20.0, 5.0], [0.02, -0.1], [0.1, 0.0]
    term = SigmoidFriction(tuple(phi1), tuple(phi2), tuple(phi3), tuple(fv))
    for v in ([0.0, 0.0], [0.3, -0.7], [-2.0, 4.0]):
        expected = [
            phi1[j] / (1 + math.exp(-phi2[j] * (v[j] + phi3[j])))
            - phi1[j] / (1 + math.exp(-phi2[j] * phi3[j]))
            + fv[j] * v[j]
            for j in range(2)
        ]
        np.testing.assert_allclose(term.friction_torque(v), expected, rtol=0, atol=1e-15)
    np.testing.assert_array_equal(term.friction_torque([0.0, 0.0]), [0.0, 0.0])
    steep = SigmoidFriction((1.0,), (1e6,), (0.0,))
    assert np.all(np.isfinite(steep.friction_torque([-5.0, 5.0])))  # exp overflows to inf: 0
    with pytest.raises(ConfigError, match="amplitude must be a list of finite non-negative"):
        SigmoidFriction((-1.0,), (1.0,), (0.0,))
    with pytest.raises(ConfigError, match="one entry per joint"):
        SigmoidFriction((1.0, 2.0), (1.0, 2.0, 3.0), (0.0,))


# ---- replays whose sampled recursion is unstable are refused, not returned ----


def _one_joint_log(count: int = 400, period: float = 1e-3) -> tuple[object, RobotLog]:
    from ndob.models import planar_nr

    model = planar_nr(1, gravity_in_plane=False)
    t = np.arange(count) * period
    q = 0.2 * np.sin(2.0 * t)[:, None]
    dq = 0.4 * np.cos(2.0 * t)[:, None]
    log = RobotLog(t, q, np.zeros_like(q), model.joint_names, dq=dq, period=period)
    return model, log


def test_the_paper_observers_euler_update_is_refused_where_the_log_makes_it_unstable():
    from ndob.observers import PaperObserver

    model, log = _one_joint_log()
    inertia = float(model.mass_matrix(np.zeros(1))[0, 0])
    # One joint of constant inertia m: e_(k+1) = (1 − T α / m) e_k, stable iff T α / m < 2.
    unstable = PaperObserver(model, 2.5 * inertia / 1e-3, 1.0, discretization="euler")
    with pytest.raises(ConfigError, match=r"forward Euler .* grows by 10\^.*reaches 2\.5"):
        replay(log, model, {"p": unstable}, path="interpreted")
    stable = PaperObserver(model, 1.5 * inertia / 1e-3, 1.0, discretization="euler")
    assert np.all(np.isfinite(replay(log, model, {"p": stable}, path="interpreted").tau_hat["p"]))
    implicit = PaperObserver(model, 2.5 * inertia / 1e-3, 1.0, discretization="implicit")
    assert np.all(np.isfinite(replay(log, model, {"p": implicit}).tau_hat["p"]))


def test_an_estimate_that_grows_without_bound_is_refused_before_it_overflows():
    model, log = _one_joint_log(count=200)
    # K T = 3: r_(k+1) − τ_d = (1 − K T)(r_k − τ_d) doubles the error every step.
    observer = MomentumObserver.create(model, 3.0 / 1e-3)
    with pytest.raises(ConfigError, match=r"diverged on the log .* \|τ̂\| passes .* at row"):
        replay(log, model, {"m": observer}, path="interpreted")
