"""Presets: the control rate, torque limits and stages of real robot interfaces, with sources.

A preset is data: the control period, optional torque limits, and per side (sensing,
actuation) the stage kinds it turns on with their scenario keys (`ndob kinds`). A scenario
names it with `preset = "..."` in `[sensing]` or `[actuation]` and may override any key
(`[actuation.low_pass] cutoff = 50.0`), drop a stage (`enabled = false`), set
`[simulation] control_period` or `torque_limit`; from Python:

    from ndob.sensing.presets import preset
    settings = preset("franka_panda").settings(model, duration=5.0)

| preset          | period | stages and limits                                            |
|-----------------|--------|--------------------------------------------------------------|
| `franka_panda`  | 1 ms   | command low-pass 100 Hz (libfranka's backward Euler), rate limit 999.999 N·m/s, |τ| ≤ 87/87/87/87/12/12/12 N·m |
| `ur_e_series`   | 2 ms   | (control period only)                                        |
| `ur_cb3`        | 8 ms   | (control period only)                                        |
| `kuka_iiwa_fri` | 2 ms   | (control period only)                                        |

Only what the cited documents state is set; a preset says nothing about what they leave
open (encoder counts, velocity filtering, network delays): add those as stages.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from ndob.errors import ConfigError

SIDES = {"sensing": "sensor", "actuation": "command"}


@dataclass(frozen=True)
class Preset:
    """A robot interface (module docs). `sensing`/`actuation`: kind name → scenario keys."""

    name: str
    control_period: float
    source: str
    torque_limit: tuple[float, ...] | None = None
    sensing: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)
    actuation: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)

    def tables(self, side: str) -> dict[str, dict[str, Any]]:
        """The preset's stage tables of `side` ("sensing" or "actuation"), as copies."""
        return {k: dict(v) for k, v in getattr(self, side).items()}

    def stages(
        self,
        model: Any,
        sensing: Mapping[str, Any] | None = None,
        actuation: Mapping[str, Any] | None = None,
        registry: Any = None,
    ) -> tuple[tuple[Any, ...], tuple[Any, ...]]:
        """(sensing stages, actuation stages) for `model`, with per-kind overrides merged in
        (`merge`)."""
        return (
            build_stages("sensing", merge(self.tables("sensing"), sensing or {}), model,
                         registry, f"preset {self.name!r}"),
            build_stages("actuation", merge(self.tables("actuation"), actuation or {}), model,
                         registry, f"preset {self.name!r}"),
        )  # fmt: skip

    def settings(
        self,
        model: Any,
        sensing: Mapping[str, Any] | None = None,
        actuation: Mapping[str, Any] | None = None,
        **overrides: Any,
    ) -> Any:
        """`SimulationSettings` with this preset's period, torque limits and stages;
        `overrides` are SimulationSettings arguments (they win)."""
        from ndob.simulation.settings import SimulationSettings

        sense, act = self.stages(model, sensing, actuation)
        limit = self.torque_limit_for(model.n_joints)
        args: dict[str, Any] = {
            "control_period": self.control_period,
            "torque_limit": limit,
            "sensing": sense,
            "actuation": act,
        }
        args.update(overrides)
        return SimulationSettings(**args)

    def torque_limit_for(self, n: int) -> tuple[float, ...] | None:
        """The preset's torque limits for an n-joint robot (a `ConfigError` if they do not fit)."""
        if self.torque_limit is None:
            return None
        if len(self.torque_limit) != n:
            raise ConfigError(
                f"preset {self.name!r} has torque limits for {len(self.torque_limit)} joints but "
                f"the robot has {n}; set [simulation] torque_limit (or torque_limit=...)"
            )
        return self.torque_limit


# Each value beside its source. libfranka: github.com/frankarobotics/libfranka (files as of
# 0.15; the same constants since 0.5). The Franka documentation: "Robot and interface
# specifications", section "Limits for Panda" (frankarobotics.github.io/docs/
# control_parameters.html). UR: "Real-Time Data Exchange (RTDE) Guide" (universal-robots.com
# articles). KUKA: "KUKA Sunrise.FRI" manual (KUKA Roboter GmbH).
PANDA = Preset(
    "franka_panda",
    # kDeltaT = 1e-3 s, include/franka/rate_limiting.h ("Sample time constant"); the FCI
    # runs at 1 kHz (Franka documentation, "Real-time requirements").
    1e-3,
    "libfranka (Franka Robotics, github.com/frankarobotics/libfranka): 1 kHz control "
    "loop (kDeltaT = 1e-3 s, include/franka/rate_limiting.h); src/control_loop.cpp "
    "(ControlLoop::createControlCommand) applies lowpassFilter, then limitRate; "
    "lowpassFilter (src/lowpass_filter.cpp) has gain T / (T + 1/(2π f_c)), ndob's "
    "'backward_euler', at kDefaultCutoffFrequency = 100 Hz (include/franka/lowpass_filter.h); "
    "limitRate at kMaxTorqueRate = 1000 − kLimitEps = 999.999 N·m/s per joint "
    "(include/franka/rate_limiting.h, kLimitEps = 1e-3); torque limits 87/87/87/87/12/12/12 "
    "N·m (Franka documentation, Robot and interface specifications, Limits for Panda, "
    "tau_j,max)",
    # Franka documentation, "Limits for Panda": τ_j,max = 87, 87, 87, 87, 12, 12, 12 N·m.
    torque_limit=(87.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0),
    actuation={
        # src/lowpass_filter.cpp: gain = T / (T + 1 / (2π f_c)), y = gain u + (1 − gain) y₋₁,
        # the backward-Euler pole 1 / (1 + 2π f_c T) (0.3859 at 1 kHz / 100 Hz), not the
        # exact e^{−2π f_c T} (gain 0.4665); f_c = kDefaultCutoffFrequency = 100.0 Hz,
        # include/franka/lowpass_filter.h.
        "low_pass": {"cutoff": 100.0, "discretization": "backward_euler"},
        # include/franka/rate_limiting.h: kMaxTorqueRate = {1000 − kLimitEps, ...} (7 joints),
        # kLimitEps = 1e-3.
        "rate_limit": {"rate": 1000.0 - 1e-3},
    },
)
PRESETS: dict[str, Preset] = {
    p.name: p
    for p in (
        PANDA,
        Preset(
            "ur_e_series",
            # RTDE Guide: the e-Series controller's real-time loop and RTDE stream run at up
            # to 500 Hz (URScript manual, "Module motion": the RuntimeMachine communicates with
            # the robot at 500 Hz).
            2e-3,
            "Universal Robots, Real-Time Data Exchange (RTDE) guide: the e-Series controller "
            "runs and streams at 500 Hz",
        ),
        Preset(
            "ur_cb3",
            # RTDE Guide: the CB-Series controller runs and streams at 125 Hz.
            8e-3,
            "Universal Robots, Real-Time Data Exchange (RTDE) guide: the CB-Series controller "
            "runs and streams at 125 Hz",
        ),
        Preset(
            "kuka_iiwa_fri",
            # Not traced to a primary document available to ndob: the Sunrise.FRI manual's
            # send-period rule for commanding (torque) mode is quoted from secondary sources
            # (FRI cycle times of 1, 2 or 4 ms); 2 ms is the value the preset takes, and a
            # scenario can set [simulation] control_period to its own cell's send period.
            2e-3,
            "KUKA Sunrise.FRI (Fast Robot Interface) for the LBR iiwa: the FRI send period "
            "for commanding (torque) mode, ≤ 2 ms; the preset takes the bound (not traced to "
            "the manual itself: see the comment in ndob/sensing/presets.py)",
        ),
    )
}


def preset(name: object, where: str = "") -> Preset:
    """The preset called `name`, or a `ConfigError` that lists the presets there are."""
    found = PRESETS.get(name) if isinstance(name, str) else None
    if found is None:
        prefix = f"{where}: " if where else ""
        raise ConfigError(f"{prefix}preset {name!r} is not one of {', '.join(PRESETS)}")
    return found


def merge(
    base: Mapping[str, Mapping[str, Any]], given: Mapping[str, Any], where: str = ""
) -> dict[str, dict[str, Any]]:
    """Per kind, `base`'s keys updated with `given`'s. A kind given as False, or with
    `enabled = false`, is dropped; `enabled` is not passed on."""
    out = {k: dict(v) for k, v in base.items()}
    for kind, keys in given.items():
        if keys is False:
            out.pop(kind, None)
            continue
        if not isinstance(keys, Mapping):
            prefix = f"{where}: " if where else ""
            raise ConfigError(
                f"{prefix}'{kind}' must be a table of the stage's keys (or false), got {keys!r:.80}"
            )
        enabled = keys.get("enabled", True)
        if not isinstance(enabled, bool):
            raise ConfigError(f"{where} [{kind}]: 'enabled' must be true or false, got {enabled!r}")
        if not enabled:
            out.pop(kind, None)
            continue
        merged = out.get(kind, {})
        merged.update({k: v for k, v in keys.items() if k != "enabled"})
        out[kind] = merged
    return out


def build_stages(
    side: str,
    tables: Mapping[str, Mapping[str, Any]],
    model: Any,
    registry: Any = None,
    where: str = "",
) -> tuple[Any, ...]:
    """The stages of `side` from validated-or-raw kind tables (each checked against its
    kind's keys, `ndob.fields.fill`), built for `model`."""
    from ndob.fields import fill
    from ndob.kinds import BuildContext
    from ndob.registry import default

    registry = registry or default()
    role = SIDES[side]
    out = []
    for name, keys in tables.items():
        at = f"{where} [{side}.{name}]" if where else f"[{side}.{name}]"
        kind = registry.get_kind(role, name, where or f"[{side}]")
        spec = fill(at, dict(keys), dict(kind.fields))
        ctx = BuildContext(n=model.n_joints, model=model, control_period=0.0, where=at)
        try:
            out.append(kind.build(spec, ctx))
        except ConfigError as exc:
            raise ConfigError(f"{at}: {exc}") from exc
    return tuple(out)
