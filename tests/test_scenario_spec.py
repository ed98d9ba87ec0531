"""A scenario is read once into a frozen `Scenario`: its sections are the schema's keys, its
data round-trips, and the stores' fingerprints are those of the file's layout."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest

from ndob.errors import ConfigError
from ndob.scenario import Scenario, build_case, bundled_scenario, load_scenario, schema
from ndob.scenario.spec import NoiseSpec, RobotSpec, SimulationSpec
from ndob.sweep.design import revalidate

BUNDLED = sorted(p.stem for p in bundled_scenario("paper_scara").parent.glob("*.toml"))


@pytest.mark.parametrize("name", BUNDLED)
def test_a_scenario_round_trips_through_its_data(name: str) -> None:
    sc = load_scenario(bundled_scenario(name))
    data = sc.to_dict()
    assert Scenario.from_dict(data) == sc
    assert revalidate(data) == sc  # the data validates again to the same scenario
    assert list(data)[:11] == [
        "source", "scenario", "simulation", "noise", "plant", "sensing", "actuation",
        "controller", "reference", "disturbance", "cases",
    ]  # fmt: skip


def test_the_sections_are_the_schema_keys() -> None:
    names = {cls: [f.name for f in dataclasses.fields(cls)] for cls in (SimulationSpec, NoiseSpec)}
    assert names[SimulationSpec] == list(schema.SIMULATION)
    assert names[NoiseSpec] == list(schema.NOISE)
    assert [f.name for f in dataclasses.fields(RobotSpec)] == list(schema.ROBOT)


def test_a_scenario_is_frozen_and_its_data_are_copies() -> None:
    sc = load_scenario(bundled_scenario("paper_scara"))
    with pytest.raises(dataclasses.FrozenInstanceError):
        sc.name = "other"  # type: ignore[misc]
    data = sc.to_dict()
    data["simulation"]["duration"] = 1.0
    data["disturbance"][0]["viscous"] = 0.0
    assert sc.simulation.duration == 20.0 and sc.disturbance[0].keys["viscous"] != 0.0
    shorter = dataclasses.replace(sc, simulation=dataclasses.replace(sc.simulation, duration=1.0))
    assert build_case(shorter, "dob").settings.duration == 1.0
    assert build_case(sc, "dob").settings.duration == 20.0


def test_a_case_takes_its_own_gains_and_the_controllers_others(tmp_path: Path) -> None:
    path = tmp_path / "s.toml"
    path.write_text(
        '[reference]\nkind = "square"\namplitude = [0.5, 0.5, 0.1, 0.5]\nperiod = 10.0\n'
        "[controller]\nkp = 16.0\nkv = 8.0\n"
        '[cases.ctc]\nobserver = "none"\n[cases.stiff]\nobserver = "none"\nkp = 25.0\nlabel = "K"\n'
    )
    sc = load_scenario(path)
    assert sc.gains("ctc") == (16.0, 8.0) and sc.gains("stiff") == (25.0, 8.0)
    assert sc.cases["stiff"].law_keys == {"kp": 25.0} and sc.cases["stiff"].label == "K"
    assert sc.to_dict()["cases"]["ctc"]["kp"] == []  # "take it from [controller]"
    with pytest.raises(ConfigError, match=r"s\.toml: no case 'dob'; cases are ctc, stiff"):
        build_case(sc, "dob")


def test_the_stores_fingerprints_are_those_of_the_files_layout() -> None:
    """Sweeps and comparisons written before the scenario was typed resume: their
    fingerprints hash the same data (values of the commit before this one)."""
    from ndob.compare import design as compare
    from ndob.sweep import design as sweep

    sc = load_scenario(bundled_scenario("scara_montecarlo"))
    assert sweep.fingerprint(sc, sweep.parse_design(sc)) == (
        "2e057915070a2fa8ca615f311876f68c3182474ae59cbdb4842ee2979b48f0e7"
    )
    sc = load_scenario(bundled_scenario("compare_scara"))
    assert compare.fingerprint(sc, compare.parse_design(sc)) == (
        "ee5dae630459682fa4b2bead630e51b9271a17ef74feaa9bd6eaeae9772f0bba"
    )
