"""Friction forms: the fit evaluates the disturbance components' own kernels (one definition
of eq. 18 and of the sigmoid), checked here against the equations written out term by term;
and their parameters recovered from synthetic residuals by the nonlinear fit."""

from __future__ import annotations

import numpy as np
import pytest

import identify_support as S
from ndob.disturbances import StribeckFriction
from ndob.identify.fit import IdentifyOptions, identify
from ndob.identify.friction import fit_joint, sigmoid, stribeck
from ndob.models import load


def _velocities(seed: int, count: int = 4000) -> np.ndarray:
    """A joint velocity that crosses zero often and reaches ±1.5 rad/s."""
    rng = np.random.default_rng(seed)
    t = np.linspace(0.0, 20.0, count)
    w = rng.uniform(0.2, 1.5, 3)
    return sum(0.5 * np.sin(wk * 2 * np.pi * t + rng.uniform(0, 6)) for wk in w)


@pytest.mark.parametrize("epsilon", [None, 0.02])
def test_stribeck_form_over_samples_is_the_kernel_sample_by_sample(epsilon):
    """`friction.stribeck` (the samples as the kernel's joints) against one call a sample."""
    v = np.linspace(-1.0, 1.0, 41)
    params = (0.3, 0.6, 0.2, 0.05)
    kernel = StribeckFriction((params[0],), (params[1],), (params[2],), (params[3],), epsilon)
    expected = np.array([kernel.friction_torque([x])[0] for x in v])
    ours = stribeck(v, np.array(params), 0.0 if epsilon is None else epsilon)
    assert np.abs(ours - expected).max() < 1e-14


def test_stribeck_form_is_equation_18_term_by_term():
    v = np.array([-0.3, -0.01, 0.0, 0.02, 0.5])
    fc, fs, fv, vs = 0.4, 1.1, 0.15, 0.07
    e = np.exp(-((v / vs) ** 2))
    written = fc * np.sign(v) * (1 - e) + fs * np.sign(v) * e + fv * v
    assert np.array_equal(stribeck(v, np.array([fc, fs, fv, vs])), written)


def test_sigmoid_form_is_gaz_et_al():
    """φ₁/(1 + e^{−φ₂(v+φ₃)}) − φ₁/(1 + e^{−φ₂φ₃}), written out; zero at rest."""
    v = np.linspace(-2, 2, 9)
    p1, p2, p3 = 0.7, 30.0, -0.02
    written = p1 / (1 + np.exp(-p2 * (v + p3))) - p1 / (1 + np.exp(-p2 * p3))
    ours = sigmoid(v, np.array([p1, p2, p3]))
    assert np.abs(ours - written).max() < 1e-15
    assert sigmoid(np.array([0.0]), np.array([p1, p2, p3]))[0] == 0.0


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_stribeck_parameters_recovered(seed):
    rng = np.random.default_rng(seed)
    v = _velocities(seed)
    true = np.array(
        [
            rng.uniform(0.2, 0.5),
            rng.uniform(0.6, 1.2),
            rng.uniform(0.05, 0.3),
            rng.uniform(0.03, 0.1),
        ]
    )
    offset = rng.uniform(-0.3, 0.3)
    target = stribeck(v, true, 0.005) + offset
    found = fit_joint("stribeck", v, target, 0.005, guess_coulomb=0.3, guess_viscous=0.1)
    assert np.abs(found.params - true).max() < 1e-6 * np.abs(true).max()
    assert abs(found.offset - offset) < 1e-7


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_sigmoid_parameters_recovered(seed):
    rng = np.random.default_rng(seed)
    v = _velocities(seed + 10)
    true = np.array([rng.uniform(0.3, 1.2), rng.uniform(10.0, 60.0), rng.uniform(-0.05, 0.05)])
    offset = rng.uniform(-0.3, 0.3)
    target = sigmoid(v, true) + offset
    found = fit_joint("sigmoid", v, target, 0.0)
    assert np.abs(found.params - true).max() < 1e-6 * np.abs(true).max()
    assert abs(found.offset - offset) < 1e-7


def test_noisy_sigmoid_parameters_close():
    """With noise of 0.05 N·m the fit stays within a few percent."""
    rng = np.random.default_rng(4)
    v = _velocities(4, 20000)
    true = np.array([0.6, 35.0, 0.01])
    target = sigmoid(v, true) - 0.1 + rng.normal(0, 0.05, v.size)
    found = fit_joint("sigmoid", v, target, 0.0)
    assert np.allclose(found.params[:2], true[:2], rtol=0.05)
    assert abs(found.params[2] - true[2]) < 0.005


def test_stribeck_plant_identified_through_the_pipeline():
    """A Panda whose joints have Stribeck friction (not the linear form): the pipeline's
    Stribeck fit predicts the torque better than the linear form, and finds F_s > F_c."""
    truth = S.truth(seed=3)
    params = np.array([0.3, 0.8, 0.2, 0.05])  # F_c, F_s, F_v, v_s on every joint
    t, q, dq, ddq = S.excitation(truth.model, 12.0, 500.0, seed=2)
    rigid = truth.torque(q, dq, ddq) - truth.friction(dq)
    tau = rigid + stribeck(dq, params, 0.002) + truth.offset
    from ndob.identify.signals import Signals

    signals = Signals(t, q, dq, ddq, tau, truth.model.joint_names)
    options = IdentifyOptions(coulomb_epsilon=0.002, forms=("viscous_coulomb", "stribeck"))
    ident = identify(load("panda"), signals, options)
    from ndob.identify.regressor import regressor

    matrix = regressor(load("panda"), signals, ident.layout, 0.002)
    linear = np.sqrt(np.mean((tau - ident.predict(matrix, dq, "viscous_coulomb")) ** 2, axis=0))
    nonlinear = np.sqrt(np.mean((tau - ident.predict(matrix, dq, "stribeck")) ** 2, axis=0))
    assert np.all(nonlinear < linear)
    found = np.array([j.params for j in ident.friction["stribeck"]])
    assert np.all(found[:, 1] > found[:, 0])  # the Stribeck peak is seen
    assert np.allclose(found[:, 0], params[0], atol=0.1)
