"""Replay of a log through the observers' own kernels (`ndob.logs.replay`, docs/data.md).

Known answers: a log written from a closed-loop run replays to that run's τ̂_d, for every
registered observer kind; the momentum observer on a constant-inertia joint under a constant
τ_d follows r_{k+1} = r_k + ω Δt_k (τ_d − r_k) over an irregular time base; a log without
q̇ replays as the same log with q̇ from numpy's backward difference.
"""

from __future__ import annotations

import numpy as np
import pytest

import ndob
from ndob.controllers import ComputedTorque, DisturbanceCompensated
from ndob.disturbances import SinusoidalTorque, StepTorque
from ndob.errors import ConfigError, ShapeError
from ndob.logs import RobotLog
from ndob.logs.replay import build_observers, replay
from ndob.models import Scara
from ndob.models.planar import planar_nr
from ndob.observers import MomentumObserver, PaperObserver
from ndob.references import Sinusoid
from ndob.registry import default
from ndob.sensing import VelocityEstimator
from ndob.simulation import RigidBodyPlant, SimulationSettings

OBSERVER_KINDS = default().names("observer")
BANDWIDTH = 20.0


@pytest.fixture(scope="module")
def scara() -> Scara:
    return Scara()


def closed_loop(model: Scara, observer: ndob.contracts.Observer) -> ndob.results.SimulationResult:
    """A SCARA under a sinusoid plus a step τ_d, with a torque limit that binds, so that the
    applied torque (which the observer is fed and the result records) differs from the
    commanded one."""
    disturbance = SinusoidalTorque(
        amplitude=(1.0, 0.5, 2.0, 0.1), frequency=(1.0, 2.0, 0.5, 3.0)
    ) + StepTorque(time=0.1, before=(0.0,) * 4, after=(1.0, -0.5, 2.0, 0.1))
    plant = RigidBodyPlant(model, disturbance, step=5e-4)
    law = ComputedTorque.create(model, 16.0, 6.0)
    reference = Sinusoid.create([0.3, 0.2, 0.05, 0.4], [0.5, 1.0, 0.7, 0.3], phase=0.2, offset=0.1)
    settings = SimulationSettings(duration=0.4, torque_limit=(60.0, 20.0, 80.0, 0.3))
    return ndob.simulate(plant, DisturbanceCompensated(law, observer), reference, settings)


def log_of(result: ndob.results.SimulationResult, names: tuple[str, ...]) -> RobotLog:
    # The loop's control period (SimulationSettings' 1 ms): a simulated log knows its period.
    period = float(result.t[1] - result.t[0])
    return RobotLog(
        result.t, result.q, result.tau, names, dq=result.dq, source="simulation", period=period
    )


@pytest.mark.parametrize("kind", OBSERVER_KINDS)
def test_a_simulated_log_replays_to_the_closed_loops_estimate(scara: Scara, kind: str) -> None:
    observer = build_observers(scara, [kind], BANDWIDTH, 1e-3)[kind]
    result = closed_loop(scara, observer)
    assert result.metadata["path"] == "compiled"
    # The limit binds on joint 4: the log's τ is the applied torque, as the observer's was.
    assert np.max(np.abs(result.tau[:, 3])) == pytest.approx(0.3)
    log = log_of(result, scara.joint_names)
    replayed = replay(log, scara, {kind: observer}, reference=(result.q_d, result.dq_d))
    scale = max(1.0, float(np.max(np.abs(result.tau_hat))))
    np.testing.assert_allclose(replayed.tau_hat[kind], result.tau_hat, rtol=0, atol=1e-9 * scale)
    assert replayed.metadata["paths"][kind] == "compiled"


def test_kind_names_and_instances_replay_side_by_side(scara: Scara) -> None:
    observer = MomentumObserver.from_bandwidth(scara, BANDWIDTH)
    result = closed_loop(scara, observer)
    log = log_of(result, scara.joint_names)
    by_name = replay(log, scara, ["momentum", "tde"], bandwidth=BANDWIDTH)
    mixed = replay(log, scara, {"mine": observer, "tde": {"kind": "tde", "bandwidth": BANDWIDTH}})
    np.testing.assert_array_equal(by_name.tau_hat["momentum"], mixed.tau_hat["mine"])
    np.testing.assert_array_equal(by_name.tau_hat["tde"], mixed.tau_hat["tde"])
    frame = by_name.to_dataframe()
    assert list(frame.columns[:2]) == ["t", f"tau[{scara.joint_names[0]}]"]
    assert f"tau_hat.tde[{scara.joint_names[3]}]" in frame.columns
    assert frame.shape == (log.n_samples, 1 + 4 * 3)


def test_the_paper_observer_without_a_reference_drops_its_coupling(scara: Scara) -> None:
    observer = PaperObserver.from_bandwidth(scara, BANDWIDTH)
    result = closed_loop(scara, observer)
    log = log_of(result, scara.joint_names)
    coupled = replay(log, scara, {"p": observer}, reference=(result.q_d, result.dq_d))
    # Feeding the measured state as the reference is the same as giving no reference.
    own = replay(log, scara, {"p": observer}, reference=(result.q, result.dq))
    plain = replay(log, scara, {"p": observer})
    np.testing.assert_array_equal(plain.tau_hat["p"], own.tau_hat["p"])
    assert np.max(np.abs(plain.tau_hat["p"] - coupled.tau_hat["p"])) > 1e-6


def test_each_samples_own_dt_momentum_closed_form() -> None:
    """One rod in a horizontal plane (M constant, G = 0, C = 0) under constant τ and τ_d:
    q̇ is exactly linear in t and the residual obeys r_{k+1} = r_k + ω Δt_k (τ_d − r_k)."""
    model = planar_nr(1, gravity_in_plane=False)
    inertia = float(model.mass_matrix([0.0])[0, 0])
    rng = np.random.default_rng(3)
    dt = rng.uniform(0.5e-3, 2e-3, 400)
    t = np.concatenate(([0.0], np.cumsum(dt)))
    tau, tau_d, omega = 0.3, 1.7, 25.0
    dq = 0.1 + (tau + tau_d) / inertia * t
    q = 0.1 * t + 0.5 * (tau + tau_d) / inertia * t**2
    log = RobotLog(t, q[:, None], np.full((t.size, 1), tau), model.joint_names, dq=dq[:, None])
    out = replay(log, model, {"m": MomentumObserver.create(model, omega)}).tau_hat["m"][:, 0]
    expected = tau_d * (1.0 - np.concatenate(([1.0], np.cumprod(1.0 - omega * dt))))
    np.testing.assert_allclose(out, expected, rtol=0, atol=1e-11)


def test_a_log_without_velocity_uses_the_velocity_estimators_kernel(scara: Scara) -> None:
    observer = MomentumObserver.from_bandwidth(scara, BANDWIDTH)
    result = closed_loop(scara, observer)
    keep = np.sort(np.random.default_rng(1).choice(result.t.size, 300, replace=False))
    t, q = result.t[keep], result.q[keep]
    no_dq = RobotLog(t, q, result.tau[keep], scara.joint_names)
    estimated = replay(no_dq, scara, {"m": observer}, velocity=VelocityEstimator())
    backward = np.vstack((np.zeros((1, 4)), np.diff(q, axis=0) / np.diff(t)[:, None]))
    given = RobotLog(t, q, result.tau[keep], scara.joint_names, dq=backward)
    direct = replay(given, scara, {"m": observer})
    np.testing.assert_allclose(estimated.dq, backward, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(estimated.tau_hat["m"], direct.tau_hat["m"], rtol=0, atol=1e-9)


def test_interpreted_and_compiled_replays_agree(scara: Scara) -> None:
    observer = MomentumObserver.from_bandwidth(scara, BANDWIDTH)
    result = closed_loop(scara, observer)
    log = log_of(result, scara.joint_names)
    a = replay(log, scara, {"m": observer}, path="compiled")
    b = replay(log, scara, {"m": observer}, path="interpreted")
    np.testing.assert_allclose(a.tau_hat["m"], b.tau_hat["m"], rtol=0, atol=1e-12)
    assert b.metadata["paths"]["m"] == "interpreted"


def test_report_statistics_are_per_joint_rms_max_and_quantile(scara: Scara) -> None:
    observer = MomentumObserver.from_bandwidth(scara, BANDWIDTH)
    log = log_of(closed_loop(scara, observer), scara.joint_names)
    out = replay(log, scara, {"m": observer})
    s = out.summary("m")
    est = out.tau_hat["m"]
    j = 2
    assert s["rms"][j] == pytest.approx(np.sqrt(np.sum(est[:, j] ** 2) / est.shape[0]))
    assert s["max"][j] == np.max(np.abs(est[:, j]))
    ranked = np.sort(np.abs(est[:, j]))
    assert ranked[-2] <= s["p99.9"][j] <= ranked[-1]


def _log(n: int = 4, dq: bool = True) -> RobotLog:
    t = np.arange(5) * 1e-3
    q = np.zeros((5, n))
    return RobotLog(t, q, q, tuple(f"j{k}" for k in range(n)), dq=q if dq else None, period=1e-3)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"log": _log(3)}, "has 3 joints"),
        ({"log": _log(dq=False)}, "has no q̇"),
        ({"velocity": VelocityEstimator()}, "has q̇ already"),
        ({"observers": ["momentum"]}, "needs a bandwidth"),
        ({"observers": ["luenberger"], "bandwidth": 5.0}, "luenberger"),
        ({"observers": {"m": 3}}, "not a int"),
        ({"observers": []}, "empty"),
        ({"observers": "momentum"}, "mapping"),
        ({"path": "fast"}, "path must be"),
        ({"reference": (np.zeros((4, 4)), np.zeros((5, 4)))}, "shape"),
        ({"observers": {"m": {"kind": "momentum", "gain": 1.0, "colour": 2}}}, "colour"),
    ],
)
def test_bad_replay_arguments_are_refused_by_name(
    scara: Scara, kwargs: dict[str, object], match: str
) -> None:
    args: dict[str, object] = {
        "log": _log(),
        "observers": {"m": MomentumObserver.create(scara, 5.0)},
    }
    args.update(kwargs)
    with pytest.raises((ConfigError, ShapeError), match=match):
        replay(args.pop("log"), scara, **args)  # type: ignore[arg-type]


def test_a_diverging_observer_names_the_row() -> None:
    model = planar_nr(1, gravity_in_plane=False)
    t = np.arange(50) * 1e-3
    log = RobotLog(
        t, np.zeros((50, 1)), np.full((50, 1), 1e300), model.joint_names, dq=np.zeros((50, 1))
    )
    with pytest.raises(ConfigError, match="not finite after row"):
        replay(log, model, {"m": MomentumObserver.create(model, 5e3)})


def test_the_cli_writes_tables_report_and_figures(scara: Scara, tmp_path) -> None:  # type: ignore[no-untyped-def]
    import pandas as pd

    from ndob.cli import main

    observer = MomentumObserver.from_bandwidth(scara, BANDWIDTH)
    result = closed_loop(scara, observer)
    np.savez(
        tmp_path / "arm.npz",
        time=result.t,
        q=result.q,
        tau=result.tau,
        joint_names=np.array(scara.joint_names),
    )
    (tmp_path / "replay.toml").write_text(
        '[log]\nfile = "arm.npz"\nperiod = 0.001\n[model]\nname = "scara"\n'
        '[replay]\nbandwidth = 20.0\nvelocity = "backward_difference"\n'
        '[observers]\nmomentum = {}\nfast = { kind = "momentum", bandwidth = 40.0 }\n'
    )
    out = tmp_path / "out"
    assert main(["replay", str(tmp_path / "replay.toml"), "--out", str(out)]) == 0
    table = pd.read_parquet(out / "tau_hat.parquet")
    log = RobotLog(result.t, result.q, result.tau, scara.joint_names)
    expected = replay(log, scara, {"m": observer}, velocity=VelocityEstimator()).tau_hat["m"]
    np.testing.assert_array_equal(
        table[f"tau_hat.momentum[{scara.joint_names[1]}]"], expected[:, 1]
    )
    csv = pd.read_csv(out / "tau_hat.csv")
    np.testing.assert_allclose(csv.to_numpy(), table.to_numpy(), rtol=1e-15, atol=0)
    report = (out / "report.md").read_text()
    assert "## momentum (MomentumObserver" in report and "## fast" in report
    rms = np.sqrt(np.mean(expected[:, 0] ** 2))
    assert f"| {scara.joint_names[0]} | {rms:.4g} |" in report
    assert (out / "figures" / "torques.png").is_file() and (
        out / "figures" / "histograms.png"
    ).is_file()


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ('[log]\nfile = "arm.npz"\n[model]\nname = "scara"\n', r"\[observers\] is required"),
        ('[log]\nfile = "none.npz"\n[model]\nname = "scara"\n[observers]\nm = {}\n', "cannot read"),
        (
            '[log]\nfile = "arm.npz"\ncolour = 1\n[model]\nname = "scara"\n[observers]\nm = {}\n',
            "colour",
        ),
        (
            '[log]\nfile = "arm.npz"\n[model]\nname = "scara"\n[observers]\nm = {}\n[plots]\n',
            r"\[plots\]",
        ),
    ],
)
def test_bad_replay_files_are_refused_by_name(tmp_path, text: str, match: str) -> None:  # type: ignore[no-untyped-def]
    from ndob.logs.replay_file import load_replay_file

    t = np.arange(4) * 1e-3
    np.savez(
        tmp_path / "arm.npz",
        time=t,
        q=np.zeros((4, 4)),
        tau=np.zeros((4, 4)),
        joint_names=np.array(["a", "b", "c", "d"]),
    )
    (tmp_path / "r.toml").write_text(text)
    with pytest.raises(ConfigError, match=match):
        load_replay_file(tmp_path / "r.toml")


def test_the_replay_prelude_only_calls_kernels(scara: Scara) -> None:
    """As for the closed loop (test_engine): the replay's role functions call the
    observer's and the model's kernels, and restate nothing."""
    from ndob.engine import compose
    from ndob.logs.replay_spec import pack_replay

    for observer in (PaperObserver.from_bandwidth(scara, 5.0), MomentumObserver.create(scara, 1.0)):
        spec = pack_replay(scara, observer, VelocityEstimator())
        text = compose.replay_prelude(spec.structure)
        body = [
            line.strip()
            for line in text.splitlines()
            if line.startswith("    ") and not line.strip().startswith("return (")
        ]
        assert body and all(line.startswith("k") or line == "pass" for line in body), body
        source = compose.source(spec, compiled=True, skeleton=compose.REPLAY)
        assert "def replay_loop(" in source and "def online_update(" in source


def test_replay_is_ndobs_entry_point() -> None:
    assert ndob.replay is replay
