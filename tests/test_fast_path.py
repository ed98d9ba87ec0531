"""The compiled fast path (`ndob.fast`) against the Python loop it must reproduce.

Every compiled model, observer, law, reference and disturbance runs in at least one case,
with sensor noise, torque saturation and model mismatch on in some. Each case is short
(≤ 1 s at 1 kHz) so that the Python loop stays quick; the kernels are compiled once per
machine (numba's on-disk cache), which dominates a first run of this file. The cases and
the tolerances are in `fast_cases`; here every case runs in the generic kernel
(`tests/test_fast_specialized.py` runs the SCARA cases in the generated ones).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from fast_cases import (
    CASES,
    assert_close_metrics,
    assert_same,
    case,
    diverging,
    paper_friction,
    with_settings,
)
from ndob import fast
from ndob.analysis import compute_metrics
from ndob.controllers import DisturbanceCompensated
from ndob.disturbances import DisturbanceSum, EndEffectorWrench
from ndob.errors import ConfigError, SimulationDiverged
from ndob.observers import NonlinearObserver, NoObserver
from ndob.references import Step
from ndob.simulation import SensorNoise, simulate


@pytest.fixture(scope="module")
def runs() -> dict[str, tuple[object, object]]:
    """Both paths' results of every case (the generic kernel), computed once for the module."""
    out = {}
    for name in CASES:
        parts = case(name)
        out[name] = (simulate(*parts), fast.simulate_compiled(*parts, kernel="generic"))
    return out


@pytest.mark.parametrize("name", CASES)
def test_compiled_matches_python(runs, name: str) -> None:  # type: ignore[no-untyped-def]
    python, compiled = runs[name]
    assert_same(python, compiled)


def test_cases_cover_every_component() -> None:
    parts = [case(name) for name in CASES]
    models = {type(p.model).__name__ for p, *_ in parts}
    observers = {
        (type(c.observer).__name__, getattr(c.observer, "coupling_sign", ""))
        for _, c, _, _ in parts
    }
    laws = {type(c.law).__name__ for _, c, _, _ in parts}
    refs = {type(r).__name__ for _, _, r, _ in parts}
    assert models == {"Scara", "PlanarArm"}
    assert {o for o, _ in observers} == {
        "NoObserver",
        "PaperObserver",
        "AccelerationObserver",
        "MomentumObserver",
    }
    assert {("PaperObserver", "corrected"), ("PaperObserver", "printed")} <= observers
    assert laws == {"ComputedTorque", "PDGravity"}
    assert refs == {"SquareWave", "Step", "Sinusoid", "Quintic"}
    assert any(s.noise.enabled for *_, s in parts)
    assert any(s.torque_limit is not None for *_, s in parts)
    assert any(p.model != c.model for p, c, _, _ in parts)
    for p, c, r, s in parts:
        assert fast.supports(p, c, r, s) == (True, "")


def test_saturation_and_noise_are_active(runs) -> None:  # type: ignore[no-untyped-def]
    _, saturated = runs["scara-momentum-saturated"]
    limit = np.array(case("scara-momentum-saturated")[3].torque_limit)
    assert np.mean(np.abs(saturated.tau) == limit) > 0.01
    _, noisy = runs["scara-acceleration-noise"]
    quiet = fast.simulate_compiled(
        *with_settings(case("scara-acceleration-noise"), noise=SensorNoise())
    )
    assert np.max(np.abs(quiet.q - noisy.q)) > 1e-6


def test_divergence_raises_the_same_in_both_paths() -> None:
    parts = diverging()
    with pytest.raises(SimulationDiverged) as py_exc:
        simulate(*parts)
    with pytest.raises(SimulationDiverged) as c_exc:
        fast.simulate_compiled(*parts)
    assert str(c_exc.value) == str(py_exc.value)
    assert (c_exc.value.time, c_exc.value.variable) == (py_exc.value.time, py_exc.value.variable)
    assert c_exc.value.partial.diverged
    assert len(c_exc.value.partial.t) < 501
    assert_same(py_exc.value.partial, c_exc.value.partial)


def test_initial_state_override_matches() -> None:
    plant, ctrl, ref, settings = with_settings(case("planar2-acceleration-pdg"), duration=0.3)
    kwargs = {"initial_position": [0.1, -0.2], "initial_velocity": [0.5, 0.0]}
    assert_same(
        simulate(plant, ctrl, ref, settings, **kwargs),
        fast.simulate_compiled(plant, ctrl, ref, settings, **kwargs),
    )


def test_batch_metrics_equal_compute_metrics(runs) -> None:  # type: ignore[no-untyped-def]
    groups: dict[tuple[int, int], list[str]] = {}
    for name in CASES:
        plant, *_, settings = case(name)
        groups.setdefault((plant.model.n_joints, settings.n_samples), []).append(name)
    for names in groups.values():
        batch = fast.run_batch([case(name) for name in names])
        for name, metrics in zip(names, batch, strict=True):
            python, compiled = runs[name]
            assert_close_metrics(metrics, compute_metrics(compiled).to_dict())
            for key, value in compute_metrics(python).to_dict().items():
                np.testing.assert_allclose(
                    metrics[key], value, rtol=1e-9, atol=1e-12, equal_nan=True
                )
            assert metrics["diverged"] is False
            assert metrics["recorded"] == len(compiled.t)


def test_batch_of_parameter_samples_on_one_and_all_threads() -> None:
    plant, ctrl, ref, settings = case("scara-paper-corrected")
    rng = np.random.default_rng(0)
    items = []
    for _ in range(6):
        weights = tuple(rng.uniform(2.0, 12.0, 2))
        friction = paper_friction(4, None)
        disturbance = DisturbanceSum((friction, EndEffectorWrench.payload(weights, (0.4,))))
        items.append((dataclasses.replace(plant, disturbance=disturbance), ctrl, ref, settings))
    one = fast.run_batch_arrays(items, threads=1)
    every = fast.run_batch_arrays(items)
    for name in (
        "rms_error",
        "max_error",
        "steady_state_error",
        "disturbance_rms_error",
        "control_effort",
    ):
        np.testing.assert_array_equal(getattr(one, name), getattr(every, name))
    for s in (0, 5):
        single = fast.simulate_compiled(*items[s])
        assert_close_metrics(one.to_dicts()[s], compute_metrics(single).to_dict())


def test_batch_flags_divergence_with_partial_metrics() -> None:
    parts = diverging()
    with pytest.raises(SimulationDiverged) as exc:
        simulate(*parts)
    partial = exc.value.partial
    healthy = with_settings(case("scara-paper-printed"), duration=0.5)
    diverged, fine = fast.run_batch([parts, healthy])
    assert diverged["diverged"] is True and fine["diverged"] is False
    assert diverged["recorded"] == len(partial.t)
    assert_close_metrics(diverged, compute_metrics(partial).to_dict())


def test_batch_rejects_mixed_lengths() -> None:
    a = case("scara-paper-corrected")
    with pytest.raises(ConfigError, match="control periods"):
        fast.stack([a, with_settings(a, duration=0.5)])


def test_unsupported_configurations_give_reasons() -> None:
    plant, ctrl, ref, settings = case("scara-paper-corrected")
    model = plant.model
    nonlinear = NonlinearObserver(model, lambda q, dq: 10.0 * np.eye(4), lambda q, dq: dq)
    ok, reason = fast.supports(plant, DisturbanceCompensated(ctrl.law, nonlinear), ref, settings)
    assert not ok and "NonlinearObserver" in reason
    ok, reason = fast.supports(
        dataclasses.replace(plant, integrator="solve_ivp"), ctrl, ref, settings
    )
    assert not ok and "solve_ivp" in reason
    with pytest.raises(ConfigError, match="NonlinearObserver"):
        fast.simulate_compiled(plant, DisturbanceCompensated(ctrl.law, nonlinear), ref, settings)
    with pytest.raises(ConfigError, match="no compiled form"):
        fast.run_batch([(plant, DisturbanceCompensated(ctrl.law, nonlinear), ref, settings)])


def test_joint_mismatch_raises_like_python() -> None:
    plant, ctrl, _, settings = case("scara-paper-corrected")
    ref = Step.create([0.0, 0.0], [1.0, 1.0], [0.1, 0.1])
    with pytest.raises(ConfigError) as py_exc:
        simulate(plant, ctrl, ref, settings)
    with pytest.raises(ConfigError) as c_exc:
        fast.simulate_compiled(plant, ctrl, ref, settings)
    assert str(c_exc.value) == str(py_exc.value)


def test_no_observer_records_zero_estimate(runs) -> None:  # type: ignore[no-untyped-def]
    _, compiled = runs["scara-mismatch-pdg"]
    assert isinstance(case("scara-mismatch-pdg")[1].observer, NoObserver)
    assert np.all(compiled.tau_hat == 0.0)
    assert np.all(np.isnan(compiled.lyapunov))
