"""Metrics on signals with known answers, Theorem 1's report, and the result object."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from ndob.analysis import compute_metrics
from ndob.analysis.metrics import constant_stretches
from ndob.controllers import check_theorem1
from ndob.results import SimulationResult


def synthetic_result() -> SimulationResult:
    """Two joints, 0.1 s sampling; joint 1 holds 1.0 then −1.0 (two 5 s plateaus), joint 2 moves."""
    t = np.arange(0, 10.0, 0.1)
    q_d = np.stack([np.where(t < 5.0, 1.0, -1.0), np.sin(t)], axis=1)
    dq_d = np.stack([np.zeros_like(t), np.cos(t)], axis=1)
    err = np.stack([np.where(t < 5.0, 0.2, 0.4), 0.1 * np.ones_like(t)], axis=1)
    q = q_d - err
    tau = np.ones((len(t), 2)) * [3.0, 4.0]
    tau_d = np.zeros((len(t), 2))
    return SimulationResult(
        t,
        q,
        np.zeros_like(q),
        q_d,
        dq_d,
        tau,
        tau_d,
        tau_d + 0.5,
        np.zeros(len(t)),
        ("a", "b"),
        ("revolute", "prismatic"),
    )


def test_metrics_on_known_signal():
    m = compute_metrics(synthetic_result())
    assert m.steady_state_error[0] == pytest.approx(0.3)  # mean of the two plateaus' 0.2 and 0.4
    assert np.isnan(m.steady_state_error[1])  # a sinusoid never holds still
    assert m.max_error == pytest.approx([0.4, 0.1])
    assert m.rms_error[0] == pytest.approx(np.sqrt((0.2**2 + 0.4**2) / 2))
    assert m.disturbance_rms_error == pytest.approx([0.5, 0.5])
    assert m.control_effort == pytest.approx([3.0, 4.0])


def test_constant_stretches_of_square_wave():
    q_d = np.r_[np.ones(50), -np.ones(50), np.ones(50)]
    assert constant_stretches(q_d, np.zeros(150)) == [(0, 50), (50, 100), (100, 150)]


def test_theorem1_paper_gains_fail_two_conditions():
    with pytest.warns(UserWarning, match="K_v > γI"):
        rep = check_theorem1(16.0, 6.0, 10.0, 10.0, n_joints=4)
    assert rep.kp_spd and rep.kv_spd and rep.alpha_positive
    assert not rep.kv_greater_than_gamma and not rep.lyapunov_positive_definite
    assert rep.min_eig_kv_minus_gamma == pytest.approx(-4.0)
    assert rep.min_eig_lyapunov_matrix == pytest.approx(16 + 60 - 100)


def test_theorem1_good_gains_hold_without_warning():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        rep = check_theorem1([16, 16, 20, 16], 12.0, 10.0, 5.0)
    assert rep.all_hold and rep.failures() == []


def test_theorem1_non_symmetric_gain():
    kp = np.array([[1.0, 2.0], [0.0, 1.0]])
    rep = check_theorem1(kp, 6.0, 1.0, 1.0, warn=False)
    assert not rep.kp_spd


def test_result_round_trip(tmp_path):
    res = synthetic_result()
    frame = res.to_dataframe()
    assert "q[a]" in frame.columns and "tau_hat[b]" in frame.columns and frame.index.name == "t"
    res.save(tmp_path, "case")
    back = SimulationResult.load(tmp_path, "case")
    np.testing.assert_allclose(back.q, res.q)
    np.testing.assert_allclose(back.tau_hat, res.tau_hat)
    assert back.joint_kinds == res.joint_kinds
