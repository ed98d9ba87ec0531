"""Payloads and scaled parameters: new models, checked against physics and across types.

A point mass m at p adds m J_pᵀ J_p to M and −m J_pᵀ g to G, with J_p = J_v − [r]× J_ω the
linear Jacobian of p = tool + r; that holds whatever the model's implementation.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from ndob.errors import ModelError
from ndob.models import (
    PinocchioModel,
    Scara,
    ScaraConstants,
    check_model,
    load,
    planar2r,
    scaled,
    with_payload,
)
from ndob.models.robots import scara_pinocchio


def _skew(r):
    return np.array([[0, -r[2], r[1]], [r[2], 0, -r[0]], [-r[1], r[0], 0]])


def _gravity_vector(model):
    if isinstance(model, PinocchioModel):
        return np.array(model.pin_model.gravity.linear)
    if isinstance(model, Scara):
        return np.array([0.0, 0.0, -model.constants.g])
    return np.array([0.0, -model.g, 0.0])  # PlanarArm in a vertical plane


CASES = [
    ("panda", 1.5, (0.02, -0.03, 0.05)),
    ("puma560", 2.0, (0.0, 0.0, 0.1)),
    ("stanford", 0.8, (0.1, 0.0, 0.0)),
    ("scara", 4.0, (0.0, 0.0, -0.05)),
    ("scara_pinocchio", 4.0, (0.05, 0.02, 0.0)),
    ("planar2r", 0.6, (0.1, 0.0, 0.0)),
]


@pytest.mark.parametrize(("name", "mass", "offset"), CASES)
def test_payload_adds_a_point_mass(name, mass, offset):
    model = load(name)
    heavy = with_payload(model, mass, offset)
    g_vec = _gravity_vector(model)
    rng = np.random.default_rng(0)
    for _ in range(5):
        q = rng.uniform(-1.5, 1.5, model.n_joints)
        jac, pose = model.jacobian(q), model.tool_pose(q)
        r = pose[:3, :3] @ np.asarray(offset)
        jp = jac[:3] - _skew(r) @ jac[3:]
        np.testing.assert_allclose(
            heavy.mass_matrix(q) - model.mass_matrix(q), mass * jp.T @ jp, atol=1e-10
        )
        np.testing.assert_allclose(
            heavy.gravity(q) - model.gravity(q), -mass * jp.T @ g_vec, atol=1e-10
        )
        np.testing.assert_allclose(heavy.tool_pose(q), pose, atol=1e-14)
    assert check_model(heavy).ok


def test_payload_never_mutates_the_original():
    model = load("ur5")
    q = np.full(6, 0.4)
    before = model.mass_matrix(q)
    heavy = with_payload(model, 3.0)
    assert heavy is not model
    np.testing.assert_array_equal(model.mass_matrix(q), before)
    assert not np.allclose(heavy.mass_matrix(q), before)


def test_closed_form_and_pinocchio_scara_agree_with_payload():
    """Scara's payload joins m4; Pinocchio's adds an inertia; the dynamics must agree."""
    closed = with_payload(Scara(), 2.5)
    twin = with_payload(scara_pinocchio(), 2.5)
    rng = np.random.default_rng(1)
    for _ in range(5):
        q, dq = rng.uniform(-3, 3, 4), rng.uniform(-2, 2, 4)
        np.testing.assert_allclose(twin.mass_matrix(q), closed.mass_matrix(q), atol=1e-10)
        np.testing.assert_allclose(twin.bias_forces(q, dq), closed.bias_forces(q, dq), atol=1e-10)


def test_lumped_parameter_scara_payload_equals_the_physical_one():
    physical = Scara()
    lumped = Scara.from_parameters(physical.p)
    np.testing.assert_allclose(with_payload(lumped, 1.7).p, with_payload(physical, 1.7).p)


def test_off_axis_payload_on_the_closed_form_scara_is_refused():
    with pytest.raises(ModelError, match=r"only on the tool axis.*scara_pinocchio"):
        with_payload(Scara(), 1.0, (0.1, 0.0, 0.0))
    with pytest.raises(ModelError, match="non-negative"):
        with_payload(Scara(), -1.0)


@pytest.mark.parametrize("name", ["scara", "scara_pinocchio", "puma560", "planar2r", "panda"])
def test_uniform_scaling_scales_m_and_g(name):
    """Every mass and inertia ×k ⇒ M, C and G all ×k (centres of mass unchanged)."""
    model = load(name)
    k = 1.3
    bigger = scaled(model, k)
    q = np.linspace(-1.0, 1.0, model.n_joints)
    dq = np.linspace(0.5, -0.5, model.n_joints)
    np.testing.assert_allclose(bigger.mass_matrix(q), k * model.mass_matrix(q), atol=1e-12)
    np.testing.assert_allclose(bigger.bias_forces(q, dq), k * model.bias_forces(q, dq), atol=1e-11)


def test_per_link_scaling_agrees_between_closed_form_and_pinocchio():
    """Scaling the Pinocchio SCARA equals a SCARA built from the scaled constants by hand."""
    fm, fi = (1.1, 0.9, 1.2, 0.8), (1.0, 1.5, 0.7, 1.3)
    c = ScaraConstants()
    by_hand = Scara(
        constants=replace(
            c, m1=c.m1 * 1.1, m2=c.m2 * 0.9, m3=c.m3 * 1.2, m4=c.m4 * 0.8,
            I1=c.I1 * 1.0, I2=c.I2 * 1.5, I3=c.I3 * 0.7, I4=c.I4 * 1.3,
        )
    )  # fmt: skip
    for model in (scaled(Scara(), fm, fi), scaled(scara_pinocchio(), fm, fi)):
        q = np.array([0.3, -1.2, 0.05, 0.8])
        np.testing.assert_allclose(model.mass_matrix(q), by_hand.mass_matrix(q), atol=1e-12)
        np.testing.assert_allclose(model.gravity(q), by_hand.gravity(q), atol=1e-12)


def test_planar_scaling_matches_its_pinocchio_equivalent():
    from ndob.models import DHRow, from_dh

    arm = planar2r()
    rows = [
        DHRow(kind="revolute", a=1.0, alpha=0.0, d=0.0, theta=0.0, mass=1.0,
              com=(-0.5, 0.0, 0.0), inertia=np.diag([1e-3, 1e-3, 1 / 12]))
        for _ in range(2)
    ]  # fmt: skip
    twin = from_dh(rows, gravity=(0.0, -9.81, 0.0))
    fm, fi = (2.0, 0.5), (0.7, 3.0)
    q = np.array([0.4, -0.9])
    np.testing.assert_allclose(
        scaled(arm, fm, fi).mass_matrix(q), scaled(twin, fm, fi).mass_matrix(q), atol=1e-12
    )
    np.testing.assert_allclose(
        scaled(arm, fm, fi).gravity(q), scaled(twin, fm, fi).gravity(q), atol=1e-12
    )


def test_mismatch_errors():
    with pytest.raises(ModelError, match="must be positive"):
        scaled(load("puma560"), [1, 1, 1, 1, 1, 0])
    with pytest.raises(ModelError, match="lumped parameters"):
        scaled(Scara.from_parameters(Scara().p), 1.1)
    with pytest.raises(ModelError, match="with_payload cannot modify a object"):
        with_payload(object(), 1.0)  # type: ignore[arg-type]
    with pytest.raises(ModelError, match="y = 0"):
        with_payload(planar2r(), 1.0, (0.0, 0.1, 0.0))
