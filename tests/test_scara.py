"""The closed-form SCARA of eq. (16) against a Pinocchio model built here, and its properties."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from ndob.models import Scara, ScaraConstants


def pinocchio_scara(c: ScaraConstants) -> tuple[pin.Model, pin.Data]:
    """The SCARA of NOTES.md §4 built joint by joint in Pinocchio (z up, q3 down, q4 axis down)."""
    model = pin.Model()
    model.gravity.linear = np.array([0.0, 0.0, -c.g])

    def inertia(mass: float, com: list[float], izz: float) -> pin.Inertia:
        return pin.Inertia(mass, np.array(com), np.diag([1e-3, 1e-3, izz]))

    j1 = model.addJoint(0, pin.JointModelRZ(), pin.SE3.Identity(), "q1")
    model.appendBodyToJoint(j1, inertia(c.m1, [c.x1, 0, 0], c.I1), pin.SE3.Identity())
    j2 = model.addJoint(j1, pin.JointModelRZ(), pin.SE3(np.eye(3), np.array([c.a1, 0, 0])), "q2")
    model.appendBodyToJoint(j2, inertia(c.m2, [c.x2, 0, 0], c.I2), pin.SE3.Identity())
    down = pin.JointModelPrismaticUnaligned(np.array([0.0, 0.0, -1.0]))
    j3 = model.addJoint(j2, down, pin.SE3(np.eye(3), np.array([c.a2, 0, 0])), "q3")
    model.appendBodyToJoint(j3, inertia(c.m3, [0, 0, 0], c.I3), pin.SE3.Identity())
    axis_down = pin.JointModelRevoluteUnaligned(np.array([0.0, 0.0, -1.0]))
    j4 = model.addJoint(j3, axis_down, pin.SE3.Identity(), "q4")
    model.appendBodyToJoint(j4, inertia(c.m4, [0, 0, 0], c.I4), pin.SE3.Identity())
    return model, model.createData()


@pytest.fixture(scope="module")
def pin_scara():
    return pinocchio_scara(ScaraConstants())


def random_states(count: int = 20):
    rng = np.random.default_rng(7)
    for _ in range(count):
        yield rng.uniform(-np.pi, np.pi, 4) * np.array([1, 1, 0.05, 1]), rng.uniform(-3, 3, 4)


def test_parameters_match_notes():
    # NOTES.md §4: p ≈ [8.2606, 4.8, 2.51, 6.0, 0.06]
    np.testing.assert_allclose(Scara().p, [8.2606, 4.8, 2.51, 6.0, 0.06], atol=1e-4)


def test_against_pinocchio(pin_scara):
    model, data = pin_scara
    scara = Scara()
    for q, dq in random_states():
        mass = pin.crba(model, data, q)
        mass = np.triu(mass) + np.triu(mass, 1).T
        np.testing.assert_allclose(scara.mass_matrix(q), mass, atol=1e-10)
        nle = pin.rnea(model, data, q, dq, np.zeros(4))
        np.testing.assert_allclose(
            scara.coriolis_matrix(q, dq) @ dq + scara.gravity(q), nle, atol=1e-10
        )
        np.testing.assert_allclose(scara.bias_forces(q, dq), nle, atol=1e-10)
        grav = pin.computeGeneralizedGravity(model, data, q)
        np.testing.assert_allclose(scara.gravity(q), grav, atol=1e-10)
        cor = pin.computeCoriolisMatrix(model, data, q, dq)
        np.testing.assert_allclose(scara.coriolis_matrix(q, dq), cor, atol=1e-10)


def test_from_parameters_equals_constants():
    a = Scara()
    b = Scara.from_parameters(list(a.p))
    q, dq = np.array([0.3, -1.1, 0.02, 0.7]), np.array([0.5, -0.2, 0.1, 1.0])
    np.testing.assert_allclose(a.mass_matrix(q), b.mass_matrix(q), atol=1e-14)
    np.testing.assert_allclose(a.bias_forces(q, dq), b.bias_forces(q, dq), atol=1e-14)


@pytest.mark.parametrize("form", ["christoffel", "printed"])
def test_mass_matrix_spd_and_skew_symmetry(form):
    scara = Scara(coriolis_form=form)
    h = 1e-6
    skew_residuals = []
    for q, dq in random_states():
        mass = scara.mass_matrix(q)
        assert np.allclose(mass, mass.T)
        assert np.linalg.eigvalsh(mass).min() > 0
        mdot = (scara.mass_matrix(q + h * dq) - scara.mass_matrix(q - h * dq)) / (2 * h)
        n_mat = mdot - 2 * scara.coriolis_matrix(q, dq)
        skew_residuals.append(np.abs(n_mat + n_mat.T).max())
        # Both forms give the same C q̇ (NOTES.md §3).
        np.testing.assert_allclose(
            scara.coriolis_matrix(q, dq) @ dq, Scara().coriolis_matrix(q, dq) @ dq, atol=1e-12
        )
    if form == "christoffel":
        assert max(skew_residuals) < 1e-7
    else:
        assert max(skew_residuals) > 1e-2  # the printed C of (16) is not the Christoffel one


def test_jacobian_is_derivative_of_tool_pose():
    scara = Scara()
    for q, dq in random_states(5):
        h = 1e-6
        p_plus, p_minus = scara.tool_pose(q + h * dq), scara.tool_pose(q - h * dq)
        v = (p_plus[:3, 3] - p_minus[:3, 3]) / (2 * h)
        yaw = lambda pose: np.arctan2(pose[1, 0], pose[0, 0])  # noqa: E731
        w = (yaw(p_plus) - yaw(p_minus)) / (2 * h)
        jac = scara.jacobian(q)
        np.testing.assert_allclose(jac[:3] @ dq, v, atol=1e-6)
        np.testing.assert_allclose(jac[5] @ dq, w, atol=1e-6)
        np.testing.assert_allclose(jac[3:5] @ dq, 0.0)


def test_payload_maps_to_plus_weight_on_q3():
    # NOTES.md §6: a downward weight W adds +W to τ_d3 through row 3 of (17).
    scara = Scara()
    tau = scara.jacobian(np.array([0.2, 0.4, 0.05, 0.1])).T @ np.array([0, 0, -10.0, 0, 0, 0])
    np.testing.assert_allclose(tau, [0, 0, 10.0, 0], atol=1e-12)


def test_bad_parameters_are_rejected():
    from ndob.errors import ModelError, ShapeError

    with pytest.raises(ShapeError, match="p1..p5"):
        Scara.from_parameters([1.0, 2.0])
    with pytest.raises(ModelError, match="positive"):
        Scara(constants=ScaraConstants(m1=-1.0))
    with pytest.raises(ModelError, match="coriolis_form"):
        Scara(coriolis_form="other")  # type: ignore[arg-type]
