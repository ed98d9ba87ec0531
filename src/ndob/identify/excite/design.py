"""Optimal excitation, the maths: Fourier coefficients that minimise the base regressor's
condition number (the search that runs it is `ndob.identify.excite.search`).

The trajectory of joint j is a finite Fourier series of N harmonics of ω_f = 2π f_f
(Swevers, Ganseman, Tükel, De Schutter, Van Brussel, "Optimal robot excitation and
identification", IEEE T-RA 13(5), 1997; the `fourier` reference kind of ndob):

    q_j(t)  = q₀_j + Σ_l (a_jl sin(l ω_f t) − b_jl cos(l ω_f t)) / (l ω_f),
    q̇_j(t)  = Σ_l a_jl cos(l ω_f t) + b_jl sin(l ω_f t),
    q̈_j(t)  = Σ_l l ω_f (b_jl cos(l ω_f t) − a_jl sin(l ω_f t)).

**Criterion** (Gautier & Khalil, "Exciting trajectories for the identification of base
inertial parameters of robots", IJRR 11(4), 1992): cond(W) = σ_max / σ_min of the base
regressor W (`ndob.identify.excite.regressor`) stacked over `samples_per_period` instants of one
period, at t_k = (k + ½) T / K (t = 0 is at rest, where the Coulomb column sgn(q̇) is
undefined). The relative error of a least-squares estimate is bounded by cond(W) times the
relative error of the torques, so a smaller cond(W) is a better log.

**Constraints, and how they are met.**

- *At rest at t = 0* (q̇(0) = 0: Σ_l a_jl = 0; q̈(0) = 0: Σ_l l b_jl = 0): the coefficients
  are a_j = N_a α_j and b_j = N_b β_j, with N_a and N_b orthonormal bases of the null spaces
  of (1, …, 1) and (1, 2, …, N). The free variables are x_j = (α_j, β_j), 2(N − 1) per joint.
- *Limits*: q̇ and q̈ are linear in x_j and q − q₀ too, so each joint's candidate is scaled by
  the largest s_j > 0 that keeps its q in the position range and its |q̇|, |q̈| within the
  velocity and acceleration limits (the limits shrunk by `margin`). The peaks are taken on a
  grid of K = 64 N points per period and raised by Bernstein's inequality for a
  trigonometric polynomial of degree N (|f''| ≤ (N ω_f)² max|f|): between grid points a
  maximum exceeds the grid's by at most c = π² N² / (2 K²) (0.12 %) of max|f|, so the scaled
  trajectory keeps the limits on the continuous time axis, not just on the grid.
- The scaled candidate is invariant to the scale of x_j, so the search is unconstrained.

**Search.** The exact criterion is not smooth where it matters: at a good design the
smallest singular values crowd together and a joint's peak sits on two limits or two
instants at once, and L-BFGS-B stops at such kinks. The search therefore minimises a
smooth version and tightens it in `SCHEDULE`'s stages (a continuation): each peak is a
p-norm over the grid, each joint's tightest limit a p-norm of peak / room (both at least the
max they replace, so the candidate stays inside its limits), and log σ_max, log σ_min are
soft extremes τ log Σ exp(± log σ_i / τ) of the singular values. Each stage runs L-BFGS-B
(scipy) with the exact gradient of that objective, by the chain rule: d = Σ_i c_i v_iᵀ Wᵀ
dW v_i over the eigenvectors v_i of WᵀW, dW/d(q, q̇, q̈) per instant by forward differences
of Pinocchio's regressor (step `FD_STEP`; the joint terms' columns analytically), and the
smooth scale differentiated in closed form. The result is then scaled exactly (the max
and Bernstein margin above) and its exact cond(W) is reported. `restarts` starting points
are drawn from N(0, I) by `numpy.random.default_rng(seed)`: the same seed gives the same
design; the best exact cond wins.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ndob._validate import FloatArray
from ndob.identify.excite.limits import Limits
from ndob.identify.excite.regressor import Regressor

#: Grid points per period and harmonic on which the peaks are found (module docs).
PEAK_GRID = 64
#: The search's stages: (p of the smooth peaks and limits, τ of the soft extremes of
#: log σ), from smooth to sharp; each stage starts where the one before stopped.
SCHEDULE = ((8.0, 0.2), (32.0, 0.05), (128.0, 0.01))
#: Forward-difference step of dW/d(q, q̇, q̈) in the gradient.
FD_STEP = 1e-6
METHOD = (
    "Swevers et al. 1997 Fourier series; coefficients on the null space of the rest "
    "conditions; each joint scaled onto its tightest limit (peaks on a 64 N-point grid, "
    "Bernstein margin); L-BFGS-B on a smoothed log cond(W), three stages from smooth to "
    "sharp, exact chain-rule gradient; the exact cond reported"
)


@dataclass(frozen=True)
class Basis:
    """q − q₀, q̇ and q̈ of one joint on a time grid as linear maps of x_j: (K, 2(N − 1))."""

    position: FloatArray
    velocity: FloatArray
    acceleration: FloatArray


def null_basis(weights: FloatArray) -> FloatArray:
    """An orthonormal basis (N, N − 1) of {x : weights · x = 0}."""
    _, _, vt = np.linalg.svd(weights[None, :])
    return np.asarray(vt[1:].T)


def basis(harmonics: int, omega: float, times: FloatArray) -> Basis:
    """The linear maps x_j → (q − q₀, q̇, q̈) at `times` (module docs)."""
    order = np.arange(1, harmonics + 1, dtype=float)
    na = null_basis(np.ones(harmonics))
    nb = null_basis(order)
    phase = np.outer(times, order * omega)
    c, s = np.cos(phase), np.sin(phase)
    w = order * omega
    return Basis(
        position=np.hstack([(s / w) @ na, -(c / w) @ nb]),
        velocity=np.hstack([c @ na, s @ nb]),
        acceleration=np.hstack([-(s * w) @ na, (c * w) @ nb]),
    )


def coefficients(harmonics: int, x: FloatArray) -> tuple[FloatArray, FloatArray]:
    """(a, b), each (n, N), of the free variables x (n, 2(N − 1))."""
    na = null_basis(np.ones(harmonics))
    nb = null_basis(np.arange(1, harmonics + 1, dtype=float))
    m = harmonics - 1
    return x[:, :m] @ na.T, x[:, m:] @ nb.T


@dataclass(frozen=True)
class Problem:
    """Everything the objective needs, fixed for one design."""

    regressor: Regressor
    columns: tuple[int, ...]
    limits: Limits
    offset: FloatArray
    harmonics: int
    grid: Basis  # the criterion's instants
    fine: Basis  # the peaks' grid
    bernstein: float  # c of the module docs

    def _signals(self, x: FloatArray) -> dict[str, FloatArray]:
        """The unscaled candidate on the peaks' grid: each limited signal, (n, K_f)."""
        p = x @ self.fine.position.T
        return {
            "velocity": x @ self.fine.velocity.T,
            "acceleration": x @ self.fine.acceleration.T,
            "upper": p,
            "lower": -p,
        }

    def room(self) -> dict[str, FloatArray]:
        lim = self.limits
        return {
            "velocity": lim.usable_velocity,
            "acceleration": lim.usable_acceleration,
            "upper": lim.usable_upper - self.offset,
            "lower": self.offset - lim.usable_lower,
        }

    def exact_scales(self, x: FloatArray) -> FloatArray:
        """s_j: the largest scale that keeps joint j within every limit on the continuous time
        axis (grid peaks raised by Bernstein's bound, module docs)."""
        c = self.bernstein
        signals, room = self._signals(x), self.room()
        extra = c / (1.0 - c) * np.abs(signals["upper"]).max(axis=1)
        s = np.full(x.shape[0], np.inf)
        for name, sig in signals.items():
            if name in ("velocity", "acceleration"):
                peak = np.abs(sig).max(axis=1) / (1.0 - c)
            else:
                peak = np.maximum(sig.max(axis=1), 0.0) + extra
            with np.errstate(divide="ignore"):
                s = np.minimum(
                    s, np.where(peak > 0.0, room[name] / np.where(peak > 0, peak, 1), np.inf)
                )
        return s

    def smooth_scales(self, x: FloatArray, power: float) -> tuple[FloatArray, FloatArray]:
        """(s_j, ∇s_j) of the search's smooth scale: every peak a p-norm over the grid and the
        tightest limit a p-norm of peak/room, both ≥ the max they replace (so s_j is below
        the exact scale, and homogeneous of degree −1 in x_j like it)."""
        signals, room = self._signals(x), self.room()
        fine = self.fine
        rows = {
            "velocity": fine.velocity,
            "acceleration": fine.acceleration,
            "upper": fine.position,
            "lower": -fine.position,
        }
        n, width = x.shape
        ratios = np.zeros((4, n))
        dratios = np.zeros((4, n, width))
        for i, (name, sig) in enumerate(signals.items()):
            mag = np.abs(sig) if name in ("velocity", "acceleration") else np.maximum(sig, 0.0)
            top = mag.max(axis=1, keepdims=True)
            top = np.where(top > 0, top, 1.0)
            norm = top[:, 0] * (np.sum((mag / top) ** power, axis=1)) ** (1.0 / power)
            weights = (mag / norm[:, None]) ** (power - 1.0) * np.sign(sig)
            ratios[i] = norm / room[name]
            dratios[i] = (weights @ rows[name]) / room[name][:, None]
        with np.errstate(all="ignore"):  # a joint that does not move: s = inf, refused later
            total = np.sum(ratios**power, axis=0)
            s = total ** (-1.0 / power)
            ds = -s[:, None] * np.einsum("ij,ijk->jk", ratios ** (power - 1.0), dratios)
            ds /= total[:, None]
        return s, ds

    def trajectory(self, z: FloatArray, grid: Basis) -> tuple[FloatArray, FloatArray, FloatArray]:
        """(q, q̇, q̈), each (K, n), of scaled variables z on `grid`."""
        return (
            self.offset + (z @ grid.position.T).T,
            (z @ grid.velocity.T).T,
            (z @ grid.acceleration.T).T,
        )

    def base_regressor(self, z: FloatArray) -> FloatArray:
        q, dq, ddq = self.trajectory(z, self.grid)
        return self.regressor.stacked(q, dq, ddq)[:, self.columns]

    def condition(self, x: FloatArray) -> float:
        """cond(W) of candidate x (n, 2(N − 1)) scaled exactly onto its limits."""
        w = self.base_regressor(self.exact_scales(x)[:, None] * x)
        sigma = np.linalg.svd(w, compute_uv=False)
        return float(sigma[0] / sigma[-1]) if sigma[-1] > 0 else math.inf

    def objective(
        self, flat: FloatArray, power: float, softness: float, gradient: bool = True
    ) -> tuple[float, FloatArray]:
        """The search's smooth log cond(W) and its gradient in x (module docs): the smooth
        scale, and soft extremes of μ_i = ½ log λ_i(WᵀW), max ≈ τ log Σ exp(μ_i/τ)."""
        n = self.regressor.n_joints
        x = flat.reshape(n, -1)
        s, ds = self.smooth_scales(x, power)
        if not np.all(np.isfinite(s)) or not np.all(np.isfinite(ds)):
            return 1e3, np.zeros_like(flat)
        z = s[:, None] * x
        q, dq, ddq = self.trajectory(z, self.grid)
        w = self.regressor.stacked(q, dq, ddq)[:, self.columns]
        # λ and v from the Gram matrix: p × p instead of an SVD of the (K n × p) stack
        lam, vec = np.linalg.eigh(w.T @ w)
        if not lam[0] > lam[-1] * 1e-28:
            return 1e3, np.zeros_like(flat)
        mu = 0.5 * np.log(lam)
        up = np.exp((mu - mu[-1]) / softness)
        down = np.exp((mu[0] - mu) / softness)
        value = float(mu[-1] + softness * np.log(up.sum()) - mu[0] + softness * np.log(down.sum()))
        if not gradient:
            return value, np.zeros_like(flat)
        # dμ_i = v_iᵀ Wᵀ dW v_i / λ_i, so d value / dW = W Σ_i c_i v_i v_iᵀ
        c = (up / up.sum() - down / down.sum()) / lam
        g = w @ ((vec * c) @ vec.T)
        dstate = self._state_gradient(g, q, dq, ddq)  # (3, K, n): d value / d(q, q̇, q̈)
        grid = self.grid
        dz = dstate[0].T @ grid.position + dstate[1].T @ grid.velocity
        dz += dstate[2].T @ grid.acceleration
        dx = s[:, None] * dz + np.sum(dz * x, axis=1)[:, None] * ds
        return value, dx.ravel()

    def _state_gradient(
        self, g: FloatArray, q: FloatArray, dq: FloatArray, ddq: FloatArray
    ) -> FloatArray:
        reg = self.regressor
        n, k = reg.n_joints, q.shape[0]
        cols = np.asarray(self.columns)
        links = cols[cols < reg.n_link_columns]
        glinks = g[:, cols < reg.n_link_columns]
        data = reg.pin_model.createData()
        out = np.zeros((3, k, n))
        h = FD_STEP
        directions = 3 * n
        for i in range(k):
            gk = glinks[i * n : (i + 1) * n]
            state = [q[i].copy(), dq[i].copy(), ddq[i].copy()]
            y0 = reg.links(data, *state)[:, links]
            ys = np.empty((directions, n, links.size))
            for d in range(directions):
                which, m = divmod(d, n)
                keep = state[which][m]
                state[which][m] = keep + h
                ys[d] = reg.links(data, *state)[:, links]
                state[which][m] = keep
            out[:, i, :] = (np.einsum("dij,ij->d", ys - y0, gk) / h).reshape(3, n)
        position = {c: p for p, c in enumerate(self.columns)}
        for term, which in (("viscous", 1), ("armature", 2)):
            if term not in reg.terms:
                continue
            for j in range(n):
                col = position.get(reg.term_column(term, j))
                if col is not None:
                    out[which, :, j] += g[j::n, col]
        return out
