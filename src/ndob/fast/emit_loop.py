"""The step functions of one loop structure as numba source (used by `ndob.fast.specialize`).

`StepFunctions(ints)` emits `reference`, `control_instant` and `finish_instant` with the
contracts of their generic counterparts in `kernel_terms` / `kernel_loop` (the same rows of
the workspace `w` read and written, the same return values), each as straight-line scalar
code for this structure: the terms come from `ndob.fast.emit`, and the loop around them
(breakpoint pieces, RK4 stages, divergence checks) follows `kernel_loop` line by line.

Two evaluations of the generic kernel are shared, because they are the same operations on
the same values: the computed torque's M(q_m) and bias are kept (slab B, row T4) for an
observer whose model has the law model's numbers, and the plant's right-hand side that a
model mismatch needs at t_k (for the recorded τ_d) is kept as the first RK4 stage.
"""

from __future__ import annotations

from collections.abc import Sequence

from ndob.fast import emit
from ndob.fast import layout as L
from ndob.fast.emit import Code, Vector


def _vec(n: int, row: int, j: int) -> str:
    return f"w[{row * n + j}]"


def _load(code: Code, n: int, row: int, stem: str) -> Vector:
    return code.vector(stem, [_vec(n, row, j) for j in range(n)])


def _store(code: Code, n: int, row: int, values: Vector) -> None:
    for j in range(n):
        code(f"{_vec(n, row, j)} = {values[j]}")


def _assign(code: Code, names: Sequence[str], values: Sequence[str]) -> None:
    """names[i] = values[i], skipping the literal zeros of a matrix pattern."""
    for name, value in zip(names, values, strict=True):
        if name != "0.0":
            code(f"{name} = {value}")


def _instant() -> Code:
    """A step function's body, opened with the period and the instant t = k T."""
    code = Code()
    code(f"fset = ints[{L.H_FSET}]")
    code(f"period = floats[fset + {L.S_PERIOD}]")
    code("t = k * period")
    return code


class StepFunctions:
    """Emits the two step functions for one structure (`ints` of any of its samples)."""

    def __init__(self, ints: Sequence[int]) -> None:
        self.ints = [int(v) for v in ints]
        self.n = self.ints[L.H_N]
        if self.n != 4:
            raise ValueError("the specialised SCARA kernel needs 4 joints")
        self.exact = self.ints[L.H_EXACT] == 1
        obs = self.ints[L.H_OBS]
        self.obs_kind, self.obs_f, self.obs_sign = self.ints[obs : obs + 3]

    def model(self, code: Code, slot: int) -> emit.Scara:
        return emit.model(code, self.ints, self.ints[slot])

    def plant_rhs(self, code: Code, t: str, q: Vector, dq: Vector, dist: Vector | None) -> Vector:
        """q̈ = M⁻¹(τ + τ_d − C q̇ − G) of the plant (`kernel_loop.plant_rhs`), τ in tau0..."""
        plant = self.model(code, L.H_PLANT)
        if dist is None:
            dist = emit.disturbance(code, self.ints, t, q, dq, plant)
        m, bias = plant.dynamics(q, dq)
        b = code.vector("b", [f"tau{j} + {dist[j]} - {bias[j]}" for j in range(self.n)])
        return plant.solve(m, b)

    def law(
        self, code: Code, qm: Vector, dqm: Vector, ref: tuple[Vector, Vector, Vector]
    ) -> Vector:
        """The law's torque (`kernel_terms.law_torque`)."""
        n, ints = self.n, self.ints
        qd, dqd, ddqd = ref
        blk = ints[L.H_LAW]
        f = ints[blk + 1]
        e = code.vector("e", [f"{qd[j]} - {qm[j]}" for j in range(n)])
        de = code.vector("de", [f"{dqd[j]} - {dqm[j]}" for j in range(n)])
        kp, kv = emit.spec_matrix(f, n), emit.spec_matrix(f + n * n, n)
        model = self.model(code, L.H_LAW_MODEL)
        if ints[blk] == L.LAW_COMPUTED_TORQUE:
            t3 = emit.matvec(code, kv, de, "kvde")
            out = emit.matvec(code, kp, e, "kpe")
            cmd = code.vector("cmd", [f"{ddqd[j]} + {t3[j]} + {out[j]}" for j in range(n)])
            m, bias = model.dynamics(qm, dqm)
            self.stash(code, m, bias)
            mc = emit.matvec(code, m, cmd, "mcmd")
            return code.vector("law", [f"{mc[j]} + {bias[j]}" for j in range(n)])
        t3 = emit.matvec(code, kp, e, "kpe")
        out = emit.matvec(code, kv, de, "kvde")
        t3 = code.vector("pd", [f"{t3[j]} + {out[j]}" for j in range(n)])
        grav = model.gravity()
        return code.vector("law", [f"{t3[j]} + {grav[j]}" for j in range(n)])

    def _shares_law_dynamics(self) -> bool:
        """The observer evaluates M(q_m), C q̇_m + G of its model, as the computed torque did."""
        ctc = self.ints[self.ints[L.H_LAW]] == L.LAW_COMPUTED_TORQUE
        return ctc and self.obs_kind in (L.OBS_PAPER, L.OBS_ACCELERATION)

    def stash(self, code: Code, m: emit.Matrix, bias: Vector) -> None:
        """Keep the law's M(q_m) and bias in the workspace (slab B, row T4) for the observer."""
        if not self._shares_law_dynamics():
            return
        n, slab = self.n, L.N_VEC * self.n + L.M_B * self.n * self.n
        for i in range(n):
            for j in range(n):
                if m[i][j] != "0.0":
                    code(f"w[{slab + i * n + j}] = {m[i][j]}")
        _store(code, n, L.V_T4, bias)

    def observer_dynamics(self, code: Code, qm: Vector, dqm: Vector) -> tuple[emit.Matrix, Vector]:
        """M(q_m), C q̇_m + G(q_m) of the observer's model: the law's, stashed, when its model's
        numbers are the law model's (the same operations on the same values), else computed."""
        model = self.model(code, L.H_OBS_MODEL)
        if not self._shares_law_dynamics():
            return model.dynamics(qm, dqm)
        n, slab = self.n, L.N_VEC * self.n + L.M_B * self.n * self.n
        law_f = self.ints[self.ints[L.H_LAW_MODEL] + 1]
        obs_f = self.ints[self.ints[L.H_OBS_MODEL] + 1]
        used = (0, 1, 2, 3, 4, 7)  # p1..p5 and g: all M and the bias depend on
        same = " and ".join(f"floats[{law_f + i}] == floats[{obs_f + i}]" for i in used)
        probe = Code()  # the pattern of exact zeros of the SCARA's M
        pattern, _ = emit.Scara(probe, 0, False).dynamics(["q0", "q1"], ["v0", "v1"])
        m = [
            [code.fresh("om") if pattern[i][j] != "0.0" else "0.0" for j in range(n)]
            for i in range(n)
        ]
        bias = [code.fresh("ob") for _ in range(n)]
        flat = [m[i][j] for i in range(n) for j in range(n)]
        with code.block(f"if {same}:"):
            _assign(code, flat, [f"w[{slab + k}]" for k in range(n * n)])
            _assign(code, bias, [_vec(n, L.V_T4, j) for j in range(n)])
        with code.block("else:"):
            fresh_m, fresh_bias = model.dynamics(qm, dqm)
            _assign(code, flat, [fresh_m[i][j] for i in range(n) for j in range(n)])
            _assign(code, bias, fresh_bias)
        return m, bias

    def estimate(self, code: Code, qm: Vector, dqm: Vector, state: Vector) -> Vector:
        """τ̂_d (`kernel_terms.observer_estimate`)."""
        n, kind = self.n, self.obs_kind
        if kind == L.OBS_NONE:
            return ["0.0"] * n
        if kind == L.OBS_PAPER:
            alpha = f"floats[{self.obs_f}]"
            return code.vector("hat", [f"{state[j]} + {alpha} * {dqm[j]}" for j in range(n)])
        if kind == L.OBS_ACCELERATION:
            return list(state)
        m = self.model(code, L.H_OBS_MODEL).mass_matrix(qm)
        p = emit.matvec(code, m, dqm, "mdq")
        r = code.vector("resid", [f"{p[j]} - {state[j]}" for j in range(n)])
        return emit.matvec(code, emit.spec_matrix(self.obs_f, n), r, "hat")

    def reference_rows(self, code: Code) -> tuple[Vector, Vector, Vector]:
        """(q_d, q̇_d, q̈_d) as written by `reference`: rows, or "0.0" where it writes zeros."""
        kind = self.ints[self.ints[L.H_REF]]
        rows = [_load(code, self.n, L.V_QD, "qd")]
        for row in (L.V_DQD, L.V_DDQD):
            moving = kind in (L.REF_SINUSOID, L.REF_QUINTIC)
            rows.append(_load(code, self.n, row, "ref") if moving else ["0.0"] * self.n)
        return rows[0], rows[1], rows[2]

    def reference(self) -> str:
        """Rows QD, DQD, DDQD ← the reference at t (`kernel_terms.reference`)."""
        code = Code()
        for row, values in zip(
            (L.V_QD, L.V_DQD, L.V_DDQD), emit.reference(code, self.ints, "t"), strict=True
        ):
            _store(code, self.n, row, values)
        return "@helper\ndef reference(ints, floats, w, t):\n" + code.text()

    def control_instant(self) -> str:
        n, ints = self.n, self.ints
        code = _instant()
        q, dq = _load(code, n, L.V_Q, "q"), _load(code, n, L.V_DQ, "dq")
        if ints[L.H_NOISY] == 1:
            sq, sv = L.S_VECTORS + n, L.S_VECTORS + 2 * n
            qm = code.vector(
                "qm", [f"{q[j]} + floats[fset + {sq + j}] * noise[k, 0, {j}]" for j in range(n)]
            )
            dqm = code.vector(
                "dqm", [f"{dq[j]} + floats[fset + {sv + j}] * noise[k, 1, {j}]" for j in range(n)]
            )
        else:
            qm, dqm = q, dq
        _store(code, n, L.V_QM, qm)
        _store(code, n, L.V_DQM, dqm)
        for j in range(n):
            code(
                f"{_vec(n, L.V_DDQ, j)} = 0.0 if k == 0 else ({dqm[j]} - {_vec(n, L.V_DQ_PREV, j)}) / period"
            )
        _store(code, n, L.V_DQ_PREV, dqm)
        code("reference(ints, floats, w, t)")
        ref = self.reference_rows(code)
        with code.block("if k == 0:"):
            alpha = f"floats[{self.obs_f}]"
            if self.obs_kind == L.OBS_PAPER:
                _store(code, n, L.V_STATE, [f"-{alpha} * {dqm[j]}" for j in range(n)])
            elif self.obs_kind == L.OBS_MOMENTUM:
                m = self.model(code, L.H_OBS_MODEL).mass_matrix(qm)
                _store(code, n, L.V_STATE, emit.matvec(code, m, dqm, "p0"))
            else:
                _store(code, n, L.V_STATE, ["0.0"] * n)
        state = _load(code, n, L.V_STATE, "state")
        hat = self.estimate(code, qm, dqm, state)
        law = self.law(code, qm, dqm, ref)
        tau = [f"tau{j}" for j in range(n)]
        for j in range(n):
            code(f"tau{j} = {law[j]} - {hat[j]}")
            if ints[L.H_LIMITED] == 1:
                lim = f"floats[fset + {L.S_VECTORS + j}]"
                with code.block(f"if tau{j} < -{lim}:"):
                    code(f"tau{j} = -{lim}")
                with code.block(f"elif tau{j} > {lim}:"):
                    code(f"tau{j} = {lim}")
        _store(code, n, L.V_TAU, tau)
        _store(code, n, L.V_HAT, hat)
        plant = self.model(code, L.H_PLANT)
        if self.exact:
            taud = emit.disturbance(code, ints, "t", q, dq, plant)
        else:
            # What the controller's model cannot see: τ_d,eff = M̂ q̈ + Ĉq̇ + Ĝ − τ.
            acc = self.plant_rhs(code, "t", q, dq, None)
            _store(code, n, L.V_T3, acc)  # the first RK4 stage, see `finish_instant`
            m, bias = self.model(code, L.H_LAW_MODEL).dynamics(q, dq)
            t2 = emit.matvec(code, m, acc, "macc")
            taud = code.vector("taud", [f"{t2[j]} + {bias[j]} - tau{j}" for j in range(n)])
        _store(code, n, L.V_TAUD, taud)
        return "@helper\ndef control_instant(ints, floats, k, noise, w):\n" + code.text()

    def observer_derivative(self, code: Code) -> Vector:
        """ẋ (`kernel_terms.observer_derivative`) from the rows the control instant wrote."""
        n, kind, f = self.n, self.obs_kind, self.obs_f
        qm, dqm = _load(code, n, L.V_QM, "qm"), _load(code, n, L.V_DQM, "dqm")
        state = _load(code, n, L.V_STATE, "state")
        model = self.model(code, L.H_OBS_MODEL)
        if kind == L.OBS_PAPER:
            qd, dqd = _load(code, n, L.V_QD, "qd"), _load(code, n, L.V_DQD, "dqd")
            m, bias = self.observer_dynamics(code, qm, dqm)
            alpha, gamma = f"floats[{f}]", f"floats[{f + 1}]"
            sign = f"({float(self.obs_sign)!r})"
            s = code.vector(
                "s", [f"({dqd[j]} - {dqm[j]}) + {gamma} * ({qd[j]} - {qm[j]})" for j in range(n)]
            )
            inner = code.vector(
                "inner",
                [f"{bias[j]} - tau{j} - {alpha} * {dqm[j]} - {state[j]}" for j in range(n)],
            )
            rhs = code.vector("zrhs", [f"{alpha} * {inner[j]} + {sign} * {s[j]}" for j in range(n)])
            return model.solve(m, rhs)
        if kind == L.OBS_ACCELERATION:
            ddq = _load(code, n, L.V_DDQ, "ddq")
            m, bias = self.observer_dynamics(code, qm, dqm)
            t1 = emit.matvec(code, m, ddq, "mddq")
            t1 = code.vector(
                "res", [f"{t1[j]} + {bias[j]} - tau{j} - {state[j]}" for j in range(n)]
            )
            return emit.matvec(code, emit.spec_matrix(f, n), t1, "dx")
        r = self.estimate(code, qm, dqm, state)
        c = model.coriolis(qm, dqm)
        terms = ["0.0" + "".join(f" + {c[i][j]} * {dqm[i]}" for i in range(n)) for j in range(n)]
        out = code.vector("px", [f"tau{j} + ({terms[j]})" for j in range(n)])
        grav = model.gravity()
        return code.vector("dx", [f"{out[j]} - {grav[j]} + {r[j]}" for j in range(n)])

    def finish_instant(self) -> str:
        n, ints = self.n, self.ints
        code = _instant()
        tau = _load(code, n, L.V_TAU, "tau_")
        for j in range(n):
            code(f"tau{j} = {tau[j]}")
        observed = self.obs_kind != L.OBS_NONE
        if observed:
            dx = self.observer_derivative(code)
            state = [_vec(n, L.V_STATE, j) for j in range(n)]
            _store(code, n, L.V_STATE, [f"{state[j]} + period * {dx[j]}" for j in range(n)])
        x = [f"x{j}" for j in range(2 * n)]
        for j in range(2 * n):
            code(f"x{j} = w[{j}]")
        if self.exact:
            taud = _load(code, n, L.V_TAUD, "known")
        code("t_end = t + period")
        code(f"nb, fb = ints[{L.H_NBREAK}], ints[{L.H_FBREAK}]")
        code("lo = _bisect(floats, fb, nb, t + 1e-12, True)")
        code("hi = _bisect(floats, fb, nb, t_end - 1e-12, False)")
        with code.block("for piece in range(lo, hi + 1):"):
            code("a = t if piece == lo else floats[fb + piece - 1]")
            code("b = t_end if piece == hi else floats[fb + piece]")
            code("left = b - 1e-12 * max(1.0, abs(b))")
            code("span = b - a")
            code(f"count = max(1, int(math.ceil(span / floats[fset + {L.S_STEP}] - 1e-9)))")
            code("h = span / count")
            with code.block("for i in range(count):"):
                code("ti = a + i * h")
                code("t1 = min(ti, left)")
                if self.exact:
                    dist = [f"d{j}" for j in range(n)]
                    with code.block("if piece == lo and i == 0 and t1 == t:"):
                        _assign(code, dist, taud)
                    with code.block("else:"):
                        fresh = emit.disturbance(
                            code, ints, "t1", x[:n], x[n:], self.model(code, L.H_PLANT)
                        )
                        _assign(code, dist, fresh)
                    k1 = self.plant_rhs(code, "t1", x[:n], x[n:], dist)
                else:
                    # Under a model mismatch the control instant evaluated this same stage.
                    k1 = [f"k1a{j}" for j in range(n)]
                    with code.block("if piece == lo and i == 0 and t1 == t:"):
                        _assign(code, k1, [_vec(n, L.V_T3, j) for j in range(n)])
                    with code.block("else:"):
                        fresh = self.plant_rhs(code, "t1", x[:n], x[n:], None)
                        _assign(code, k1, fresh)
                k1 = x[n:] + k1
                code("t_mid = min(ti + 0.5 * h, left)")
                tmp = code.vector("y", [f"{x[j]} + (0.5 * h) * {k1[j]}" for j in range(2 * n)])
                k2 = tmp[n:] + self.plant_rhs(code, "t_mid", tmp[:n], tmp[n:], None)
                tmp = code.vector("y", [f"{x[j]} + (0.5 * h) * {k2[j]}" for j in range(2 * n)])
                k3 = tmp[n:] + self.plant_rhs(code, "t_mid", tmp[:n], tmp[n:], None)
                tmp = code.vector("y", [f"{x[j]} + h * {k3[j]}" for j in range(2 * n)])
                k4 = tmp[n:] + self.plant_rhs(code, "min(ti + h, left)", tmp[:n], tmp[n:], None)
                slopes = [f"{k1[j]} + 2.0 * ({k2[j]} + {k3[j]}) + {k4[j]}" for j in range(2 * n)]
                new = code.vector(
                    "xn", [f"{x[j]} + (h / 6.0) * ({slopes[j]})" for j in range(2 * n)]
                )
                for j in range(2 * n):
                    code(f"x{j} = {new[j]}")
        for j in range(2 * n):
            code(f"w[{j}] = x{j}")
        code(f"bound = floats[fset + {L.S_BOUND}]")
        for j in range(2 * n):
            bad = L.BAD_Q if j < n else L.BAD_DQ
            with code.block(f"if not np.isfinite(x{j}) or abs(x{j}) > bound:"):
                code(f"return {bad}, {j % n}, x{j}")
        if observed:
            for j in range(n):
                with code.block(f"if not np.isfinite({_vec(n, L.V_STATE, j)}):"):
                    code(f"return {L.BAD_STATE}, {j}, {_vec(n, L.V_STATE, j)}")
        code(f"return {L.OK}, 0, 0.0")
        return "@helper\ndef finish_instant(ints, floats, k, w):\n" + code.text()
