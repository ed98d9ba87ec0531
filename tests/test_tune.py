"""`ndob.tune` and `ndob tune`: predictions against closed forms, the search's optimality,
the scenario it writes, Theorem 1, the command line, the noise of a log, and the
recommendations measured in the simulated closed loop on the SCARA and the Panda (within
10 % of the predicted delay and τ̂ noise, docs/tuning.md).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from ndob.cli import main
from ndob.controllers import check_theorem1
from ndob.errors import ConfigError
from ndob.models.planar import uniform_rods
from ndob.scenario import build_case, load_scenario
from ndob.tune import FRACTION, Requirement, Setup, crossing_time, predict, setup_for_model, tune
from ndob.tune.families import family
from ndob.tune.noise import second_difference_std
from ndob.tune.search import recommend
from ndob.tune.verify import verify

T = 1e-3
SIGMA_Q, SIGMA_V = 1e-5, 2e-3


def rod_setup() -> Setup:
    rod = uniform_rods(1, 1.0, 1.0, gravity_in_plane=False)
    from ndob.controllers import ComputedTorque

    return Setup(rod, [0.0], T, ComputedTorque.create(rod, 100.0, 20.0), SIGMA_Q, SIGMA_V)


def _law_radius() -> float:
    from ndob.analysis.sampled import computed_torque_radius

    return computed_torque_radius(100.0, 20.0, T)


# ---- closed forms on one joint of constant inertia m = 1/3 ----


def test_first_order_momentum_delay_and_noise_closed_forms() -> None:
    """r_k = (1 − (1 − ωT)^k) Δ, so the 63 % crossing is at k* = ln(1 − F)/ln(1 − ωT)
    (interpolated); with white velocity noise ε_{k+1} = (1 − ωT) ε_k − ωT m n_k and
    r_k = ω (ε_k + m n_k), so σ_r = ω m σ_v (2/(2 − ωT))^{1/2}."""
    setup = rod_setup()
    m = 1.0 / 3.0
    for w in (5.0, 40.0, 300.0):
        p = predict(family("momentum").build(setup, w), w, setup, np.ones(1), 5.0)
        k = np.arange(2000)
        response = 1.0 - (1.0 - w * T) ** k
        want = crossing_time(response[:, None], np.array([FRACTION]), T)[0]
        assert p.delay == pytest.approx(want, rel=1e-9)
        assert p.noise[0] == pytest.approx(w * m * SIGMA_V * math.sqrt(2 / (2 - w * T)), rel=1e-9)
        # the observer's own margin is its recursion's, 1 − |1 − ωT|; the whole loop's
        # is the law's (K_p = 100, K_v = 20: poles near 0.99) wherever those are slower
        assert p.observer_margin == pytest.approx(1.0 - abs(1.0 - w * T), rel=1e-6)
        assert p.margin == pytest.approx(min(p.observer_margin, 1.0 - _law_radius()), rel=1e-9)


def test_first_order_momentum_detection_delay_closed_form() -> None:
    """The detection delay is the crossing of θ = h σ_τ̂ by the same sequence."""
    setup = rod_setup()
    m, w, h, step = 1.0 / 3.0, 40.0, 5.0, 0.5
    p = predict(family("momentum").build(setup, w), w, setup, np.full(1, step), h)
    theta = h * w * m * SIGMA_V * math.sqrt(2 / (2 - w * T))
    response = step * (1.0 - (1.0 - w * T) ** np.arange(2000))
    want = crossing_time(response[:, None], np.array([theta]), T)[0]
    assert p.detection_delay == pytest.approx(want, rel=1e-9)


def test_crossing_time_interpolates_between_instants() -> None:
    values = np.array([[0.0, 0.0], [0.5, -0.2], [1.0, -0.6]])
    np.testing.assert_allclose(crossing_time(values, np.array([0.75, -0.4]), 0.1), [0.15, 0.15])
    assert crossing_time(values, np.array([2.0, -0.1]), 0.1)[0] == math.inf


def test_the_search_returns_the_edge_of_the_requirement() -> None:
    """The smallest ω meeting a delay (a 0.2 % smaller one fails it) and the largest meeting
    a noise floor (a 0.2 % larger one fails it)."""
    setup = rod_setup()
    fam = family("momentum2")
    delay = Requirement("delay", 0.04)
    rec = recommend(fam, setup, delay)
    assert rec.prediction.delay <= 0.04
    assert not delay.met(
        predict(fam.build(setup, rec.bandwidth / 1.002), 1.0, setup, np.ones(1), 5)
    )
    noise = Requirement("noise", 0.01)
    rec = recommend(fam, setup, noise)
    assert rec.prediction.worst_noise <= 0.01
    assert not noise.met(
        predict(fam.build(setup, rec.bandwidth * 1.002), 1.0, setup, np.ones(1), 5)
    )


def test_an_impossible_requirement_says_what_the_best_is() -> None:
    rec = recommend(family("eso"), rod_setup(), Requirement("delay", 1e-4))
    assert not rec.found and "best stable bandwidth" in rec.reason


def test_bad_requirements_are_refused() -> None:
    with pytest.raises(ConfigError, match="requirement must be one of"):
        Requirement("latency", 0.1)  # type: ignore[arg-type]
    with pytest.raises(ConfigError, match="> 0"):
        Requirement("delay", -1.0)
    with pytest.raises(ConfigError, match="non-zero"):
        Requirement("delay", 0.1, step=0.0).steps(3)
    with pytest.raises(ConfigError, match="unknown observer family"):
        family("super_twisting")


# ---- the scenario it writes, and Theorem 1 ----


@pytest.fixture(scope="module")
def scara_result():  # type: ignore[no-untyped-def]
    setup = setup_for_model(
        "scara",
        T,
        kp=100.0,
        kv=20.0,
        q0=[0.3, 0.5, 0.05, 0.0],
        position_std=SIGMA_Q,
        velocity_std=SIGMA_V,
    )
    return tune(setup, Requirement("delay", 0.05))


def test_the_scenario_loads_and_builds_the_recommended_observers(scara_result, tmp_path) -> None:  # type: ignore[no-untyped-def]
    path = tmp_path / "tuned.toml"
    path.write_text(scara_result.scenario_toml())
    scenario = load_scenario(path)
    setup = scara_result.setup
    for rec in scara_result.recommendations:
        case = build_case(scenario, rec.family.kind)
        assert case.settings.control_period == T
        built = case.controller.observer
        mine = rec.family.build(setup, rec.bandwidth)
        assert type(built) is type(mine)
        np.testing.assert_allclose(built.pack().floats, mine.pack().floats, rtol=1e-12)
        np.testing.assert_allclose(case.reference.pack().floats[:4], setup.q0)
        np.testing.assert_allclose(case.settings.noise.velocity_std, SIGMA_V)


def test_theorem1_is_checked_for_the_law_and_the_paper_observer_s_alpha(scara_result) -> None:  # type: ignore[no-untyped-def]
    rec = next(r for r in scara_result.recommendations if r.family.kind == "paper")
    alpha = rec.family.keys(scara_result.setup, rec.bandwidth)["alpha"]
    want = check_theorem1(100.0, 20.0, alpha, 10.0, 4, warn=False)
    assert scara_result.theorem1 == want
    assert "Theorem 1" in scara_result.table()


# ---- the command line ----


def test_cli_writes_the_table_json_and_scenario(tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    out = tmp_path / "tune"
    code = main(
        [
            "tune",
            "--model",
            "scara",
            "--period",
            "1e-3",
            "--kp",
            "100",
            "--kv",
            "20",
            "--position-std",
            "1e-5",
            "--velocity-std",
            "2e-3",
            "--noise",
            "0.05",
            "--families",
            "momentum,kalman",
            "--out",
            str(out),
            "--json",
        ]
    )
    assert code == 0
    data = json.loads(capsys.readouterr().out)
    assert [row["family"] for row in data["families"]] == ["momentum", "kalman"]
    assert all(max(row["noise"]) <= 0.05 for row in data["families"])
    assert (out / "tuning.md").read_text().startswith("Requirement:")
    assert "q₀ = 0," in (out / "tuning.md").read_text()  # the rest point, defaulted, is stated
    load_scenario(out / "tuned.toml")


def test_cli_refuses_a_model_without_its_gains(capsys) -> None:  # type: ignore[no-untyped-def]
    code = main(["tune", "--model", "scara", "--delay", "0.05", "--position-std", "0"])
    assert code == 2
    assert "--model needs --period, --kp, --kv" in capsys.readouterr().err


@pytest.mark.parametrize("kp", ["nan", "1,x", "inf,1,1,1"])
def test_cli_refuses_gains_that_are_not_finite_numbers(kp: str, capsys) -> None:  # type: ignore[no-untyped-def]
    """Bad numbers stop at the argument, naming it, before any loop is built."""
    with pytest.raises(SystemExit) as stop:
        main(["tune", "--model", "scara", "--period", "1e-3", "--kp", kp, "--kv", "20",
              "--position-std", "1e-5", "--velocity-std", "2e-3", "--delay", "0.05"])  # fmt: skip
    assert stop.value.code == 2
    err = capsys.readouterr().err
    assert err.startswith("ndob: error: argument --kp:") and kp in err and "Traceback" not in err


def test_cli_takes_the_loop_from_a_scenario(capsys) -> None:  # type: ignore[no-untyped-def]
    from ndob.scenario import bundled_scenario

    code = main(
        [
            "tune",
            "--scenario",
            str(bundled_scenario("compare_scara")),
            "--delay",
            "0.05",
            "--families",
            "momentum",
            "--json",
        ]
    )
    assert code == 0
    data = json.loads(capsys.readouterr().out)
    assert data["velocity_std"] == [2e-3] * 4 and data["control_period"] == 1e-3


def test_cli_takes_the_noise_from_a_log(capsys) -> None:  # type: ignore[no-untyped-def]
    """The bundled UR10 log (ext_observer): σ_q, σ_q̇ are its second differences over √6."""
    from ndob.logs.info import load_any

    mapping = Path(__file__).resolve().parents[1] / "src/ndob/data/ur10/link4.toml"
    code = main(
        [
            "tune",
            "--model",
            "ur10",
            "--period",
            "0.01",
            "--kp",
            "25",
            "--kv",
            "10",
            "--q0",
            "0,-1.5708,0,-1.5708,0,0",
            "--log",
            str(mapping),
            "--delay",
            "0.5",
            "--families",
            "momentum",
            "--json",
        ]
    )
    assert code == 0
    data = json.loads(capsys.readouterr().out)
    log = load_any(str(mapping), None)
    np.testing.assert_allclose(data["position_std"], second_difference_std(log.q))
    np.testing.assert_allclose(data["velocity_std"], second_difference_std(log.dq))


def test_the_noise_of_a_log_is_its_second_difference_over_root_six() -> None:
    rng = np.random.default_rng(3)
    t = np.arange(20000) * T
    smooth = np.column_stack((np.sin(2 * t), 0.3 * np.cos(5 * t)))
    noisy = smooth + rng.standard_normal(smooth.shape) * np.array([1e-3, 4e-3])
    np.testing.assert_allclose(second_difference_std(noisy), [1e-3, 4e-3], rtol=0.03)


# ---- the recommendation measured in the simulated loop ----


@pytest.mark.parametrize(
    ("robot", "q0", "families"),
    [
        ("scara", [0.3, 0.5, 0.05, 0.0], ("momentum", "eso", "kalman")),
        ("panda", [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785], ("momentum2", "kalman")),
    ],
)
def test_measured_delay_and_noise_are_within_ten_percent_of_the_prediction(
    robot: str, q0: list[float], families: tuple[str, ...]
) -> None:
    setup = setup_for_model(
        robot, T, kp=100.0, kv=20.0, q0=q0, position_std=SIGMA_Q, velocity_std=SIGMA_V
    )
    result = tune(setup, Requirement("delay", 0.05, step=0.1), families=families)
    checks = verify(result, delay_duration=0.3, noise_duration=12.0)
    assert [c.family for c in checks] == list(families)
    for c in checks:
        assert c.delay_error < 0.1, c
        assert c.noise_error < 0.1, c
