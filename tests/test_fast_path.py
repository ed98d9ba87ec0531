"""The compiled fast path (`ndob.fast`) against the Python loop it must reproduce.

Every compiled model, observer, law, reference and disturbance runs in at least one case,
with sensor noise, torque saturation and model mismatch on in some. Each case is short
(≤ 1 s at 1 kHz) so that the Python loop stays quick; the kernels are compiled once per
machine (numba's on-disk cache), which dominates a first run of this file.

Tolerance: every recorded array agrees to `ATOL` = 1e-9 absolute (in practice the paths
agree to rounding, ~1e-15, because the kernel follows the Python loop's order of
operations). Batch metrics agree with `compute_metrics` of the single runs to 1e-12
relative (summation order differs only).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from ndob import fast
from ndob.analysis import compute_metrics
from ndob.controllers import ComputedTorque, DisturbanceCompensated, PDGravity
from ndob.disturbances import (
    ConstantTorque,
    DisturbanceSum,
    EndEffectorWrench,
    SinusoidalTorque,
    StepTorque,
    StribeckFriction,
)
from ndob.errors import ConfigError, SimulationDiverged
from ndob.models import Scara, ScaraConstants
from ndob.models.planar import planar2r, planar_nr, uniform_rods
from ndob.observers import (
    AccelerationObserver,
    MomentumObserver,
    NonlinearObserver,
    NoObserver,
    PaperObserver,
)
from ndob.references import Quintic, Sinusoid, SquareWave, Step
from ndob.results import SERIES
from ndob.simulation import RigidBodyPlant, SensorNoise, SimulationSettings, simulate

ATOL = 1e-9
BATCH_RTOL = 1e-12


def _paper_friction(n: int, smooth: float | None = None) -> StribeckFriction:
    return StribeckFriction(
        coulomb=(0.49, 0.31, 0.1, 0.1)[:n],
        static=(3.5, 2.8, 0.7, 0.7)[:n],
        viscous=(0.15, 0.12, 0.03, 0.03)[:n],
        stribeck_velocity=(0.19, 0.15, 0.03, 0.03)[:n],
        smooth_epsilon=smooth,
    )


def _case(name: str):  # type: ignore[no-untyped-def]
    """(plant, controller, reference, settings) of a named case."""
    scara = Scara()
    payload = EndEffectorWrench.payload((10.0, 5.0), (0.4,))
    if name == "scara-paper-corrected":
        plant = RigidBodyPlant(scara, DisturbanceSum((_paper_friction(4), payload)), step=5e-4)
        law = ComputedTorque.create(scara, 16.0, 6.0)
        ctrl = DisturbanceCompensated(law, PaperObserver(scara, 10.0, 10.0))
        ref = SquareWave.create([0.5, 0.5, 0.1, 0.5], 0.5)
        return plant, ctrl, ref, SimulationSettings(duration=1.0)
    if name == "scara-paper-printed":
        plant = RigidBodyPlant(scara, DisturbanceSum((_paper_friction(4), payload)), step=1e-3)
        law = ComputedTorque.create(scara, 16.0, 6.0)
        ctrl = DisturbanceCompensated(law, PaperObserver(scara, 10.0, 10.0, "printed"))
        ref = Sinusoid.create([0.3, 0.2, 0.05, 0.4], [0.5, 1.0, 0.7, 0.3], phase=0.2, offset=0.1)
        return plant, ctrl, ref, SimulationSettings(duration=1.0)
    if name == "scara-acceleration-noise":
        plant = RigidBodyPlant(
            scara, DisturbanceSum((_paper_friction(4, 1e-2), payload)), step=1e-3
        )
        law = ComputedTorque.create(scara, [16.0, 20.0, 25.0, 16.0], 6.0)
        ctrl = DisturbanceCompensated(law, AccelerationObserver.create(scara, 5.0))
        ref = Step.create([0.0, 0.1, 0.0, 0.0], [0.4, -0.2, 0.1, 0.3], [0.1, 0.2, 0.3, 0.05])
        noise = SensorNoise(position_std=1e-4, velocity_std=(1e-3, 2e-3, 1e-3, 5e-4), seed=7)
        return plant, ctrl, ref, SimulationSettings(duration=0.8, noise=noise)
    if name == "scara-momentum-saturated":
        plant = RigidBodyPlant(scara, DisturbanceSum((_paper_friction(4), payload)), step=1e-3)
        law = ComputedTorque.create(scara, 100.0, 20.0)
        observer = MomentumObserver.create(scara.with_coriolis_form("printed"), 8.0)
        ctrl = DisturbanceCompensated(law, observer)
        ref = Quintic.create([0.0] * 4, [0.8, -0.5, 0.1, 1.0], t_start=0.1, duration=0.5)
        settings = SimulationSettings(duration=1.0, torque_limit=(30.0, 10.0, 80.0, 2.0))
        return plant, ctrl, ref, settings
    if name == "scara-mismatch-pdg":
        heavy = Scara(constants=ScaraConstants(m4=4.0))
        torques = (
            ConstantTorque((0.5, -0.2, 1.0, 0.0)),
            StepTorque(0.3, (0.0,), (1.0, 0.5, -2.0, 0.1)),
            SinusoidalTorque((0.3,), (2.0, 1.0, 3.0, 0.5), phase=(0.1,)),
        )
        plant = RigidBodyPlant(
            heavy, DisturbanceSum((_paper_friction(4, 5e-3), *torques)), step=1e-3
        )
        law = PDGravity.create(scara, 200.0, 30.0)
        ctrl = DisturbanceCompensated.without_observer(law)
        ref = SquareWave.create([0.2, 0.2, 0.05, 0.2], 0.4, offset=0.1)
        return plant, ctrl, ref, SimulationSettings(duration=1.0)
    if name == "planar3-paper-noise":
        arm = planar_nr(3)
        wrench = EndEffectorWrench(
            times=(0.0, 0.3), wrenches=((1.0, -4.0, 0.0), (0.5, -2.0, 0.0, 0.0, 0.0, 0.2))
        )
        # Smoothed sgn: with the exact one, a joint at rest turns 1-ulp differences between the
        # paths' planar M(q) (matrix products vs suffix sums) into a stick-slip jump.
        plant = RigidBodyPlant(arm, DisturbanceSum((_paper_friction(3, 1e-2), wrench)), step=5e-4)
        law = ComputedTorque.create(arm, 25.0, 10.0)
        ctrl = DisturbanceCompensated(law, PaperObserver(arm, 5.0, 4.0))
        ref = Quintic.create([0.3, -0.2, 0.1], [0.8, 0.4, -0.5], t_start=0.0, duration=0.6)
        noise = SensorNoise(position_std=2e-4, velocity_std=1e-3, seed=3)
        return plant, ctrl, ref, SimulationSettings(duration=1.0, noise=noise)
    if name == "planar2-momentum-mismatch":
        model = planar2r(gravity_in_plane=False)
        true_arm = uniform_rods(2, 1.0, 1.3, gravity_in_plane=False)
        plant = RigidBodyPlant(true_arm, ConstantTorque((0.4, -0.3)), step=1e-3)
        law = ComputedTorque.create(model, 30.0, 8.0)
        ctrl = DisturbanceCompensated(law, MomentumObserver.create(model, [6.0, 9.0]))
        ref = Sinusoid.create([0.4, 0.3], [0.8, 1.2])
        return plant, ctrl, ref, SimulationSettings(duration=1.0, torque_limit=3.0)
    if name == "planar2-acceleration-pdg":
        arm = planar2r()
        plant = RigidBodyPlant(arm, _paper_friction(2), step=1e-3)
        law = PDGravity.create(arm, 60.0, 12.0)
        ctrl = DisturbanceCompensated(law, AccelerationObserver.create(arm, [10.0, 4.0]))
        ref = SquareWave.create([0.3, 0.2], [0.6, 0.4], offset=[0.2, -0.1])
        return plant, ctrl, ref, SimulationSettings(duration=1.0)
    raise KeyError(name)


CASES = (
    "scara-paper-corrected",
    "scara-paper-printed",
    "scara-acceleration-noise",
    "scara-momentum-saturated",
    "scara-mismatch-pdg",
    "planar3-paper-noise",
    "planar2-momentum-mismatch",
    "planar2-acceleration-pdg",
)


@pytest.fixture(scope="module")
def runs() -> dict[str, tuple[object, object]]:
    """Both paths' results of every case, computed once for the module."""
    out = {}
    for name in CASES:
        parts = _case(name)
        out[name] = (simulate(*parts), fast.simulate_compiled(*parts))
    return out


def _assert_same(python, compiled, atol: float = ATOL) -> None:  # type: ignore[no-untyped-def]
    assert compiled.t.shape == python.t.shape
    np.testing.assert_array_equal(compiled.t, python.t)
    for name in SERIES:
        np.testing.assert_allclose(
            getattr(compiled, name), getattr(python, name), rtol=0, atol=atol, err_msg=name
        )
    np.testing.assert_allclose(
        compiled.lyapunov, python.lyapunov, rtol=0, atol=atol, equal_nan=True
    )
    assert compiled.joint_names == python.joint_names
    assert compiled.joint_kinds == python.joint_kinds
    assert compiled.metadata == {**python.metadata, "path": "compiled"}
    assert (compiled.diverged, compiled.error) == (python.diverged, python.error)


@pytest.mark.parametrize("name", CASES)
def test_compiled_matches_python(runs, name: str) -> None:  # type: ignore[no-untyped-def]
    python, compiled = runs[name]
    _assert_same(python, compiled)


def test_cases_cover_every_component() -> None:
    parts = [_case(name) for name in CASES]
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
    limit = np.array(_case("scara-momentum-saturated")[3].torque_limit)
    assert np.mean(np.abs(saturated.tau) == limit) > 0.01
    _, noisy = runs["scara-acceleration-noise"]
    quiet = fast.simulate_compiled(*_with(_case("scara-acceleration-noise"), noise=SensorNoise()))
    assert np.max(np.abs(quiet.q - noisy.q)) > 1e-6


def _with(parts, **changes):  # type: ignore[no-untyped-def]
    plant, ctrl, ref, settings = parts
    return plant, ctrl, ref, dataclasses.replace(settings, **changes)


def _diverging():  # type: ignore[no-untyped-def]
    return _with(_case("scara-paper-printed"), state_bound=0.35, duration=0.5)


def test_divergence_raises_the_same_in_both_paths() -> None:
    parts = _diverging()
    with pytest.raises(SimulationDiverged) as py_exc:
        simulate(*parts)
    with pytest.raises(SimulationDiverged) as c_exc:
        fast.simulate_compiled(*parts)
    assert str(c_exc.value) == str(py_exc.value)
    assert (c_exc.value.time, c_exc.value.variable) == (py_exc.value.time, py_exc.value.variable)
    assert c_exc.value.partial.diverged
    assert len(c_exc.value.partial.t) < 501
    _assert_same(py_exc.value.partial, c_exc.value.partial)


def test_initial_state_override_matches() -> None:
    plant, ctrl, ref, settings = _with(_case("planar2-acceleration-pdg"), duration=0.3)
    kwargs = {"initial_position": [0.1, -0.2], "initial_velocity": [0.5, 0.0]}
    _assert_same(
        simulate(plant, ctrl, ref, settings, **kwargs),
        fast.simulate_compiled(plant, ctrl, ref, settings, **kwargs),
    )


def _close(batch: dict, single: dict) -> None:  # type: ignore[type-arg]
    for key, value in single.items():
        np.testing.assert_allclose(
            batch[key], value, rtol=BATCH_RTOL, atol=1e-300, equal_nan=True, err_msg=key
        )


def test_batch_metrics_equal_compute_metrics(runs) -> None:  # type: ignore[no-untyped-def]
    groups: dict[tuple[int, int], list[str]] = {}
    for name in CASES:
        plant, *_, settings = _case(name)
        groups.setdefault((plant.model.n_joints, settings.n_samples), []).append(name)
    for names in groups.values():
        batch = fast.run_batch([_case(name) for name in names])
        for name, metrics in zip(names, batch, strict=True):
            python, compiled = runs[name]
            _close(metrics, compute_metrics(compiled).to_dict())
            for key, value in compute_metrics(python).to_dict().items():
                np.testing.assert_allclose(
                    metrics[key], value, rtol=1e-9, atol=1e-12, equal_nan=True
                )
            assert metrics["diverged"] is False
            assert metrics["recorded"] == len(compiled.t)


def test_batch_of_parameter_samples_on_one_and_all_threads() -> None:
    plant, ctrl, ref, settings = _case("scara-paper-corrected")
    rng = np.random.default_rng(0)
    items = []
    for _ in range(6):
        weights = tuple(rng.uniform(2.0, 12.0, 2))
        friction = _paper_friction(4, None)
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
        _close(one.to_dicts()[s], compute_metrics(single).to_dict())


def test_batch_flags_divergence_with_partial_metrics() -> None:
    parts = _diverging()
    with pytest.raises(SimulationDiverged) as exc:
        simulate(*parts)
    partial = exc.value.partial
    healthy = _with(_case("scara-paper-printed"), duration=0.5)
    diverged, fine = fast.run_batch([parts, healthy])
    assert diverged["diverged"] is True and fine["diverged"] is False
    assert diverged["recorded"] == len(partial.t)
    _close(diverged, compute_metrics(partial).to_dict())


def test_batch_rejects_mixed_lengths() -> None:
    a = _case("scara-paper-corrected")
    with pytest.raises(ConfigError, match="control periods"):
        fast.stack([a, _with(a, duration=0.5)])


def test_unsupported_configurations_give_reasons() -> None:
    plant, ctrl, ref, settings = _case("scara-paper-corrected")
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
    plant, ctrl, _, settings = _case("scara-paper-corrected")
    ref = Step.create([0.0, 0.0], [1.0, 1.0], [0.1, 0.1])
    with pytest.raises(ConfigError) as py_exc:
        simulate(plant, ctrl, ref, settings)
    with pytest.raises(ConfigError) as c_exc:
        fast.simulate_compiled(plant, ctrl, ref, settings)
    assert str(c_exc.value) == str(py_exc.value)


def test_no_observer_records_zero_estimate(runs) -> None:  # type: ignore[no-untyped-def]
    _, compiled = runs["scara-mismatch-pdg"]
    assert isinstance(_case("scara-mismatch-pdg")[1].observer, NoObserver)
    assert np.all(compiled.tau_hat == 0.0)
    assert np.all(np.isnan(compiled.lyapunov))
