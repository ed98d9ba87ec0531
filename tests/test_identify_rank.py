"""Rank-deficient data is refused or reported, naming what it cannot see; never fitted
silently. Wrong shapes and non-finite values are `ndob.errors` errors."""

from __future__ import annotations

import numpy as np
import pytest

import identify_support as S
from ndob.errors import IdentificationError, ModelError, ShapeError
from ndob.identify.base import structural_base
from ndob.identify.fit import IdentifyOptions, identify
from ndob.identify.parameters import layout_of
from ndob.identify.signals import Signals
from ndob.models import load


@pytest.fixture(scope="module")
def prior():
    return load("panda")


@pytest.fixture(scope="module")
def truth():
    return S.truth(seed=1)


def test_structural_base_of_the_panda(prior):
    """69 base parameters; the unseen ones are what a z-axis first joint on a fixed base
    cannot feel (link 1 except I_zz) and link 2's mass and m c_z; the same set from any seed."""
    layout = layout_of(prior.pin_model)
    a = structural_base(prior, layout, 0.01, np.random.default_rng(0))
    b = structural_base(prior, layout, 0.01, np.random.default_rng(7), samples=300)
    assert a.rank == b.rank == 69
    assert a.unseen_names == b.unseen_names
    assert set(a.unseen_names) == {
        *(
            f"panda_link1.{p}"
            for p in ("m", "mcx", "mcy", "mcz", "Ixx", "Ixy", "Iyy", "Ixz", "Iyz")
        ),
        "panda_link2.m",
        "panda_link2.mcz",
    }
    # armature of joint 1 and link 1's I_zz are one base parameter
    lead = a.names.index("panda_link1.Izz")
    assert "armature.panda_joint1" in a.expression(lead)
    # Y θ = Y_b K θ for any θ: the regrouping is exact
    from ndob.identify.regressor import predict, regressor

    signals = S.signals(S.truth(seed=2), duration=0.5)
    matrix = regressor(prior, signals, layout, 0.01)
    theta = np.random.default_rng(3).normal(size=layout.size)
    base = predict(matrix[..., list(a.independent)], a.of(theta))
    assert np.abs(base - predict(matrix, theta)).max() < 1e-10 * np.abs(base).max()


def test_a_joint_that_never_moves_is_refused_by_name(prior, truth):
    signals = S.signals(truth, duration=6.0, still=(2,))
    with pytest.raises(IdentificationError) as err:
        identify(prior, signals, IdentifyOptions(coulomb_epsilon=truth.epsilon))
    message = str(err.value)
    assert "panda_joint3 never move" in message
    for name in ("viscous.panda_joint3", "coulomb.panda_joint3"):
        assert name in message
    assert "on_rank_deficiency" in message


def test_a_still_joint_with_noise_is_still_refused(prior, truth):
    """A joint held still, whose sensors show noise only, is not 'identified' from noise."""
    signals = S.signals(truth, duration=6.0, still=(4,))
    rng = np.random.default_rng(0)
    noisy = Signals(
        signals.time,
        signals.q + rng.normal(0, 1e-4, signals.q.shape),
        signals.dq + rng.normal(0, 5e-3, signals.q.shape),
        signals.ddq + rng.normal(0, 0.1, signals.q.shape),
        signals.tau,
        signals.joint_names,
    )
    with pytest.raises(IdentificationError, match="panda_joint5 never move"):
        identify(prior, noisy, IdentifyOptions(coulomb_epsilon=truth.epsilon))


def test_with_the_prior_policy_the_unseen_are_reported_and_kept_at_the_prior(prior, truth):
    signals = S.signals(truth, duration=6.0, still=(2,))
    options = IdentifyOptions(coulomb_epsilon=truth.epsilon, on_rank_deficiency="prior")
    ident = identify(prior, signals, options)
    assert ident.check.still_joints == ("panda_joint3",)
    unseen = [ident.base.expression(k) for k in ident.check.unseen]
    assert any(e.startswith("viscous.panda_joint3") for e in unseen)
    assert len(ident.seen) == ident.base.rank - len(ident.check.unseen)
    layout = ident.layout
    for group in ("viscous", "coulomb"):
        k = layout.group(group).start + 2
        assert abs(ident.theta[k] - ident.prior[k]) < 1e-5 * ident.scales[k]
    # what the log does see is still found (noise-free): the offsets of the moving joints
    moving = [j for j in range(7) if j != 2]
    found = ident.theta[layout.group("offset")][moving]
    assert np.allclose(found, truth.offset[moving], atol=1e-4)


def test_too_short_a_log_is_refused(prior, truth):
    signals = S.signals(truth, duration=0.04, rate=200.0)  # 8 samples × 7 joints < 69
    with pytest.raises(IdentificationError, match="too short"):
        identify(prior, signals, IdentifyOptions(coulomb_epsilon=truth.epsilon))


def test_a_short_log_that_excites_too_little_names_what_it_misses(prior, truth):
    """Enough equations (30 samples × 7 joints) but a motion too short to separate every
    base parameter: refused, listing base parameters by their expressions."""
    signals = S.signals(truth, duration=0.15, rate=200.0)
    with pytest.raises(IdentificationError, match="cannot see") as err:
        identify(prior, signals, IdentifyOptions(coulomb_epsilon=truth.epsilon, min_motion=0.0))
    assert "panda_link" in str(err.value)


def test_signals_are_checked():
    t = np.arange(5.0)
    good = np.zeros((5, 2))
    with pytest.raises(ShapeError, match="shape"):
        Signals(t, good, good, np.zeros((5, 3)), good, ("a", "b"))
    bad = good.copy()
    bad[3, 1] = np.nan
    with pytest.raises(ShapeError, match=r"tau is not finite at \(3, 1\)"):
        Signals(t, good, good, good, bad, ("a", "b"))
    with pytest.raises(ShapeError, match="increasing"):
        Signals(t[::-1], good, good, good, good, ("a", "b"))


def test_a_model_without_pinocchio_is_refused(truth):
    signals = S.signals(truth, duration=1.0)
    with pytest.raises(ModelError, match="Pinocchio model"):
        identify(load("scara"), signals)


def test_joint_count_mismatch(prior):
    t = np.arange(10.0)
    z = np.zeros((10, 3))
    with pytest.raises(IdentificationError, match="3 joints but the model has 7"):
        identify(prior, Signals(t, z, z, z, z, ("a", "b", "c")))
