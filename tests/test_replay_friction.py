"""Replay with a known friction and sensor offset taken out of τ (issue 18: "replaying the log
through the momentum observer with the identified model brings τ̂ down"), and the identified
friction as the registry's disturbance terms.

The log is written from the equation of motion itself: q a sum of sines, τ = M q̈ + C q̇ + G
+ τ_f(q̇) + o with τ_f the sigmoid form written out here (Gaz et al. 2019), not by ndob.
"""

from __future__ import annotations

import numpy as np
import pytest

from ndob.errors import ConfigError
from ndob.identify.tables import FrictionTable
from ndob.logs import RobotLog
from ndob.logs.replay import replay
from ndob.models import planar2r
from ndob.observers import MomentumObserver

PHI = {"phi1": (1.2, 0.8), "phi2": (30.0, 15.0), "phi3": (0.01, -0.02)}
OFFSET = (0.3, -0.2)


def _sigmoid(v: np.ndarray) -> np.ndarray:
    p1, p2, p3 = (np.array(PHI[k]) for k in ("phi1", "phi2", "phi3"))
    return p1 / (1 + np.exp(-p2 * (v + p3))) - p1 / (1 + np.exp(-p2 * p3))


def _log() -> tuple[object, RobotLog]:
    model = planar2r()
    t = np.arange(3001) * 1e-3
    w = np.array([1.3, 2.1])
    q = np.column_stack([0.4 * np.sin(w[0] * t), 0.3 * np.sin(w[1] * t) + 0.5])
    dq = np.column_stack([0.4 * w[0] * np.cos(w[0] * t), 0.3 * w[1] * np.cos(w[1] * t)])
    ddq = np.column_stack(
        [-0.4 * w[0] ** 2 * np.sin(w[0] * t), -0.3 * w[1] ** 2 * np.sin(w[1] * t)]
    )
    rigid = np.array(
        [
            model.mass_matrix(a) @ c + model.bias_forces(a, b)
            for a, b, c in zip(q, dq, ddq, strict=True)
        ]
    )
    tau = rigid + _sigmoid(dq) + np.array(OFFSET)
    return model, RobotLog(t, q, tau, model.joint_names, dq=dq, period=1e-3, source="equation")


def test_friction_taken_out_of_tau_leaves_only_what_the_model_misses():
    model, log = _log()
    observer = {"m": MomentumObserver.from_bandwidth(model, 50.0)}
    table = FrictionTable("sigmoid", PHI, OFFSET)
    raw = replay(log, model, observer)
    compensated = replay(log, model, observer, friction=table)
    settled = log.time > 0.2  # past the observer's transient (ω = 50 rad/s)
    # Without: τ̂ follows the friction and offset, τ_d = −(τ_f + o), filtered at ω.
    expected = -(_sigmoid(log.dq) + np.array(OFFSET))
    lag = np.abs(raw.tau_hat["m"][settled] - expected[settled]).max()
    assert lag < 0.2 * np.abs(expected).max()
    # With: only the forward-Euler error of a smooth, exactly modelled motion is left.
    left = np.abs(compensated.tau_hat["m"][settled]).max()
    assert left < 1e-2 * np.abs(expected[settled]).max()
    assert compensated.metadata["friction"] == "FrictionTable (sigmoid)"


def test_friction_is_refused_without_dq_or_without_a_torque_method():
    model, log = _log()
    no_dq = RobotLog(log.time, log.q, log.tau, log.joint_names, period=1e-3)
    from ndob.sensing import VelocityEstimator

    with pytest.raises(ConfigError, match="no q̇: a friction of q̇ cannot"):
        replay(
            no_dq,
            model,
            ["momentum"],
            bandwidth=10.0,
            velocity=VelocityEstimator("backward_difference"),
            friction=FrictionTable("sigmoid", PHI, OFFSET),
        )
    with pytest.raises(ConfigError, match="friction must have torque"):
        replay(log, model, ["momentum"], bandwidth=10.0, friction=object())


def test_the_replay_file_reads_an_identify_friction_table(tmp_path):
    from ndob.identify.tables import FrictionFile, friction_text
    from ndob.logs.replay_file import load_replay_file

    model, log = _log()
    table = FrictionFile(
        model.joint_names, (0.0, 0.0), {"sigmoid": FrictionTable("sigmoid", PHI, OFFSET)}
    )
    (tmp_path / "friction.toml").write_text(friction_text(table))
    np.savez(
        tmp_path / "run.npz",
        time=log.time,
        q=log.q,
        dq=log.dq,
        tau=log.tau,
        joint_names=np.array(model.joint_names),
    )
    head = '[log]\nfile = "run.npz"\nperiod = 0.001\n[model]\nname = "planar2r"\n'
    observers = "[observers]\nmomentum = { bandwidth = 50.0 }\n"
    (tmp_path / "r.toml").write_text(
        head + '[replay]\nfriction = "friction.toml"\nfriction_form = "sigmoid"\n' + observers
    )
    spec = load_replay_file(tmp_path / "r.toml")
    np.testing.assert_allclose(spec.friction.torque(log.dq), _sigmoid(log.dq) + OFFSET, atol=1e-12)
    (tmp_path / "bad.toml").write_text(
        head + '[replay]\nfriction = "friction.toml"\nfriction_form = "stribeck"\n' + observers
    )
    with pytest.raises(
        ConfigError, match=r"friction_form must name one of the table's forms \(sigmoid\)"
    ):
        load_replay_file(tmp_path / "bad.toml")


@pytest.mark.parametrize(
    ("form", "parameters"),
    [
        ("sigmoid", PHI),
        ("stribeck", {"coulomb": (0.4, 0.2), "static": (0.7, 0.3), "viscous": (0.1, 0.05), "stribeck_velocity": (0.05, 0.1)}),
        ("viscous_coulomb", {"viscous": (0.1, 0.05), "coulomb": (0.4, 0.2)}),
    ],
)  # fmt: skip
def test_each_identified_form_is_a_disturbance_term_of_the_registry(form, parameters):
    table = FrictionTable(form, parameters, (0.0, 0.0), 0.02 if form != "sigmoid" else 0.0)
    term = table.as_disturbance()
    v = np.linspace(-1.0, 1.0, 9)
    for dq in np.column_stack([v, -0.5 * v]):
        # τ_d = −τ_f: the term's torque is minus the table's friction (offset 0 here).
        np.testing.assert_allclose(
            term.torque(0.0, np.zeros(2), dq, planar2r()), -table.torque(dq[None])[0], atol=1e-14
        )
