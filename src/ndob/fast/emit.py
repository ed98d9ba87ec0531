"""Source emitters for the specialised kernels: the loop's terms as straight-line scalar code.

`ndob.fast.specialize` turns one loop *structure* (the component kinds, the number of
joints and the offsets of the spec, see `structure_key`) into numba source in which every
joint is its own local variable and every branch on a kind is decided at generation time.
The numbers stay in the spec (`floats`, read at fixed offsets), so one generated kernel
serves every sample of a Monte Carlo over parameters.

Each emitter writes the operations of its counterpart in `ndob.fast.kernel_models` /
`kernel_terms` in the same order, so that the specialised kernel gives the generic one's
results to the last bit; `tests/test_fast_path.py` checks both against the Python loop.
Vectors are lists of expression strings (one per joint) and matrices lists of rows, with
the literal "0.0" where the generic kernel stores an exact zero (kept in the sums: 0 · x
is −0, +0 or NaN exactly as there).
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from contextlib import contextmanager

from ndob.fast import layout as L

Vector = list[str]
Matrix = list[list[str]]


class Code:
    """Lines of Python source with an indentation level and fresh local names."""

    def __init__(self, indent: int = 1) -> None:
        self.lines: list[str] = []
        self.indent = indent
        self._count = 0

    def __call__(self, line: str) -> None:
        self.lines.append("    " * self.indent + line)

    @contextmanager
    def block(self, header: str) -> Iterator[None]:
        self(header)
        self.indent += 1
        yield
        self.indent -= 1

    def fresh(self, stem: str) -> str:
        self._count += 1
        return f"{stem}_{self._count}"

    def vector(self, stem: str, values: Sequence[str]) -> Vector:
        """Assign each expression to a fresh local; the locals' names."""
        name = self.fresh(stem)
        out = []
        for j, value in enumerate(values):
            self(f"{name}_{j} = {value}")
            out.append(f"{name}_{j}")
        return out

    def text(self) -> str:
        return "\n".join(self.lines)


def spec_vector(offset: int, n: int) -> Vector:
    return [f"floats[{offset + j}]" for j in range(n)]


def spec_matrix(offset: int, n: int) -> Matrix:
    return [[f"floats[{offset + i * n + j}]" for j in range(n)] for i in range(n)]


def matvec(code: Code, a: Matrix, x: Vector, stem: str) -> Vector:
    """A x, each row summed from 0.0 in column order (`kernel_models.matvec`)."""
    rows = ["0.0" + "".join(f" + {a[i][j]} * {x[j]}" for j in range(len(x))) for i in range(len(a))]
    return code.vector(stem, rows)


class Scara:
    """The SCARA of `ndob.models.scara` (eq. 16) as scalar code; `f` is its float offset."""

    def __init__(self, code: Code, f: int, printed: bool) -> None:
        self.code, self.printed = code, printed
        self.p1, self.p2, self.p3, self.p4, self.p5 = (f"floats[{f + i}]" for i in range(5))
        self.a1, self.a2, self.g = f"floats[{f + 5}]", f"floats[{f + 6}]", f"floats[{f + 7}]"

    def _mass(self, c2: str) -> Matrix:
        code = self.code
        m00 = code.fresh("m00")
        m01 = code.fresh("m01")
        code(f"{m00} = {self.p1} + {self.p2} * {c2}")
        code(f"{m01} = {self.p3} + 0.5 * {self.p2} * {c2}")
        p5 = self.code.fresh("mp5")
        code(f"{p5} = -{self.p5}")
        return [
            [m00, m01, "0.0", p5],
            [m01, self.p3, "0.0", p5],
            ["0.0", "0.0", self.p4, "0.0"],
            [p5, p5, "0.0", self.p5],
        ]

    def dynamics(self, q: Vector, dq: Vector) -> tuple[Matrix, Vector]:
        """(M(q), C(q, q̇) q̇ + G(q)) as in `kernel_models.dynamics`."""
        code = self.code
        s2, c2 = code.fresh("s2"), code.fresh("c2")
        code(f"{s2} = math.sin({q[1]})")
        code(f"{c2} = math.cos({q[1]})")
        bias = code.vector("bias", self._bias_terms(s2, dq))
        return self._mass(c2), bias

    def _bias_terms(self, s2: str, dq: Vector) -> Vector:
        p2 = self.p2
        return [
            f"-{p2} * {s2} * ({dq[0]} * {dq[1]} + 0.5 * {dq[1]} * {dq[1]})",
            f"0.5 * {p2} * {s2} * ({dq[0]} * {dq[0]})",
            f"-{self.p4} * {self.g}",
            "0.0",
        ]

    def mass_matrix(self, q: Vector) -> Matrix:
        c2 = self.code.fresh("c2")
        self.code(f"{c2} = math.cos({q[1]})")
        return self._mass(c2)

    def gravity(self) -> Vector:
        return self.code.vector("grav", ["0.0", "0.0", f"-{self.p4} * {self.g}", "0.0"])

    def coriolis(self, q: Vector, dq: Vector) -> Matrix:
        code = self.code
        s2 = code.fresh("s2")
        code(f"{s2} = math.sin({q[1]})")
        p2 = self.p2
        if self.printed:
            c00 = f"-{p2} * {s2} * {dq[1]}"
            c01 = f"-0.5 * {p2} * {s2} * {dq[1]}"
            c10 = f"0.5 * {p2} * {s2} * {dq[0]}"
        else:
            h = code.fresh("h")
            code(f"{h} = -0.5 * {p2} * {s2}")
            c00, c01, c10 = f"{h} * {dq[1]}", f"{h} * ({dq[0]} + {dq[1]})", f"-{h} * {dq[0]}"
        names = code.vector("cor", [c00, c01, c10])
        zero = ["0.0"] * 4
        return [[names[0], names[1], "0.0", "0.0"], [names[2], "0.0", "0.0", "0.0"], zero, zero]

    def solve(self, m: Matrix, b: Vector) -> Vector:
        """M⁻¹ b by `kernel_models._solve_decoupled4` (the branch `solve` takes for M)."""
        code = self.code
        x = code.fresh("x")
        entries = ", ".join(m[i][j] for i in (0, 1, 3) for j in (0, 1, 3))
        code(f"{x}0, {x}1, {x}3 = solve3({entries}, {b[0]}, {b[1]}, {b[3]})")
        code(f"{x}2 = {b[2]} / {m[2][2]}")
        return [f"{x}{j}" for j in range(4)]

    def wrench_torque(self, q: Vector, wrench: str, out: Vector) -> None:
        """out += J(q)ᵀ ω, ω = floats[wrench : wrench + 6] (`wrench` a local) (`kernel_models.add_wrench_torque`)."""
        code = self.code
        w = [f"floats[{wrench} + {r}]" for r in range(6)]
        with code.block(f"if {w[0]} != 0.0 or {w[1]} != 0.0:"):
            s1, c1, s12, c12 = (code.fresh(s) for s in ("s1", "c1", "s12", "c12"))
            code(f"{s1} = math.sin({q[0]})")
            code(f"{c1} = math.cos({q[0]})")
            code(f"{s12} = math.sin({q[0]} + {q[1]})")
            code(f"{c12} = math.cos({q[0]} + {q[1]})")
            a1, a2 = self.a1, self.a2
            jac = [
                [f"(-{a1} * {s1} - {a2} * {s12})", f"(-{a2} * {s12})", "0.0", "0.0"],
                [f"({a1} * {c1} + {a2} * {c12})", f"({a2} * {c12})", "0.0", "0.0"],
                ["0.0", "0.0", "-1.0", "0.0"],
                ["0.0"] * 4,
                ["0.0"] * 4,
                ["1.0", "1.0", "0.0", "-1.0"],
            ]
            for j in range(4):
                terms = "".join(f" + {jac[r][j]} * {w[r]}" for r in range(6))
                code(f"{out[j]} += 0.0{terms}")
        with code.block("else:"):
            code(f"{out[0]} += {w[5]}")
            code(f"{out[1]} += {w[5]}")
            code(f"{out[2]} += -{w[2]}")
            code(f"{out[3]} += -{w[5]}")


def model(code: Code, ints: Sequence[int], blk: int) -> Scara:
    """The emitter of the model block at ints[blk] (only the SCARA is specialised)."""
    if ints[blk] != L.MODEL_SCARA:
        raise ValueError("only the SCARA has a specialised form")
    return Scara(code, int(ints[blk + 1]), ints[blk + 2] == L.CORIOLIS_PRINTED)


def disturbance(
    code: Code, ints: Sequence[int], t: str, q: Vector, dq: Vector, plant: Scara
) -> Vector:
    """τ_d(t, q, q̇): the terms of `kernel_terms.disturbance`, in order, summed from 0.0."""
    n = int(ints[L.H_N])
    out = code.vector("dist", ["0.0"] * n)
    blk = int(ints[L.H_DIST])
    for term in range(int(ints[blk])):
        kind, f, m = (int(v) for v in ints[blk + 1 + 3 * term : blk + 4 + 3 * term])
        if kind == L.DIST_FRICTION:
            for j in range(n):
                v = dq[j]
                sgn, e = code.fresh("sgn"), code.fresh("e")
                if m == 1:
                    code(f"{sgn} = math.tanh({v} / floats[{f}])")
                else:
                    code(f"{sgn} = 1.0 if {v} > 0.0 else (-1.0 if {v} < 0.0 else {v})")
                code(f"{e} = math.exp(-({v} * {v}) * floats[{f + 1 + 3 * n + j}])")
                level = f"floats[{f + 1 + j}] * (1.0 - {e}) + floats[{f + 1 + n + j}] * {e}"
                code(f"{out[j]} += -({sgn} * ({level}) + floats[{f + 1 + 2 * n + j}] * {v})")
        elif kind == L.DIST_WRENCH:
            k = code.fresh("k")
            code(f"{k} = 0")
            with code.block(f"while {k} < {m} and floats[{f} + {k}] <= {t}:"):
                code(f"{k} += 1")
            base = code.fresh("wrench")
            code(f"{base} = {f + m} + 6 * max({k} - 1, 0)")
            plant.wrench_torque(q, base, out)
        elif kind == L.DIST_CONSTANT:
            for j in range(n):
                code(f"{out[j]} += floats[{f + j}]")
        elif kind == L.DIST_STEP:
            with code.block(f"if {t} >= floats[{f}]:"):
                for j in range(n):
                    code(f"{out[j]} += floats[{f + 1 + n + j}]")
            with code.block("else:"):
                for j in range(n):
                    code(f"{out[j]} += floats[{f + 1 + j}]")
        elif kind == L.DIST_SINUSOID:
            for j in range(n):
                arg = f"TWO_PI * floats[{f + n + j}] * {t} + floats[{f + 2 * n + j}]"
                code(f"{out[j]} += floats[{f + 3 * n + j}] + floats[{f + j}] * math.sin({arg})")
        else:
            raise ValueError(f"unknown disturbance kind {kind}")
    return out


def reference(code: Code, ints: Sequence[int], t: str) -> tuple[Vector, Vector, Vector]:
    """(q_d, q̇_d, q̈_d) at t, as `kernel_terms.reference`."""
    n = int(ints[L.H_N])
    blk = int(ints[L.H_REF])
    kind, f = int(ints[blk]), int(ints[blk + 1])
    zeros = ["0.0"] * n
    if kind == L.REF_SQUARE:
        pos = []
        for j in range(n):
            period, phase = f"floats[{f + n + j}]", code.fresh("phase")
            code(f"{phase} = floor_mod({t}, {period})")
            first = code.fresh("first")
            code(f"{first} = {phase} < 0.5 * {period} - 1e-12 * {period}")
            code(f"{first} = {first} or abs({phase} - {period}) <= 1e-12 * {period}")
            sign = f"(1.0 if {first} else -1.0)"
            pos.append(f"floats[{f + 2 * n + j}] + {sign} * floats[{f + j}]")
        return code.vector("qd", pos), zeros, zeros
    if kind == L.REF_STEP:
        pos = [
            f"floats[{f + n + j}] if {t} >= floats[{f + 2 * n + j}] else floats[{f + j}]"
            for j in range(n)
        ]
        return code.vector("qd", pos), zeros, zeros
    if kind == L.REF_SINUSOID:
        omega = code.vector("omega", [f"TWO_PI * floats[{f + n + j}]" for j in range(n)])
        arg = code.vector("arg", [f"{omega[j]} * {t} + floats[{f + 2 * n + j}]" for j in range(n)])
        amp = [f"floats[{f + j}]" for j in range(n)]
        pos = code.vector(
            "qd", [f"floats[{f + 3 * n + j}] + {amp[j]} * math.sin({arg[j]})" for j in range(n)]
        )
        vel = code.vector("dqd", [f"{amp[j]} * {omega[j]} * math.cos({arg[j]})" for j in range(n)])
        acc = code.vector(
            "ddqd", [f"-{amp[j]} * {omega[j]} * {omega[j]} * math.sin({arg[j]})" for j in range(n)]
        )
        return pos, vel, acc
    if kind == L.REF_QUINTIC:
        t_start, duration = f"floats[{f + 2 * n}]", f"floats[{f + 2 * n + 1}]"
        tau, s, ds, dds = (code.fresh(x) for x in ("tau", "s", "ds", "dds"))
        code(f"{tau} = min(max(({t} - {t_start}) / {duration}, 0.0), 1.0)")
        code(f"{s} = {tau} ** 3.0 * (10.0 - 15.0 * {tau} + 6.0 * {tau} ** 2.0)")
        code(f"{ds} = 30.0 * {tau} ** 2.0 * (1.0 - {tau}) ** 2.0 / {duration}")
        code(f"{dds} = 60.0 * {tau} * (1.0 - {tau}) * (1.0 - 2.0 * {tau}) / {duration} ** 2.0")
        delta = code.vector("delta", [f"floats[{f + n + j}] - floats[{f + j}]" for j in range(n)])
        pos = code.vector("qd", [f"floats[{f + j}] + {s} * {delta[j]}" for j in range(n)])
        vel = code.vector("dqd", [f"{ds} * {delta[j]}" for j in range(n)])
        acc = code.vector("ddqd", [f"{dds} * {delta[j]}" for j in range(n)])
        return pos, vel, acc
    raise ValueError(f"unknown reference kind {kind}")
