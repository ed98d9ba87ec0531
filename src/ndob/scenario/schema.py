"""The scenario file format: sections, their keys, rules and defaults.

A scenario is data (TOML). Loading fills every missing key with its default and rejects
unknown keys and values of the wrong type or range, naming the file and the key (the rules
are `ndob.fields`). `scenarios/paper_scara.toml` spells out every default.
Sections:

- `[scenario]` name (a plain identifier: it names the default output folder), description;
- `[simulation]` duration, rates, integrator, mode, divergence bound, torque limit, path;
- `[noise]` sensor noise;
- `[plant]` and `[controller]` the two (separate) robot models, with mismatch on the plant;
- `[reference]` the desired trajectory (`kind` selects the keys);
- `[[disturbance]]` a list of terms (`kind` selects the keys);
- `[cases.NAME]` one entry per compared configuration (`observer` selects the keys; the
  law's keys, e.g. kp and kv, may be overridden per case); NAME is a plain identifier (it
  names the case's time-series files).

- `[sensing]`, `[actuation]` optional: `preset = "franka_panda"` (`ndob.sensing.presets`)
  and one table per stage kind, `[sensing.encoder]`, `[sensing.velocity]`,
  `[actuation.low_pass]`, ... (roles "sensor" and "command"; each also takes
  `enabled = false` to drop a preset's stage; a table with no keys, or only
  `enabled = true`, is the stage with every key at its default); chained in the order of
  `ndob.sensing.stages_of` (docs/sensing.md).

The kinds and their keys come from the registry (`ndob.registry`); `ndob kinds` lists them.
- `[sweep]` optional, read by `ndob.sweep`.
"""

from __future__ import annotations

from ndob.fields import (
    Field,
    choice,
    integer,
    names,
    nonnegative,
    positive,
    reals,
    table,
    text,
    vector,
)
from ndob.kinds import kind_spec as kind_spec  # a kind's table: lives with `Kind`

Spec = dict[str, Field]

SIMULATION: Spec = {
    "duration": positive(20.0),
    "control_period": positive(1e-3),
    "plant_step": positive(2.5e-4),
    "integrator": choice("rk4", "solve_ivp"),
    "mode": choice("sampled", "continuous"),
    "path": choice("auto", "python", "compiled"),
    "state_bound": positive(1e4),
    "torque_limit": vector([], low=0.0, strict=True, empty_ok=True),
    "observer_torque": choice("applied", "commanded"),
}
NOISE: Spec = {
    "position_std": vector(0.0, low=0.0),
    "velocity_std": vector(0.0, low=0.0),
    "seed": integer(0, low=0, high=2**63 - 1),
}
ROBOT: Spec = {
    "model": text("scara"),
    "urdf": text(""),
    "mjcf": text(""),
    "tool_frame": text(""),
    "backend": choice("ndob", "mujoco"),
    "payload_mass": nonnegative(0.0),
    "mass_scale": vector(1.0, low=0.0, strict=True),
    "inertia_scale": vector(1.0, low=0.0, strict=True),
    "friction": choice("ndob", "mujoco"),
    "timestep": nonnegative(0.0),
}
CONTROLLER_EXTRA: Spec = {"backend": choice("ndob"), "law": text("computed_torque")}
SCENARIO: Spec = {"name": text("scenario"), "description": text("")}
CASE_EXTRA: Spec = {"label": text("")}


def inherited(spec: Spec) -> Spec:
    """`spec` with every default [] ("take it from [controller]"), for per-case overrides."""
    return {k: Field([], f.rule, f.low, f.strict, f.high, f.choices, True) for k, f in spec.items()}


SWEEP: Spec = {
    "samples": integer(0, low=0),
    "seed": integer(0, low=0, high=2**63 - 1),
    "cases": names([]),
    "keep_timeseries": reals([]),
    "chunk_size": integer(50, low=1),
    "parameters": table({}),
    "grid": table({}),
}


def allowed(section: str) -> Spec:
    """Keys and rules of a fixed section."""
    return {
        "simulation": SIMULATION,
        "noise": NOISE,
        "plant": ROBOT,
        "controller": {**ROBOT, **CONTROLLER_EXTRA},  # plus the law's keys (see `load`)
        "scenario": SCENARIO,
    }[section]
