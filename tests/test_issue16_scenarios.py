"""Issue 16, scenario and API items: empty stage tables (8), `[compare]` refused up front (9,
13), huge mismatch factors (12a), exact-sign friction under adaptive steps (14), messages
that name the key (15) and the public API's exception types (16)."""

from __future__ import annotations

import tomllib

import pytest

from ndob.errors import ConfigError
from ndob.scenario import bundled_scenario
from ndob.scenario.load import validate


def paper() -> dict:
    return tomllib.loads(bundled_scenario("paper_scara").read_text())


# --------------------------------------------------------------------------- item 8

#: The defaults docs/sensing.md states for each stage kind (typed from the page, not read
#: from the code): an empty table must mean exactly these.
DOCUMENTED = {
    ("sensing", "encoder"): {"counts_per_revolution": 2**18, "linear_resolution": 1e-6},
    ("sensing", "velocity"): {"method": "backward_difference"},
    ("actuation", "low_pass"): {"cutoff": 100.0, "discretization": "exact"},
}


@pytest.mark.parametrize("side, kind", sorted(DOCUMENTED))
@pytest.mark.parametrize("table", [{}, {"enabled": True}], ids=["empty", "enabled only"])
def test_an_empty_stage_table_is_the_stage_with_its_documented_defaults(side, kind, table):
    raw = paper()
    raw[side] = {kind: dict(table)}
    section = getattr(validate(raw, "s.toml"), side).tables
    assert section[kind]["enabled"] is True
    for key, value in DOCUMENTED[(side, kind)].items():
        assert section[kind][key] == value, key


@pytest.mark.parametrize("side, kind", sorted(DOCUMENTED))
def test_an_empty_stage_table_loads_as_the_spelled_out_one(side, kind):
    empty, spelled = paper(), paper()
    empty[side] = {kind: {}}
    spelled[side] = {kind: dict(DOCUMENTED[(side, kind)])}
    assert getattr(validate(empty, "s.toml"), side) == getattr(validate(spelled, "s.toml"), side)


def test_a_comparison_case_with_an_empty_stage_table_is_parsed():
    from ndob.compare.design import parse_design

    raw = tomllib.loads(bundled_scenario("paper_encoder").read_text())
    raw["compare"]["cases"]["encoder"]["sensing"] = {"encoder": {}}
    design = parse_design(validate(raw, "s.toml"))
    stage = design.case("encoder").sensing["encoder"]
    assert stage["enabled"] is True
    assert stage["counts_per_revolution"] == 2**18


def test_a_preset_stage_given_as_an_empty_table_keeps_the_preset_values():
    raw = paper()
    raw["actuation"] = {"preset": "franka_panda", "low_pass": {}}
    raw["simulation"]["torque_limit"] = 50.0  # the preset's are for 7 joints
    section = validate(raw, "s.toml").actuation.tables
    from ndob.sensing.presets import preset

    for kind, keys in preset("franka_panda").tables("actuation").items():
        for key, value in keys.items():  # the preset's values, not the kind's defaults
            assert section[kind][key] == value, (kind, key)


def test_a_stage_kind_with_a_required_key_refuses_an_empty_table_naming_the_key():
    from dataclasses import replace

    from ndob.registry import default
    from ndob.scenario.fields import REQUIRED, Field

    base = default().get_kind("sensor", "delay")
    needy = replace(base, name="needy", fields={"samples": Field(REQUIRED, "integer", low=0)})
    raw = paper()
    raw["sensing"] = {"needy": {}}
    with pytest.raises(ConfigError, match=r"\[sensing\.needy\]: required key 'samples'"):
        validate(raw, "s.toml", default().extended(needy))


# --------------------------------------------------------------------------- item 12a


@pytest.mark.parametrize("section", ["controller", "plant"])
@pytest.mark.parametrize("factor", [1e300, 1e-300, 1e200])
def test_an_absurd_mass_scale_is_refused_naming_the_key(section, factor):
    from ndob.scenario.build import build_case

    raw = paper()
    raw[section]["mass_scale"] = factor
    with pytest.raises(ConfigError, match=rf"s\.toml \[{section}\] mass_scale"):
        build_case(validate(raw, "s.toml"), "dob")


def test_the_api_refuses_an_absurd_mismatch_factor():
    from ndob.errors import ModelError
    from ndob.models import Scara, scaled

    with pytest.raises(ModelError, match="mass_factors must lie in"):
        scaled(Scara(), 1e300)
    assert scaled(Scara(), 1e6).n_joints == 4  # the bound itself is allowed


@pytest.mark.parametrize(
    "mass",
    [[[1e308, 5e307], [5e307, 1e308]], [[1e-300]], [[float("nan")]], [[-1.0]], [[0.0]]],
    ids=["near the largest float", "tiny", "nan", "negative", "singular"],
)
def test_the_sampled_check_names_a_mass_matrix_it_cannot_evaluate(mass):
    import numpy as np

    from ndob.analysis.sampled import check

    with pytest.raises(ConfigError, match="sampled-loop check"):
        check(np.array(mass), 16.0, 6.0, 10.0, 10.0, 1e-3, -1.0, False)


def test_the_sampled_check_still_finds_the_puma_wrist_instability():
    """The guard does not change a finite answer: a light joint (λ = 4e-5) at α = 20,
    T = 1 ms is unstable with forward Euler (module docs of ndob.analysis.sampled)."""
    import numpy as np

    from ndob.analysis.sampled import check

    found = check(np.diag([1.0, 4e-5]), 16.0, 6.0, 20.0, 10.0, 1e-3, -1.0, False)
    assert found is not None and found.joint == 1


# --------------------------------------------------------------------------- items 9 and 13


def compare_scara() -> dict:
    return tomllib.loads(bundled_scenario("compare_scara").read_text())


def design_error(raw: dict) -> str:
    from ndob.compare.design import parse_design

    with pytest.raises(ConfigError) as info:
        parse_design(validate(raw, "s.toml"))
    return str(info.value)


BAD_LAWS = [
    ("computed_torque", "kp", -1.0, "K_p must be positive definite"),
    ("slotine_li", "lambda", -1.0, "lambda"),
    ("slotine_li", "kd", [130.0, 25.0], "kd"),
    ("slotine_li", "kd", [[1.0, 2.0, 0, 0], [0, 1.0, 0, 0], [0, 0, 1.0, 0], [0, 0, 0, 1.0]], "kd"),
]


@pytest.mark.parametrize("law, key, value, words", BAD_LAWS)
def test_a_bad_comparison_law_gain_is_refused_naming_its_compare_table(law, key, value, words):
    raw = compare_scara()
    raw["compare"]["laws"][law][key] = value
    text = design_error(raw)
    assert text.startswith(f"s.toml [compare.laws.{law}]: "), text
    assert words in text and "[controller]" not in text


def test_a_comparison_term_of_the_wrong_length_is_refused_naming_the_case():
    raw = compare_scara()
    raw["compare"]["cases"]["step"]["terms"][0]["after"] = [4.0, 2.0]
    text = design_error(raw)
    assert "[compare.cases.step]" in text and "'after' has 2 entries" in text
    assert text.count("[compare.cases.step]") == 1  # not prefixed twice


def test_a_comparison_case_mass_scale_outside_the_model_range_is_refused():
    raw = compare_scara()
    raw["compare"]["cases"]["step"]["mass_scale"] = 1e300
    assert "[compare.cases.step]" in design_error(raw)


def test_an_observer_key_the_bandwidth_overrides_is_refused_naming_both():
    raw = compare_scara()
    raw["compare"]["observer_keys"]["momentum"] = {"gain": -1.0}
    text = design_error(raw)
    assert "[compare.observer_keys.momentum]" in text
    assert "'gain'" in text and "bandwidth" in text


def test_an_observer_key_the_bandwidth_tuning_uses_is_accepted():
    """derivative_bound sets the super-twisting gains beside the bandwidth (the bundled
    file gives it), and a key equal to its default changes nothing to refuse."""
    from ndob.compare.design import parse_design

    raw = compare_scara()
    raw["compare"]["observer_keys"]["momentum"] = {"gain": 10.0}
    design = parse_design(validate(raw, "s.toml"))
    assert ("derivative_bound", 50.0) in next(
        m.observer_keys for m in design.methods if m.observer == "super_twisting"
    )


@pytest.mark.parametrize("settle", [4.0, 5.0, 100.0])
def test_a_settle_time_not_shorter_than_the_run_is_refused(settle):
    raw = compare_scara()  # duration 4 s
    raw["compare"]["settle"] = settle
    text = design_error(raw)
    assert "settle" in text and "duration" in text


def test_ndob_compare_refuses_a_bad_law_gain_before_any_run(tmp_path):
    import fuzz_support as fz

    raw = compare_scara()
    raw["compare"]["laws"]["computed_torque"]["kp"] = -1.0
    file = tmp_path / "s.toml"
    file.write_text(fz.dumps(raw))
    out = tmp_path / "out"
    res = fz.call_main(["compare", str(file), "--out", str(out), "--quiet"])
    assert res.exc is None and res.code == 2, res.brief()
    assert len(res.lines) == 1 and res.lines[0].startswith("ndob: error:"), res.stderr
    assert "[compare.laws.computed_torque]" in res.lines[0]
    assert not (out / "results.parquet").exists()


# --------------------------------------------------------------------------- item 14


def test_exact_sign_friction_under_solve_ivp_warns_before_the_run():
    """With warnings as errors the warning stops `simulate` before anything runs: a
    0.2 s run of this loop once took over 200 s, this returns at once."""
    import warnings

    from conftest import paper_controller, paper_reference
    from ndob import simulate
    from ndob.disturbances import StribeckFriction
    from ndob.models import Scara
    from ndob.simulation import RigidBodyPlant, SimulationSettings

    settings = SimulationSettings(duration=0.2)
    for plant, mode in (
        (RigidBodyPlant(Scara(), StribeckFriction(), integrator="solve_ivp"), "sampled"),
        (RigidBodyPlant(Scara(), StribeckFriction()), "continuous"),
    ):
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            with pytest.raises(UserWarning, match="smooth_epsilon"):
                simulate(plant, paper_controller(), paper_reference(), settings, mode=mode)


def test_only_exact_sign_friction_under_an_adaptive_integrator_is_flagged():
    from ndob.disturbances import DisturbanceSum, StribeckFriction
    from ndob.models import Scara
    from ndob.simulation import RigidBodyPlant
    from ndob.simulation.checks import exact_sign_terms

    exact, smooth = StribeckFriction(), StribeckFriction(smooth_epsilon=0.01)
    both = DisturbanceSum((smooth, exact))
    assert exact_sign_terms(RigidBodyPlant(Scara(), exact, integrator="solve_ivp"), "sampled")
    assert exact_sign_terms(RigidBodyPlant(Scara(), both), "continuous") == (exact,)
    assert not exact_sign_terms(RigidBodyPlant(Scara(), exact), "sampled")  # RK4: fixed step
    assert not exact_sign_terms(RigidBodyPlant(Scara(), smooth, integrator="solve_ivp"), "x")


# --------------------------------------------------------------------------- item 15


def scara_mujoco() -> dict:
    path = bundled_scenario("scara_mujoco")
    raw = tomllib.loads(path.read_text())
    raw["plant"]["mjcf"] = str((path.parent / raw["plant"]["mjcf"]).resolve())
    raw["simulation"]["duration"] = 0.01
    return raw


def test_a_mujoco_timestep_that_does_not_divide_the_period_names_timestep():
    pytest.importorskip("mujoco")
    from ndob.scenario.build import build_case

    raw = scara_mujoco()
    raw["plant"]["timestep"] = 3e-4
    sc = validate(raw, "s.toml")
    with pytest.raises(ConfigError) as info:
        build_case(sc, next(iter(sc.cases)))
    text = str(info.value)
    assert text.startswith("s.toml [plant]:") and "timestep" in text
    assert "plant_step" not in text


@pytest.mark.parametrize("kind", ["lugre", "dahl"])
def test_a_bristle_friction_on_a_mujoco_plant_names_the_backend(kind):
    pytest.importorskip("mujoco")
    from ndob.scenario.build import build_case

    raw = scara_mujoco()
    raw["disturbance"][0] = {"kind": kind}
    sc = validate(raw, "s.toml")
    with pytest.raises(ConfigError) as info:
        build_case(sc, next(iter(sc.cases)))
    text = str(info.value)
    assert f"[[disturbance]] #1 ({kind})" in text and "[plant] backend" in text


def test_the_api_names_a_mujoco_plant_step_timestep():
    pytest.importorskip("mujoco")
    from conftest import paper_controller, paper_reference
    from ndob import simulate
    from ndob.simulation import SimulationSettings
    from ndob.simulation.mujoco_plant import MujocoPlant

    plant = MujocoPlant.from_mjcf(scara_mujoco()["plant"]["mjcf"], timestep=3e-4)
    with pytest.raises(ConfigError, match="whole multiple of MuJoCo timestep"):
        simulate(
            plant, paper_controller(), paper_reference(), SimulationSettings(0.01), path="python"
        )


# --------------------------------------------------------------------------- item 16 (API)


@pytest.fixture
def loop():
    from conftest import paper_controller, paper_disturbance, paper_reference
    from ndob.models import Scara
    from ndob.simulation import RigidBodyPlant, SimulationSettings

    plant = RigidBodyPlant(Scara(), paper_disturbance(0.01))
    return plant, paper_controller(), paper_reference(), SimulationSettings(duration=0.01)


def test_simulate_without_a_plant_is_a_type_error_saying_what_it_wants(loop):
    from ndob import simulate
    from ndob.errors import ArgumentTypeError, NdobError

    assert issubclass(ArgumentTypeError, TypeError) and issubclass(ArgumentTypeError, NdobError)
    _, controller, reference, settings = loop
    with pytest.raises(ArgumentTypeError, match="plant must be a plant .*RigidBodyPlant"):
        simulate(None, controller, reference, settings)


def test_simulate_with_a_bare_law_says_how_to_wrap_it(loop):
    from ndob import simulate

    plant, controller, reference, settings = loop
    with pytest.raises(TypeError, match=r"DisturbanceCompensated\.without_observer\(law\)"):
        simulate(plant, controller.law, reference, settings)
    with pytest.raises(TypeError, match="reference must be"):
        simulate(plant, controller, "square", settings)


def test_simulate_refuses_metadata_that_is_not_a_dict(loop):
    from ndob import simulate

    with pytest.raises(TypeError, match="metadata must be a dict"):
        simulate(*loop, metadata="x")


@pytest.mark.parametrize("threads", [0, -1, 10**6])
def test_simulate_batch_refuses_a_thread_count_out_of_range(loop, threads):
    from ndob import simulate_batch

    with pytest.raises(ConfigError, match="threads must be from 1 to"):
        simulate_batch([loop], threads=threads)


def test_simulate_batch_refuses_a_thread_count_of_the_wrong_type(loop):
    from ndob import simulate_batch

    with pytest.raises(TypeError, match="threads must be a whole number"):
        simulate_batch([loop], threads="2")


@pytest.mark.parametrize(
    "loops", [["x"], [(1, 2)], "abc", 5], ids=["str item", "pair", "str", "int"]
)
def test_simulate_batch_refuses_items_that_are_not_loops(loops):
    from ndob import simulate_batch

    with pytest.raises(TypeError, match="loops"):
        simulate_batch(loops)


def test_simulate_batch_names_the_bad_part_of_a_loop(loop):
    from ndob import simulate_batch

    plant, controller, reference, settings = loop
    with pytest.raises(TypeError, match=r"loops\[1\]: controller is a bare control law"):
        simulate_batch([loop, (plant, controller.law, reference, settings)])


def test_the_divergence_report_names_the_recorded_signal_that_was_non_finite():
    """A record (series × instants × joints) whose last instant has τ̂ NaN at joint q3:
    the report names τ̂ and q3, not the first joint the NaN reached."""
    import numpy as np

    from ndob.results import SERIES
    from ndob.simulation.checks import non_finite_origin

    record = np.zeros((len(SERIES), 3, 4))
    record[SERIES.index("tau_hat"), 1, 2] = np.nan
    text = non_finite_origin(record, 2, ("q1", "q2", "q3", "q4"), 1e-3)
    assert "non-finite" in text and "τ̂ at q3" in text and "t = 0.001 s" in text
    assert "q1" not in text
    clean = non_finite_origin(np.zeros((len(SERIES), 3, 4)), 2, ("a", "b", "c", "d"), 1e-3)
    assert "integration over that period overflowed" in clean


def test_a_run_that_turns_non_finite_says_so_and_which_signal(loop):
    """A step of q_d to 1e308 makes K_p Δq overflow: the command is infinite at every joint
    before the state is."""
    from ndob import simulate
    from ndob.errors import SimulationDiverged
    from ndob.references import Step

    plant, controller, _, settings = loop
    reference = Step.create([0.0] * 4, [1e308] * 4, [0.0005] * 4)
    with pytest.raises(SimulationDiverged) as info:
        simulate(plant, controller, reference, settings, path="python")
    text = str(info.value)
    assert "the state became non-finite" in text
    assert "the command τ" in text
