"""The comparison harness (`ndob compare`) and what it relies on: matched tuning across
observer kinds, neutral disturbance terms, the ramp term, the kept noise stage, the delay
metric, and the resumable run with its report."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from ndob import simulate
from ndob.compare.design import parse_design
from ndob.compare.metrics import estimation_delay
from ndob.compare.run import run_compare
from ndob.controllers import ComputedTorque, DisturbanceCompensated
from ndob.disturbances import StepTorque
from ndob.disturbances.torques import RampTorque
from ndob.errors import ConfigError
from ndob.models import Scara, load
from ndob.models.planar import uniform_rods
from ndob.references import Sinusoid
from ndob.registry import default
from ndob.scenario import load_scenario
from ndob.simulation import RigidBodyPlant, SensorNoise, SimulationSettings

OBSERVERS = [k for k in default().of_role("observer") if hasattr(k.cls, "from_bandwidth")]


def test_every_observer_kind_takes_a_bandwidth() -> None:
    """Matched tuning is one setting: every registered observer has `from_bandwidth`, an
    `error_order`, and (but for `none`) a scenario key `bandwidth`."""
    for kind in default().of_role("observer"):
        if kind.name == "none":
            continue
        if kind.cls.compiled_reason is not None:  # the general Python-callable observer
            continue
        assert hasattr(kind.cls, "from_bandwidth"), kind.name
        assert isinstance(kind.cls.error_order, int), kind.name
        assert "bandwidth" in kind.fields, kind.name


@pytest.mark.parametrize(
    "kind", [k for k in OBSERVERS if k.cls.error_order == 1], ids=lambda k: k.name
)
def test_equal_bandwidth_gives_equal_delay_for_first_order_observers(kind) -> None:  # type: ignore[no-untyped-def]
    """On one joint of constant inertia, a step disturbance is estimated to 90 % after
    ln(10)/ω for every observer whose error dynamics are first order at bandwidth ω (the
    acceptance: within 5 %)."""
    model = uniform_rods(1, 1.0, 1.0, gravity_in_plane=False)
    omega, period = 20.0, 1e-3
    observer = kind.cls.from_bandwidth(model, omega)
    plant = RigidBodyPlant(model, StepTorque(0.5, (0.0,), (0.4,)), step=period / 4)
    law = ComputedTorque.create(model, 25.0, 10.0)
    ref = Sinusoid.create([0.2], [0.5])
    settings = SimulationSettings(duration=1.5, control_period=period)
    result = simulate(plant, DisturbanceCompensated(law, observer), ref, settings)
    assert result.metadata["path"] == "compiled"
    delay = estimation_delay(result.t, result.tau_d, result.tau_hat, 0.5)
    assert delay == pytest.approx(math.log(10.0) / omega, rel=0.05), kind.name


def test_delay_metric_of_a_first_order_lag() -> None:
    """τ̂ = 1 − e^{−ω(t − t_s)} after a unit step at t_s: the 90 % time is ln(10)/ω, to the
    sample (the metric reports the first sample at or past 90 %)."""
    t = np.arange(0.0, 2.0, 1e-4)
    step = 0.5
    tau_d = np.where(t >= step, 2.0, 0.0)[:, None]
    lag = np.where(t >= step, 2.0 * (1.0 - np.exp(-8.0 * (t - step))), 0.0)[:, None]
    assert estimation_delay(t, tau_d, lag, step) == pytest.approx(math.log(10) / 8.0, abs=1e-4)
    assert math.isnan(estimation_delay(t, tau_d, 0.5 * lag, step))  # never reaches 90 %
    assert math.isnan(estimation_delay(t, tau_d, lag, None))


def test_neutral_terms_add_nothing() -> None:
    model = Scara()
    rng = np.random.default_rng(1)
    for kind in default().of_role("disturbance"):
        if kind.neutral is None:
            continue
        term = kind.neutral(model)
        states = term.pack(4).state  # a stateful term adds nothing whatever its state
        for _ in range(5):
            q, dq = rng.uniform(-1, 1, 4), rng.uniform(-2, 2, 4)
            t = float(rng.uniform(0, 10))
            z = rng.uniform(-1e-3, 1e-3, states) if states else None
            assert np.array_equal(term.torque(t, q, dq, model, z), np.zeros(4)), kind.name


def test_ramp_torque_closed_form() -> None:
    model = Scara()
    ramp = RampTorque(1.0, 3.0, (2.0, -1.0, 0.5, 0.0))
    q = np.zeros(4)
    for t, want in ((0.5, 0.0), (1.0, 0.0), (2.5, 1.5), (3.0, 2.0), (9.0, 2.0)):
        np.testing.assert_allclose(
            ramp.torque(t, q, q, model), want * np.array([2.0, -1.0, 0.5, 0.0]), atol=1e-15
        )
    with pytest.raises(ConfigError, match="must not be before start"):
        RampTorque(2.0, 1.0, (1.0,))


def test_kept_noise_stage_with_zero_deviations_changes_nothing() -> None:
    from loop_cases import case

    plant, ctrl, ref, settings = case("scara-paper-corrected")
    import dataclasses

    kept = dataclasses.replace(settings, noise=SensorNoise(seed=3, keep_stage=True))
    a, b = simulate(plant, ctrl, ref, settings), simulate(plant, ctrl, ref, kept)
    for name in ("q", "dq", "tau", "tau_hat"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name


SCENARIO = """
[scenario]
name = "cmp"
[simulation]
duration = 1.2
control_period = 1e-3
plant_step = 5e-4
[noise]
position_std = 1e-5
velocity_std = 1e-3
seed = 4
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
observers = ["none", "paper", "momentum"]
bandwidth = 25.0
noise_levels = [0.0, 1.0]
seeds = 2
tradeoff_bandwidths = [10.0, 40.0]
settle = 0.3
chunk_size = 3
[compare.cases.quiet]
terms = []
[compare.cases.step]
terms = [{ kind = "step", time = 0.6, before = 0.0, after = [2.0, 1.0] }]
[compare.cases.mismatch]
mass_scale = 1.3
terms = [{ kind = "ramp", start = 0.2, stop = 0.8, slope = [1.0, 0.5] }]
"""


@pytest.fixture(scope="module")
def compared(tmp_path_factory):  # type: ignore[no-untyped-def]
    folder = tmp_path_factory.mktemp("cmp")
    path = folder / "cmp.toml"
    path.write_text(SCENARIO)
    table = run_compare(path, folder / "out", workers=1, quiet=True)
    return path, folder / "out", table


def test_compare_runs_every_method_on_every_sample(compared) -> None:  # type: ignore[no-untyped-def]
    path, _out, table = compared
    design = parse_design(load_scenario(path))
    samples = design.samples()
    # 3 cases × 2 noise levels × 2 seeds, plus 2 bandwidths × (delay case, noise case).
    assert len(samples) == 3 * 2 * 2 + 2 * 2
    assert len(table) == len(samples) * 3
    assert set(table["case"]) == {
        "none+computed_torque",
        "paper+computed_torque",
        "momentum+computed_torque",
    }
    assert (table["path"] == "compiled").all()
    assert not table["diverged"].any() and table["error"].isna().all()
    # Paired: with no observer the estimate is 0, so its estimation error is τ_d alone and
    # the quiet case's is 0; the observers see the same draws (same seed column per sample).
    quiet = table[(table["disturbance"] == "quiet") & (table["observer"] == "none")]
    assert (quiet["estimation_rmse"] == 0.0).all()
    per_sample = table.groupby("sample")["seed"].nunique()
    assert (per_sample == 1).all()
    # The observers estimate the step: delay near ln(10)/ω for the first-order momentum
    # observer on the step case without noise (2 joints, coupled: within 25 %).
    step = table[(table["disturbance"] == "step") & (table["noise"] == 0) & ~table["tradeoff"]]
    mom = step[step["observer"] == "momentum"]["estimation_delay"]
    assert mom.mean() == pytest.approx(math.log(10) / 25.0, rel=0.25)
    # Noise makes the estimate spread on the quiet case; none has no spread.
    loud = table[(table["disturbance"] == "quiet") & (table["noise"] == 1.0) & ~table["tradeoff"]]
    spread = loud.groupby("observer")["estimate_std"].mean()
    assert spread["none"] == 0.0 and spread["momentum"] > 0 and spread["paper"] > 0


def test_trade_off_bandwidth_buys_delay_with_noise(compared) -> None:  # type: ignore[no-untyped-def]
    """A higher bandwidth: a shorter delay and a larger τ̂ spread, for each observer."""
    path, _out, table = compared
    from ndob.compare.report import tradeoff

    design = parse_design(load_scenario(path))
    trade = tradeoff(table, design)
    for observer in ("paper", "momentum"):
        part = trade[trade["observer"] == observer].sort_values("bandwidth")
        assert part["estimation_delay"].is_monotonic_decreasing, observer
        assert part["noise_amplification"].is_monotonic_increasing, observer


def test_compare_resumes_and_refuses_a_changed_design(compared, tmp_path) -> None:  # type: ignore[no-untyped-def]
    path, out, table = compared
    again = run_compare(path, out, workers=1, quiet=True)
    pd.testing.assert_frame_equal(again, table)
    meta = __import__("json").loads((out / "sweep.json").read_text())
    assert meta["runs"][-1]["computed_samples"] == 0
    changed = tmp_path / "changed.toml"
    changed.write_text(SCENARIO.replace("bandwidth = 25.0", "bandwidth = 30.0"))
    with pytest.raises(ConfigError, match="different design"):
        run_compare(changed, out, workers=1, quiet=True)


def test_compare_report_and_cli(compared, tmp_path) -> None:  # type: ignore[no-untyped-def]
    from ndob.cli import main

    path, out, _table = compared
    assert main(["compare", str(path), "--out", str(out), "--quiet", "--no-timing"]) == 0
    report = (out / "compare.md").read_text()
    assert "## Which method wins" in report and "`momentum+computed_torque`" in report
    assert "## Overview" in report and "| `momentum` |" in report
    assert (out / "figures" / "tradeoff.png").is_file()
    assert (out / "figures" / "metric_estimation_rmse.png").is_file()
    summary = pd.read_parquet(out / "summary.parquet")
    assert len(summary) == 3 * 2 * 3  # cases × noise levels × methods


@pytest.mark.parametrize(
    "old, new, message",
    [
        ('"paper", "momentum"]', '"nope"]', "observer kind 'nope' is not one of none, paper"),
        ("seeds = 2", "seeds = 0", "'seeds' must be a whole number ≥ 1"),
        ("bandwidth = 25.0", "bandwidth = -1.0", "'bandwidth' must be finite and > 0"),
        ("chunk_size = 3", "chunk_size = 3\ncolour = 1", "unknown key 'colour'"),
        (
            "chunk_size = 3",
            "chunk_size = 3\n[compare.observer_keys.eso]\nomega = 3.0",
            "observer_keys.eso is not one of the observers",
        ),
        (
            "chunk_size = 3",
            "chunk_size = 3\n[compare.observer_keys.paper]\ngamma = -1.0",
            "observers.paper: 'gamma' must be",
        ),
        ("noise_case", "noise_case", None),
    ],
)
def test_compare_design_errors_name_the_key(old, new, message, tmp_path) -> None:  # type: ignore[no-untyped-def]
    if message is None:  # the default noise case is "quiet", which exists
        assert parse_design(load_scenario_text(SCENARIO, tmp_path)).noise_case == "quiet"
        return
    with pytest.raises(ConfigError, match=message) as caught:
        parse_design(load_scenario_text(SCENARIO.replace(old, new), tmp_path))
    assert "bad.toml" in str(caught.value)


def load_scenario_text(text: str, folder):  # type: ignore[no-untyped-def]
    path = folder / "bad.toml"
    path.write_text(text)
    return load_scenario(path)


def test_compare_case_terms_are_checked(tmp_path) -> None:  # type: ignore[no-untyped-def]
    path = tmp_path / "bad.toml"
    path.write_text(SCENARIO.replace('kind = "ramp", start = 0.2', 'kind = "ramp", start = "x"'))
    with pytest.raises(ConfigError, match=r"cases.mismatch terms\[0\].*'start' must be a number"):
        parse_design(load_scenario(path))


def test_panda_paper_observer_matched_bandwidth_is_implicit() -> None:
    """On the Panda, α = ω λ_max(M) makes the wrist modes too fast for forward Euler at 1 kHz;
    `from_bandwidth` therefore uses the implicit update, and it runs compiled."""
    from ndob.observers import PaperObserver

    panda = load("panda")
    observer = PaperObserver.from_bandwidth(panda, 20.0)
    assert observer.discretization == "implicit"
    q0 = np.array([0.0, -0.5, 0.0, -2.0, 0.0, 1.6, 0.8])
    lam = np.linalg.eigvalsh(panda.mass_matrix(np.zeros(7)))
    assert observer.alpha == pytest.approx(20.0 * lam[-1])
    plant = RigidBodyPlant(panda, StepTorque(0.05, (0.0,) * 7, (1.0,) * 7), step=2.5e-4)
    law = ComputedTorque.create(panda, 100.0, 20.0)
    ref = Sinusoid.create(np.full(7, 0.05), np.full(7, 0.5), offset=q0)
    settings = SimulationSettings(duration=0.3, control_period=1e-3)
    result = simulate(plant, DisturbanceCompensated(law, observer), ref, settings)
    assert result.metadata["path"] == "compiled"
    assert np.abs(result.tau_hat[-1] - 1.0).max() < 0.05


def test_bundled_comparisons_load_and_build_every_method() -> None:
    """Both bundled comparisons parse; every method builds with its observer at the matched
    bandwidth and its own keys (the super-twisting observer gets its sliding gains)."""
    from ndob.compare.run import build_run
    from ndob.scenario import bundled_scenario

    for name in ("compare_scara", "compare_panda"):
        sc = load_scenario(bundled_scenario(name))
        design = parse_design(sc)
        sample = design.samples()[0]
        assert len({m.observer for m in design.methods}) == 10
        for method in design.methods:
            _, case = build_run(sc, design, sample, method)
            observer = case.controller.observer
            assert (
                type(observer).__name__
                == default().get_kind("observer", method.observer).cls.__name__
            )
            if method.observer == "super_twisting":
                bound = dict(method.observer_keys)["derivative_bound"]
                floats = observer.pack().floats
                n = case.plant.model.n_joints
                np.testing.assert_allclose(floats[:n], 1.5 * math.sqrt(bound))
                np.testing.assert_allclose(floats[n : 2 * n], 1.1 * bound)


def test_compare_cli_refuses_conflicting_executors(compared, capsys) -> None:  # type: ignore[no-untyped-def]
    from ndob.cli import main

    path, _out, _table = compared
    assert main(["compare", str(path), "--scheduler", "tcp://x:1", "--dask-local", "1"]) == 2
    assert "give either --scheduler or --dask-local, not both" in capsys.readouterr().err
    assert main(["compare", str(path), "--workers", "2", "--dask-local", "1"]) == 2
    assert "--workers is for the local executor" in capsys.readouterr().err
