"""Payload identification (issue 18) against known answers.

- Simulated: the perturbed Panda of `excite_support` with a 1.5 kg box 5 cm off the tool
  point, Stribeck or LuGre friction, under computed torque along the designed excitation:
  mass within 1 % and centre of mass within 5 mm, from the loaded log and the true unloaded
  model, and from a loaded/unloaded pair with only the URDF model, noise-free and noisy.
- Exact: logs whose torque is Pinocchio's inverse dynamics of the loaded robot recover all
  10 parameters (to the accuracy of q̈ by differences), and with white torque noise the
  errors match the reported standard errors over seeds.
- Refusals: a motion that cannot see some parameters (checked against numpy's rank of the
  load regressor built here from Pinocchio), too short a log, stateful friction, logs of
  different motions.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import excite_support as S
from ndob.errors import ConfigError
from ndob.identify.payload import (
    NotIdentifiable,
    PayloadEstimate,
    apply_payload,
    identify_payload,
    identify_payload_difference,
)
from ndob.models import load, with_payload

TRUTH = S.payload_inertia().toDynamicParameters()


def _errors(estimate: PayloadEstimate) -> tuple[float, float]:
    """(relative mass error, centre-of-mass error in m)."""
    return (
        abs(estimate.mass / S.PAYLOAD_MASS - 1.0),
        float(np.linalg.norm(estimate.com - S.PAYLOAD_COM)),
    )


@pytest.mark.parametrize(("noisy", "cutoff"), [(False, 20.0), (True, 10.0)])
def test_payload_from_the_loaded_log_and_the_true_unloaded_model(noisy, cutoff) -> None:
    unloaded, _ = S.plants()
    log = S.simulated_log(True, "stribeck", noisy)
    estimate = identify_payload(
        unloaded, log, filter_cutoff=cutoff, friction=S.stribeck(), nuisance=()
    )
    mass, com = _errors(estimate)
    assert mass < 0.01 and com < 5e-3, (mass, com)
    assert estimate.method == "model" and estimate.frame == unloaded.tool_frame
    assert estimate.min_pseudo_inertia_eigenvalue >= -1e-9


@pytest.mark.parametrize(("noisy", "cutoff"), [(False, 20.0), (True, 10.0)])
def test_payload_from_a_loaded_and_unloaded_pair_with_lugre_friction(noisy, cutoff) -> None:
    """Only the URDF model (20 % off per link) and no friction model: the pair cancels both."""
    loaded = S.simulated_log(True, "lugre", noisy, seed=0)
    unloaded = S.simulated_log(False, "lugre", noisy, seed=1)
    estimate = identify_payload_difference(
        load("panda"), loaded, unloaded, filter_cutoff=cutoff, nuisance=()
    )
    mass, com = _errors(estimate)
    assert mass < 0.01 and com < 5e-3, (mass, com)


def test_payload_with_unknown_lugre_friction_fitted_as_nuisance() -> None:
    unloaded, _ = S.plants()
    log = S.simulated_log(True, "lugre", True)
    estimate = identify_payload(
        unloaded,
        log,
        filter_cutoff=10.0,
        friction=None,
        nuisance=("viscous", "coulomb", "offset"),
    )
    mass, com = _errors(estimate)
    assert mass < 0.01 and com < 5e-3, (mass, com)
    assert len(estimate.nuisance) == 21
    # the fitted viscous terms are near the plant's F_v = σ₂ = 0.2 N·m·s/rad
    viscous = [v for k, v in estimate.nuisance.items() if k.endswith("viscous")]
    np.testing.assert_allclose(viscous, 0.2, atol=0.1)


def test_exact_inverse_dynamics_give_every_parameter() -> None:
    unloaded, loaded = S.plants()
    trajectory = S.reference_trajectory(S.excitation().reference)
    log = S.pinocchio_log(loaded, trajectory, 4.0)
    estimate = identify_payload(unloaded, log, filter_cutoff=None, friction=None, nuisance=())
    np.testing.assert_allclose(estimate.parameters, TRUTH, atol=1e-5)
    assert not estimate.constrained  # the least-squares answer is already a body
    np.testing.assert_allclose(estimate.inertia_com, S.payload_inertia().inertia, atol=1e-5)


def test_standard_errors_match_the_scatter_over_seeds() -> None:
    """White τ noise, no filter: (estimate − truth) / standard error has unit variance."""
    unloaded, loaded = S.plants()
    trajectory = S.reference_trajectory(S.excitation().reference)
    z = []
    for seed in range(12):
        log = S.pinocchio_log(loaded, trajectory, 2.0, tau_noise=0.05, seed=seed)
        est = identify_payload(unloaded, log, filter_cutoff=None, friction=None, nuisance=())
        z.append((np.array(est.least_squares) - TRUTH) / np.array(est.standard_errors))
    mean_square = float(np.mean(np.square(z)))
    assert 0.6 < mean_square < 1.5, mean_square  # χ² of 120 values: 1 ± 0.13


def _one_joint(t: float):  # type: ignore[no-untyped-def]
    q = np.array([0.3 * np.sin(t), -0.4, 0.0, -2.0, 0.0, 1.6, 0.8])
    dq, ddq = np.zeros(7), np.zeros(7)
    dq[0], ddq[0] = 0.3 * np.cos(t), -0.3 * np.sin(t)
    return q, dq, ddq


def test_a_motion_that_cannot_see_the_load_is_refused_naming_what_it_misses() -> None:
    unloaded, loaded = S.plants()
    log = S.pinocchio_log(loaded, _one_joint, 2.0)
    with pytest.raises(NotIdentifiable) as info:
        identify_payload(unloaded, log, filter_cutoff=None, friction=None, nuisance=())
    missing = info.value.parameters
    assert missing and all(name in str(info.value) for name in missing)
    # independently: Pinocchio's load regressor over that motion has rank < 10
    pm, data = unloaded.pin_model, unloaded.pin_model.createData()
    fid = unloaded.frame_id("tool")
    rows = []
    for t in np.linspace(0.0, 2.0, 200):
        q, dq, ddq = _one_joint(float(t))
        pin.rnea(pm, data, q, dq, ddq)
        jac = pin.computeFrameJacobian(pm, data, q, fid, pin.LOCAL)
        rows.append(jac.T @ pin.frameBodyRegressor(pm, data, fid))
    assert np.linalg.matrix_rank(np.vstack(rows), tol=1e-9) <= 10 - len(missing)


def test_too_short_a_log_and_other_bad_inputs_are_refused() -> None:
    unloaded, loaded = S.plants()
    trajectory = S.reference_trajectory(S.excitation().reference)
    short = S.pinocchio_log(loaded, trajectory, 0.001)
    with pytest.raises(ConfigError, match="longer"):
        identify_payload(unloaded, short, filter_cutoff=None, friction=None, nuisance=())
    log = S.pinocchio_log(loaded, trajectory, 0.5)
    with pytest.raises(ConfigError, match="internal states"):
        identify_payload(unloaded, log, filter_cutoff=None, friction=S.lugre(), nuisance=())
    with pytest.raises(ConfigError, match="nuisance"):
        identify_payload(unloaded, log, filter_cutoff=None, friction=None, nuisance=("stiction",))
    with pytest.raises(ConfigError, match="filter_cutoff"):
        identify_payload(unloaded, log, filter_cutoff=600.0, friction=None, nuisance=())
    with pytest.raises(ConfigError, match="mass_bounds"):
        identify_payload(
            unloaded, log, filter_cutoff=None, friction=None, nuisance=(), mass_bounds=(2, 1)
        )
    other = S.pinocchio_log(loaded, trajectory, 0.4)
    with pytest.raises(ConfigError, match="same motion"):
        identify_payload_difference(unloaded, log, other, filter_cutoff=None, nuisance=())
    with pytest.raises(Exception, match="Pinocchio"):
        identify_payload(load("scara"), log, filter_cutoff=None, friction=None, nuisance=())


def test_mass_bounds_are_imposed_with_the_pseudo_inertia() -> None:
    unloaded, loaded = S.plants()
    log = S.pinocchio_log(loaded, S.reference_trajectory(S.excitation().reference), 1.0)
    est = identify_payload(
        unloaded, log, filter_cutoff=None, friction=None, nuisance=(), mass_bounds=(0.0, 1.2)
    )
    assert est.constrained and est.mass <= 1.2 + 1e-6
    assert est.min_pseudo_inertia_eigenvalue >= -1e-7


def _estimate(parameters) -> PayloadEstimate:  # type: ignore[no-untyped-def]
    return PayloadEstimate(
        parameters=tuple(parameters),
        standard_errors=(0.0,) * 10,
        least_squares=tuple(parameters),
        frame="panda_hand_tcp",
        method="model",
        nuisance={},
        residual_rms=(0.0,) * 7,
        condition_number=1.0,
        constrained=False,
        min_pseudo_inertia_eigenvalue=0.0,
        filter_cutoff=None,
        samples=0,
    )


def test_an_estimate_applied_to_the_model_is_the_loaded_robot() -> None:
    """A point-mass estimate applied equals `with_payload` (main's own implementation); the
    box applied to the unloaded plant has the loaded plant's dynamics."""
    panda = load("panda")
    mass, com = 1.5, np.array([0.03, -0.01, 0.04])
    point = _estimate(pin.Inertia(mass, com, np.zeros((3, 3))).toDynamicParameters())
    ours, theirs = apply_payload(panda, point), with_payload(panda, *point.point_mass())
    rng = np.random.default_rng(3)
    for _ in range(5):
        q, dq = rng.uniform(-1, 1, 7), rng.normal(size=7)
        np.testing.assert_allclose(ours.mass_matrix(q), theirs.mass_matrix(q), atol=1e-12)
        np.testing.assert_allclose(ours.bias_forces(q, dq), theirs.bias_forces(q, dq), atol=1e-11)
    unloaded, loaded = S.plants()
    applied = apply_payload(unloaded, _estimate(TRUTH))
    for _ in range(5):
        q, dq = rng.uniform(-1, 1, 7), rng.normal(size=7)
        np.testing.assert_allclose(applied.mass_matrix(q), loaded.mass_matrix(q), atol=1e-12)
        np.testing.assert_allclose(applied.gravity(q), loaded.gravity(q), atol=1e-11)


def test_the_load_regressor_is_the_difference_of_pinocchios_inverse_dynamics() -> None:
    """J_Fᵀ Y(v_F, a_F) π = rnea(loaded) − rnea(unloaded), at random states."""
    from ndob.identify.payload.regressor import load_regressor

    unloaded, loaded = S.plants()
    rng = np.random.default_rng(7)
    q, dq, ddq = rng.uniform(-1.5, 1.5, (3, 20, 7))
    rows, rigid = load_regressor(unloaded, unloaded.frame_id("tool"), q, dq, ddq)
    pm_u, pm_l = unloaded.pin_model, loaded.pin_model
    d_u, d_l = pm_u.createData(), pm_l.createData()
    for s in range(20):
        expected = pin.rnea(pm_l, d_l, q[s], dq[s], ddq[s]) - pin.rnea(
            pm_u, d_u, q[s], dq[s], ddq[s]
        )
        np.testing.assert_allclose(rows[s * 7 : (s + 1) * 7] @ TRUTH, expected, atol=1e-12)
        np.testing.assert_allclose(rigid[s], pin.rnea(pm_u, d_u, q[s], dq[s], ddq[s]), atol=1e-12)
