"""What every component of ndob provides: read this module first.

A closed loop is built from components of six roles. Each component is **one class**: its
numbers are frozen, validated fields; its maths is a handful of module-level numba
*kernels* (`ndob.engine.jit.kernel`) that the class names in `kernels`. That one
definition runs on every path: from Python (the methods of the classes below call the
kernels), inside the compiled loop (`ndob.engine` generates a small module per loop
structure that *calls* the kernels, never restates them), interpreted for checking, and
around a MuJoCo plant.

    model (eq. 1) ─ law (eq. 9) ─ observer (eqs. 11–14) ─ reference ─ disturbance ─ stages

A component turns itself into arrays with `pack()`, a `Packed`: `floats` (its numbers),
`ints` (its integers), and how much `workspace` (scratch floats), `state` and per-instant
`randoms` its kernels need. Kernels receive those arrays first, as `f, i` (and `ws`), then
the signals. n is the number of joints; every array argument is float64 unless said.

**Models** (`Model`, `ModelKernels`): M(q) q̈ + C(q, q̇) q̇ + G(q) = τ + τ_d.

| kernel                                         | writes                                   |
|------------------------------------------------|------------------------------------------|
| `mass_matrix(f, i, ws, q, M)`                  | M (n, n)                                 |
| `bias_forces(f, i, ws, q, dq, out)`            | C q̇ + G (n)                              |
| `mass_and_bias(f, i, ws, q, dq, M, out)`       | both at one state                        |
| `gravity(f, i, ws, q, out)`                    | G (n)                                    |
| `coriolis_matrix(f, i, ws, q, dq, C)`          | C (n, n), Christoffel: Ṁ − 2C skew       |
| `momentum_terms(f, i, ws, q, dq, p, c, g)`     | p ← M q̇, c ← Cᵀ q̇, g ← G (n each), for momentum observers |
| `solve_mass(f, i, ws, A, b)`                   | b ← A⁻¹ b for A with M's sparsity (A destroyed) |
| `forward_dynamics(f, i, ws, q, dq, force, acc, bias)` | acc ← M⁻¹(force − C q̇ − G), bias ← C q̇ + G (`mass_and_bias`, then `solve_mass`) |
| `frame_jacobian(f, i, ws, q, slot, J)`         | J (6, n) of frame `slot`, [v; ω], base axes |
| `frame_placement(f, i, ws, q, slot, T)`        | T (4, 4) of frame `slot` in the base     |
| `add_frame_wrench(f, i, ws, q, slot, w, out)`  | out += J(q)ᵀ w, w (6) = (force, moment)  |

Frame slot 0 is the tool; `pack(frames)` adds the named frames as slots 1, 2, ...

**Disturbances** (`Disturbance`, `DisturbanceKernels`): terms of τ_d, evaluated by the plant
at its own state, summed in order from 0. `output = "torque"`: `torque(f, i, ws, t, q, dq,
z, out)` adds a joint torque to `out` (n). `output = "wrench"`: `wrench(f, i, ws, t, q, dq,
z, w)` writes a 6-vector acting at frame slot `i[0]`, which the loop maps with the plant's
`add_frame_wrench`. A term with `state > 0` has internal states z, integrated with the
plant's RK4 stages through `derivative(f, i, ws, t, q, dq, z, dz)`. Two optional kernels
(`docs/friction.md`):

- `step(f, i, ws, t, h, q, dq, z)`: z ← its states advanced over h at the frozen (q, q̇),
  for states too stiff for explicit RK4 (LuGre's bristles). The loop then holds z through
  the RK4 stages of (q, q̇) (its `derivative` is not integrated there) and calls `step` for
  h/2 before and after every RK4 step (Strang splitting: second order, and as stable as
  `step` is);
- `hold(f, i, ws, t, q, dq, z, M, net, out, accel)`: constraint forces (Karnopp's
  stick). At every evaluation of the plant's dynamics, with M = M(q) and net = τ + τ_d −
  C q̇ − G (τ_d including this term's `torque`), it adds to `out` and to `net` the change of
  its torque and sets accel[j] to the q̈_j it imposes on a joint it holds (the loop fills
  accel with NaN and gives those joints exactly that q̈). Only `RigidBodyPlant` resolves
  it; elsewhere (the continuous mode, `torque()` from Python) the term is its `torque`.

**References** (`Reference`): `evaluate(f, i, ws, t, out)` writes q_d, q̇_d, q̈_d as the
rows of `out` (3, n); `breakpoints(t_end)` (Python) lists the times where they jump.

**Laws** (`ControlLaw`): `torque(f, i, ws, t, s, mats, out)` writes τ (n) from the
*sample*:

    s     (SAMPLE_ROWS, n): rows Q, DQ, DDQ (measured q, q̇, backward-difference q̈),
          QD, DQD, DDQD (reference), BIAS = C q̇ + G, GRAV = G, MOM = M q̇ and
          CTDQ = Cᵀ q̇ of the law's model at the measured state;
    mats  (2, n, n): MASS = M(q) and CORIOLIS = C(q, q̇) of that model.

Only the evaluations a class lists in `needs` ("mass_matrix", "bias", "gravity",
"coriolis", "momentum": the rows MOM, CTDQ and GRAV) are filled in; the others hold stale
numbers. A component asks for the least it reads: a momentum observer needs M q̇, Cᵀ q̇
and G, which a tree evaluates in O(n) without forming M or C.

**Observers** (`Observer`): a state x of `state` entries and, at every control instant
t_k = k dt (dt the control period),

    initial(f, i, ws, t, dt, s, mats, x)            x ← x₀ (first instant only)
    estimate(f, i, ws, t, dt, s, mats, x, out)      out ← τ̂_d; may correct x with this sample
    update(f, i, ws, t, dt, s, mats, tau, x)        x ← the state at the next instant
    derivative(f, i, ws, t, s, mats, tau, x, dx)    continuous-time ẋ (the continuous mode)

`estimate` runs *before* the law at the same instant and `update` *after* it, with the
torque that was applied. The sample `s` is that of the observer's own model. The continuous
mode calls `initial` and `estimate` with dt = 0, asking for their T → 0 form.

**Stages** (`ndob.sensing`): `measure(f, i, ws, k, t, dt, x, rnd, q, dq)` transforms the
measured q, q̇ in place before anything reads them; `command(f, i, ws, k, t, dt, x, rnd,
tau)` transforms the torque the controller commands. `rnd` holds the stage's `randoms`
standard normal draws of instant k (from its own seed).

**Plants** (`ndob.simulation.plant`): `RigidBodyPlant` (ndob's model under disturbances,
RK4 between control instants, compiled) and `MujocoPlant` (MuJoCo's physics, driven from
Python with the controller compiled).

`ndob.engine.check_component` checks any component against this contract.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from functools import cached_property
from typing import TYPE_CHECKING, Any, ClassVar, NamedTuple, Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ndob._validate import FloatArray, joint_vector
from ndob.errors import ConfigError

IntArray = NDArray[np.int64]
Kernel = Callable[..., Any]

# Rows of the sample `s` (see the module docs).
Q, DQ, DDQ, QD, DQD, DDQD, BIAS, GRAV, MOM, CTDQ = range(10)
SAMPLE_ROWS = 10
# Slabs of `mats`.
MASS, CORIOLIS = 0, 1
# What a law or an observer may ask of its model.
NEEDS = ("mass_matrix", "bias", "gravity", "coriolis", "momentum")


@dataclass(frozen=True, eq=False)
class Packed:
    """A component as arrays: its numbers, its integers, and what its kernels need."""

    floats: FloatArray = field(default_factory=lambda: np.zeros(0))
    ints: IntArray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    workspace: int = 0
    state: int = 0
    randoms: int = 0

    def __post_init__(self) -> None:
        f = np.ascontiguousarray(self.floats, dtype=np.float64).ravel()
        i = np.ascontiguousarray(self.ints, dtype=np.int64).ravel()
        object.__setattr__(self, "floats", f)
        object.__setattr__(self, "ints", i)
        for name in ("workspace", "state", "randoms"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < 0:
                raise ConfigError(f"Packed.{name} must be a whole number ≥ 0, got {value!r}")


class ModelKernels(NamedTuple):
    mass_matrix: Kernel
    bias_forces: Kernel
    mass_and_bias: Kernel
    gravity: Kernel
    coriolis_matrix: Kernel
    solve_mass: Kernel
    frame_jacobian: Kernel
    frame_placement: Kernel
    add_frame_wrench: Kernel
    forward_dynamics: Kernel
    momentum_terms: Kernel


class DisturbanceKernels(NamedTuple):
    output: str  # "torque" or "wrench"
    evaluate: Kernel  # `torque` or `wrench` (see the module docs)
    derivative: Kernel | None = None
    step: Kernel | None = None  # z advanced over a plant step (see the module docs)
    hold: Kernel | None = None  # constraint (sticking) forces (see the module docs)


class ReferenceKernels(NamedTuple):
    evaluate: Kernel


class LawKernels(NamedTuple):
    torque: Kernel


class ObserverKernels(NamedTuple):
    initial: Kernel
    estimate: Kernel
    update: Kernel
    derivative: Kernel | None = None


def _work(size: int) -> FloatArray:
    return np.zeros(max(size, 1))


def interpreted(kernels: Any) -> Any:
    """The same kernels as plain Python functions (their `py_func`), for the interpreted loop."""
    return type(kernels)(*(getattr(k, "py_func", k) for k in kernels))


class _Kinded:
    """What every component class shares: whether it compiles, and its Python kernels.

    `compiled_reason` is None for a component whose kernels numba compiles; a class that
    cannot be compiled (it calls Python objects) sets it to the reason, which the loop
    reports, and overrides `host_kernels`.
    """

    kernels: ClassVar[Any]
    compiled_reason: ClassVar[str | None] = None

    def host_kernels(self) -> Any:
        """The kernels the interpreted loop calls (by default, the compiled ones' py_func)."""
        return interpreted(self.kernels)

    def _kern(self) -> Any:
        """What the Python methods call: the compiled kernels, or the host ones if none."""
        return self.kernels if self.compiled_reason is None else self.host_kernels()


class Model(_Kinded, ABC):
    """A robot model with compiled kernels (module docs); also a `Manipulator` in Python."""

    kernels: ClassVar[ModelKernels]

    @property
    @abstractmethod
    def name(self) -> str: ...

    @property
    @abstractmethod
    def n_joints(self) -> int: ...

    @property
    @abstractmethod
    def joint_kinds(self) -> tuple[Any, ...]: ...

    @property
    @abstractmethod
    def joint_names(self) -> tuple[str, ...]: ...

    @abstractmethod
    def pack(self, frames: Sequence[str] = ()) -> Packed:
        """The model's arrays with the tool as frame slot 0 and `frames` as slots 1, 2, ..."""

    @cached_property
    def _packed(self) -> Packed:
        return self.pack()

    def _q(self, q: ArrayLike, name: str = "q") -> FloatArray:
        return np.ascontiguousarray(joint_vector(q, self.n_joints, name))

    def mass_matrix(self, q: ArrayLike) -> FloatArray:
        """M(q), (n, n)."""
        p, n = self._packed, self.n_joints
        out = np.zeros((n, n))
        self._kern().mass_matrix(p.floats, p.ints, _work(p.workspace), self._q(q), out)
        return out

    def bias_forces(self, q: ArrayLike, dq: ArrayLike) -> FloatArray:
        """C(q, q̇) q̇ + G(q), (n,)."""
        p = self._packed
        out = np.zeros(self.n_joints)
        self._kern().bias_forces(
            p.floats, p.ints, _work(p.workspace), self._q(q), self._q(dq, "dq"), out
        )
        return out

    def gravity(self, q: ArrayLike) -> FloatArray:
        """G(q), (n,)."""
        p = self._packed
        out = np.zeros(self.n_joints)
        self._kern().gravity(p.floats, p.ints, _work(p.workspace), self._q(q), out)
        return out

    def coriolis_matrix(self, q: ArrayLike, dq: ArrayLike) -> FloatArray:
        """C(q, q̇) in the Christoffel form, (n, n)."""
        p, n = self._packed, self.n_joints
        out = np.zeros((n, n))
        self._kern().coriolis_matrix(
            p.floats, p.ints, _work(p.workspace), self._q(q), self._q(dq, "dq"), out
        )
        return out

    def momentum_terms(
        self, q: ArrayLike, dq: ArrayLike
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """(M(q) q̇, C(q, q̇)ᵀ q̇, G(q)), each (n,): what a momentum observer reads."""
        p, n = self._packed, self.n_joints
        momentum, transposed, grav = np.zeros(n), np.zeros(n), np.zeros(n)
        self._kern().momentum_terms(
            p.floats, p.ints, _work(p.workspace), self._q(q), self._q(dq, "dq"), momentum,
            transposed, grav,
        )  # fmt: skip
        return momentum, transposed, grav

    def jacobian(self, q: ArrayLike) -> FloatArray:
        """6×n geometric Jacobian of the tool point in base axes, rows [v; ω]."""
        return self.frame_jacobian(q, 0)

    def tool_pose(self, q: ArrayLike) -> FloatArray:
        """4×4 homogeneous transform of the tool frame in the base frame."""
        return self.frame_placement(q, 0)

    def frame_jacobian(self, q: ArrayLike, slot: int = 0, frames: Sequence[str] = ()) -> FloatArray:
        """J (6, n) of frame `slot` of `pack(frames)` (0: the tool)."""
        p = self.pack(frames) if frames else self._packed
        out = np.zeros((6, self.n_joints))
        self._kern().frame_jacobian(p.floats, p.ints, _work(p.workspace), self._q(q), slot, out)
        return out

    def frame_placement(
        self, q: ArrayLike, slot: int = 0, frames: Sequence[str] = ()
    ) -> FloatArray:
        """T (4, 4) of frame `slot` of `pack(frames)` (0: the tool)."""
        p = self.pack(frames) if frames else self._packed
        out = np.zeros((4, 4))
        self._kern().frame_placement(p.floats, p.ints, _work(p.workspace), self._q(q), slot, out)
        return out

    def forward_dynamics(self, q: ArrayLike, dq: ArrayLike, force: ArrayLike) -> FloatArray:
        """q̈ = M⁻¹(q) (force − C q̇ − G)."""
        p, n = self._packed, self.n_joints
        ws = _work(p.workspace)
        qv, dqv = self._q(q), self._q(dq, "dq")
        mass, bias = np.zeros((n, n)), np.zeros(n)
        self._kern().mass_and_bias(p.floats, p.ints, ws, qv, dqv, mass, bias)
        acc = self._q(force, "force") - bias
        self._kern().solve_mass(p.floats, p.ints, ws, mass, acc)
        return acc


def control_period(dt: Any) -> float:
    """`dt` as a control period: a finite number > 0 (s), or a `ConfigError` naming `dt`.

    There is no default: an observer's discrete update depends on the period it runs at
    (the implicit paper observer at 100 Hz is several N·m off if told 1 kHz).
    """
    if isinstance(dt, bool) or not isinstance(dt, int | float | np.integer | np.floating):
        raise ConfigError(f"dt (the control period, s) must be a number, got {dt!r:.80}")
    value = float(dt)
    if not np.isfinite(value) or value <= 0.0:
        raise ConfigError(f"dt (the control period, s) must be finite and > 0, got {dt!r}")
    return value


def _check_needs(cls: type, needs: frozenset[str]) -> None:
    unknown = sorted(needs - set(NEEDS))
    if unknown:
        raise TypeError(f"{cls.__name__}.needs has {unknown}; allowed: {NEEDS}")


def sample_arrays(
    model: Model | None, needs: frozenset[str], sample: Any
) -> tuple[FloatArray, FloatArray]:
    """(s, mats) of a `ndob.sample.Sample` for a component whose model is `model`.

    The Python counterpart of what the loop fills in: the measured and reference rows, then
    the model's evaluations the component `needs`, by the model's own kernels.
    """
    n = np.size(sample.q)
    s = np.zeros((SAMPLE_ROWS, n))
    for row, value in (
        (Q, sample.q),
        (DQ, sample.dq),
        (DDQ, sample.ddq),
        (QD, sample.q_d),
        (DQD, sample.dq_d),
        (DDQD, sample.ddq_d),
    ):
        s[row] = value
    mats = np.zeros((2, n, n))
    if model is not None and needs:
        fill_model_rows(model, needs, s, mats)
    return s, mats


def fill_model_rows(model: Model, needs: frozenset[str], s: FloatArray, mats: FloatArray) -> None:
    """The model evaluations of `needs` at the measured state of `s` (Python side)."""
    p = model._packed
    k = model._kern()
    ws = _work(p.workspace)
    q, dq = s[Q].copy(), s[DQ].copy()
    if "mass_matrix" in needs and "bias" in needs:
        k.mass_and_bias(p.floats, p.ints, ws, q, dq, mats[MASS], s[BIAS])
    elif "mass_matrix" in needs:
        k.mass_matrix(p.floats, p.ints, ws, q, mats[MASS])
    elif "bias" in needs:
        k.bias_forces(p.floats, p.ints, ws, q, dq, s[BIAS])
    if "momentum" in needs:  # G comes with it (the loop's order, `engine.compose`)
        k.momentum_terms(p.floats, p.ints, ws, q, dq, s[MOM], s[CTDQ], s[GRAV])
    elif "gravity" in needs:
        k.gravity(p.floats, p.ints, ws, q, s[GRAV])
    if "coriolis" in needs:
        k.coriolis_matrix(p.floats, p.ints, ws, q, dq, mats[CORIOLIS])


class Disturbance(_Kinded, ABC):
    """A term of τ_d (module docs). `frame` names where a wrench term acts ("tool")."""

    kernels: ClassVar[DisturbanceKernels]

    @abstractmethod
    def pack(self, n: int, slot: int = 0) -> Packed:
        """The term's arrays for an n-joint plant; a wrench term acts at frame `slot`."""

    def breakpoints(self, t_end: float) -> tuple[float, ...]:
        """Times in (0, t_end) where the term jumps (the integrator lands on them)."""
        return ()

    def frame_name(self) -> str | None:
        """The plant frame a wrench term acts at (None: a joint torque; "tool": slot 0)."""
        return "tool" if self._kern().output == "wrench" else None

    def initial_state(self, n: int) -> FloatArray:
        """z(0) of a stateful term (zeros unless a class says otherwise)."""
        return np.zeros(self.pack(n).state)

    def torque(
        self,
        t: float,
        q: ArrayLike,
        dq: ArrayLike,
        plant: Any,
        state: ArrayLike | None = None,
    ) -> FloatArray:
        """The term's contribution to τ_d at (t, q, q̇) of `plant` (z: its state, required
        for a stateful term)."""
        n = plant.n_joints
        frame = self.frame_name()
        frames = () if frame in (None, "tool") else (frame,)
        slot = 0 if not frames else 1
        cache = self.__dict__.setdefault("_host_packs", {})
        p = cache.get((n, slot))
        if p is None:
            p = cache[(n, slot)] = self.pack(n, slot)
        qv = np.ascontiguousarray(joint_vector(q, n, "q"))
        dqv = np.ascontiguousarray(joint_vector(dq, n, "dq"))
        if state is None and p.state:
            raise ConfigError(
                f"{type(self).__name__} has {p.state} internal states: its torque needs them "
                "(state=...). Only the sampled-data loop with ndob's RigidBodyPlant integrates "
                "disturbance states; the continuous mode and MuJoCo plants do not"
            )
        z = np.zeros(p.state) if state is None else np.asarray(state, dtype=float)
        out = np.zeros(n)
        ws = _work(p.workspace)
        if self._kern().output == "torque":
            self._kern().evaluate(p.floats, p.ints, ws, float(t), qv, dqv, z, out)
            return out
        w = np.zeros(6)
        self._kern().evaluate(p.floats, p.ints, ws, float(t), qv, dqv, z, w)
        mp = plant.pack(frames) if frames else plant._packed
        plant._kern().add_frame_wrench(mp.floats, mp.ints, _work(mp.workspace), qv, slot, w, out)
        return out

    def __add__(self, other: Disturbance) -> Any:
        return DisturbanceSum((self, other))


# A plant's disturbance is one term, a sum of terms, or none; they live here, beside the term's
# contract, because `term + term` is part of it (`ndob.disturbances` exports them).


@dataclass(frozen=True)
class NoDisturbance:
    """τ_d = 0."""

    def torque(self, t: float, q: ArrayLike, dq: ArrayLike, plant: Any) -> FloatArray:
        return np.zeros(plant.n_joints)

    def breakpoints(self, t_end: float) -> tuple[float, ...]:
        return ()

    def terms(self) -> tuple[Disturbance, ...]:
        return ()


@dataclass(frozen=True)
class DisturbanceSum:
    """τ_d = Σ terms[i].torque(...), in order from 0; breakpoints are the union of the terms'."""

    terms: tuple[Any, ...]

    def __post_init__(self) -> None:
        if isinstance(self.terms, Disturbance | DisturbanceSum | NoDisturbance) or not hasattr(
            self.terms, "__iter__"
        ):
            raise ConfigError(f"DisturbanceSum needs a tuple of terms, got {self.terms!r:.80}")
        flat: list[Disturbance] = []
        for term in self.terms:
            flat.extend(terms_of(term))
        object.__setattr__(self, "terms", tuple(flat))

    def torque(self, t: float, q: ArrayLike, dq: ArrayLike, plant: Any) -> FloatArray:
        total = np.zeros(plant.n_joints)
        for term in self.terms:
            total += term.torque(t, q, dq, plant)
        return total

    def breakpoints(self, t_end: float) -> tuple[float, ...]:
        times = {b for term in self.terms for b in term.breakpoints(t_end)}
        return tuple(sorted(times))

    def __add__(self, other: Any) -> DisturbanceSum:
        return DisturbanceSum((self, other))


def terms_of(disturbance: Any) -> tuple[Disturbance, ...]:
    """The flat tuple of terms of a term, a sum or `NoDisturbance` (anything else refused)."""
    if isinstance(disturbance, NoDisturbance):
        return ()
    if isinstance(disturbance, DisturbanceSum):
        return tuple(disturbance.terms)
    if isinstance(disturbance, Disturbance):
        return (disturbance,)
    raise ConfigError(
        "a disturbance must be a term of ndob.disturbances (a subclass of "
        "ndob.contracts.Disturbance), a DisturbanceSum or NoDisturbance, got "
        f"{disturbance!r:.80}"
    )


class ReferenceSample(NamedTuple):
    """q_d, q̇_d, q̈_d at one instant (what `Reference.evaluate` returns)."""

    position: FloatArray
    velocity: FloatArray
    acceleration: FloatArray


class Reference(_Kinded, ABC):
    """A desired trajectory q_d(t) with q̇_d, q̈_d (module docs)."""

    kernels: ClassVar[ReferenceKernels]

    @property
    @abstractmethod
    def n_joints(self) -> int: ...

    @abstractmethod
    def pack(self) -> Packed: ...

    @abstractmethod
    def breakpoints(self, t_end: float) -> tuple[float, ...]: ...

    @cached_property
    def _packed(self) -> Packed:
        return self.pack()

    def evaluate(self, t: float) -> ReferenceSample:
        """(q_d, q̇_d, q̈_d) at t as a `ReferenceSample`."""
        p = self._packed
        out = np.zeros((3, self.n_joints))
        self._kern().evaluate(p.floats, p.ints, _work(p.workspace), float(t), out)
        return ReferenceSample(out[0], out[1], out[2])


class ControlLaw(_Kinded, ABC):
    """τ = law(sample), with the law's own robot model (module docs)."""

    kernels: ClassVar[LawKernels]
    needs: ClassVar[frozenset[str]] = frozenset()
    model: Model

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        _check_needs(cls, cls.needs)

    @abstractmethod
    def pack(self) -> Packed: ...

    @cached_property
    def _packed(self) -> Packed:
        return self.pack()

    def torque(self, sample: Any) -> FloatArray:
        """τ for a `ndob.sample.Sample` (measured state and reference)."""
        s, mats = sample_arrays(self.model, self.needs, sample)
        p = self._packed
        out = np.zeros(s.shape[1])
        self._kern().torque(p.floats, p.ints, _work(p.workspace), float(sample.t), s, mats, out)
        return out


class Observer(_Kinded, ABC):
    """A disturbance observer with an explicit state (module docs)."""

    kernels: ClassVar[ObserverKernels]
    needs: ClassVar[frozenset[str]] = frozenset()
    if TYPE_CHECKING:  # a field or a property of each class

        @property
        def n_joints(self) -> int: ...

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        _check_needs(cls, cls.needs)

    @property
    def observer_model(self) -> Model | None:
        """The model whose evaluations the kernels read (None: no model)."""
        return getattr(self, "model", None)

    @abstractmethod
    def pack(self) -> Packed: ...

    @cached_property
    def _packed(self) -> Packed:
        return self.pack()

    def _arrays(self, sample: Any) -> tuple[FloatArray, FloatArray]:
        return sample_arrays(self.observer_model, self.needs, sample)

    def initial_state(self, sample: Any, dt: float) -> FloatArray:
        """x₀ from the first sample, for a loop at control period `dt` (s, finite, > 0)."""
        return self._initial(sample, control_period(dt))

    def estimate(self, state: ArrayLike, sample: Any, dt: float) -> FloatArray:
        """τ̂_d at this sample of a loop at control period `dt` (s, finite, > 0). The state is
        not modified: a corrected copy is discarded."""
        return self._estimate(state, sample, control_period(dt))

    def step(self, state: ArrayLike, sample: Any, torque: ArrayLike, dt: float) -> FloatArray:
        """The state at the next control instant: `estimate`'s correction, then `update`."""
        dt = control_period(dt)
        s, mats = self._arrays(sample)
        p = self._packed
        ws = _work(p.workspace)
        x = np.array(state, dtype=float)
        hat = np.zeros(self.n_joints)
        self._kern().estimate(p.floats, p.ints, ws, float(sample.t), dt, s, mats, x, hat)
        tau = np.ascontiguousarray(joint_vector(torque, self.n_joints, "torque"))
        self._kern().update(p.floats, p.ints, ws, float(sample.t), dt, s, mats, tau, x)
        return x

    def continuous_initial_state(self, sample: Any) -> FloatArray:
        """x₀ of the continuous-time observer (the continuous mode): its kernels' T → 0 form,
        which they are given as dt = 0."""
        self._require_continuous()
        return self._initial(sample, 0.0)

    def continuous_estimate(self, state: ArrayLike, sample: Any) -> FloatArray:
        """τ̂_d of the continuous-time observer (the continuous mode; dt = 0, as above)."""
        self._require_continuous()
        return self._estimate(state, sample, 0.0)

    def _require_continuous(self) -> None:
        if self._kern().derivative is None:
            raise ConfigError(
                f"{type(self).__name__} is a discrete-time observer; it has no continuous-time "
                "derivative (use the sampled-data mode)"
            )

    def _initial(self, sample: Any, dt: float) -> FloatArray:
        s, mats = self._arrays(sample)
        p = self._packed
        x = np.zeros(p.state)
        self._kern().initial(p.floats, p.ints, _work(p.workspace), float(sample.t), dt, s, mats, x)
        return x

    def _estimate(self, state: ArrayLike, sample: Any, dt: float) -> FloatArray:
        s, mats = self._arrays(sample)
        p = self._packed
        x = np.array(state, dtype=float)
        out = np.zeros(self.n_joints)
        self._kern().estimate(
            p.floats, p.ints, _work(p.workspace), float(sample.t), dt, s, mats, x, out
        )
        return out

    def derivative(self, state: ArrayLike, sample: Any, torque: ArrayLike) -> FloatArray:
        """ẋ of the continuous-time observer (for the continuous mode)."""
        self._require_continuous()
        s, mats = self._arrays(sample)
        p = self._packed
        x = np.array(state, dtype=float)
        dx = np.zeros_like(x)
        tau = np.ascontiguousarray(joint_vector(torque, self.n_joints, "torque"))
        self._kern().derivative(
            p.floats, p.ints, _work(p.workspace), float(sample.t), s, mats, tau, x, dx
        )
        return dx


class SensorKernels(NamedTuple):
    measure: Kernel


class CommandKernels(NamedTuple):
    command: Kernel


class SensorStage(_Kinded, ABC):
    """Transforms the measured q, q̇ in place, in chain order (module docs). `seed` seeds its
    own random draws."""

    kernels: ClassVar[SensorKernels]
    seed: int = 0

    @abstractmethod
    def pack(self, n: int) -> Packed: ...


class CommandStage(_Kinded, ABC):
    """Transforms the commanded torque in place, in chain order (module docs)."""

    kernels: ClassVar[CommandKernels]
    seed: int = 0

    @abstractmethod
    def pack(self, n: int) -> Packed: ...


@runtime_checkable
class Plant(Protocol):
    """What the loop needs of a plant (module docs).

    Every plant: `model` (its `Model`), `disturbance` (terms, a sum or `NoDisturbance`),
    `step` (its integration step, s), `breakpoints(t_end)` and `describe()`. A plant that
    Python drives (MuJoCo) also has `advance(t0, t1, q, dq, torque) -> (q, dq)`,
    `acceleration(t, q, dq, torque) -> q̈` and `disturbance_torque(t, q, dq) -> τ_d`.
    """

    @property
    def model(self) -> Any: ...

    @property
    def disturbance(self) -> Any: ...

    @property
    def step(self) -> float: ...

    def breakpoints(self, t_end: float) -> tuple[float, ...]: ...

    def describe(self) -> dict[str, object]: ...
