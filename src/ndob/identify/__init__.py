"""Identify the model an observer needs: inertial parameters, friction and offsets from logs.

`identify(model, signals, options)` fits one set of signals; `prepare(log, FilterSpec(...))`
makes those signals from a `RobotLog` (one zero-phase filter for q, q̇, τ; q̈ from q̇);
`run_identification` splits a log into fit and held-out parts and reports both ways;
`identified_model` is the result as a `PinocchioModel`, `urdf_text` / `load_identified`
its URDF and friction table. The maths, the choices and the workflow: docs/identification.md.

Two subpackages build on these: `ndob.identify.excite` (`ndob excite`: a Fourier excitation
that makes the base parameters well conditioned) and `ndob.identify.payload` (the 10
parameters of a load at the tool; docs/excitation_and_payload.md).
"""

from typing import Any

_LAZY = {
    "BaseParameters": "ndob.identify.base",
    "structural_base": "ndob.identify.base",
    "ConsistencyOptions": "ndob.identify.consistency",
    "FilterSpec": "ndob.identify.filtering",
    "prepare": "ndob.identify.filtering",
    "Identification": "ndob.identify.fit",
    "IdentifyOptions": "ndob.identify.fit",
    "identify": "ndob.identify.fit",
    "Layout": "ndob.identify.parameters",
    "layout_of": "ndob.identify.parameters",
    "pseudo_inertia": "ndob.identify.parameters",
    "regressor": "ndob.identify.regressor",
    "Split": "ndob.identify.run",
    "run_identification": "ndob.identify.run",
    "Signals": "ndob.identify.signals",
    "load_identified": "ndob.identify.tables",
    "read_friction": "ndob.identify.tables",
    "identified_model": "ndob.identify.urdf",
    "urdf_text": "ndob.identify.urdf",
    "load_identify_file": "ndob.identify.config",
}


def __getattr__(name: str) -> Any:
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'ndob.identify' has no attribute {name!r}")
    import importlib

    return getattr(importlib.import_module(module), name)


__all__ = sorted(_LAZY)
