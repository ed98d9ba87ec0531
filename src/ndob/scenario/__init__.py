"""Scenario files: load and validate (TOML), build the objects of a case, run it."""

from ndob.scenario.build import Case, build_case, run_case
from ndob.scenario.load import bundled_scenario, load_scenario, validate

__all__ = ["Case", "build_case", "bundled_scenario", "load_scenario", "run_case", "validate"]
