"""How one run of a comparison is built (one method on one sample of a `[compare]` design),
and the table its rows fill, with the check that the table fits in memory.

`ndob.compare.design` checks a design by building its runs here; `ndob.compare.run` runs
them. Every case is padded with neutral terms to the union of the cases' disturbance terms,
so that one method is one compiled structure across cases.
"""

from __future__ import annotations

import copy
import dataclasses
from dataclasses import replace
from typing import TYPE_CHECKING, Any

import pyarrow as pa

from ndob.compare.metrics import METRICS
from ndob.scenario.spec import CaseSpec, KindSpec, Scenario, Stages

if TYPE_CHECKING:
    from ndob.compare.design import CompareDesign, Method, Sample


def table_schema() -> pa.Schema:
    """The Arrow schema of a comparison's results table: one row per run, its design
    coordinates (case, disturbance, noise, seed, bandwidth, observer, law), every metric,
    `diverged`, `error` and the path the run took."""
    fields = [pa.field("sample", pa.int64()), pa.field("case", pa.string())]
    fields += [
        pa.field("disturbance", pa.string()),
        pa.field("noise", pa.float64()),
        pa.field("seed", pa.int64()),
        pa.field("bandwidth", pa.float64()),
        pa.field("tradeoff", pa.bool_()),
        pa.field("observer", pa.string()),
        pa.field("law", pa.string()),
    ]
    fields += [pa.field(m, pa.float64()) for m in METRICS]
    fields += [pa.field("diverged", pa.bool_()), pa.field("error", pa.string())]
    fields += [pa.field("path", pa.string())]
    return pa.schema(fields)


# ----------------------------------------------------------------------------- building runs


def _union_slots(design: CompareDesign) -> list[tuple[str, int]]:
    """(kind, occurrence) of every disturbance term any case has, in first-seen order."""
    slots: list[tuple[str, int]] = []
    for case in design.cases:
        seen: dict[str, int] = {}
        for term in case.terms:
            k = seen.get(term["kind"], 0)
            seen[term["kind"]] = k + 1
            if (term["kind"], k) not in slots:
                slots.append((term["kind"], k))
    return slots


def _disturbance(scenario: Scenario, design: CompareDesign, case_name: str, model: Any):  # type: ignore[no-untyped-def]
    """The case's terms in the union order, neutral terms where the case has none."""
    from ndob.disturbances.base import total
    from ndob.registry import default
    from ndob.scenario.build import build_disturbance

    registry = scenario.registry or default()
    case = design.case(case_name)
    source = f"{scenario.source} [compare] cases.{case_name}"
    built = []
    for kind_name, k in _union_slots(design):
        mine = [t for t in case.terms if t["kind"] == kind_name]
        if k < len(mine):
            term = KindSpec.of(mine[k], "kind")
            built.append(build_disturbance([term], model, source, registry))
            continue
        kind = registry.get_kind("disturbance", kind_name)
        if kind.neutral is not None:
            built.append(kind.neutral(model))
    return total(built)


def _scaled(value: Any, factor: float) -> Any:
    return [v * factor for v in value] if isinstance(value, list) else value * factor


def sample_scenario(
    scenario: Scenario, design: CompareDesign, sample: Sample, method: Method
) -> Scenario:
    """The scenario (one case, "run") of one method on one sample."""
    from ndob.fields import fill
    from ndob.registry import default
    from ndob.scenario import schema

    registry = scenario.registry or default()
    case = design.case(sample.case)
    plant = replace(
        scenario.plant,
        mass_scale=_scaled(scenario.plant.mass_scale, case.mass_scale),
        payload_mass=scenario.plant.payload_mass + case.payload_mass,
    )
    noise = replace(
        scenario.noise,
        position_std=_scaled(scenario.noise.position_std, sample.noise),
        velocity_std=_scaled(scenario.noise.velocity_std, sample.noise),
        seed=int(scenario.noise.seed) + sample.seed,
    )
    # a case's own stages replace the scenario's
    sensing = scenario.sensing if case.sensing is None else Stages.of(copy.deepcopy(case.sensing))
    actuation = (
        scenario.actuation if case.actuation is None else Stages.of(copy.deepcopy(case.actuation))
    )
    kind = registry.get_kind("observer", method.observer)
    given: dict[str, Any] = {"observer": method.observer, **dict(method.observer_keys)}
    if "bandwidth" in kind.fields:
        given["bandwidth"] = sample.bandwidth
    spec = schema.kind_spec(registry, "observer", method.observer, "observer", "[compare]")
    observer = fill(f"{scenario.source} [compare]", given, {**spec})
    return replace(
        scenario,
        plant=plant,
        noise=noise,
        disturbance=(),
        sensing=sensing,
        actuation=actuation,
        law=KindSpec(method.law, dict(method.law_keys)),
        cases={"run": CaseSpec("run", KindSpec.of(observer, "observer"))},
    )


def build_run(scenario: Scenario, design: CompareDesign, sample: Sample, method: Method):  # type: ignore[no-untyped-def]
    """The built case (plant with the padded disturbance, controller, reference, settings)."""
    from ndob.scenario.build import build_case

    sc = sample_scenario(scenario, design, sample, method)
    case = build_case(sc, "run")
    if max(design.noise_levels) > 0:  # one structure for noisy and noise-free samples
        noise = dataclasses.replace(case.settings.noise, keep_stage=True)
        case = dataclasses.replace(case, settings=dataclasses.replace(case.settings, noise=noise))
    plant: Any = case.plant
    plant = dataclasses.replace(
        plant, disturbance=_disturbance(scenario, design, sample.case, plant.model)
    )
    return sc, dataclasses.replace(case, plant=plant)


def sample_count(design: CompareDesign) -> int:
    """len(design.samples()), without building them (see `CompareDesign.samples`)."""
    loud = max(design.noise_levels)
    per_bandwidth = (design.delay_case is not None) + (design.noise_case is not None and loud > 0)
    main = len(design.cases) * len(design.noise_levels) * design.seeds
    return main + len(design.tradeoff_bandwidths) * per_bandwidth


def check_memory(design: CompareDesign, where: str) -> None:
    """Refuse a design whose table cannot fit in memory (`ndob.sweep.budget`), before its
    samples are listed."""
    from ndob.sweep import budget

    schema = table_schema()
    numbers = sum(1 for f in schema if not pa.types.is_string(f.type))
    samples = sample_count(design)
    runs = samples * len(design.methods)
    budget.require_memory(
        budget.table_bytes(samples, runs, numbers, len(schema)),
        where,
        f"{runs} runs ({samples} samples × {len(design.methods)} methods)",
        "lower [compare] seeds, the noise levels, the cases or the methods",
    )
