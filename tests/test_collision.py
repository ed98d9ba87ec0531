"""Collision events as a disturbance (`ndob.disturbances.collision`), their detection on an
observer's τ̂_d (`ndob.analysis.collision`), and the detection columns of `ndob compare`.

Closed forms: a first-order lag τ̂ = (1 − e^{−ω(t − t_c)}) v crosses a norm threshold θ at
t_c − ln(1 − θ/‖v‖_W)/ω and a joint threshold θ_j at t_c − ln(1 − θ_j/|v_j|)/ω; the
momentum observer (K_O = ω I, forward Euler at T) answers a collision of joint torque Δτ
with r_{c+j} = (1 − (1 − ωT)^j) Δτ, so its first detection is j* periods after the onset,
ln(1 − θ/‖Δτ‖)/ln(1 − ωT) < j* ≤ −ln(1 − θ/‖Δτ‖)/(ωT) + 1.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from ndob import simulate
from ndob.analysis.collision import Detector, collision_onsets, schedule_onsets, score
from ndob.controllers import ComputedTorque, DisturbanceCompensated
from ndob.disturbances import EndEffectorWrench, StepTorque
from ndob.disturbances.collision import Collision
from ndob.errors import ConfigError
from ndob.models import load
from ndob.observers import MomentumObserver
from ndob.references import Sinusoid
from ndob.simulation import RigidBodyPlant, SensorNoise, SimulationSettings

# --------------------------------------------------------------------------- the disturbance


def test_collision_is_the_wrench_of_its_events_mapped_by_the_frame_jacobian() -> None:
    """τ_d = J_frame(q)ᵀ w_k during event k (onset included, end excluded), 0 elsewhere; the
    onsets and ends are breakpoints; adjacent events share their boundary."""
    model = load("planar2r")
    w1, w2 = (3.0, -2.0, 0.0), (0.0, 1.0, 0.0, 0.0, 0.0, 0.5)
    term = Collision((0.25, 0.5, 0.75), (0.125, 0.25, 0.125), (w1, w2, w1))
    q, dq = np.array([0.3, -0.7]), np.zeros(2)
    jac = model.jacobian(q)
    full1 = np.array([*w1, 0.0, 0.0, 0.0])
    for t, w in (
        (0.0, None),
        (0.2499, None),
        (0.25, full1),
        (0.3, full1),
        (0.375, None),
        (0.5, np.array(w2)),
        (0.7499, np.array(w2)),
        (0.75, full1),
        (0.875, None),
        (3.0, None),
    ):
        want = np.zeros(2) if w is None else jac.T @ w
        np.testing.assert_allclose(term.torque(t, q, dq, model), want, atol=1e-14, err_msg=t)
    assert term.breakpoints(10.0) == (0.25, 0.375, 0.5, 0.75, 0.875)
    assert term.breakpoints(0.6) == (0.25, 0.375, 0.5)
    assert collision_onsets(term + StepTorque(0.1, 0.0, 1.0)) == (0.25, 0.5, 0.75)
    # One duration and one wrench for every event; no events adds nothing.
    same = Collision((0.1, 0.4), (0.02,), (w1,))
    assert same.durations == (0.02, 0.02)
    assert same.wrenches == ((3.0, -2.0, 0.0, 0.0, 0.0, 0.0),) * 2
    empty = Collision((), (), ())
    assert np.array_equal(empty.torque(0.5, q, dq, model), np.zeros(2))
    assert empty.breakpoints(1.0) == ()


@pytest.mark.parametrize(
    "args, message",
    [
        (((0.2, 0.1), (0.01,), ((1.0, 0.0, 0.0),)), "times must be ≥ 0 and increase"),
        (((-0.1,), (0.01,), ((1.0, 0.0, 0.0),)), "times must be ≥ 0 and increase"),
        (((0.1,), (0.0,), ((1.0, 0.0, 0.0),)), "durations must be > 0"),
        (((0.1, 0.2), (0.2,), ((1.0, 0.0, 0.0),)), "events overlap: event 0"),
        (((0.1, 0.2, 0.3), (0.01, 0.01), ((1.0, 0.0, 0.0),)), "durations: give one per event"),
        (((0.1,), (0.01,), ((1.0, 0.0),)), "3 \\(force\\) or 6"),
        (((0.1,), (0.01,), ("abc",)), "collision wrench"),
        (("0.1", (0.01,), ((1.0, 0.0, 0.0),)), "collision times must be a list"),
    ],
)
def test_collision_refuses_bad_events(args, message) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(ConfigError, match=message):
        Collision(*args)


def test_collision_refuses_a_missing_frame_name() -> None:
    with pytest.raises(ConfigError, match="collision frame must be a frame name"):
        Collision((0.1,), (0.01,), ((1.0, 0.0, 0.0),), frame="")


def test_schedule_onsets_are_where_the_wrench_turns_on() -> None:
    payload = EndEffectorWrench.payload((10.0, 5.0), (7.0,))
    assert schedule_onsets(payload.times, payload.wrenches) == ()  # on from t = 0
    times = (0.0, 1.5, 1.52, 2.0, 2.5, 3.0)
    wrenches = ((0, 0, 0), (30, 0, 0), (0, 0, 0), (0, 5, 0), (0, 6, 0), (0, 0, 0))
    assert schedule_onsets(times, wrenches) == (1.5, 2.0)


# --------------------------------------------------------------------------- detection


def _lag(t: np.ndarray, onset: float, omega: float) -> np.ndarray:
    return np.where(t >= onset, 1.0 - np.exp(-omega * (t - onset)), 0.0)


def test_detection_time_of_a_first_order_lag_norm_and_joint() -> None:
    """The first sample past the closed-form crossing time, for the weighted norm and for
    per-joint thresholds (the earliest joint), and the delay that `score` reports."""
    dt = 1e-4
    t = dt * np.arange(10001)
    onset, omega = 0.3, 30.0
    v = np.array([2.0, -4.0, 1.0])
    tau_hat = _lag(t, onset, omega)[:, None] * v
    weights = np.array([1.0, 0.5, 2.0])
    cases = [
        (Detector(2.0, "norm", tuple(weights)), -math.log(1 - 2.0 / np.linalg.norm(weights * v))),
        (Detector(3.0, "norm"), -math.log(1 - 3.0 / np.linalg.norm(v))),
        (
            Detector((1.5, 1.5, 0.5)),
            min(-math.log(1 - th / abs(x)) for th, x in zip((1.5, 1.5, 0.5), v, strict=True)),
        ),
        (Detector(1.5), -math.log(1 - 1.5 / 4.0)),
    ]
    for detector, scaled in cases:
        crossing = onset + scaled / omega
        found = detector.detect(t, tau_hat)
        assert len(found) == 1, detector
        (t_det,) = found.times
        assert crossing - 1e-12 < t_det <= crossing + dt + 1e-12, detector
        assert found.alarm[found.indices[0] :].all() and not found.alarm[: found.indices[0]].any()
        s = score(found.times, [onset], 0.1, float(t[-1]))
        assert s.delays == (pytest.approx(t_det - onset, abs=1e-15),)
        assert s.missed == 0 and s.false_alarms == 0
        assert s.detection_delay == pytest.approx(scaled / omega, abs=dt + 1e-12)
    # A threshold above the final value is never crossed: the collision is missed.
    never = Detector(1.01 * np.linalg.norm(v), "norm").detect(t, tau_hat)
    assert len(never) == 0
    s = score(never.times, [onset], 0.1, float(t[-1]))
    assert s.missed == 1 and math.isnan(s.detection_delay)


def test_false_alarms_hold_off_and_misses_on_a_planted_signal() -> None:
    """Bounded noise (0.4 θ, never crossing), spikes of 2θ at known times, a collision pulse
    at 60 s and a collision at 90 s that shows nothing: the false alarms are the spikes
    outside the windows, the hold-off merges the spikes closer than it, and the rate is per
    minute of the time outside the windows."""
    dt, duration = 1e-3, 120.0
    t = dt * np.arange(int(round(duration / dt)) + 1)
    rng = np.random.default_rng(7)
    theta, omega, width = 1.0, 50.0, 0.02
    signal = rng.uniform(-0.4 * theta, 0.4 * theta, size=(t.size, 2))
    index = {s: int(round(s / dt)) for s in (5.0, 20.0, 20.03, 47.0, 60.15, 80.0, 80.01, 100.0)}
    for k in index.values():
        signal[k, 1] = 2.0 * theta
    # The collision at 60 s: first-order rise on joint 0 for 20 ms, then decay.
    s_since = t - 60.0
    height = 3.0
    rise = height * (1.0 - np.exp(-omega * np.clip(s_since, 0.0, width)))
    pulse = np.where(s_since >= 0, rise * np.exp(-omega * np.clip(s_since - width, 0, None)), 0)
    signal[:, 0] += pulse
    onsets, window = (60.0, 90.0), 0.2
    observed = duration - 2 * window
    # The collision's crossing lies between those of the lag with the noise bound ∓ 0.4θ.
    early = -math.log(1 - 0.6 * theta / height) / omega
    late = -math.log(1 - 1.4 * theta / height) / omega
    for hold_off, false_alarms in ((0.0, 7), (0.05, 5), (0.025, 6)):
        found = Detector(theta, hold_off=hold_off).detect(t, signal)
        s = score(found.times, onsets, window, duration)
        assert s.false_alarms == false_alarms, hold_off
        assert s.false_alarms_per_minute == pytest.approx(60.0 * false_alarms / observed)
        assert s.observed_seconds == pytest.approx(observed)
        assert s.missed == 1 and math.isnan(s.delays[1])
        assert early - 1e-9 <= s.delays[0] <= late + dt, hold_off
    # The alarm latches for the hold-off after a one-sample spike.
    found = Detector(theta, hold_off=0.05).detect(t, signal)
    k = index[5.0]
    assert found.alarm[k : k + 49].all() and not found.alarm[k + 51 : k + 200].any()
    assert not found.alarm[: index[5.0]].any()
    # Detections before `start` are left out; so is a collision before it.
    late_start = score(found.times, onsets, window, duration, start=70.0)
    assert late_start.onsets == (90.0,) and late_start.false_alarms == 2  # 80.0 and 100.0
    assert late_start.observed_seconds == pytest.approx(duration - 70.0 - window)


def test_detector_refuses_bad_settings() -> None:
    for kwargs, message in (
        ({"threshold": 0.0}, "threshold must be > 0"),
        ({"threshold": (1.0, 2.0), "statistic": "norm"}, "norm detection threshold is one"),
        ({"threshold": 1.0, "statistic": "max"}, "statistic must be one of joint, norm"),
        ({"threshold": 1.0, "weights": 2.0}, "weights apply to the norm statistic only"),
        ({"threshold": 1.0, "statistic": "norm", "weights": (0.0, 0.0)}, "not all 0"),
        ({"threshold": 1.0, "hold_off": -1.0}, "hold_off must be ≥ 0"),
    ):
        with pytest.raises(ConfigError, match=message):
            Detector(**kwargs)
    with pytest.raises(ConfigError, match="3 entries but τ̂ has 2 joints"):
        Detector((1.0, 1.0, 1.0)).detect(np.arange(3.0), np.zeros((3, 2)))
    with pytest.raises(ConfigError, match="window must be a number > 0"):
        score([], [1.0], 0.0, 2.0)


# --------------------------------------------------------------------------- on the Panda

PANDA_Q0 = np.array([0.0, -0.5, 0.0, -2.0, 0.0, 1.6, 0.8])
OMEGA, PERIOD = 50.0, 1e-3


def _panda_run(term, duration: float, noise: SensorNoise):  # type: ignore[no-untyped-def]
    """The Panda under computed torque with the momentum observer at ω = 50 rad/s; every run
    here shares one compiled structure (a collision term, a kept noise stage)."""
    panda = load("panda")
    observer = MomentumObserver.from_bandwidth(panda, OMEGA)
    law = ComputedTorque.create(panda, 100.0, 20.0)
    ref = Sinusoid.create(np.full(7, 0.05), np.full(7, 0.5), offset=PANDA_Q0)
    plant = RigidBodyPlant(panda, term, step=PERIOD / 4)
    settings = SimulationSettings(duration=duration, control_period=PERIOD, noise=noise)
    result = simulate(plant, DisturbanceCompensated(law, observer), ref, settings)
    assert result.metadata["path"] == "compiled"
    return panda, result


def test_momentum_observer_detects_a_20ms_tool_collision_within_its_bandwidth_bound() -> None:
    """A 20 N + 20 N push at the tool for 20 ms at 0.3 s, noise-free. With ω = 50 rad/s, T =
    1 ms, the sampled residual after j periods is (1 − (1 − ωT)^j) Δτ + e, |e| ≤ ε (the
    collision-free floor of the forward-Euler momentum, checked below the onset to be under
    ε = 0.02 N·m), Δτ = J(q)ᵀF between Δ_min and Δ_max along the event. So the first
    detection is j* periods after the onset with

        ln(1 − (θ − ε)/Δ_max) / ln(1 − ωT) < j*,   j* T ≤ −ln(1 − (θ + ε)/Δ_min)/ω + T,

    for the norm (Δ = ‖Δτ‖) and for per-joint thresholds (Δ = |Δτ_j|, the earliest joint).
    Both bounds are below the 20 ms the collision lasts."""
    onset, width, force = 0.3, 0.02, np.array([20.0, 0.0, -20.0])
    panda, result = _panda_run(
        Collision((onset,), (width,), (tuple(force),)),
        0.5,
        SensorNoise(seed=3, keep_stage=True),
    )
    t = result.t
    k0 = int(np.searchsorted(t, onset - 1e-12))
    event = (t >= onset) & (t < onset + width)
    jt = np.array([panda.jacobian(q)[:3].T @ force for q in result.q[event]])  # (samples, n)
    # The loop records τ_d = J(q)ᵀF during the event (the plant's disturbance).
    np.testing.assert_allclose(result.tau_d[event], jt, atol=1e-9)
    eps = 0.02
    assert np.linalg.norm(result.tau_hat[:k0], axis=1).max() < eps
    a = OMEGA * PERIOD

    def bounds(theta: float, low: float, high: float) -> tuple[float, float]:
        lower = PERIOD * math.log(1 - (theta - eps) / high) / math.log(1 - a)
        upper = -math.log(1 - (theta + eps) / low) / OMEGA + PERIOD
        return lower, upper

    norms = np.linalg.norm(jt, axis=1)
    theta = 5.0
    found = Detector(theta, "norm").detect_result(result)
    s = score(found.times, [onset], 0.1, float(t[-1]))
    lower, upper = bounds(theta, norms.min(), norms.max())
    assert upper < width
    assert s.missed == 0 and s.false_alarms == 0
    assert lower < s.delays[0] <= upper + 1e-12, (lower, s.delays[0], upper)
    # Per joint, θ_j = 5 N·m: the earliest joint's bounds.
    per = [
        bounds(theta, np.abs(jt[:, j]).min(), np.abs(jt[:, j]).max())
        for j in range(7)
        if np.abs(jt[:, j]).min() > theta + eps
    ]
    found = Detector(theta).detect_result(result)
    s = score(found.times, [onset], 0.1, float(t[-1]))
    lower, upper = min(p[0] for p in per), min(p[1] for p in per)
    assert s.missed == 0 and s.false_alarms == 0
    assert lower < s.delays[0] <= upper + 1e-12, (lower, s.delays[0], upper)


def test_collision_at_a_link_frame_runs_compiled_with_that_frames_jacobian() -> None:
    force = np.array([0.0, 15.0, 0.0])
    term = Collision((0.1,), (0.03,), (tuple(force),), frame="panda_link4")
    panda, result = _panda_run(term, 0.2, SensorNoise(seed=3, keep_stage=True))
    event = (result.t >= 0.1) & (result.t < 0.13)
    want = [panda.frame_jacobian(q, 1, ("panda_link4",))[:3].T @ force for q in result.q[event]]
    np.testing.assert_allclose(result.tau_d[event], want, atol=1e-9)
    assert np.array_equal(result.tau_d[~event], np.zeros_like(result.tau_d[~event]))
    # The observer sees it: j periods after the onset, r ≈ (1 − (1 − ωT)^j) J_linkᵀF.
    j = int(np.count_nonzero(event)) - 1
    lag = 1.0 - (1.0 - OMEGA * PERIOD) ** j
    last = np.flatnonzero(event)[-1]
    miss = np.linalg.norm(result.tau_hat[last] - lag * want[-1])
    assert miss < 0.02 + 0.01 * np.linalg.norm(want[-1]), miss


def test_false_alarms_on_a_collision_free_noisy_run_are_the_up_crossings() -> None:
    """No collision (the neutral term), sensor noise: every detection is a false alarm, and
    without a hold-off they are the up-crossings of the statistic (counted here by a
    difference of the exceedance), per minute of the run after the start; a longer hold-off
    never finds more; a threshold above the largest value finds none."""
    duration, start = 1.0, 0.1
    _, result = _panda_run(
        Collision((), (), ()), duration, SensorNoise(1e-5, 2e-3, seed=5, keep_stage=True)
    )
    t = result.t
    norm = np.linalg.norm(result.tau_hat, axis=1)
    after = t >= start
    theta = float(np.quantile(norm[after], 0.95))  # inside the noise: a few dozen crossings
    exceed = norm > theta
    up = np.flatnonzero(exceed & ~np.r_[False, exceed[:-1]])
    expected = int(np.count_nonzero(t[up] >= start))
    assert expected > 5
    counts = []
    for hold_off in (0.0, 0.005, 0.05, 10.0):
        found = Detector(theta, "norm", hold_off=hold_off).detect_result(result)
        s = score(found.times, [], 0.1, float(t[-1]), start=start)
        assert s.missed == 0 and math.isnan(s.detection_delay)
        assert s.false_alarms_per_minute == pytest.approx(
            60.0 * s.false_alarms / (float(t[-1]) - start)
        )
        counts.append(s.false_alarms)
    assert counts[0] == expected
    assert counts == sorted(counts, reverse=True) and counts[-1] <= 1
    quiet = Detector(1.01 * norm.max(), "norm").detect_result(result)
    assert len(quiet) == 0


# --------------------------------------------------------------------------- compare

SCENARIO = """
[scenario]
name = "cmp_collision"
[simulation]
duration = 1.0
control_period = 1e-3
plant_step = 5e-4
[noise]
position_std = 1e-5
velocity_std = 1e-3
seed = 2
[plant]
model = "planar2r"
[controller]
model = "planar2r"
law = "computed_torque"
kp = 100.0
kv = 20.0
[reference]
kind = "sinusoid"
amplitude = [0.3, 0.2]
frequency = [0.5, 0.7]
[cases.dob]
observer = "momentum"
[compare]
observers = ["none", "momentum"]
bandwidth = 40.0
noise_levels = [0.0, 1.0]
seeds = 2
settle = 0.2
chunk_size = 4
detection_threshold = 1.0
detection_statistic = "norm"
detection_hold_off = 0.05
detection_window = 0.1
[compare.cases.quiet]
terms = []
[compare.cases.bump]
terms = [{ kind = "collision", times = [0.4, 0.7], durations = 0.03, wrenches = [[15.0, 15.0, 0.0]] }]
[compare.cases.declared]
collision_times = [0.5]
terms = [{ kind = "step", time = 0.5, before = 0.0, after = [3.0, 2.0] }]
"""


@pytest.fixture(scope="module")
def compared(tmp_path_factory):  # type: ignore[no-untyped-def]
    from ndob.compare.run import run_compare

    folder = tmp_path_factory.mktemp("cmp_collision")
    path = folder / "cmp.toml"
    path.write_text(SCENARIO)
    table = run_compare(path, folder / "out", workers=1, quiet=True)
    return path, folder / "out", table


def test_compare_rows_get_finite_detection_columns(compared) -> None:  # type: ignore[no-untyped-def]
    from ndob.compare.design import parse_design
    from ndob.scenario import load_scenario

    path, _out, table = compared
    design = parse_design(load_scenario(path))
    assert design.case("bump").collisions == (0.4, 0.7)
    assert design.case("declared").collisions == (0.5,)
    assert design.case("quiet").collisions == ()
    assert (table["path"] == "compiled").all() and table["error"].isna().all()
    for column in ("detection_delay", "false_alarms_per_minute", "missed_detections"):
        assert column in table.columns
    mom = table[table["observer"] == "momentum"]
    hits = mom[mom["disturbance"] != "quiet"]
    assert np.isfinite(hits["detection_delay"]).all()
    assert (hits["missed_detections"] == 0).all()
    assert np.isfinite(mom["false_alarms_per_minute"]).all()
    # No observer: τ̂ = 0, nothing is detected, nothing is a false alarm.
    none = table[table["observer"] == "none"]
    assert (none["false_alarms_per_minute"] == 0).all()
    want = none["disturbance"].map({"quiet": 0, "bump": 2, "declared": 1})
    assert (none["missed_detections"] == want).all()
    assert none["detection_delay"].isna().all()
    # Noise-free: the first-order bound −ln(1 − θ/‖Δτ‖)/ω + T, with ‖Δτ‖ ≥ the smaller of the
    # step's norm ‖(3, 2)‖ and the bump's at the arm's poses (checked loosely: a 2-link arm
    # under ‖F‖ = 21 N gives ‖Δτ‖ > 2θ, so the delay is below ln 2/ω + T).
    quiet_noise = mom[(mom["noise"] == 0) & (mom["disturbance"] != "quiet")]
    assert (quiet_noise["detection_delay"] <= math.log(2) / 40.0 + 1e-3).all()
    assert (quiet_noise["detection_delay"] > 0).all()


def test_compare_report_has_the_collision_detection_section(compared) -> None:  # type: ignore[no-untyped-def]
    import pandas as pd

    from ndob.cli import main

    path, out, _table = compared
    assert main(["compare", str(path), "--out", str(out), "--quiet", "--no-timing"]) == 0
    report = (out / "compare.md").read_text()
    assert "## Collision detection" in report
    assert "‖τ̂_d‖_W > θ = 1.0" in report
    assert "| `momentum+computed_torque` | bump | 0 | 2 |" in report
    summary = pd.read_parquet(out / "summary.parquet")
    assert "detection_delay_mean" in summary.columns


def test_compare_resumes_a_store_written_before_the_detection_columns(compared, tmp_path) -> None:  # type: ignore[no-untyped-def]
    """Part files without the new columns (as an older ndob wrote them) are filled with NaN
    and the comparison resumes without recomputing."""
    import shutil

    import pyarrow.parquet as pq

    from ndob.compare.run import run_compare

    path, out, table = compared
    old = tmp_path / "old"
    shutil.copytree(out, old)
    for part in sorted((old / "table").glob("part-*.parquet")):
        t = pq.read_table(part)
        pq.write_table(t.drop_columns(["detection_delay", "missed_detections"]), part)
    again = run_compare(path, old, workers=1, quiet=True)
    assert len(again) == len(table)
    assert again["detection_delay"].isna().all() and again["missed_detections"].isna().all()
    np.testing.assert_array_equal(
        again["false_alarms_per_minute"].to_numpy(), table["false_alarms_per_minute"].to_numpy()
    )
    meta = json.loads((old / "sweep.json").read_text())
    assert meta["runs"][-1]["computed_samples"] == 0
    assert "detection_delay" in meta["columns"]


@pytest.mark.parametrize(
    "old, new, message",
    [
        ("detection_threshold = 1.0\n", "", "'detection_statistic' needs 'detection_threshold'"),
        ("detection_threshold = 1.0", "detection_threshold = -1.0", "must be finite and > 0"),
        ('detection_statistic = "norm"', 'detection_statistic = "max"', "is not one of joint"),
        (
            'detection_statistic = "norm"',
            'detection_statistic = "norm"\ndetection_weights = [0.0, 0.0]',
            "not all 0",
        ),
        ("detection_window = 0.1", "detection_window = 0.0", "'detection_window' must be"),
        ("collision_times = [0.5]", "collision_times = [0.5, 0.4]", "must increase"),
    ],
)
def test_compare_detection_keys_are_checked(old, new, message, tmp_path) -> None:  # type: ignore[no-untyped-def]
    from ndob.compare.design import parse_design
    from ndob.scenario import load_scenario

    assert old in SCENARIO
    path = tmp_path / "bad.toml"
    path.write_text(SCENARIO.replace(old, new))
    with pytest.raises(ConfigError, match=message):
        parse_design(load_scenario(path))


def test_compare_refuses_per_joint_thresholds_of_the_wrong_length(tmp_path) -> None:  # type: ignore[no-untyped-def]
    from ndob.compare.run import run_compare

    path = tmp_path / "bad.toml"
    text = SCENARIO.replace("detection_threshold = 1.0", "detection_threshold = [1.0, 1.0, 1.0]")
    path.write_text(text.replace('detection_statistic = "norm"', 'detection_statistic = "joint"'))
    with pytest.raises(ConfigError, match="has 3 entries but the robot has 2 joints"):
        run_compare(path, tmp_path / "out", workers=1, quiet=True)
