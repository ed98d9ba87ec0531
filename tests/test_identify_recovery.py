"""Known answers: a Panda whose bodies differ from the URDF's by up to ±20 %, with known
armature, viscous and Coulomb friction and offsets, its torques from Pinocchio's `rnea`.

- noise-free, the base parameters come back to 1e-8 relative and the torques to round-off;
- with white noise, over seeds, the estimates fall within their reported standard errors
  as often as a normal distribution says (coverage);
- the consistent fit is physically consistent where the least-squares fit is not, and what
  no torque depends on stays at the prior.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import identify_support as S
from ndob.identify.fit import IdentifyOptions, identify
from ndob.identify.parameters import layout_of, min_eigenvalues, prior_vector, pseudo_inertia
from ndob.identify.regressor import predict, regressor
from ndob.models import load


@pytest.fixture(scope="module")
def prior():
    return load("panda")


@pytest.fixture(scope="module")
def truth():
    return S.truth(seed=0)


@pytest.fixture(scope="module")
def exact(prior, truth):
    signals = S.signals(truth)
    return signals, identify(prior, signals, IdentifyOptions(coulomb_epsilon=truth.epsilon))


def test_the_perturbed_plant_is_consistent_and_differs_from_the_prior(prior, truth):
    layout = layout_of(prior.pin_model)
    assert min_eigenvalues(truth.theta, layout).min() > 0
    ratio = (
        truth.theta[: layout.n_inertial : 10]
        / prior_vector(prior.pin_model)[: layout.n_inertial : 10]
    )
    assert np.all(np.abs(ratio - 1) <= 0.2) and np.abs(ratio - 1).max() > 0.05


def test_regressor_times_parameters_is_pinocchio_rnea(prior, truth):
    """Y θ (Pinocchio's regressor + the joint columns) against rnea + friction, sample by sample."""
    signals = S.signals(truth, duration=1.0)
    layout = layout_of(prior.pin_model)
    matrix = regressor(prior, signals, layout, truth.epsilon)
    assert np.abs(predict(matrix, truth.theta) - signals.tau).max() < 1e-10


def test_noise_free_base_parameters_to_1e_8(exact, truth):
    _, ident = exact
    beta_true = ident.base.of(truth.theta)
    error = np.abs(ident.wls.estimate - beta_true) / np.abs(beta_true)
    assert ident.base.rank == 69 and not ident.check.unseen
    assert error.max() < 1e-8, ident.base.expression(int(np.argmax(error)))


def test_noise_free_torques_to_round_off(prior, exact, truth):
    signals, ident = exact
    matrix = regressor(prior, signals, ident.layout, truth.epsilon)
    base_torque = predict(matrix[..., list(ident.base.independent)], ident.wls.estimate)
    assert np.abs(base_torque - signals.tau).max() < 1e-10 * np.abs(signals.tau).max()
    # the consistent model is solved by an interior-point method: solver accuracy, not round-off
    consistent = predict(matrix, ident.theta)
    assert np.abs(consistent - signals.tau).max() < 1e-7 * np.abs(signals.tau).max()
    rel = np.abs(ident.base.of(ident.theta) - ident.base.of(truth.theta))
    assert np.all(rel <= 1e-5 * np.maximum(np.abs(ident.base.of(truth.theta)), 1e-3))


def test_the_identified_model_is_pinocchio_with_the_found_bodies(prior, exact, truth):
    """rnea of the identified PinocchioModel (its own copy of the tree) + friction = τ."""
    from ndob.identify.urdf import identified_model

    signals, ident = exact
    model = identified_model(prior, ident.theta, ident.layout)
    pm = model.pin_model
    data = pm.createData()
    friction = (
        ident.theta[ident.layout.group("viscous")] * signals.dq
        + ident.theta[ident.layout.group("coulomb")] * np.tanh(signals.dq / truth.epsilon)
        + ident.theta[ident.layout.group("offset")]
    )
    k = np.arange(0, signals.n_samples, 97)
    rnea = np.stack([pin.rnea(pm, data, signals.q[i], signals.dq[i], signals.ddq[i]) for i in k])
    assert np.abs(rnea + friction[k] - signals.tau[k]).max() < 1e-7 * np.abs(signals.tau).max()


@pytest.mark.parametrize("seed", [11, 12, 13, 14])
def test_noisy_estimates_lie_within_their_standard_errors(prior, truth, seed):
    """White noise of 2 % of each joint's RMS torque: |β̂ − β| ≤ 3 SE for ≥ 90 % of the base
    parameters, and ≤ 1 SE for 50–85 % of them (a normal's 68 %): the errors are neither
    too small nor inflated."""
    signals = S.signals(truth, noise=0.02, seed=seed)
    ident = identify(prior, signals, IdentifyOptions(coulomb_epsilon=truth.epsilon))
    z = (ident.wls.estimate - ident.base.of(truth.theta)) / ident.wls.std_error
    assert np.mean(np.abs(z) <= 3) >= 0.9
    assert 0.5 <= np.mean(np.abs(z) <= 1) <= 0.85
    # white noise: the correlation time the report quotes is about one sample
    assert ident.wls.correlation_time < 2.0


def test_coverage_over_seeds_pooled(prior, truth):
    """Pooled over six more seeds: within 2 SE for 90–99 % (a normal's 95.4 %)."""
    z = []
    for seed in range(21, 27):
        signals = S.signals(truth, noise=0.02, seed=seed, duration=6.0)
        ident = identify(prior, signals, IdentifyOptions(coulomb_epsilon=truth.epsilon))
        z.append((ident.wls.estimate - ident.base.of(truth.theta)) / ident.wls.std_error)
    within = np.mean(np.abs(np.concatenate(z)) <= 2)
    assert 0.90 <= within <= 0.99


@pytest.fixture(scope="module")
def noisy(prior, truth):
    signals = S.signals(truth, noise=0.02, seed=5)
    return signals, identify(prior, signals, IdentifyOptions(coulomb_epsilon=truth.epsilon))


def test_consistent_pseudo_inertias_are_positive_semidefinite(noisy):
    _, ident = noisy
    for i in range(ident.layout.n_joints):
        eig = np.linalg.eigvalsh(pseudo_inertia(ident.theta[ident.layout.body(i)]))
        assert eig.min() >= -1e-9 * eig.max()
        assert ident.theta[ident.layout.body(i)][0] >= 0.01  # min_link_mass
    for group in ("armature", "viscous", "coulomb"):
        assert np.all(ident.theta[ident.layout.group(group)] >= -1e-9)


def test_an_infeasible_least_squares_fit_is_pulled_into_feasibility(prior, noisy):
    """The least-squares fit, completed toward the prior, has a body with a negative
    pseudo-inertia eigenvalue; the consistent fit has none, at nearly the same residual."""
    signals, ident = noisy
    eig = ident.min_eigenvalues()
    assert eig["least squares"].min() < -1e-3
    assert eig["consistent"].min() >= -1e-9
    matrix = regressor(prior, signals, ident.layout, ident.options.coulomb_epsilon)
    cols = list(ident.base.independent)
    wls = np.sqrt(np.mean((signals.tau - predict(matrix[..., cols], ident.wls.estimate)) ** 2))
    fit = np.sqrt(np.mean((signals.tau - predict(matrix, ident.theta)) ** 2))
    assert wls <= fit <= 1.01 * wls


def test_what_no_torque_depends_on_stays_at_the_prior(noisy):
    """Link 1's mass and first moments and all but its I_zz, link 2's mass and m c_z: no
    column of the regressor. Where the body's LMI is inactive (link 1), they stay at the
    URDF's values; the data still fix the base combinations they belong to."""
    _, ident = noisy
    names = ident.layout.names
    unseen = list(ident.base.unseen)
    assert [names[k] for k in unseen][:3] == ["panda_link1.m", "panda_link1.mcx", "panda_link1.mcy"]
    link1 = [k for k in unseen if names[k].startswith("panda_link1.")]
    assert ident.consistent.min_eigenvalues[0] > 1e-4  # link 1's LMI is inactive
    drift = np.abs(ident.theta[link1] - ident.prior[link1]) / ident.scales[link1]
    assert drift.max() < 1e-5
