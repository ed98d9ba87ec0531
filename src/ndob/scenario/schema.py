"""The scenario file format: sections, their keys, types and defaults.

A scenario is data (TOML). Loading fills every missing key with its default and rejects
unknown keys, naming the key and the file. `scenarios/paper_scara.toml` spells out every
default. Sections:

- `[scenario]` name, description;
- `[simulation]` duration, rates, integrator, mode, divergence bound, torque limit, path;
- `[noise]` sensor noise;
- `[plant]` and `[controller]` the two (separate) robot models, with mismatch on the plant;
- `[reference]` the desired trajectory (`kind` selects the keys);
- `[[disturbance]]` a list of terms (`kind` selects the keys);
- `[cases.NAME]` one entry per compared configuration (observer and its gains);
- `[sweep]` optional, read by `ndob.sweep`.
"""

from __future__ import annotations

from typing import Any

Number = (int, float)

#: None marks "no default, required".
SIMULATION: dict[str, Any] = {
    "duration": 20.0,
    "control_period": 1e-3,
    "plant_step": 2.5e-4,
    "integrator": "rk4",
    "mode": "sampled",
    "path": "auto",
    "state_bound": 1e4,
    "torque_limit": [],
}
NOISE: dict[str, Any] = {"position_std": 0.0, "velocity_std": 0.0, "seed": 0}
ROBOT: dict[str, Any] = {
    "model": "scara",
    "urdf": "",
    "mjcf": "",
    "tool_frame": "",
    "backend": "ndob",
    "payload_mass": 0.0,
    "mass_scale": 1.0,
    "inertia_scale": 1.0,
    "friction": "ndob",
    "timestep": 0.0,
}
CONTROLLER_EXTRA: dict[str, Any] = {"law": "computed_torque", "kp": 16.0, "kv": 6.0}

REFERENCES: dict[str, dict[str, Any]] = {
    "square": {"kind": "square", "amplitude": None, "period": None, "offset": 0.0},
    "step": {"kind": "step", "initial": 0.0, "final": None, "time": None},
    "sinusoid": {
        "kind": "sinusoid",
        "amplitude": None,
        "frequency": None,
        "phase": 0.0,
        "offset": 0.0,
    },
    "quintic": {"kind": "quintic", "start": None, "goal": None, "t_start": 0.0, "duration": None},
}
DISTURBANCES: dict[str, dict[str, Any]] = {
    "stribeck": {
        "kind": "stribeck",
        "coulomb": None,
        "static": None,
        "viscous": None,
        "stribeck_velocity": None,
        "smooth_epsilon": 0.0,
    },
    "payload": {"kind": "payload", "weights": None, "switch_times": []},
    "wrench": {"kind": "wrench", "times": None, "wrenches": None},
    "constant": {"kind": "constant", "value": None},
    "step": {"kind": "step", "time": None, "before": None, "after": None},
    "sinusoid": {
        "kind": "sinusoid",
        "amplitude": None,
        "frequency": None,
        "phase": 0.0,
        "offset": 0.0,
    },
    "declared_friction": {"kind": "declared_friction"},
}
OBSERVERS: dict[str, dict[str, Any]] = {
    "none": {"observer": "none"},
    "paper": {
        "observer": "paper",
        "alpha": 10.0,
        "gamma": 10.0,
        "coupling_sign": "corrected",
        "discretization": "euler",
    },
    "acceleration": {"observer": "acceleration", "gain": 10.0},
    "momentum": {"observer": "momentum", "gain": 10.0},
}
CASE_EXTRA: dict[str, Any] = {"label": "", "kp": [], "kv": []}
SWEEP: dict[str, Any] = {
    "samples": 0,
    "seed": 0,
    "cases": [],
    "keep_timeseries": [],
    "chunk_size": 50,
    "parameters": {},
    "grid": {},
}


def allowed(section: str) -> dict[str, Any]:
    """Keys and defaults of a fixed section."""
    return {
        "simulation": SIMULATION,
        "noise": NOISE,
        "plant": ROBOT,
        "controller": {**ROBOT, **CONTROLLER_EXTRA},
        "scenario": {"name": "scenario", "description": ""},
    }[section]
