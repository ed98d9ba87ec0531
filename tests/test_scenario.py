"""Scenario files: validation errors name the key and the file; the bundled file shows every default."""

from __future__ import annotations

import tomllib

import pytest

from ndob.errors import ConfigError
from ndob.scenario import build_case, bundled_scenario, load_scenario, schema


def write(tmp_path, text: str):
    path = tmp_path / "s.toml"
    path.write_text(text)
    return path


MINIMAL = """
[reference]
kind = "square"
amplitude = [0.5, 0.5, 0.1, 0.5]
period = 10.0
"""


def test_paper_scenario_loads_and_builds():
    sc = load_scenario(bundled_scenario("paper_scara"))
    assert list(sc.cases) == ["ctc", "dob", "dob_printed_sign"]
    case = build_case(sc, "dob")
    assert case.plant.model is not case.controller.model  # separate objects, even when equal
    assert case.controller.observer.coupling_sign == "corrected"
    assert build_case(sc, "dob_printed_sign").controller.observer.coupling_sign == "printed"


def test_bundled_file_spells_out_every_default():
    from ndob.registry import default

    raw = tomllib.loads(bundled_scenario("paper_scara").read_text())
    kinds = default()
    law = kinds.get_kind("law", raw["controller"]["law"])
    for section in ("simulation", "noise", "plant"):
        assert set(raw[section]) == set(schema.allowed(section)), section
    assert set(raw["controller"]) == set(schema.allowed("controller")) | set(law.fields)
    for case in raw["cases"].values():
        observer = kinds.get_kind("observer", case["observer"])
        expected = {"observer", *observer.fields, *schema.CASE_EXTRA, *law.fields}
        assert set(case) == expected
    for term in raw["disturbance"]:
        assert set(term) == {"kind", *kinds.get_kind("disturbance", term["kind"]).fields}


def test_unknown_key_names_key_and_file(tmp_path):
    path = write(tmp_path, MINIMAL + "\n[simulation]\ncontrol_perod = 0.001\n")
    with pytest.raises(ConfigError, match=r"s\.toml \[simulation\]: unknown key 'control_perod'"):
        load_scenario(path)


def test_unknown_section_and_kind(tmp_path):
    with pytest.raises(ConfigError, match="unknown section 'simulatoin'"):
        load_scenario(write(tmp_path, MINIMAL + "\n[simulatoin]\n"))
    with pytest.raises(ConfigError, match="reference kind 'triangle' is not one of square"):
        load_scenario(write(tmp_path, '[reference]\nkind = "triangle"\n'))


def test_type_and_value_errors(tmp_path):
    with pytest.raises(ConfigError, match="'duration' must be a number"):
        load_scenario(write(tmp_path, MINIMAL + '\n[simulation]\nduration = "long"\n'))
    with pytest.raises(ConfigError, match="whole multiple"):
        load_scenario(write(tmp_path, MINIMAL + "\n[simulation]\nplant_step = 3e-4\n"))
    with pytest.raises(ConfigError, match="required key 'amplitude'"):
        load_scenario(write(tmp_path, '[reference]\nkind = "square"\nperiod = 1.0\n'))
    with pytest.raises(ConfigError, match="not valid TOML"):
        load_scenario(write(tmp_path, "[reference\n"))
    with pytest.raises(ConfigError, match="does not exist"):
        load_scenario(tmp_path / "missing.toml")


def test_joint_count_mismatch_between_reference_and_model(tmp_path):
    sc = load_scenario(
        write(tmp_path, '[reference]\nkind = "square"\namplitude = [0.5, 0.5]\nperiod = 1.0\n')
    )
    with pytest.raises(ConfigError, match="'amplitude' has 2 entries but the robot has 4 joints"):
        build_case(sc, "default")


def test_non_spd_gain_in_file(tmp_path):
    sc = load_scenario(write(tmp_path, MINIMAL + "\n[controller]\nkp = -3.0\n"))
    with pytest.raises(ConfigError, match="K_p must be positive definite"):
        build_case(sc, "default")


@pytest.mark.parametrize(
    "name", ["paper_scara", "scara_mujoco", "puma560_payload", "stanford_payload", "panda_payload"]
)
def test_every_bundled_scenario_builds_each_case(name):
    sc = load_scenario(bundled_scenario(name))
    for case in sc.cases:
        built = build_case(sc, case)
        assert built.plant.model.n_joints == built.controller.n_joints


def test_gain_vector_of_wrong_length_names_the_problem(tmp_path):
    sc = load_scenario(write(tmp_path, MINIMAL + "\n[controller]\nkp = [16.0, 16.0, 16.0]\n"))
    with pytest.raises(
        ConfigError, match=r"s\.toml \[controller\]: K_p as a diagonal must have 4 entries, got 3"
    ):
        build_case(sc, "default")


def test_plant_and_controller_with_different_joint_counts(tmp_path):
    text = MINIMAL + '\n[plant]\nmodel = "panda"\n'
    with pytest.raises(
        ConfigError, match="plant model has 7 joints but the controller model has 4"
    ):
        build_case(load_scenario(write(tmp_path, text)), "default")


def test_declared_friction_becomes_a_friction_term(tmp_path):
    """The PUMA's friction declared in its model becomes ndob's Stribeck term (Pinocchio's
    dynamics ignore it); the numbers are the model's own declaration."""
    from ndob.disturbances import StribeckFriction
    from ndob.models import load

    text = (
        '[reference]\nkind = "sinusoid"\namplitude = [0.1, 0.1, 0.1, 0.1, 0.1, 0.1]\n'
        'frequency = 0.2\n\n[plant]\nmodel = "puma560"\n\n[controller]\nmodel = "puma560"\n\n'
        '[[disturbance]]\nkind = "declared_friction"\n'
    )
    case = build_case(load_scenario(write(tmp_path, text)), "default")
    term = case.plant.disturbance
    assert isinstance(term, StribeckFriction)
    declared = load("puma560").declared_friction
    assert term.coulomb == pytest.approx(declared.coulomb) and term.viscous == pytest.approx(
        declared.viscous
    )
    assert max(term.coulomb) > 1.0  # the PUMA declares real (gear-reflected) friction
