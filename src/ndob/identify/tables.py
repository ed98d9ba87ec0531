"""The friction table `friction.toml`: friction forms, offsets and armature, per joint.

Written by `ndob identify` next to `model.urdf`; read back by `read_friction` and
`load_identified`. Every array has one value per joint, in `joint_names` order. Sign: the
measured joint torque is τ = rnea(q, q̇, q̈) + τ_f(q̇) + o (rnea with the URDF's bodies and
the armature below), so friction as a disturbance is τ_d = −τ_f, and o is a constant
offset of the torque sensor (not a force on the robot).

    [identified]                # where it came from
    prior_model = "panda"
    urdf = "model.urdf"
    tool_frame = "panda_hand_tcp"
    joint_names = [...]
    gravity = [0.0, 0.0, -9.81]  # m/s², what the URDF cannot hold
    fitted = "t < 14.61 s of ..."

    [armature]                   # kg·m², on M's diagonal (pinocchio model.armature)
    values = [...]

    [viscous_coulomb]            # τ_f = F_v q̇ + F_c s(q̇), s = tanh(q̇/ε) (sgn if ε = 0)
    viscous = [...]              # N·m·s/rad
    coulomb = [...]              # N·m
    smooth_epsilon = 0.01        # rad/s
    offset = [...]               # N·m

    [stribeck]                   # eq. (18), the fields of ndob.disturbances.StribeckFriction
    coulomb, static, viscous, stribeck_velocity, smooth_epsilon, offset

    [sigmoid]                    # Gaz et al. 2019: φ₁/(1+e^{−φ₂(q̇+φ₃)}) − φ₁/(1+e^{−φ₂φ₃})
    phi1, phi2, phi3, offset

Only the forms that were fitted are present. Unknown sections and keys are refused.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ndob._validate import read_toml
from ndob.errors import ConfigError
from ndob.fields import refuse_unknown
from ndob.identify.friction import FORM_PARAMETERS, FORMS, evaluate
from ndob.identify.parameters import FloatArray

_IDENTIFIED = ("prior_model", "urdf", "tool_frame", "joint_names", "gravity", "fitted")


@dataclass(frozen=True)
class FrictionTable:
    """One form's parameters per joint (`FORM_PARAMETERS` names), offsets and ε."""

    form: str
    parameters: Mapping[str, tuple[float, ...]]
    offset: tuple[float, ...]
    smooth_epsilon: float = 0.0

    def torque(self, dq: FloatArray) -> FloatArray:
        """τ_f(q̇) + o, shape (N, n), for velocities (N, n) (module docs' sign)."""
        dq = np.atleast_2d(np.asarray(dq, dtype=float))
        out = np.empty_like(dq)
        names = FORM_PARAMETERS[self.form]
        for j in range(dq.shape[1]):
            params = np.array([self.parameters[k][j] for k in names])
            out[:, j] = evaluate(self.form, dq[:, j], params, self.smooth_epsilon) + self.offset[j]
        return out

    def as_disturbance(self) -> Any:
        """This form as the registry's disturbance term (τ_d = −τ_f), for a plant or a
        model of `ndob.simulate`: `SigmoidFriction` (`sigmoid_friction`) or
        `StribeckFriction` (`stribeck`; viscous + Coulomb is eq. (18) with F_s = F_c). The
        offset is the torque sensor's, not a force on the robot, so it is not in it."""
        from ndob.disturbances import SigmoidFriction, StribeckFriction

        p = self.parameters
        eps = self.smooth_epsilon or None
        if self.form == "sigmoid":
            return SigmoidFriction(p["phi1"], p["phi2"], p["phi3"])
        if self.form == "stribeck":
            return StribeckFriction(
                p["coulomb"], p["static"], p["viscous"], p["stribeck_velocity"], eps
            )
        ones = (1.0,) * len(p["coulomb"])
        return StribeckFriction(p["coulomb"], p["coulomb"], p["viscous"], ones, eps)


@dataclass(frozen=True)
class FrictionFile:
    """A parsed `friction.toml` (module docs)."""

    joint_names: tuple[str, ...]
    armature: tuple[float, ...]
    tables: Mapping[str, FrictionTable]
    gravity: tuple[float, float, float] = (0.0, 0.0, -9.81)
    tool_frame: str | None = None
    urdf: str | None = None
    prior_model: str | None = None
    fitted: str = ""
    extra: Mapping[str, Any] = field(default_factory=dict)


def _value(v: Any) -> str:
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, Sequence):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    x = float(v)
    if not math.isfinite(x):
        raise ConfigError(f"friction table: a value is not finite ({x!r})")
    return repr(x)


def friction_text(table: FrictionFile) -> str:
    """`friction.toml` of the module docs."""
    lines = [
        "# Friction and armature identified by `ndob identify` (docs/identification.md).",
        "# tau_measured = rnea(q, dq, ddq) + tau_f(dq) + offset; as a disturbance, -tau_f.",
        "",
        "[identified]",
    ]
    head = {
        "prior_model": table.prior_model or "",
        "urdf": table.urdf or "",
        "tool_frame": table.tool_frame or "",
        "joint_names": list(table.joint_names),
        "gravity": list(table.gravity),
        "fitted": table.fitted,
    }
    lines += [f"{k} = {_value(v)}" for k, v in head.items()]
    lines += ["", "[armature]", f"values = {_value(table.armature)}"]
    for form in FORMS:
        if form not in table.tables:
            continue
        t = table.tables[form]
        lines += ["", f"[{form}]"]
        lines += [f"{k} = {_value(t.parameters[k])}" for k in FORM_PARAMETERS[form]]
        if form != "sigmoid":
            lines.append(f"smooth_epsilon = {_value(t.smooth_epsilon)}")
        lines.append(f"offset = {_value(t.offset)}")
    return "\n".join(lines) + "\n"


def _numbers(where: str, key: str, value: Any, n: int) -> tuple[float, ...]:
    if (
        not isinstance(value, list)
        or len(value) != n
        or not all(isinstance(v, int | float) and not isinstance(v, bool) for v in value)
        or not all(math.isfinite(v) for v in value)
    ):
        raise ConfigError(f"{where}: {key} must be a list of {n} finite numbers, got {value!r:.80}")
    return tuple(float(v) for v in value)


def _scalar(where: str, key: str, value: Any) -> float:
    if not isinstance(value, int | float) or isinstance(value, bool) or not math.isfinite(value):
        raise ConfigError(f"{where}: {key} must be a finite number, got {value!r}")
    if value < 0:
        raise ConfigError(f"{where}: {key} must be ≥ 0, got {value!r}")
    return float(value)


def parse_friction(doc: Mapping[str, Any], where: str) -> FrictionFile:
    """A `FrictionFile` from the parsed TOML `doc` (module docs); errors name `where`."""
    refuse_unknown(where, doc, ("identified", "armature", *FORMS))
    for section in ("identified", "armature"):
        if not isinstance(doc.get(section), Mapping):
            raise ConfigError(f"{where}: section [{section}] is required")
    head = doc["identified"]
    refuse_unknown(f"{where} [identified]", head, _IDENTIFIED)
    names = head.get("joint_names")
    if not isinstance(names, list) or not names or not all(isinstance(x, str) for x in names):
        raise ConfigError(f"{where} [identified]: joint_names must be a list of joint names")
    n = len(names)
    refuse_unknown(f"{where} [armature]", doc["armature"], ("values",))
    armature = _numbers(f"{where} [armature]", "values", doc["armature"].get("values"), n)
    gravity = _numbers(
        f"{where} [identified]", "gravity", head.get("gravity", [0.0, 0.0, -9.81]), 3
    )
    tables = {}
    for form in FORMS:
        if form not in doc:
            continue
        section = doc[form]
        here = f"{where} [{form}]"
        if not isinstance(section, Mapping):
            raise ConfigError(f"{here} must be a table")
        keys = (
            *FORM_PARAMETERS[form],
            "offset",
            *(() if form == "sigmoid" else ("smooth_epsilon",)),
        )
        refuse_unknown(here, section, keys)
        params = {k: _numbers(here, k, section.get(k), n) for k in FORM_PARAMETERS[form]}
        eps = _scalar(here, "smooth_epsilon", section.get("smooth_epsilon", 0.0))
        offset = _numbers(here, "offset", section.get("offset"), n)
        tables[form] = FrictionTable(form, params, offset, eps)
    text = {k: head.get(k) for k in ("prior_model", "urdf", "tool_frame", "fitted")}
    for k, v in text.items():
        if v is not None and not isinstance(v, str):
            raise ConfigError(f"{where} [identified]: {k} must be a string, got {v!r}")
    return FrictionFile(
        tuple(names),
        armature,
        tables,
        (gravity[0], gravity[1], gravity[2]),
        text["tool_frame"] or None,
        text["urdf"] or None,
        text["prior_model"] or None,
        text["fitted"] or "",
    )


def read_friction(path: str | Path) -> FrictionFile:
    """Read and check a `friction.toml`."""
    file = Path(path)
    doc = read_toml(file, "friction table")
    return parse_friction(doc, str(file))


def load_identified(urdf: str | Path, friction: str | Path | None = None) -> Any:
    """The identified `PinocchioModel`: `model.urdf`, with `friction.toml`'s armature, tool
    frame and gravity applied (`friction`: default `friction.toml` beside the URDF)."""
    import pinocchio as pin

    from ndob.models import PinocchioModel, from_urdf

    urdf = Path(urdf)
    table = read_friction(urdf.with_name("friction.toml") if friction is None else friction)
    base = from_urdf(urdf, tool_frame=table.tool_frame)
    if base.joint_names != table.joint_names:
        raise ConfigError(
            f"{urdf}: its joints {base.joint_names} are not the friction table's {table.joint_names}"
        )
    pm = base.pin_model.copy()
    pm.armature = np.array(table.armature)
    pm.gravity = pin.Motion(np.concatenate([np.array(table.gravity), np.zeros(3)]))
    return PinocchioModel(pm, tool_frame=base.tool_frame, name=base.name)
