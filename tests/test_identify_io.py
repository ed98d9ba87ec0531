"""The identified model written as a URDF and a friction table, and loaded back: the same
dynamics as Pinocchio's own algorithms on the in-memory model, to 1e-10."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import identify_support as S
from ndob.errors import ConfigError
from ndob.identify.parameters import layout_of, prior_vector
from ndob.identify.tables import (
    FrictionFile,
    FrictionTable,
    friction_text,
    load_identified,
    parse_friction,
    read_friction,
)
from ndob.identify.urdf import identified_model, urdf_text
from ndob.models import load


def _random_states(pm: pin.Model, count: int, seed: int):
    rng = np.random.default_rng(seed)
    n = pm.nv
    return (
        rng.uniform(-1.5, 1.5, (count, n)),
        rng.normal(size=(count, n)),
        rng.normal(size=(count, n)),
    )


def _friction_file(model, armature, gravity=(0.0, 0.0, -9.81)) -> FrictionFile:
    n = model.n_joints
    rng = np.random.default_rng(1)
    tables = {
        "viscous_coulomb": FrictionTable(
            "viscous_coulomb",
            {"viscous": tuple(rng.uniform(0, 1, n)), "coulomb": tuple(rng.uniform(0, 1, n))},
            tuple(rng.normal(size=n)),
            0.01,
        ),
        "stribeck": FrictionTable(
            "stribeck",
            {
                k: tuple(rng.uniform(0.01, 1, n))
                for k in ("coulomb", "static", "viscous", "stribeck_velocity")
            },
            tuple(rng.normal(size=n)),
            0.0,
        ),
        "sigmoid": FrictionTable(
            "sigmoid",
            {
                "phi1": tuple(rng.uniform(0, 1, n)),
                "phi2": tuple(rng.uniform(5, 50, n)),
                "phi3": tuple(rng.normal(0, 0.02, n)),
            },
            tuple(rng.normal(size=n)),
        ),
    }
    return FrictionFile(
        model.joint_names,
        tuple(armature),
        tables,
        gravity,
        model.tool_frame,
        "model.urdf",
        "x",
        "a test",
    )


@pytest.mark.parametrize("name", ["panda", "ur10", "puma560_geared", "stanford"])
def test_urdf_and_friction_table_round_trip_to_1e_10(tmp_path, name):
    """A perturbed copy of a bundled robot (prismatic and DH-built ones included), written
    and read back: rnea, crba and the tool's placement agree with the in-memory model."""
    prior = load(name)
    pm = prior.pin_model
    layout = layout_of(pm)
    rng = np.random.default_rng(4)
    theta = prior_vector(pm)
    for j in range(1, pm.njoints):
        body = pm.inertias[j]
        if body.mass <= 0:  # the PUMA's massless link 1: an identified body has m > 0
            body = pin.Inertia(0.5, body.lever, body.inertia)
        theta[layout.body(j - 1)] = S.perturbed_inertia(body, rng, 0.2).toDynamicParameters()
    theta[layout.group("armature")] = rng.uniform(0.0, 0.3, layout.n_joints)
    model = identified_model(prior, theta, layout)
    viscous = rng.uniform(0, 1, layout.n_joints)
    coulomb = rng.uniform(0, 1, layout.n_joints)
    (tmp_path / "model.urdf").write_text(urdf_text(model, viscous=viscous, coulomb=coulomb))
    table = _friction_file(model, theta[layout.group("armature")], tuple(pm.gravity.linear))
    (tmp_path / "friction.toml").write_text(friction_text(table))
    loaded = load_identified(tmp_path / "model.urdf")
    a, b = model.pin_model, loaded.pin_model
    da, db = a.createData(), b.createData()
    assert loaded.joint_names == model.joint_names and loaded.tool_frame == model.tool_frame
    for q, v, acc in zip(*_random_states(a, 20, 5), strict=True):
        qa, qb = model.configuration(q), loaded.configuration(q)
        assert np.abs(pin.rnea(a, da, qa, v, acc) - pin.rnea(b, db, qb, v, acc)).max() < 1e-10
        assert np.abs(pin.crba(a, da, qa) - pin.crba(b, db, qb)).max() < 1e-10
        pin.framesForwardKinematics(a, da, qa)
        pin.framesForwardKinematics(b, db, qb)
        pa = da.oMf[model.frame_id("tool")]
        pb = db.oMf[loaded.frame_id("tool")]
        assert np.abs(pa.homogeneous - pb.homogeneous).max() < 1e-10
    assert np.allclose(loaded.declared_friction.viscous, viscous, rtol=0, atol=1e-15)
    assert np.allclose(loaded.declared_friction.coulomb, coulomb, rtol=0, atol=1e-15)


def test_identified_model_runs_ndobs_kernels(tmp_path):
    """The loaded model's compiled tree kernels (what simulate, replay and online run)
    against Pinocchio on the identified parameters, armature included."""
    prior = load("panda")
    truth = S.truth(seed=6)
    layout = layout_of(prior.pin_model)
    model = identified_model(prior, truth.theta, layout)
    (tmp_path / "model.urdf").write_text(urdf_text(model))
    (tmp_path / "friction.toml").write_text(
        friction_text(_friction_file(model, truth.model.pin_model.armature))
    )
    loaded = load_identified(tmp_path / "model.urdf")
    pm = truth.model.pin_model
    data = pm.createData()
    for q, v, _ in zip(*_random_states(pm, 5, 8), strict=True):
        assert np.abs(loaded.mass_matrix(q) - pin.crba(pm, data, q)).max() < 1e-10
        assert np.abs(loaded.bias_forces(q, v) - pin.nonLinearEffects(pm, data, q, v)).max() < 1e-10


def test_friction_table_round_trip_and_evaluation(tmp_path):
    model = load("panda")
    table = _friction_file(model, np.zeros(7))
    path = tmp_path / "friction.toml"
    path.write_text(friction_text(table))
    back = read_friction(path)
    assert back.joint_names == table.joint_names and back.armature == table.armature
    dq = np.random.default_rng(2).normal(size=(50, 7))
    for form, t in table.tables.items():
        assert back.tables[form].parameters == t.parameters
        assert back.tables[form].offset == t.offset
        assert np.array_equal(back.tables[form].torque(dq), t.torque(dq))
    # the linear form, written out: F_v q̇ + F_c tanh(q̇/ε) + o
    lin = table.tables["viscous_coulomb"]
    expected = (
        np.array(lin.parameters["viscous"]) * dq
        + np.array(lin.parameters["coulomb"]) * np.tanh(dq / 0.01)
        + np.array(lin.offset)
    )
    assert np.abs(lin.torque(dq) - expected).max() < 1e-14


def test_friction_table_refuses_unknown_and_bad_keys(tmp_path):
    model = load("panda")
    import tomllib

    doc = tomllib.loads(friction_text(_friction_file(model, np.zeros(7))))
    doc["sigmoid"]["phi4"] = [1.0] * 7
    with pytest.raises(ConfigError, match="unknown key 'phi4'"):
        parse_friction(doc, "f.toml")
    doc = tomllib.loads(friction_text(_friction_file(model, np.zeros(7))))
    doc["stribeck"]["coulomb"] = [1.0] * 6
    with pytest.raises(ConfigError, match="coulomb must be a list of 7 finite numbers"):
        parse_friction(doc, "f.toml")
    doc = tomllib.loads(friction_text(_friction_file(model, np.zeros(7))))
    doc["lugre"] = {}
    with pytest.raises(ConfigError, match="unknown key 'lugre'"):
        parse_friction(doc, "f.toml")
    with pytest.raises(ConfigError, match="does not exist|cannot read"):
        read_friction(tmp_path / "absent.toml")
    (tmp_path / "bad.toml").write_bytes(b"[identified\n")
    with pytest.raises(ConfigError, match="not valid TOML"):
        read_friction(tmp_path / "bad.toml")
