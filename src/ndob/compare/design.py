"""The `[compare]` section: observers × laws × disturbance cases × noise levels × seeds.

    [compare]
    observers = ["none", "paper", "momentum", "eso"]   # observer kinds, or tables (below)
    laws = ["computed_torque", "slotine_li"]           # law kinds, or tables (below)
    bandwidth = 20.0               # rad/s: every observer built by `from_bandwidth` (matched)
    noise_levels = [0.0, 1.0]      # multiples of the scenario's [noise] standard deviations
    seeds = 3                      # paired seeds: every method sees the same noise per seed
    tradeoff_bandwidths = [5.0, 10.0, 20.0, 40.0, 80.0]   # optional: the trade-off curve
    delay_case = "step"            # the case whose step gives the estimation delay
    noise_case = "quiet"           # the case whose τ̂ spread is the noise amplification
    settle = 0.5                   # s after t = 0 left out of the estimation statistics
    chunk_size = 4                 # samples per task (resumable unit)

    # instead of a list, `laws` may be tables, one per law kind, with its keys (a kind not
    # given a key takes its default, or the [controller]'s when it is the [controller] law):
    # and so may `observers`; or, beside the list, [compare.observer_keys.super_twisting]
    # derivative_bound = 50.0 gives one kind its keys (its bandwidth is [compare] bandwidth):
    # [compare.laws.computed_torque]
    # [compare.laws.slotine_li]
    # lambda = 20.0

    [compare.cases.step]           # a disturbance case: its [[disturbance]] terms, and an
    terms = [{ kind = "step", time = 1.0, before = 0.0, after = 5.0 }]   # optional mismatch
    [compare.cases.mismatch]
    terms = []
    mass_scale = 1.2               # plant model × this (the controller keeps the nominal)
    payload_mass = 0.5             # kg added at the plant's tool
    [compare.cases.encoder]        # a case may replace the scenario's [sensing] and/or
    terms = []                     # [actuation] with its own tables (same keys; a preset
    sensing = { encoder = { counts_per_revolution = 262144 }, velocity = { method = "backward_difference" } }
                                   # there brings its stages, not its rate or limits)

Collision detection (optional; `ndob.analysis.collision`): with a `detection_threshold`,
every run's τ̂_d goes through a static-threshold detector and its row gets
`detection_delay`, `false_alarms_per_minute` and `missed_detections` (NaN without one):

    detection_threshold = 5.0      # N·m: θ_j for every joint, a list: one per joint, or,
    detection_statistic = "joint"  # with "norm", the one θ on ‖τ̂‖_W
    detection_weights = [1.0, 1.0] # w_j of the norm (optional, "norm" only)
    detection_hold_off = 0.05      # s a detection latches the alarm (default 0)
    detection_window = 0.2         # s after an onset in which a detection counts (default 0.2)

A case's collisions are its explicit `collision_times = [...]` (onsets, s) if given, else
the onsets of its `collision` terms and the times where a `wrench` term's schedule turns
on (zero to non-zero, t > 0); a case without any has no collisions, so every detection on
it is a false alarm. Detections and onsets before `settle` are left out.

A *sample* is one (bandwidth, disturbance case, noise level, seed); every method (observer,
law) runs on every sample, so methods are compared on paired draws. The main samples use
`bandwidth` over every case, noise level and seed; the trade-off samples add, for each of
`tradeoff_bandwidths`, the delay case without noise and the noise case at the largest noise
level (seed 0). Cases are padded with the registry's neutral terms (`Kind.neutral`) so that
they share one compiled structure per method; a kind without a neutral term keeps its own.
"""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import dataclass
from typing import Any

from ndob.analysis.collision import STATISTICS, Detector, schedule_onsets
from ndob.errors import ConfigError, NdobError
from ndob.fields import refuse_unknown
from ndob.io.files import check_name
from ndob.scenario.spec import Scenario

KEYS = {
    "observers",
    "observer_keys",
    "laws",
    "bandwidth",
    "noise_levels",
    "seeds",
    "tradeoff_bandwidths",
    "delay_case",
    "noise_case",
    "settle",
    "chunk_size",
    "cases",
    "detection_threshold",
    "detection_statistic",
    "detection_weights",
    "detection_hold_off",
    "detection_window",
}
CASE_KEYS = {
    "terms",
    "mass_scale",
    "payload_mass",
    "label",
    "collision_times",
    "sensing",
    "actuation",
}
#: Default `detection_window`, s.
DETECTION_WINDOW = 0.2


@dataclass(frozen=True)
class Method:
    """One compared controller: an observer kind and a law kind (with the law's keys)."""

    observer: str
    law: str
    law_keys: tuple[tuple[str, Any], ...] = ()
    observer_keys: tuple[tuple[str, Any], ...] = ()

    @property
    def name(self) -> str:
        return f"{self.observer}+{self.law}"


@dataclass(frozen=True)
class DisturbanceCase:
    name: str
    terms: tuple[dict[str, Any], ...]
    mass_scale: float = 1.0
    payload_mass: float = 0.0
    label: str = ""
    #: `collision_times` as given (None: derived from the terms, see `collisions`).
    collision_times: tuple[float, ...] | None = None
    #: The onsets of the case's collisions, s (module docs).
    collisions: tuple[float, ...] = ()
    #: The case's own [sensing] / [actuation] sections, validated (None: the scenario's).
    sensing: dict[str, Any] | None = None
    actuation: dict[str, Any] | None = None


@dataclass(frozen=True)
class Sample:
    index: int
    bandwidth: float
    case: str
    noise: float
    seed: int
    tradeoff: bool


@dataclass(frozen=True)
class CompareDesign:
    methods: tuple[Method, ...]
    cases: tuple[DisturbanceCase, ...]
    bandwidth: float
    noise_levels: tuple[float, ...]
    seeds: int
    tradeoff_bandwidths: tuple[float, ...]
    delay_case: str | None
    noise_case: str | None
    settle: float
    chunk_size: int
    #: The collision detector (None: no detection metrics) and its scoring window, s.
    detector: Detector | None = None
    detection_window: float = DETECTION_WINDOW

    def case(self, name: str) -> DisturbanceCase:
        return next(c for c in self.cases if c.name == name)

    @property
    def method_names(self) -> tuple[str, ...]:
        return tuple(m.name for m in self.methods)

    def samples(self) -> tuple[Sample, ...]:
        out: list[Sample] = []
        for case in self.cases:
            for noise in self.noise_levels:
                for seed in range(self.seeds):
                    out.append(Sample(len(out), self.bandwidth, case.name, noise, seed, False))
        loud = max(self.noise_levels)
        for omega in self.tradeoff_bandwidths:
            if self.delay_case is not None:
                out.append(Sample(len(out), omega, self.delay_case, 0.0, 0, True))
            if self.noise_case is not None and loud > 0:
                out.append(Sample(len(out), omega, self.noise_case, loud, 0, True))
        return tuple(out)

    def identity(self) -> str:
        """A stable text of the design (for the resumable store's fingerprint)."""
        body = {
            "methods": [
                [m.observer, m.law, list(m.law_keys), list(m.observer_keys)] for m in self.methods
            ],
            "cases": [
                [c.name, list(c.terms), c.mass_scale, c.payload_mass]
                + ([list(c.collision_times)] if c.collision_times is not None else [])
                + ([{"sensing": c.sensing}] if c.sensing is not None else [])
                + ([{"actuation": c.actuation}] if c.actuation is not None else [])
                for c in self.cases
            ],
            "bandwidth": self.bandwidth,
            "noise": list(self.noise_levels),
            "seeds": self.seeds,
            "tradeoff": list(self.tradeoff_bandwidths),
            "delay_case": self.delay_case,
            "noise_case": self.noise_case,
            "settle": self.settle,
        }
        if self.detector is not None:  # absent from older designs: their fingerprints hold
            d = self.detector
            body["detection"] = [
                d.statistic,
                d.threshold,
                d.weights,
                d.hold_off,
                self.detection_window,
            ]
        return json.dumps(body, sort_keys=True, default=str)


def fingerprint(scenario: Scenario, design: CompareDesign) -> str:
    """SHA-256 of the scenario's data (minus its location and [compare]/[sweep]) and the
    design."""
    skip = ("source", "base_dir", "sweep", "compare", "registry")
    body = {k: v for k, v in scenario.to_dict().items() if k not in skip}
    text = json.dumps({"scenario": body, "design": design.identity()}, sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()


def _number(where: str, key: str, value: Any, low: float, strict: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ConfigError(f"{where}: {key!r} must be a number, got {value!r}")
    x = float(value)
    if not math.isfinite(x) or (x <= low if strict else x < low):
        bound = f"> {low:g}" if strict else f"≥ {low:g}"
        raise ConfigError(f"{where}: {key!r} must be finite and {bound}, got {value!r}")
    return x


def _integer(where: str, key: str, value: Any, low: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < low:
        raise ConfigError(f"{where}: {key!r} must be a whole number ≥ {low}, got {value!r}")
    return value


def _names(where: str, key: str, value: Any) -> tuple[str, ...]:
    if not isinstance(value, list) or not value or not all(isinstance(v, str) for v in value):
        raise ConfigError(f"{where}: {key!r} must be a non-empty list of kind names, got {value!r}")
    if len(set(value)) != len(value):
        raise ConfigError(f"{where}: {key!r} lists a kind twice: {value!r}")
    return tuple(value)


def _numbers(where: str, key: str, value: Any, strict: bool) -> tuple[float, ...]:
    if not isinstance(value, list):
        raise ConfigError(f"{where}: {key!r} must be a list of numbers, got {value!r}")
    return tuple(_number(where, f"{key}[{k}]", v, 0.0, strict) for k, v in enumerate(value))


def parse_design(scenario: Scenario, registry: Any = None) -> CompareDesign:
    """The `[compare]` design of a loaded scenario; every error names the file and key."""
    from ndob.fields import fill
    from ndob.registry import default

    registry = registry or scenario.registry or default()
    source = scenario.source
    where = f"{source} [compare]"
    if scenario.compare is None:
        raise ConfigError(f"{source}: no [compare] section; add one to run `ndob compare`")
    raw = dict(scenario.compare)
    refuse_unknown(where, raw, sorted(KEYS))
    observers_raw = raw.get("observers", ["none", "paper", "momentum"])
    observer_tables: dict[str, Any] = raw.get("observer_keys", {})
    if not isinstance(observer_tables, dict):
        raise ConfigError(f"{where}: 'observer_keys' must be a table of tables, one per kind")
    if isinstance(observers_raw, dict):  # [compare.observers.NAME] tables with their keys
        observer_tables, observers = observers_raw, tuple(observers_raw)
    else:
        observers = _names(where, "observers", observers_raw)
    for name in observer_tables:
        if name not in observers:
            raise ConfigError(f"{where}: observer_keys.{name} is not one of the observers")
    observer_keys = {}
    for name in observers:
        kind = registry.get_kind("observer", name, where)
        given = observer_tables.get(name, {})
        if not isinstance(given, dict):
            raise ConfigError(f"{where} observers.{name} must be a table of the kind's keys")
        if "bandwidth" in given:
            raise ConfigError(
                f"{where} observers.{name}: 'bandwidth' is set for all by [compare] bandwidth"
            )
        checked = fill(f"{where} observers.{name}", given, dict(kind.fields))
        observer_keys[name] = tuple(sorted((k, checked[k]) for k in given))
    law_tables: dict[str, Any] = {}
    laws_raw = raw.get("laws", [scenario.law.kind])
    if isinstance(laws_raw, dict):  # [compare.laws.NAME] tables: the laws and their keys
        law_tables, laws = laws_raw, tuple(laws_raw)
    else:
        laws = _names(where, "laws", laws_raw)
    methods = []
    for law in laws:
        kind = registry.get_kind("law", law, where)
        keys = _law_keys(scenario, kind, law_tables.get(law, {}), f"{where} laws.{law}")
        for observer in observers:
            methods.append(Method(observer, law, keys, observer_keys[observer]))
    cases_raw = raw.get("cases")
    if not isinstance(cases_raw, dict) or not cases_raw:
        raise ConfigError(f"{where}: give at least one disturbance case as [compare.cases.NAME]")
    cases = tuple(_case(scenario, name, spec, where, registry) for name, spec in cases_raw.items())
    names = [c.name for c in cases]
    delay_case = raw.get("delay_case", "step" if "step" in names else None)
    noise_case = raw.get("noise_case", "quiet" if "quiet" in names else None)
    for key, value in (("delay_case", delay_case), ("noise_case", noise_case)):
        if value is not None and value not in names:
            raise ConfigError(f"{where}: {key} = {value!r} is not a case; cases are {names}")
    noise = _numbers(where, "noise_levels", raw.get("noise_levels", [0.0]), strict=False)
    if not noise:
        raise ConfigError(f"{where}: 'noise_levels' must not be empty")
    detector, window = _detection(raw, where)
    design = CompareDesign(
        methods=tuple(methods),
        cases=cases,
        bandwidth=_number(where, "bandwidth", raw.get("bandwidth", 20.0), 0.0, strict=True),
        noise_levels=noise,
        seeds=_integer(where, "seeds", raw.get("seeds", 3), 1),
        tradeoff_bandwidths=_numbers(
            where, "tradeoff_bandwidths", raw.get("tradeoff_bandwidths", []), strict=True
        ),
        delay_case=delay_case,
        noise_case=noise_case,
        settle=_number(where, "settle", raw.get("settle", 0.5), 0.0),
        chunk_size=_integer(where, "chunk_size", raw.get("chunk_size", 4), 1),
        detector=detector,
        detection_window=window,
    )
    # The table's size is refused before `check_runs` lists the samples (issue 16, item 10);
    # the estimate lives beside the table's schema in `compare.runs`.
    from ndob.compare.runs import check_memory

    check_memory(design, f"{source} [compare]")
    check_runs(scenario, design, registry)
    return design


def _detection(raw: dict[str, Any], where: str) -> tuple[Detector | None, float]:
    """The detector of the `detection_*` keys (None without `detection_threshold`)."""
    keys = [k for k in raw if k.startswith("detection_")]
    window = _number(
        where, "detection_window", raw.get("detection_window", DETECTION_WINDOW), 0.0, True
    )
    if "detection_threshold" not in raw:
        if keys:
            raise ConfigError(
                f"{where}: {keys[0]!r} needs 'detection_threshold' (the detector's threshold)"
            )
        return None, window
    theta = raw["detection_threshold"]
    if isinstance(theta, list):
        if not theta:
            raise ConfigError(f"{where}: 'detection_threshold' must not be an empty list")
        threshold: Any = _numbers(where, "detection_threshold", theta, strict=True)
    else:
        threshold = _number(where, "detection_threshold", theta, 0.0, strict=True)
    statistic = raw.get("detection_statistic", "joint")
    if statistic not in STATISTICS:
        raise ConfigError(
            f"{where}: detection_statistic = {statistic!r} is not one of {', '.join(STATISTICS)}"
        )
    weights: Any = None
    if "detection_weights" in raw:
        w = raw["detection_weights"]
        weights = (
            _numbers(where, "detection_weights", w, strict=False)
            if isinstance(w, list)
            else _number(where, "detection_weights", w, 0.0)
        )
    hold = _number(where, "detection_hold_off", raw.get("detection_hold_off", 0.0), 0.0)
    try:
        detector = Detector(threshold, statistic, weights, hold)
    except ConfigError as exc:
        raise ConfigError(f"{where}: {exc}") from None
    return detector, window


def _law_keys(scenario: Scenario, kind: Any, given: Any, where: str) -> tuple[tuple[str, Any], ...]:
    from ndob.fields import fill

    if not isinstance(given, dict):
        raise ConfigError(f"{where} must be a table of the law's keys, got {given!r:.80}")
    base = {}
    law = scenario.law
    if law.kind == kind.name:  # the [controller] law: start from its keys
        base = {k: law.keys[k] for k in kind.fields if k in law.keys}
    keys = fill(where, {**base, **given}, dict(kind.fields))
    return tuple(sorted(keys.items()))


def _case(scenario: Scenario, name: str, spec: Any, where: str, registry: Any) -> DisturbanceCase:
    from ndob.fields import fill
    from ndob.scenario import schema

    check_name(name, f"{where}: case name")
    here = f"{where} cases.{name}"
    if not isinstance(spec, dict):
        raise ConfigError(f"{here} must be a table")
    refuse_unknown(here, spec, sorted(CASE_KEYS))
    terms_raw = spec.get("terms", [])
    if not isinstance(terms_raw, list) or not all(isinstance(t, dict) for t in terms_raw):
        raise ConfigError(f"{here}: 'terms' must be a list of disturbance tables")
    terms = []
    for k, term in enumerate(terms_raw):
        at = f"{here} terms[{k}]"
        kind_spec = schema.kind_spec(registry, "disturbance", term.get("kind"), "kind", at)
        terms.append(fill(at, term, kind_spec))
    label = spec.get("label", "")
    if not isinstance(label, str):
        raise ConfigError(f"{here}: 'label' must be a string, got {label!r}")
    explicit = None
    if "collision_times" in spec:
        explicit = _numbers(here, "collision_times", spec["collision_times"], strict=False)
        if any(b <= a for a, b in zip(explicit, explicit[1:], strict=False)):
            raise ConfigError(f"{here}: 'collision_times' must increase, got {list(explicit)}")
    stages = _case_stages(spec, here, registry)
    return DisturbanceCase(
        name=name,
        terms=tuple(terms),
        mass_scale=_number(here, "mass_scale", spec.get("mass_scale", 1.0), 0.0, strict=True),
        payload_mass=_number(here, "payload_mass", spec.get("payload_mass", 0.0), 0.0),
        label=label,
        collision_times=explicit,
        collisions=explicit if explicit is not None else _term_onsets(terms),
        sensing=stages.get("sensing"),
        actuation=stages.get("actuation"),
    )


def _case_stages(spec: dict[str, Any], here: str, registry: Any) -> dict[str, Any]:
    """A case's `sensing` / `actuation` tables, validated as the scenario's [sensing] and
    [actuation] sections are (`ndob.scenario.load`). They replace the scenario's section of
    that side for the case's runs; a preset named there brings its stages only (the control
    period and torque limits stay the scenario's: every case runs at the same rate)."""
    from ndob.scenario.load import stage_sections

    given: dict[str, Any] = {s: spec[s] for s in ("sensing", "actuation") if s in spec}
    if not given:
        return {}
    out: dict[str, Any] = {}
    stage_sections(given, out, here, registry, sides=tuple(given), fill_simulation=False)
    return {side: out[side] for side in given}


def _term_onsets(terms: list[dict[str, Any]]) -> tuple[float, ...]:
    """Onsets of a case's `collision` terms and of its `wrench` terms' schedules (sorted)."""
    onsets: set[float] = set()
    for term in terms:
        if term["kind"] == "collision":
            onsets.update(float(t) for t in term["times"])
        elif term["kind"] == "wrench":
            onsets.update(schedule_onsets(term["times"], term["wrenches"]))
    return tuple(sorted(onsets))


# ----------------------------------------------------------------------------- up-front checks


def check_runs(scenario: Scenario, design: CompareDesign, registry: Any = None) -> None:
    """Refuse, before any run, a design whose runs could not be built, naming its key.

    Every run is built as `ndob run` builds a case (`ndob.scenario.build`: the kinds' own
    builders check their keys), so what would fail in every row of one method or case (a
    law gain that is not positive definite, a term of the wrong length) is one
    `ConfigError` that names the `[compare]` table it came from. Also refused: an observer
    key that its matched tuning ignores (`_ignored_keys`), and a `settle` that leaves no
    time for statistics."""
    from ndob.registry import default

    registry = registry or scenario.registry or default()
    source = scenario.source
    duration = scenario.simulation.duration
    if design.settle >= duration:
        raise ConfigError(
            f"{source} [compare]: settle = {design.settle:g} s is not shorter than [simulation] "
            f"duration = {duration:g} s, so no sample is left for the statistics; lower settle "
            "or lengthen duration"
        )
    laws, observers = _built_methods(scenario, design, registry)
    for case in design.cases:
        _check_case(scenario, case, registry)
    _check_every_run(scenario, design, laws, observers)


def _table_where(scenario: Scenario, key: str, name: str) -> str:
    """Where a method's keys were written: [compare.laws.NAME] (or observers, observer_keys)
    if the file has that table, else the [compare] list."""
    source = scenario.source
    raw = scenario.compare or {}
    if isinstance(raw.get(key), dict) and name in raw[key]:
        return f"{source} [compare.{key}.{name}]"
    if key == "observers" and name in raw.get("observer_keys", {}):
        return f"{source} [compare.observer_keys.{name}]"
    if key == "laws" and name == scenario.law.kind:
        return f"{source} [controller]"  # a [compare] list takes the [controller]'s keys
    return f"{source} [compare] {key} ({name})"


def _built_methods(
    scenario: Scenario, design: CompareDesign, registry: Any
) -> tuple[dict[str, Any], dict[str, Any]]:
    """Each law and observer of the design built for the controller's model, at [compare]
    bandwidth; a failure names the table of its keys."""
    from ndob.controllers import DisturbanceCompensated
    from ndob.fields import fill
    from ndob.kinds import BuildContext
    from ndob.scenario import schema
    from ndob.scenario.build import build_kind, build_model

    source = scenario.source
    model = build_model(scenario.controller, scenario.base_dir, f"{source} [controller]")
    period = scenario.simulation.control_period
    laws: dict[str, Any] = {}
    observers: dict[str, Any] = {}
    for method in design.methods:
        if method.law not in laws:
            at = _table_where(scenario, "laws", method.law)
            ctx = BuildContext(n=model.n_joints, model=model, control_period=period, where=at)
            spec = {"law": method.law, **dict(method.law_keys)}
            laws[method.law] = build_kind(registry, "law", spec, "law", ctx)
        if method.observer not in observers:
            at = _table_where(scenario, "observers", method.observer)
            ctx = BuildContext(n=model.n_joints, model=model, control_period=period, where=at)
            kind = registry.get_kind("observer", method.observer)
            given = {"observer": method.observer, **dict(method.observer_keys)}
            if "bandwidth" in kind.fields:
                given["bandwidth"] = design.bandwidth
            spec = fill(
                at, given, schema.kind_spec(registry, "observer", kind.name, "observer", at)
            )
            built = build_kind(registry, "observer", spec, "observer", ctx)
            if "bandwidth" in kind.fields:
                _ignored_keys(registry, kind, spec, dict(method.observer_keys), built, ctx)
            observers[method.observer] = built
        at = f"{source} [compare] {method.name}"
        try:
            DisturbanceCompensated(laws[method.law], observers[method.observer])
        except NdobError as exc:
            raise ConfigError(f"{at}: {exc}") from exc
    return laws, observers


def _ignored_keys(
    registry: Any, kind: Any, spec: dict[str, Any], given: dict[str, Any], built: Any, ctx: Any
) -> None:
    """Refuse a key given beside the bandwidth that the observer built from the bandwidth
    does not use: the same observer results with the key at its default."""
    from ndob.scenario.build import build_kind

    for key, value in given.items():
        default = kind.fields[key].default
        if value == default:
            continue  # nothing to tell apart
        other = build_kind(registry, "observer", {**spec, key: default}, "observer", ctx)
        if _same(built, other):
            raise ConfigError(
                f"{ctx.where}: '{key}' = {value!r} is not used: [compare] bandwidth "
                f"({spec['bandwidth']:g} rad/s) sets this observer's tuning; remove '{key}', "
                "or compare it with its own tuning in [cases] (ndob run)"
            )


def _same(a: Any, b: Any) -> bool:
    """Two components are the same when their class, fields and packed numbers are."""
    import numpy as np

    if type(a) is not type(b) or repr(a) != repr(b):
        return False
    pa, pb = a.pack(), b.pack()
    return (
        np.array_equal(pa.floats, pb.floats)
        and np.array_equal(pa.ints, pb.ints)
        and (pa.workspace, pa.state, pa.randoms) == (pb.workspace, pb.state, pb.randoms)
    )


def _check_case(scenario: Scenario, case: DisturbanceCase, registry: Any) -> None:
    """A case's plant model (its mismatch applied), terms and stages, built as a run builds
    them; a failure names [compare.cases.NAME]."""
    from dataclasses import replace

    from ndob.scenario.build import build_disturbance, build_model, build_stages
    from ndob.scenario.spec import KindSpec, Stages

    source = scenario.source
    at = f"{source} [compare.cases.{case.name}]"
    base = scenario.base_dir
    plant = scenario.plant
    model = build_model(plant, base, f"{source} [plant]")
    if case.mass_scale != 1.0 or case.payload_mass != 0.0:  # as `sample_scenario` applies them
        scale = plant.mass_scale
        factor = case.mass_scale
        plant = replace(
            plant,
            mass_scale=[v * factor for v in scale] if isinstance(scale, list) else scale * factor,
            payload_mass=plant.payload_mass + case.payload_mass,
        )
        model = build_model(plant, base, at)
    build_disturbance([KindSpec.of(t, "kind") for t in case.terms], model, at, registry)
    sensing, actuation = Stages.of(case.sensing or {}), Stages.of(case.actuation or {})
    build_stages(sensing, actuation, model, registry, at)


def _check_every_run(
    scenario: Scenario, design: CompareDesign, laws: dict[str, Any], observers: Any
) -> None:
    """Each method on the first case, and each case with the first method, built as its
    runs are (`ndob.compare.runs.build_run`): what is left (the scenario's own sections as
    every run uses them) is refused here, not reported in each row."""
    from ndob.compare.runs import build_run

    source = scenario.source
    firsts: dict[str, Sample] = {}
    for sample in design.samples():
        firsts.setdefault(sample.case, sample)
    first_method = design.methods[0]
    pairs = [(next(iter(firsts.values())), m) for m in design.methods]
    pairs += [(s, first_method) for s in firsts.values()]
    for sample, method in pairs:
        try:
            build_run(scenario, design, sample, method)
        except NdobError as exc:
            raise ConfigError(
                f"{source} [compare]: {method.name} on case {sample.case!r}: {exc}"
            ) from exc
