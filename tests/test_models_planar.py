"""The closed-form planar arm against textbook 2R formulas and a Pinocchio chain."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from ndob.errors import ModelError
from ndob.models import PlanarArm, check_model, planar2r, planar_nr


def test_planar2r_matches_the_textbook_two_link_arm():
    """Spong, Hutchinson & Vidyasagar's planar elbow manipulator, written out by hand."""
    arm = PlanarArm(
        lengths=(0.9, 0.7),
        masses=(2.0, 1.3),
        com_distances=(0.4, 0.25),
        inertias=(0.15, 0.06),
        g=9.81,
    )
    l1, m1, m2, c1, c2, i1, i2, g = 0.9, 2.0, 1.3, 0.4, 0.25, 0.15, 0.06, 9.81
    rng = np.random.default_rng(0)
    for _ in range(10):
        q, dq = rng.uniform(-3, 3, 2), rng.uniform(-2, 2, 2)
        cos2 = np.cos(q[1])
        m11 = m1 * c1**2 + m2 * (l1**2 + c2**2 + 2 * l1 * c2 * cos2) + i1 + i2
        m12 = m2 * (c2**2 + l1 * c2 * cos2) + i2
        m22 = m2 * c2**2 + i2
        h = -m2 * l1 * c2 * np.sin(q[1])
        cor = np.array([[h * dq[1], h * (dq[0] + dq[1])], [-h * dq[0], 0.0]])
        grav = np.array(
            [
                (m1 * c1 + m2 * l1) * g * np.cos(q[0]) + m2 * c2 * g * np.cos(q[0] + q[1]),
                m2 * c2 * g * np.cos(q[0] + q[1]),
            ]
        )
        np.testing.assert_allclose(arm.mass_matrix(q), [[m11, m12], [m12, m22]], atol=1e-14)
        np.testing.assert_allclose(arm.coriolis_matrix(q, dq), cor, atol=1e-14)
        np.testing.assert_allclose(arm.gravity(q), grav, atol=1e-13)
        tip = [l1 * np.cos(q[0]) + 0.7 * np.cos(q[0] + q[1]),
               l1 * np.sin(q[0]) + 0.7 * np.sin(q[0] + q[1])]  # fmt: skip
        np.testing.assert_allclose(arm.tool_pose(q)[:2, 3], tip, atol=1e-14)


def _pinocchio_chain(arm: PlanarArm) -> tuple[pin.Model, int]:
    """The same arm built joint by joint with Pinocchio (gravity −g ŷ in a vertical plane)."""
    model = pin.Model()
    model.gravity = pin.Motion(np.array([0.0, -arm.g if arm.gravity_in_plane else 0.0, 0, 0, 0, 0]))
    parent, offset = 0, 0.0
    for i in range(arm.n_joints):
        jid = model.addJoint(
            parent, pin.JointModelRZ(), pin.SE3(np.eye(3), np.array([offset, 0, 0])), f"j{i}"
        )
        inertia = np.diag([1e-3, 1e-3, arm.inertias[i]])
        model.appendBodyToJoint(
            jid,
            pin.Inertia(arm.masses[i], np.array([arm.com_distances[i], 0, 0]), inertia),
            pin.SE3.Identity(),
        )
        parent, offset = jid, arm.lengths[i]
    tip = model.addFrame(
        pin.Frame(
            "tip", parent, 0, pin.SE3(np.eye(3), np.array([offset, 0, 0])), pin.FrameType.OP_FRAME
        )
    )
    return model, tip


@pytest.mark.parametrize("gravity_in_plane", [True, False])
def test_planar_nr_matches_a_pinocchio_chain(gravity_in_plane):
    arm = PlanarArm(
        lengths=(0.5, 0.4, 0.6, 0.3, 0.35),
        masses=(1.0, 2.0, 0.7, 1.5, 0.4),
        com_distances=(0.2, 0.25, -0.1, 0.15, 0.3),
        inertias=(0.02, 0.05, 0.01, 0.03, 0.005),
        gravity_in_plane=gravity_in_plane,
    )
    model, tip = _pinocchio_chain(arm)
    data = model.createData()
    rng = np.random.default_rng(1)
    for _ in range(8):
        q, dq = rng.uniform(-3, 3, 5), rng.uniform(-2, 2, 5)
        mass = pin.crba(model, data, q)
        np.testing.assert_allclose(
            arm.mass_matrix(q), np.triu(mass) + np.triu(mass, 1).T, atol=1e-12
        )
        np.testing.assert_allclose(
            arm.bias_forces(q, dq), pin.rnea(model, data, q, dq, np.zeros(5)), atol=1e-12
        )
        np.testing.assert_allclose(
            arm.gravity(q), pin.computeGeneralizedGravity(model, data, q), atol=1e-12
        )
        jac = pin.computeFrameJacobian(model, data, q, tip, pin.LOCAL_WORLD_ALIGNED)
        np.testing.assert_allclose(arm.jacobian(q), jac, atol=1e-12)
        np.testing.assert_allclose(arm.tool_pose(q), data.oMf[tip].homogeneous, atol=1e-12)
    assert check_model(arm).ok


def test_horizontal_plane_has_no_gravity():
    arm = planar_nr(4, gravity_in_plane=False)
    np.testing.assert_array_equal(arm.gravity(np.array([0.3, 1.0, -0.4, 2.0])), np.zeros(4))


def test_defaults_are_uniform_rods():
    arm = planar2r()
    assert arm.lengths == (1.0, 1.0) and arm.masses == (1.0, 1.0)
    assert arm.com_distances == (0.5, 0.5)
    assert arm.inertias == pytest.approx((1 / 12, 1 / 12))
    assert planar_nr().n_joints == 3 and planar_nr(6).name == "planar6r"


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        (dict(lengths=(1.0, -1.0)), "lengths must be finite and positive"),
        (dict(masses=(1.0,)), "masses must have one entry per link"),
        (dict(inertias=(0.1, 0.0)), "inertias must be finite and positive"),
        (dict(g=-9.81), "g must be a finite non-negative"),
    ],
)
def test_planar_arm_validation(kwargs, message):
    params = dict(lengths=(1.0, 1.0), masses=(1.0, 1.0), com_distances=(0.5, 0.5),
                  inertias=(0.1, 0.1))  # fmt: skip
    params.update(kwargs)
    with pytest.raises(ModelError, match=message):
        PlanarArm(**params)
