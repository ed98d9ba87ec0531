"""`check_component`: does a component keep the contract of `ndob.contracts`?

Run it on your own model, disturbance, reference, law, observer or stage, like Gymnasium's
`check_env`; the tests run it over every registered kind. It checks:

- the class: `kernels` is the role's NamedTuple, each kernel a module-level numba function
  (unless the class says why it cannot be compiled, `compiled_reason`); `pack()` returns
  a `Packed` whose arrays are the same on every call;
- every kernel, on random inputs: outputs of the right shape, finite, deterministic (two
  calls, the same bits), and the compiled kernel equal to its interpreted `py_func` to
  round-off (`tol`, relative);
- the maths the contract promises: for a model, M symmetric positive definite,
  C q̇ + G = bias, Ṁ − 2C skew-symmetric, `solve_mass` and `forward_dynamics` consistent
  with M, the Jacobian's linear rows the derivative of the frame's position,
  `add_frame_wrench` = Jᵀ w; for a reference, q̇_d and q̈_d the derivatives of q_d;
- with `loop=True`, a short closed loop around the component, compiled and interpreted:
  every recorded series equal to round-off.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ndob import contracts as C
from ndob.errors import ConfigError

#: Central differences at h = 1e-6 agree with a derivative to about 1e-9 relative.
FD_TOL = 1e-6

_ROLES = (
    ("model", C.Model, C.ModelKernels),
    ("disturbance", C.Disturbance, C.DisturbanceKernels),
    ("reference", C.Reference, C.ReferenceKernels),
    ("law", C.ControlLaw, C.LawKernels),
    ("observer", C.Observer, C.ObserverKernels),
    ("sensor", C.SensorStage, C.SensorKernels),
    ("command", C.CommandStage, C.CommandKernels),
)


@dataclass(frozen=True)
class ComponentCheck:
    """Outcome of `check_component`: `ok`, the problems found, and the worst residuals."""

    role: str
    ok: bool
    problems: tuple[str, ...]
    residuals: dict[str, float] = field(default_factory=dict)


class _Report:
    def __init__(self, tol: float) -> None:
        self.tol = tol
        self.problems: list[str] = []
        self.residuals: dict[str, float] = {}

    def close(self, name: str, a: Any, b: Any, tol: float | None = None) -> None:
        """a and b agree to `tol` (default: the report's) relative to max(1, |b|)."""
        a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
        if a.shape != b.shape:
            self.problems.append(f"{name}: shapes {a.shape} and {b.shape} differ")
            return
        tol = self.tol if tol is None else tol
        err = float(np.max(np.abs(a - b), initial=0.0)) / max(
            1.0, float(np.max(np.abs(b), initial=0.0))
        )
        if not np.isfinite(err):
            err = 0.0 if np.array_equal(a, b, equal_nan=True) else np.inf
        self.residuals[name] = max(self.residuals.get(name, 0.0), err)
        if err > tol:
            self.problems.append(f"{name}: differ by {err:.3g} (relative), more than {tol:g}")

    def finite(self, name: str, a: Any) -> None:
        if not np.all(np.isfinite(np.asarray(a, dtype=float))):
            self.problems.append(f"{name}: not finite")


def _role(component: Any) -> tuple[str, Any]:
    for name, base, kernels_type in _ROLES:
        if isinstance(component, base):
            return name, kernels_type
    raise ConfigError(
        f"{type(component).__name__} is not an ndob component (a subclass of a class of "
        "ndob.contracts: Model, Disturbance, Reference, ControlLaw, Observer, SensorStage, "
        "CommandStage)"
    )


def _both(kernels: Any, field_name: str) -> tuple[Any, Any]:
    fn = getattr(kernels, field_name)
    return fn, getattr(fn, "py_func", fn)


def _call(report: _Report, label: str, fn: Any, py: Any, args: list[Any], outs: list[int]) -> Any:
    """Call the compiled and interpreted kernel on copies; compare the outputs `outs`."""
    results = []
    for f in (fn, fn, py):
        copies = [np.array(a, copy=True) if isinstance(a, np.ndarray) else a for a in args]
        value = f(*copies)
        results.append(([copies[k] for k in outs], value))
    (first, v1), (second, _), (interp, _) = results
    for k, (a, b, c) in enumerate(zip(first, second, interp, strict=True)):
        if not np.array_equal(a, b, equal_nan=True):
            report.problems.append(f"{label}: two calls give different results (output {k})")
        report.close(f"{label} compiled vs interpreted", a, c)
        report.finite(label, a)
    return first, v1


def _static(report: _Report, component: Any, kernels_type: Any, role: str) -> None:
    kernels = type(component).kernels
    if not isinstance(kernels, kernels_type):
        report.problems.append(
            f"kernels is a {type(kernels).__name__}, not ndob.contracts.{kernels_type.__name__}"
        )
        return
    if type(component).compiled_reason is None:
        from ndob.engine.compose import _importable

        for fn in kernels:
            if fn is None or isinstance(fn, str):
                continue
            try:
                _importable(fn, component)
            except ConfigError as exc:
                report.problems.append(str(exc))


def _packed(report: _Report, pack: Any, *args: Any) -> C.Packed:
    a, b = pack(*args), pack(*args)
    if not isinstance(a, C.Packed):
        report.problems.append(f"pack() returned {type(a).__name__}, not ndob.contracts.Packed")
        return C.Packed()
    if not (np.array_equal(a.floats, b.floats) and np.array_equal(a.ints, b.ints)):
        report.problems.append("pack() gives different arrays on two calls")
    report.finite("pack() floats", a.floats)
    return a


def _state(model: Any, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    from ndob.models.checks import random_state

    return random_state(model, rng)


def _check_model(report: _Report, model: Any, rng: np.random.Generator, samples: int) -> None:
    from ndob.models.checks import check_model

    n = model.n_joints
    p = _packed(report, model.pack)
    k = model._kern()
    ws = np.zeros(max(p.workspace, 1))
    for _ in range(samples):
        q, dq = _state(model, rng)
        force = rng.normal(size=n)
        w = rng.normal(size=6)
        (mass,), _ = _call(
            report,
            "mass_matrix",
            *_both(k, "mass_matrix"),
            [p.floats, p.ints, ws, q, np.zeros((n, n))],
            [4],
        )
        (bias,), _ = _call(
            report,
            "bias_forces",
            *_both(k, "bias_forces"),
            [p.floats, p.ints, ws, q, dq, np.zeros(n)],
            [5],
        )
        (grav,), _ = _call(
            report, "gravity", *_both(k, "gravity"), [p.floats, p.ints, ws, q, np.zeros(n)], [4]
        )
        (cor,), _ = _call(
            report,
            "coriolis_matrix",
            *_both(k, "coriolis_matrix"),
            [p.floats, p.ints, ws, q, dq, np.zeros((n, n))],
            [5],
        )
        (m2, b2), _ = _call(
            report,
            "mass_and_bias",
            *_both(k, "mass_and_bias"),
            [p.floats, p.ints, ws, q, dq, np.zeros((n, n)), np.zeros(n)],
            [5, 6],
        )
        report.close("mass_and_bias vs mass_matrix", m2, mass)
        report.close("mass_and_bias vs bias_forces", b2, bias)
        report.close("C q̇ + G vs bias_forces", cor @ dq + grav, bias, 1e-10)
        (mom, ctdq, g2), _ = _call(
            report,
            "momentum_terms",
            *_both(k, "momentum_terms"),
            [p.floats, p.ints, ws, q, dq, np.zeros(n), np.zeros(n), np.zeros(n)],
            [5, 6, 7],
        )
        report.close("momentum_terms p vs M q̇", mom, mass @ dq, 1e-10)
        report.close("momentum_terms vs Cᵀ q̇", ctdq, cor.T @ dq, 1e-10)
        report.close("momentum_terms vs gravity", g2, grav)
        (sol,), _ = _call(
            report,
            "solve_mass",
            *_both(k, "solve_mass"),
            [p.floats, p.ints, ws, mass.copy(), force.copy()],
            [4],
        )
        report.close("M · solve_mass(b) vs b", mass @ sol, force, 1e-9)
        (acc, b3), _ = _call(
            report,
            "forward_dynamics",
            *_both(k, "forward_dynamics"),
            [p.floats, p.ints, ws, q, dq, force.copy(), np.zeros(n), np.zeros(n)],
            [6, 7],
        )
        report.close("forward_dynamics vs M⁻¹(τ − bias)", mass @ acc, force - bias, 1e-9)
        report.close("forward_dynamics bias", b3, bias)
        (jac,), _ = _call(
            report,
            "frame_jacobian",
            *_both(k, "frame_jacobian"),
            [p.floats, p.ints, ws, q, 0, np.zeros((6, n))],
            [5],
        )
        (pose,), _ = _call(
            report,
            "frame_placement",
            *_both(k, "frame_placement"),
            [p.floats, p.ints, ws, q, 0, np.zeros((4, 4))],
            [5],
        )
        h = 1e-6
        fd = np.zeros((3, n))
        for j in range(n):
            e = np.zeros(n)
            e[j] = h
            up, down = np.zeros((4, 4)), np.zeros((4, 4))
            k.frame_placement(p.floats, p.ints, ws, q + e, 0, up)
            k.frame_placement(p.floats, p.ints, ws, q - e, 0, down)
            fd[:, j] = (up[:3, 3] - down[:3, 3]) / (2 * h)
        report.close(
            "Jacobian linear rows vs d(position)/dq",
            jac[:3],
            fd,
            FD_TOL,
        )
        (out,), _ = _call(
            report,
            "add_frame_wrench",
            *_both(k, "add_frame_wrench"),
            [p.floats, p.ints, ws, q, 0, w, np.zeros(n)],
            [6],
        )
        report.close("add_frame_wrench vs Jᵀ w", out, jac.T @ w, 1e-12)
        del pose
    result = check_model(model, rng=rng, samples=samples)
    report.problems.extend(result.problems)
    report.residuals.update({f"check_model {k}": v for k, v in result.residuals.items()})


def _sample_arrays(model: Any, needs: frozenset[str], rng: np.random.Generator) -> tuple[Any, Any]:
    n = model.n_joints
    q, dq = _state(model, rng)
    s = np.zeros((C.SAMPLE_ROWS, n))
    s[C.Q], s[C.DQ], s[C.DDQ] = q, dq, rng.normal(size=n)
    s[C.QD], s[C.DQD], s[C.DDQD] = (
        q + rng.normal(scale=0.1, size=n),
        rng.normal(size=n),
        rng.normal(size=n),
    )
    mats = np.zeros((2, n, n))
    C.fill_model_rows(model, frozenset(C.NEEDS), s, mats)
    return s, mats


def check_component(
    component: Any,
    model: Any = None,
    *,
    rng: np.random.Generator | None = None,
    samples: int = 5,
    tol: float = 1e-12,
    loop: bool = False,
    duration: float = 0.05,
) -> ComponentCheck:
    """Check `component` against the contract (module docs). `model` is the robot a
    disturbance, reference or stage is checked on (default: a 2-link planar arm)."""
    from ndob.models import planar2r

    rng = rng if rng is not None else np.random.default_rng(0)
    role, kernels_type = _role(component)
    report = _Report(tol)
    _static(report, component, kernels_type, role)
    if report.problems:
        return ComponentCheck(role, False, tuple(report.problems), report.residuals)
    host = model or getattr(component, "model", None) or getattr(component, "observer_model", None)
    host = host if host is not None else (component if role == "model" else planar2r())
    n = host.n_joints
    k = component._kern()
    if role == "model":
        _check_model(report, component, rng, samples)
    elif role == "disturbance":
        p = _packed(report, component.pack, n)
        ws = np.zeros(max(p.workspace, 1))
        for _ in range(samples):
            q, dq = _state(host, rng)
            z = rng.normal(size=p.state)
            t = float(rng.uniform(0.0, 1.0))
            size = n if k.output == "torque" else 6
            _call(
                report,
                "evaluate",
                *_both(k, "evaluate"),
                [p.floats, p.ints, ws, t, q, dq, z, np.zeros(size)],
                [7],
            )
            if p.state and k.derivative is not None:
                _call(
                    report,
                    "derivative",
                    *_both(k, "derivative"),
                    [p.floats, p.ints, ws, t, q, dq, z, np.zeros(p.state)],
                    [7],
                )
            elif p.state:
                report.problems.append("the term has state but no derivative kernel")
    elif role == "reference":
        p = _packed(report, component.pack)
        ws = np.zeros(max(p.workspace, 1))
        breaks = component.breakpoints(1.0)
        for t in rng.uniform(0.0, 1.0, samples):
            (out,), _ = _call(
                report,
                "evaluate",
                *_both(k, "evaluate"),
                [p.floats, p.ints, ws, float(t), np.zeros((3, n))],
                [4],
            )
            if all(abs(t - b) > 1e-3 for b in breaks):
                h = 1e-6
                up, down = np.zeros((3, n)), np.zeros((3, n))
                k.evaluate(p.floats, p.ints, ws, float(t) + h, up)
                k.evaluate(p.floats, p.ints, ws, float(t) - h, down)
                report.close("q̇_d vs dq_d/dt", out[1], (up[0] - down[0]) / (2 * h), FD_TOL)
                report.close("q̈_d vs dq̇_d/dt", out[2], (up[1] - down[1]) / (2 * h), FD_TOL)
    elif role == "law":
        p = _packed(report, component.pack)
        ws = np.zeros(max(p.workspace, 1))
        for _ in range(samples):
            s, mats = _sample_arrays(host, component.needs, rng)
            _call(
                report,
                "torque",
                *_both(k, "torque"),
                [p.floats, p.ints, ws, 0.0, s, mats, np.zeros(n)],
                [6],
            )
    elif role == "observer":
        p = _packed(report, component.pack)
        ws = np.zeros(max(p.workspace, 1))
        dt = 1e-3
        for _ in range(samples):
            s, mats = _sample_arrays(host, component.needs, rng)
            tau = rng.normal(size=n)
            (x0,), _ = _call(
                report,
                "initial",
                *_both(k, "initial"),
                [p.floats, p.ints, ws, 0.0, dt, s, mats, np.zeros(p.state)],
                [7],
            )
            (x1, _hat), _ = _call(
                report,
                "estimate",
                *_both(k, "estimate"),
                [p.floats, p.ints, ws, 0.0, dt, s, mats, x0, np.zeros(n)],
                [7, 8],
            )
            (x2,), _ = _call(
                report,
                "update",
                *_both(k, "update"),
                [p.floats, p.ints, ws, 0.0, dt, s, mats, tau, x1],
                [8],
            )
            _call(
                report,
                "estimate after update",
                *_both(k, "estimate"),
                [p.floats, p.ints, ws, dt, dt, s, mats, x2, np.zeros(n)],
                [7, 8],
            )
            if k.derivative is not None:
                _call(
                    report,
                    "derivative",
                    *_both(k, "derivative"),
                    [p.floats, p.ints, ws, 0.0, s, mats, tau, x1, np.zeros(p.state)],
                    [8],
                )
    else:  # sensor or command stage
        p = _packed(report, component.pack, n)
        ws = np.zeros(max(p.workspace, 1))
        for step in range(samples):
            q, dq = _state(host, rng)
            rnd = rng.normal(size=p.randoms)
            x = np.zeros(p.state)
            if role == "sensor":
                _call(
                    report,
                    "measure",
                    *_both(k, "measure"),
                    [p.floats, p.ints, ws, step, step * 1e-3, 1e-3, x, rnd, q, dq],
                    [6, 8, 9],
                )
            else:
                _call(
                    report,
                    "command",
                    *_both(k, "command"),
                    [
                        p.floats,
                        p.ints,
                        ws,
                        step,
                        step * 1e-3,
                        1e-3,
                        x,
                        rnd,
                        rng.normal(scale=10.0, size=n),
                    ],
                    [6, 8],
                )
    if loop and not report.problems:
        _check_loop(report, component, role, host, duration)
    return ComponentCheck(role, not report.problems, tuple(report.problems), report.residuals)


def _check_loop(report: _Report, component: Any, role: str, model: Any, duration: float) -> None:
    """A short loop around `component`, compiled and interpreted: the same series."""
    from ndob.controllers import ComputedTorque, DisturbanceCompensated
    from ndob.disturbances import NoDisturbance
    from ndob.observers import PaperObserver
    from ndob.references import Sinusoid
    from ndob.results import SERIES
    from ndob.simulation.plant import RigidBodyPlant
    from ndob.simulation.run import simulate
    from ndob.simulation.settings import SimulationSettings

    n = model.n_joints
    plant_model = component if role == "model" else model
    law = component if role == "law" else ComputedTorque.create(plant_model, 25.0, 10.0)
    observer = component if role == "observer" else PaperObserver(plant_model, 5.0, 4.0)
    reference = component if role == "reference" else Sinusoid.create([0.1] * n, 1.0, 0.2)
    disturbance = component if role == "disturbance" else NoDisturbance()
    plant = RigidBodyPlant(plant_model, disturbance, step=5e-4)
    controller = DisturbanceCompensated(law, observer)
    settings = SimulationSettings(
        duration=duration,
        sensing=(component,) if role == "sensor" else (),
        actuation=(component,) if role == "command" else (),
    )
    results = []
    for path in ("compiled", "python"):
        if path == "compiled" and type(component).compiled_reason is not None:
            continue
        results.append(simulate(plant, controller, reference, settings, path=path))  # type: ignore[arg-type]
    if len(results) == 2:
        for name in SERIES:
            report.close(
                f"loop {name}: compiled vs interpreted",
                getattr(results[0], name),
                getattr(results[1], name),
            )
