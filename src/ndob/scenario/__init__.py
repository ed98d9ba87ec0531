"""Scenario files: load and validate (TOML) once into a `Scenario`, build the objects of a
case, run it.

    from ndob.scenario import load_scenario, build_case, run_case

    scenario = load_scenario("scenarios/paper_scara.toml")   # a frozen `Scenario`
    result = run_case(scenario, "dob")

(Imported lazily, so that `import ndob.scenario.fields` stays light; the key rules live in
`ndob.fields`.)
"""

from typing import Any

__all__ = [
    "Case",
    "CaseSpec",
    "KindSpec",
    "Scenario",
    "build_case",
    "bundled_scenario",
    "load_scenario",
    "run_case",
    "validate",
]


def __getattr__(name: str) -> Any:
    if name in ("Case", "build_case", "run_case"):
        from ndob.scenario import build

        return getattr(build, name)
    if name in ("bundled_scenario", "load_scenario", "validate"):
        from ndob.scenario import load

        return getattr(load, name)
    if name in ("CaseSpec", "KindSpec", "Scenario"):
        from ndob.scenario import spec

        return getattr(spec, name)
    raise AttributeError(f"module 'ndob.scenario' has no attribute {name!r}")
