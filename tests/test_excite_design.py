"""`design_excitation` and `ndob excite` (issue 18): the designed trajectory keeps every
limit (checked on a fine grid by the reference's own kernel, not the optimiser's basis),
starts at rest, beats a random feasible start, sees every base parameter (rank by numpy
against random states, not the design's QR), reports the cond that Pinocchio's regressor
gives, and its `excitation.toml` runs as a scenario's reference."""

from __future__ import annotations

import math
import tomllib

import numpy as np
import pinocchio as pin
import pytest

import excite_support as S
from ndob.errors import ConfigError
from ndob.identify.excite import design_excitation
from ndob.models import load


def _fine(reference, points: int = 20000):
    t = np.linspace(0.0, reference.period, points)
    rows = [reference.evaluate(float(s)) for s in t]
    return (
        np.array([r.position for r in rows]),
        np.array([r.velocity for r in rows]),
        np.array([r.acceleration for r in rows]),
    )


def _stacked(pm, q, dq, ddq, terms=("viscous", "coulomb", "offset", "armature")):
    """Pinocchio's regressor with the joint terms' columns, built here independently."""
    data = pm.createData()
    n = pm.nv
    blocks = []
    for s in range(q.shape[0]):
        links = pin.computeJointTorqueRegressor(pm, data, q[s], dq[s], ddq[s])
        extra = {
            "viscous": np.diag(dq[s]),
            "coulomb": np.diag(np.sign(dq[s])),
            "offset": np.eye(n),
            "armature": np.diag(ddq[s]),
        }
        blocks.append(np.hstack([links, *(extra[t] for t in terms)]))
    return np.vstack(blocks)


def test_the_panda_design_keeps_every_limit_on_a_fine_grid() -> None:
    result = S.excitation()
    lim = result.limits
    q, dq, ddq = _fine(result.reference)
    assert np.all(q >= lim.usable_lower - 1e-12) and np.all(q <= lim.usable_upper + 1e-12)
    assert np.all(np.abs(dq) <= lim.usable_velocity + 1e-12)
    assert np.all(np.abs(ddq) <= lim.usable_acceleration + 1e-12)
    # each joint is scaled onto its tightest limit: within 0.2 % of it somewhere
    use = np.max(
        [
            np.abs(dq).max(axis=0) / lim.usable_velocity,
            np.abs(ddq).max(axis=0) / lim.usable_acceleration,
            (q.max(axis=0) - result.reference.offset)
            / (lim.usable_upper - result.reference.offset),
            (result.reference.offset - q.min(axis=0))
            / (result.reference.offset - lim.usable_lower),
        ],
        axis=0,
    )
    assert np.all(use > 0.998), use


def test_the_design_starts_and_ends_at_rest_at_its_start_posture() -> None:
    result = S.excitation()
    ref = result.reference
    start, end = ref.evaluate(0.0), ref.evaluate(ref.period)
    np.testing.assert_allclose(start.velocity, 0.0, atol=1e-12)
    np.testing.assert_allclose(start.acceleration, 0.0, atol=1e-12)
    np.testing.assert_allclose(end.position, start.position, atol=1e-12)
    np.testing.assert_allclose(start.position, result.start_posture, atol=1e-15)
    # the closed form q(0) = q0 − Σ b_l / (l ω_f)
    omega = 2 * math.pi * ref.base_frequency
    b = np.array(ref.b)
    q0 = np.array(ref.offset) - (b / (omega * np.arange(1, b.shape[1] + 1))).sum(axis=1)
    np.testing.assert_allclose(result.start_posture, q0, atol=1e-12)


def test_cond_is_below_the_random_start_and_matches_pinocchios_regressor() -> None:
    result = S.excitation()
    assert result.condition_number < 0.2 * result.initial_condition_number
    panda = load("panda")
    pm = panda.pin_model
    ref = result.reference
    k = result.settings["samples_per_period"]
    rows = [ref.evaluate((s + 0.5) * ref.period / k) for s in range(k)]
    q, dq, ddq = (
        np.array([getattr(r, f) for r in rows]) for f in ("position", "velocity", "acceleration")
    )
    w = _stacked(pm, q, dq, ddq)
    names = [
        f"{pm.names[j]}.{p}"
        for j in range(1, 8)
        for p in ("m", "mc_x", "mc_y", "mc_z", "I_xx", "I_xy", "I_yy", "I_xz", "I_yz", "I_zz")
    ]
    names += [
        f"{pm.names[j + 1]}.{t}"
        for t in ("viscous", "coulomb", "offset", "armature")
        for j in range(7)
    ]
    cols = [names.index(c) for c in result.base_columns]
    sigma = np.linalg.svd(w[:, cols], compute_uv=False)
    assert sigma[0] / sigma[-1] == pytest.approx(result.condition_number, rel=1e-9)


def test_the_design_has_full_base_rank() -> None:
    """Rank over one designed period = rank over 300 random states (numpy's SVD rank)."""
    result = S.excitation()
    pm = load("panda").pin_model
    q, dq, ddq = _fine(result.reference, 200)
    rng = np.random.default_rng(0)
    lo, hi = pm.lowerPositionLimit, pm.upperPositionLimit
    qr = rng.uniform(lo, hi, (300, 7))
    dqr = rng.uniform(-2, 2, (300, 7))
    ddqr = rng.uniform(-5, 5, (300, 7))
    rank_random = np.linalg.matrix_rank(_stacked(pm, qr, dqr, ddqr))
    assert rank_random == len(result.base_columns) == 69
    assert np.linalg.matrix_rank(_stacked(pm, q, dq, ddq)) == rank_random


def test_same_seed_same_design_and_the_model_limits_are_used() -> None:
    ur5 = load("ur5")
    kwargs = dict(
        harmonics=2,
        base_frequency=0.5,
        acceleration_limits=5.0,
        margin=0.0,
        offset="middle",
        seed=11,
        restarts=1,
        samples_per_period=12,
        max_iterations=5,
        joint_terms=(),
    )
    a, b = design_excitation(ur5, **kwargs), design_excitation(ur5, **kwargs)
    assert a.reference == b.reference and a.condition_number == b.condition_number
    assert a.limits.sources == {
        "position": "the robot file",
        "velocity": "the robot file",
        "acceleration": "given",
    }
    np.testing.assert_array_equal(a.limits.velocity, ur5.pin_model.velocityLimit)
    c = design_excitation(ur5, **{**kwargs, "seed": 12})
    assert c.reference != a.reference


@pytest.mark.parametrize(
    ("change", "key"),
    [
        ({"harmonics": 1}, "harmonics"),
        ({"margin": 1.0}, "margin"),
        ({"offset": [9.0] * 6}, "offset"),
        ({"offset": "centre"}, "offset"),
        ({"acceleration_limits": [1.0] * 5}, "acceleration_limits"),
        ({"acceleration_limits": -1.0}, "acceleration_limits"),
        ({"samples_per_period": 4}, "samples_per_period"),
        ({"joint_terms": ("stiction",)}, "joint_terms"),
        ({"position_limits": ([1.0] * 6, [0.0] * 6)}, "position_limits"),
    ],
)
def test_bad_arguments_are_refused_naming_them(change, key) -> None:
    kwargs = dict(
        harmonics=2,
        base_frequency=0.5,
        acceleration_limits=5.0,
        margin=0.1,
        offset="middle",
        seed=1,
    )
    with pytest.raises(ConfigError, match=key):
        design_excitation(load("ur5"), **{**kwargs, **change})


def test_a_robot_without_limits_asks_for_them() -> None:
    with pytest.raises(ConfigError, match="position_limits"):
        design_excitation(
            load("puma560"),
            harmonics=2,
            base_frequency=0.5,
            acceleration_limits=5.0,
            margin=0.1,
            offset="middle",
            seed=1,
        )


def test_ndob_excite_writes_a_reference_that_a_scenario_runs(tmp_path) -> None:
    """The CLI on a small design; its excitation.toml pasted into a scenario that is then
    validated, built and run (compiled), starting at rest at the start posture."""
    from ndob.cli import main
    from ndob.scenario import validate
    from ndob.scenario.build import run_case

    config = tmp_path / "excite.toml"
    config.write_text(
        'model = "panda"\nharmonics = 3\nbase_frequency = 0.25\noffset = "middle"\n'
        "margin = 0.2\nacceleration_limits = [15, 7.5, 10, 12.5, 15, 20, 20]\nseed = 2\n"
        "restarts = 1\nsamples_per_period = 16\nmax_iterations = 10\n"
    )
    out = tmp_path / "out"
    assert main(["excite", str(config), "--out", str(out)]) == 0
    for name in ("excitation.toml", "report.md", "excitation.png", "excitation.svg"):
        assert (out / name).is_file(), name
    report = (out / "report.md").read_text()
    assert "the middle of the position limits" in report and "samples_per_period | 16" in report
    snippet = tomllib.loads((out / "excitation.toml").read_text())
    scenario_text = (
        '[scenario]\nname = "excite"\n[simulation]\nduration = 0.2\ncontrol_period = 1e-3\n'
        'plant_step = 5e-4\n[plant]\nmodel = "panda"\n[controller]\nmodel = "panda"\n'
        'law = "computed_torque"\nkp = 2500.0\nkv = 100.0\n'
        '[[disturbance]]\nkind = "stribeck"\ncoulomb = [0.5, 0.5, 0.5, 0.5, 0.2, 0.2, 0.2]\n'
        "static = [0.8, 0.8, 0.8, 0.8, 0.3, 0.3, 0.3]\nviscous = 0.2\nstribeck_velocity = 0.05\n"
        '[cases.ctc]\nobserver = "none"\n'
    )
    raw = tomllib.loads(scenario_text)
    raw["reference"] = snippet["reference"]
    scenario = validate(raw, "excite-scenario")
    result = run_case(scenario, "ctc")
    assert result.metadata["path"] == "compiled" and not result.diverged
    first = np.array(snippet["reference"]["offset"])
    assert first.shape == (7,)
    comment = (out / "excitation.toml").read_text().splitlines()[3]
    posture = np.array(tomllib.loads("x = " + comment.lstrip("# "))["x"])
    np.testing.assert_allclose(result.q_d[0], posture, atol=1e-12)
    np.testing.assert_allclose(result.dq_d[0], 0.0, atol=1e-12)
    np.testing.assert_allclose(result.q[0], posture, atol=1e-12)


def test_the_cli_refuses_bad_files_in_one_line(tmp_path, capsys) -> None:
    from ndob.cli import main

    config = tmp_path / "excite.toml"
    config.write_text(
        'model = "scara"\nharmonics = 3\nbase_frequency = 0.25\noffset = "middle"\nmargin = 0.1\nacceleration_limits = 5\nseed = 1\n'
    )
    assert main(["excite", str(config), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "model" in err[0] and str(config) in err[0]


def test_excite_help_reads_like_the_readme() -> None:
    import subprocess
    import sys

    proc = subprocess.run(
        [sys.executable, "-m", "ndob.cli", "excite", "--help"],
        capture_output=True,
        text=True,
        check=False,
    )
    assert proc.returncode == 0 and "usage: ndob excite" in proc.stdout and "--out" in proc.stdout
