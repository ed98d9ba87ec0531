"""Numba kernels of `ndob.models.tree`: rigid-body dynamics of a tree of 1-DOF joints.

The arrays `floats`, `ints` come from `ndob.models.tree.pack_tree` (layout table there; the
offsets are the constants below). `ws` is the caller's scratch of `workspace_size` floats:
the kernels allocate nothing and make no array views, so they cost the same inside a numba
loop as straight-line code. Joints are numbered 0..n−1 (Pinocchio joint i is joint i − 1,
parents before children); every joint turns or slides about the z axis of its own frame
(`pack_tree` rotates each joint frame so that its axis is z).

All spatial vectors are Plücker coordinates in the **base frame at the base origin**, linear
part first like Pinocchio: a motion (v, ω), a force (f, n). For a body of mass m, first
moment h = m c and rotational inertia I_O about the base origin (10 numbers),

    I (v, ω) = (m v − h × ω,  I_O ω + h × v),
    (v, ω) × (u, ν) = (ω × u + v × ν,  ω × ν),     (v, ω) ×* (f, n) = (ω × f,  ω × n + v × f),

(Featherstone, "Rigid Body Dynamics Algorithms", 2008, ch. 2). A joint's motion
subspace is S = (p × z, z) for a revolute joint at p with axis z, and S = (z, 0) for a
prismatic one; since S is fixed in the body, Ṡ = v × S. Working at one origin makes the
composite inertias plain sums and lets M_kj be a dot product S_jᵀ (I_k^c S_k), with no
transform per pair of joints (Pinocchio's `computeCoriolisMatrix` also works in the world
frame).
"""

from __future__ import annotations

import math

from ndob.engine.jit import kernel, large_kernel
from ndob.engine.linalg import solve as _linalg_solve

# The whole algorithms are called (`large_kernel`); their small helpers are inlined by LLVM
# (`kernel`). Neither allocates nor counts references (see `ndob.engine.jit`).
_kernel = large_kernel
_inline = kernel

KIND_REVOLUTE = 0
KIND_PRISMATIC = 1

# ints: header, then (parent, kind) per joint, then the parent joint of each frame slot.
I_N = 0
I_FRAMES = 1
I_HEAD = 2

# floats: gravity, then one block per joint, then one block per frame slot.
F_GRAVITY = 0
F_HEAD = 3
FJ_ROT = 0  # 3 × 3 row-major rotation of the joint placement
FJ_POS = 9  # translation of the joint placement
FJ_MASS = 12
FJ_LEVER = 13  # centre of mass in the joint frame
FJ_INERTIA = 16  # rotational inertia about the COM: xx, xy, xz, yy, yz, zz
FJ_ARMATURE = 22
FJ_STRIDE = 23
FF_ROT = 0  # frame placement in its parent joint frame
FF_POS = 9
FF_STRIDE = 12

# ws: one block per joint, then a scratch block.
W_ROT = 0  # base-frame rotation of the joint frame
W_POS = 9  # base-frame origin of the joint frame
W_S = 12  # motion subspace S (6)
W_VEL = 18  # body velocity v (6)
W_ACC = 24  # body acceleration a (RNEA) or Ṡ (Coriolis) (6)
W_INERTIA = 30  # body, then composite, inertia: m, h (3), I_O (6)
W_FORCE = 40  # RNEA force, or I_c S (6)
W_B = 46  # Coriolis B: b (3), D (9 row-major)
W_STRIDE = 58
W_SCRATCH = 18


def workspace_size(n: int) -> int:
    """Floats of scratch the kernels need for a tree of n joints."""
    return W_STRIDE * n + W_SCRATCH


@_inline
def _place(floats, ints, ws, q, i):  # type: ignore[no-untyped-def]
    """Pose of joint frame i and its S: oMi = oMλ(i) · placement · Rz(q) or Tz(q)."""
    parent = ints[I_HEAD + 2 * i]
    fj = F_HEAD + FJ_STRIDE * i
    w = W_STRIDE * i
    if parent < 0:
        a00, a01, a02 = floats[fj], floats[fj + 1], floats[fj + 2]
        a10, a11, a12 = floats[fj + 3], floats[fj + 4], floats[fj + 5]
        a20, a21, a22 = floats[fj + 6], floats[fj + 7], floats[fj + 8]
        px, py, pz = floats[fj + FJ_POS], floats[fj + FJ_POS + 1], floats[fj + FJ_POS + 2]
    else:
        wp = W_STRIDE * parent
        r00, r01, r02 = ws[wp], ws[wp + 1], ws[wp + 2]
        r10, r11, r12 = ws[wp + 3], ws[wp + 4], ws[wp + 5]
        r20, r21, r22 = ws[wp + 6], ws[wp + 7], ws[wp + 8]
        b00, b01, b02 = floats[fj], floats[fj + 1], floats[fj + 2]
        b10, b11, b12 = floats[fj + 3], floats[fj + 4], floats[fj + 5]
        b20, b21, b22 = floats[fj + 6], floats[fj + 7], floats[fj + 8]
        a00 = r00 * b00 + r01 * b10 + r02 * b20
        a01 = r00 * b01 + r01 * b11 + r02 * b21
        a02 = r00 * b02 + r01 * b12 + r02 * b22
        a10 = r10 * b00 + r11 * b10 + r12 * b20
        a11 = r10 * b01 + r11 * b11 + r12 * b21
        a12 = r10 * b02 + r11 * b12 + r12 * b22
        a20 = r20 * b00 + r21 * b10 + r22 * b20
        a21 = r20 * b01 + r21 * b11 + r22 * b21
        a22 = r20 * b02 + r21 * b12 + r22 * b22
        tx, ty, tz = floats[fj + FJ_POS], floats[fj + FJ_POS + 1], floats[fj + FJ_POS + 2]
        px = ws[wp + W_POS] + r00 * tx + r01 * ty + r02 * tz
        py = ws[wp + W_POS + 1] + r10 * tx + r11 * ty + r12 * tz
        pz = ws[wp + W_POS + 2] + r20 * tx + r21 * ty + r22 * tz
    if ints[I_HEAD + 2 * i + 1] == KIND_REVOLUTE:
        c, s = math.cos(q[i]), math.sin(q[i])
        ws[w], ws[w + 1] = c * a00 + s * a01, c * a01 - s * a00
        ws[w + 3], ws[w + 4] = c * a10 + s * a11, c * a11 - s * a10
        ws[w + 6], ws[w + 7] = c * a20 + s * a21, c * a21 - s * a20
        ws[w + W_S] = py * a22 - pz * a12
        ws[w + W_S + 1] = pz * a02 - px * a22
        ws[w + W_S + 2] = px * a12 - py * a02
        ws[w + W_S + 3], ws[w + W_S + 4], ws[w + W_S + 5] = a02, a12, a22
    else:
        ws[w], ws[w + 1], ws[w + 3], ws[w + 4], ws[w + 6], ws[w + 7] = a00, a01, a10, a11, a20, a21
        px, py, pz = px + q[i] * a02, py + q[i] * a12, pz + q[i] * a22
        ws[w + W_S], ws[w + W_S + 1], ws[w + W_S + 2] = a02, a12, a22
        ws[w + W_S + 3], ws[w + W_S + 4], ws[w + W_S + 5] = 0.0, 0.0, 0.0
    ws[w + 2], ws[w + 5], ws[w + 8] = a02, a12, a22
    ws[w + W_POS], ws[w + W_POS + 1], ws[w + W_POS + 2] = px, py, pz


@_inline
def _body_inertia(floats, ws, i, rotational):  # type: ignore[no-untyped-def]
    """Inertia of body i at the base origin: h = m c, I_O = R I_C Rᵀ + m (|c|² 1 − c cᵀ)."""
    fj = F_HEAD + FJ_STRIDE * i
    w = W_STRIDE * i
    wi = w + W_INERTIA
    m = floats[fj + FJ_MASS]
    lx, ly, lz = floats[fj + FJ_LEVER], floats[fj + FJ_LEVER + 1], floats[fj + FJ_LEVER + 2]
    r00, r01, r02 = ws[w], ws[w + 1], ws[w + 2]
    r10, r11, r12 = ws[w + 3], ws[w + 4], ws[w + 5]
    r20, r21, r22 = ws[w + 6], ws[w + 7], ws[w + 8]
    cx = ws[w + W_POS] + r00 * lx + r01 * ly + r02 * lz
    cy = ws[w + W_POS + 1] + r10 * lx + r11 * ly + r12 * lz
    cz = ws[w + W_POS + 2] + r20 * lx + r21 * ly + r22 * lz
    ws[wi], ws[wi + 1], ws[wi + 2], ws[wi + 3] = m, m * cx, m * cy, m * cz
    if not rotational:
        return
    k = fj + FJ_INERTIA
    ixx, ixy, ixz = floats[k], floats[k + 1], floats[k + 2]
    iyy, iyz, izz = floats[k + 3], floats[k + 4], floats[k + 5]
    # T = R I_C, then I_O = T Rᵀ (upper triangle) plus the parallel-axis term.
    t00 = r00 * ixx + r01 * ixy + r02 * ixz
    t01 = r00 * ixy + r01 * iyy + r02 * iyz
    t02 = r00 * ixz + r01 * iyz + r02 * izz
    t10 = r10 * ixx + r11 * ixy + r12 * ixz
    t11 = r10 * ixy + r11 * iyy + r12 * iyz
    t12 = r10 * ixz + r11 * iyz + r12 * izz
    t20 = r20 * ixx + r21 * ixy + r22 * ixz
    t21 = r20 * ixy + r21 * iyy + r22 * iyz
    t22 = r20 * ixz + r21 * iyz + r22 * izz
    c2 = cx * cx + cy * cy + cz * cz
    ws[wi + 4] = t00 * r00 + t01 * r01 + t02 * r02 + m * (c2 - cx * cx)
    ws[wi + 5] = t00 * r10 + t01 * r11 + t02 * r12 - m * cx * cy
    ws[wi + 6] = t00 * r20 + t01 * r21 + t02 * r22 - m * cx * cz
    ws[wi + 7] = t10 * r10 + t11 * r11 + t12 * r12 + m * (c2 - cy * cy)
    ws[wi + 8] = t10 * r20 + t11 * r21 + t12 * r22 - m * cy * cz
    ws[wi + 9] = t20 * r20 + t21 * r21 + t22 * r22 + m * (c2 - cz * cz)


@_inline
def _inertia_times(ws, wi, src, dst):  # type: ignore[no-untyped-def]
    """ws[dst:dst+6] ← I ws[src:src+6] for the inertia (m, h, I_O) at ws[wi]."""
    m, hx, hy, hz = ws[wi], ws[wi + 1], ws[wi + 2], ws[wi + 3]
    vx, vy, vz = ws[src], ws[src + 1], ws[src + 2]
    ox, oy, oz = ws[src + 3], ws[src + 4], ws[src + 5]
    ws[dst] = m * vx - (hy * oz - hz * oy)
    ws[dst + 1] = m * vy - (hz * ox - hx * oz)
    ws[dst + 2] = m * vz - (hx * oy - hy * ox)
    ws[dst + 3] = ws[wi + 4] * ox + ws[wi + 5] * oy + ws[wi + 6] * oz + (hy * vz - hz * vy)
    ws[dst + 4] = ws[wi + 5] * ox + ws[wi + 7] * oy + ws[wi + 8] * oz + (hz * vx - hx * vz)
    ws[dst + 5] = ws[wi + 6] * ox + ws[wi + 8] * oy + ws[wi + 9] * oz + (hx * vy - hy * vx)


@_inline
def _dot(ws, a, b):  # type: ignore[no-untyped-def]
    return (
        ws[a] * ws[b]
        + ws[a + 1] * ws[b + 1]
        + ws[a + 2] * ws[b + 2]
        + ws[a + 3] * ws[b + 3]
        + ws[a + 4] * ws[b + 4]
        + ws[a + 5] * ws[b + 5]
    )


@_inline
def _add(ws, src, dst, count):  # type: ignore[no-untyped-def]
    for k in range(count):
        ws[dst + k] += ws[src + k]


@_inline
def _cross_motion(ws, a, b, scale, dst):  # type: ignore[no-untyped-def]
    """ws[dst:dst+6] += scale · (a × b) for motions a, b."""
    vx, vy, vz, ox, oy, oz = ws[a], ws[a + 1], ws[a + 2], ws[a + 3], ws[a + 4], ws[a + 5]
    ux, uy, uz, nx, ny, nz = ws[b], ws[b + 1], ws[b + 2], ws[b + 3], ws[b + 4], ws[b + 5]
    ws[dst] += scale * (oy * uz - oz * uy + vy * nz - vz * ny)
    ws[dst + 1] += scale * (oz * ux - ox * uz + vz * nx - vx * nz)
    ws[dst + 2] += scale * (ox * uy - oy * ux + vx * ny - vy * nx)
    ws[dst + 3] += scale * (oy * nz - oz * ny)
    ws[dst + 4] += scale * (oz * nx - ox * nz)
    ws[dst + 5] += scale * (ox * ny - oy * nx)


@_inline
def _cross_force(ws, a, f, dst):  # type: ignore[no-untyped-def]
    """ws[dst:dst+6] += a ×* f for a motion a and a force f."""
    vx, vy, vz, ox, oy, oz = ws[a], ws[a + 1], ws[a + 2], ws[a + 3], ws[a + 4], ws[a + 5]
    fx, fy, fz, nx, ny, nz = ws[f], ws[f + 1], ws[f + 2], ws[f + 3], ws[f + 4], ws[f + 5]
    ws[dst] += oy * fz - oz * fy
    ws[dst + 1] += oz * fx - ox * fz
    ws[dst + 2] += ox * fy - oy * fx
    ws[dst + 3] += oy * nz - oz * ny + vy * fz - vz * fy
    ws[dst + 4] += oz * nx - ox * nz + vz * fx - vx * fz
    ws[dst + 5] += ox * ny - oy * nx + vx * fy - vy * fx


@_inline
def _kinematics(floats, ints, ws, q, n):  # type: ignore[no-untyped-def]
    """Poses, S and base-frame inertias of all n bodies."""
    for i in range(n):
        _place(floats, ints, ws, q, i)
        _body_inertia(floats, ws, i, True)


@_inline
def _velocity_and_sdot(ints, ws, dq, i):  # type: ignore[no-untyped-def]
    """Body i's velocity v_i = v_λ(i) + S_i q̇_i (W_VEL) and Ṡ_i = v_i × S_i (W_ACC); its
    parent's v first (parents precede children)."""
    w = W_STRIDE * i
    parent = ints[I_HEAD + 2 * i]
    for k in range(6):
        ws[w + W_VEL + k] = ws[w + W_S + k] * dq[i]
        ws[w + W_ACC + k] = 0.0
    if parent >= 0:
        _add(ws, W_STRIDE * parent + W_VEL, w + W_VEL, 6)
    _cross_motion(ws, w + W_VEL, w + W_S, 1.0, w + W_ACC)


@_inline
def _crba(floats, ints, ws, M):  # type: ignore[no-untyped-def]
    """M from the kinematics; turns the body inertias into composite ones."""
    n = ints[I_N]
    for r in range(n):
        for c in range(n):
            M[r, c] = 0.0
    for k in range(n - 1, -1, -1):
        w = W_STRIDE * k
        _inertia_times(ws, w + W_INERTIA, w + W_S, w + W_FORCE)
        j = k
        while j >= 0:
            value = _dot(ws, w + W_FORCE, W_STRIDE * j + W_S)
            M[k, j] = value
            M[j, k] = value
            j = ints[I_HEAD + 2 * j]
        M[k, k] += floats[F_HEAD + FJ_STRIDE * k + FJ_ARMATURE]
        parent = ints[I_HEAD + 2 * k]
        if parent >= 0:
            _add(ws, w + W_INERTIA, W_STRIDE * parent + W_INERTIA, 10)


@_inline
def _rnea(floats, ints, ws, dq, out):  # type: ignore[no-untyped-def]
    """C q̇ + G from the kinematics (the body inertias are left as they are)."""
    n = ints[I_N]
    tmp = W_STRIDE * n
    for i in range(n):
        w = W_STRIDE * i
        parent = ints[I_HEAD + 2 * i]
        for k in range(6):
            ws[w + W_VEL + k] = ws[w + W_S + k] * dq[i]
        if parent < 0:
            # v_i × S_i = q̇_i S_i × S_i = 0: the base acceleration only.
            for k in range(3):
                ws[w + W_ACC + k] = -floats[F_GRAVITY + k]
                ws[w + W_ACC + 3 + k] = 0.0
        else:
            wp = W_STRIDE * parent
            for k in range(6):
                ws[w + W_ACC + k] = ws[wp + W_ACC + k]
            _cross_motion(ws, wp + W_VEL, w + W_S, dq[i], w + W_ACC)
            _add(ws, wp + W_VEL, w + W_VEL, 6)
        _inertia_times(ws, w + W_INERTIA, w + W_ACC, w + W_FORCE)
        _inertia_times(ws, w + W_INERTIA, w + W_VEL, tmp)
        _cross_force(ws, w + W_VEL, tmp, w + W_FORCE)
    for i in range(n - 1, -1, -1):
        w = W_STRIDE * i
        out[i] = _dot(ws, w + W_S, w + W_FORCE)
        parent = ints[I_HEAD + 2 * i]
        if parent >= 0:
            _add(ws, w + W_FORCE, W_STRIDE * parent + W_FORCE, 6)


@_kernel
def mass_matrix(floats, ints, ws, q, M):  # type: ignore[no-untyped-def]
    """M[:, :] ← M(q) + diag(armature), the joint-space inertia (n × n, full symmetric).

    Composite-rigid-body algorithm (Featherstone 2008, §6.2, Table 6.2): composite inertias
    I_k^c = I_k + Σ_children I_c^c summed leaf to root, then for every ancestor j of k
    (k included) M_kj = M_jk = S_jᵀ I_k^c S_k; entries of unrelated joints are zero. The
    armature is added to the diagonal, as Pinocchio's `crba` does.
    """
    _kinematics(floats, ints, ws, q, ints[I_N])
    _crba(floats, ints, ws, M)


@_kernel
def bias_forces(floats, ints, ws, q, dq, out):  # type: ignore[no-untyped-def]
    """out[:] ← C(q, q̇) q̇ + G(q), Pinocchio's `nonLinearEffects`.

    Recursive Newton–Euler algorithm with q̈ = 0 (Featherstone 2008, §5.3, Table 5.1, in
    base coordinates): v_i = v_λ(i) + S_i q̇_i, a_i = a_λ(i) + (v_i × S_i) q̇_i with
    a_0 = (−g, 0) standing for gravity, f_i = I_i a_i + v_i ×* I_i v_i; then leaf to root
    τ_i = S_iᵀ f_i and f_λ(i) += f_i.
    """
    _kinematics(floats, ints, ws, q, ints[I_N])
    _rnea(floats, ints, ws, dq, out)


@_kernel
def mass_matrix_and_bias(floats, ints, ws, q, dq, M, out):  # type: ignore[no-untyped-def]
    """`mass_matrix` and `bias_forces` at one (q, q̇), sharing one forward kinematics."""
    _kinematics(floats, ints, ws, q, ints[I_N])
    _rnea(floats, ints, ws, dq, out)  # first: the CRBA overwrites the body inertias
    _crba(floats, ints, ws, M)


@_inline
def _gravity_pass(floats, ints, ws, out):  # type: ignore[no-untyped-def]
    """out ← G from the placed bodies' m and h (summed into their parents: destroyed)."""
    n = ints[I_N]
    gx, gy, gz = floats[F_GRAVITY], floats[F_GRAVITY + 1], floats[F_GRAVITY + 2]
    for k in range(n - 1, -1, -1):
        w = W_STRIDE * k
        wi = w + W_INERTIA
        m, hx, hy, hz = ws[wi], ws[wi + 1], ws[wi + 2], ws[wi + 3]
        f = ws[w + W_S] * gx + ws[w + W_S + 1] * gy + ws[w + W_S + 2] * gz
        n_g = (
            ws[w + W_S + 3] * (hy * gz - hz * gy)
            + ws[w + W_S + 4] * (hz * gx - hx * gz)
            + ws[w + W_S + 5] * (hx * gy - hy * gx)
        )
        out[k] = -m * f - n_g
        parent = ints[I_HEAD + 2 * k]
        if parent >= 0:
            _add(ws, wi, W_STRIDE * parent + W_INERTIA, 4)


@_kernel
def gravity(floats, ints, ws, q, out):  # type: ignore[no-untyped-def]
    """out[:] ← G(q) = ∂U/∂q, Pinocchio's `computeGeneralizedGravity`.

    RNEA with q̇ = q̈ = 0 (Featherstone 2008, §5.3): each body's force is I_i (−g, 0) =
    (−m_i g, −h_i × g), so τ_k = S_kᵀ (−M_k^c g, −h_k^c × g) with the subtree's mass M_k^c
    and first moment h_k^c summed leaf to root.
    """
    n = ints[I_N]
    for i in range(n):
        _place(floats, ints, ws, q, i)
        _body_inertia(floats, ws, i, False)
    _gravity_pass(floats, ints, ws, out)


@_kernel
def _coriolis_terms(ws, w):  # type: ignore[no-untyped-def]
    """B of the body at block w from its v and inertia: b = ḣ, D = ½ (İ_O − [n]×)."""
    wi, wv, wb = w + W_INERTIA, w + W_VEL, w + W_B
    m, hx, hy, hz = ws[wi], ws[wi + 1], ws[wi + 2], ws[wi + 3]
    ux, uy, uz = ws[wv], ws[wv + 1], ws[wv + 2]
    ox, oy, oz = ws[wv + 3], ws[wv + 4], ws[wv + 5]
    i00, i01, i02 = ws[wi + 4], ws[wi + 5], ws[wi + 6]
    i11, i12, i22 = ws[wi + 7], ws[wi + 8], ws[wi + 9]
    ws[wb] = m * ux + oy * hz - oz * hy
    ws[wb + 1] = m * uy + oz * hx - ox * hz
    ws[wb + 2] = m * uz + ox * hy - oy * hx
    # n = I_O ω + h × u, the angular momentum about the base origin.
    nx = i00 * ox + i01 * oy + i02 * oz + hy * uz - hz * uy
    ny = i01 * ox + i11 * oy + i12 * oz + hz * ux - hx * uz
    nz = i02 * ox + i12 * oy + i22 * oz + hx * uy - hy * ux
    # P = [ω]× I_O column by column; İ_O = P + Pᵀ − h uᵀ − u hᵀ + 2 (u·h) 1.
    p00, p10, p20 = oy * i02 - oz * i01, oz * i00 - ox * i02, ox * i01 - oy * i00
    p01, p11, p21 = oy * i12 - oz * i11, oz * i01 - ox * i12, ox * i11 - oy * i01
    p02, p12, p22 = oy * i22 - oz * i12, oz * i02 - ox * i22, ox * i12 - oy * i02
    uh = 2.0 * (ux * hx + uy * hy + uz * hz)
    d = wb + 3
    ws[d] = 0.5 * (2.0 * p00 - 2.0 * hx * ux + uh)
    ws[d + 4] = 0.5 * (2.0 * p11 - 2.0 * hy * uy + uh)
    ws[d + 8] = 0.5 * (2.0 * p22 - 2.0 * hz * uz + uh)
    e01 = 0.5 * (p01 + p10 - hx * uy - ux * hy)
    e02 = 0.5 * (p02 + p20 - hx * uz - ux * hz)
    e12 = 0.5 * (p12 + p21 - hy * uz - uy * hz)
    ws[d + 1], ws[d + 3] = e01 + 0.5 * nz, e01 - 0.5 * nz
    ws[d + 2], ws[d + 6] = e02 - 0.5 * ny, e02 + 0.5 * ny
    ws[d + 5], ws[d + 7] = e12 + 0.5 * nx, e12 - 0.5 * nx


@_kernel
def _b_times(ws, wb, src, dst, transpose):  # type: ignore[no-untyped-def]
    """ws[dst:dst+6] += B s (or Bᵀ s) for B = [[0, −[b]×], [0, D]] at ws[wb], s at ws[src]."""
    bx, by, bz = ws[wb], ws[wb + 1], ws[wb + 2]
    d = wb + 3
    lx, ly, lz = ws[src], ws[src + 1], ws[src + 2]
    ox, oy, oz = ws[src + 3], ws[src + 4], ws[src + 5]
    if transpose:
        ws[dst + 3] += by * lz - bz * ly + ws[d] * ox + ws[d + 3] * oy + ws[d + 6] * oz
        ws[dst + 4] += bz * lx - bx * lz + ws[d + 1] * ox + ws[d + 4] * oy + ws[d + 7] * oz
        ws[dst + 5] += bx * ly - by * lx + ws[d + 2] * ox + ws[d + 5] * oy + ws[d + 8] * oz
    else:
        ws[dst] -= by * oz - bz * oy
        ws[dst + 1] -= bz * ox - bx * oz
        ws[dst + 2] -= bx * oy - by * ox
        ws[dst + 3] += ws[d] * ox + ws[d + 1] * oy + ws[d + 2] * oz
        ws[dst + 4] += ws[d + 3] * ox + ws[d + 4] * oy + ws[d + 5] * oz
        ws[dst + 5] += ws[d + 6] * ox + ws[d + 7] * oy + ws[d + 8] * oz


@_kernel
def coriolis_matrix(floats, ints, ws, q, dq, C):  # type: ignore[no-untyped-def]
    """C[:, :] ← C(q, q̇) of Pinocchio's `computeCoriolisMatrix`: the Christoffel form.

    C = Σ_i J_iᵀ (I_i J̇_i + B_i J_i), with J_i the base-frame Jacobian of body i (columns
    S_j of its ancestors; J̇_i has columns Ṡ_j = v_j × S_j) and
    B_i = ½ (v_i ×* I_i − I_i v_i× + (I_i v_i)×̄), where f×̄ is the skew map m ↦ m ×* f
    (Echeandia & Wensing, "Numerical methods to compute the Coriolis matrix and
    Christoffel symbols for rigid-body systems", J. Comput. Nonlinear Dynam. 16(9), 2021,
    doi:10.1115/1.4051169). B + Bᵀ = İ gives Ṁ = C + Cᵀ with any skew third term; this
    one gives C_kj = Σ_l Γ_kjl q̇_l, the Christoffel symbols of M, which is what Pinocchio
    returns (with −(I v)×̄ or none, C differs). In blocks, with ḣ = m u + ω × h and
    (f, n) = I v, the linear rows of B vanish but for B = [[0, −[ḣ]×], [0, D]],
    D = ½ (İ_O − [n]×), so a composite B_k^c is a sum of 12 numbers.

    Grouped by joint as in the CRBA: for j an ancestor of k (or k), C_jk =
    S_jᵀ (I_k^c Ṡ_k + B_k^c S_k) and C_kj = (I_k^c S_k)ᵀ Ṡ_j + (B_k^cᵀ S_k)ᵀ S_j.
    """
    n = ints[I_N]
    f1, f2, f3 = W_STRIDE * n, W_STRIDE * n + 6, W_STRIDE * n + 12
    _kinematics(floats, ints, ws, q, n)
    for i in range(n):
        _velocity_and_sdot(ints, ws, dq, i)
        _coriolis_terms(ws, W_STRIDE * i)
    for r in range(n):
        for c in range(n):
            C[r, c] = 0.0
    for k in range(n - 1, -1, -1):
        w = W_STRIDE * k
        _inertia_times(ws, w + W_INERTIA, w + W_ACC, f1)
        _b_times(ws, w + W_B, w + W_S, f1, False)
        _inertia_times(ws, w + W_INERTIA, w + W_S, f2)
        for c in range(6):
            ws[f3 + c] = 0.0
        _b_times(ws, w + W_B, w + W_S, f3, True)
        C[k, k] = _dot(ws, f1, w + W_S)
        parent = ints[I_HEAD + 2 * k]
        j = parent
        while j >= 0:
            wj = W_STRIDE * j
            C[j, k] = _dot(ws, f1, wj + W_S)
            C[k, j] = _dot(ws, f2, wj + W_ACC) + _dot(ws, f3, wj + W_S)
            j = ints[I_HEAD + 2 * j]
        if parent >= 0:
            wp = W_STRIDE * parent
            _add(ws, w + W_INERTIA, wp + W_INERTIA, 10)
            _add(ws, w + W_B, wp + W_B, 12)


@_kernel
def momentum_terms(floats, ints, ws, q, dq, p, ctdq, g):  # type: ignore[no-untyped-def]
    """p[:] ← M(q) q̇, ctdq[:] ← C(q, q̇)ᵀ q̇ (Christoffel C) and g[:] ← G(q) in O(n),
    forming neither M nor C: what a momentum observer reads, from one placement of the
    bodies (G by `gravity`'s pass).

    With the momentum of each body h_i = I_i v_i and the subtree sums F_j = Σ h_i over
    the bodies i that joint j carries (base coordinates, one origin: plain sums),

        p_j = S_jᵀ F_j + armature_j q̇_j,        (Cᵀ q̇)_j = Ṡ_jᵀ F_j,   Ṡ_j = v_j × S_j.

    The first is M q̇ grouped by joint (M_jk = S_jᵀ I_k^c S_k, as in `mass_matrix`). For the
    second, ṗ = M q̈ + Ṁ q̇, so at q̈ = 0 ṗ = Ṁ q̇: d/dt (S_jᵀ F_j) = Ṡ_jᵀ F_j + S_jᵀ Σ ḣ_i,
    and ḣ_i = İ_i v_i + I_i a_i = v_i ×* I_i v_i + I_i a_i (İ = v ×* I − I v×, Featherstone
    2008, §2.13; a_i the velocity-product acceleration) is the RNEA force without gravity,
    whose projections sum to C q̇. With Ṁ = C + Cᵀ (the Christoffel form) what remains,
    Ṡ_jᵀ F_j, is Cᵀ q̇. Neither the (constant) armature nor gravity enters it.
    """
    n = ints[I_N]
    _kinematics(floats, ints, ws, q, n)
    for i in range(n):
        w = W_STRIDE * i
        _velocity_and_sdot(ints, ws, dq, i)
        _inertia_times(ws, w + W_INERTIA, w + W_VEL, w + W_FORCE)
    for i in range(n - 1, -1, -1):
        w = W_STRIDE * i
        armature = floats[F_HEAD + FJ_STRIDE * i + FJ_ARMATURE]
        p[i] = _dot(ws, w + W_S, w + W_FORCE) + armature * dq[i]
        ctdq[i] = _dot(ws, w + W_ACC, w + W_FORCE)
        parent = ints[I_HEAD + 2 * i]
        if parent >= 0:
            _add(ws, w + W_FORCE, W_STRIDE * parent + W_FORCE, 6)
    _gravity_pass(floats, ints, ws, g)


@_kernel
def _frame_pose(floats, ints, ws, q, slot):  # type: ignore[no-untyped-def]
    """Poses of joints 0..parent and, in the scratch block, the frame's R (9) and p (3).

    Returns the frame's parent joint (−1: the base). Ancestors precede their children, so
    joints beyond the parent are not needed.
    """
    n = ints[I_N]
    parent = ints[I_HEAD + 2 * n + slot]
    ff = F_HEAD + FJ_STRIDE * n + FF_STRIDE * slot
    out = W_STRIDE * n
    for i in range(parent + 1):
        _place(floats, ints, ws, q, i)
    if parent < 0:
        for k in range(12):
            ws[out + k] = floats[ff + k]
        return parent
    w = W_STRIDE * parent
    for r in range(3):
        for c in range(3):
            ws[out + 3 * r + c] = (
                ws[w + 3 * r] * floats[ff + c]
                + ws[w + 3 * r + 1] * floats[ff + 3 + c]
                + ws[w + 3 * r + 2] * floats[ff + 6 + c]
            )
        ws[out + 9 + r] = (
            ws[w + W_POS + r]
            + ws[w + 3 * r] * floats[ff + FF_POS]
            + ws[w + 3 * r + 1] * floats[ff + FF_POS + 1]
            + ws[w + 3 * r + 2] * floats[ff + FF_POS + 2]
        )
    return parent


@_kernel
def frame_placement(floats, ints, ws, q, slot, T):  # type: ignore[no-untyped-def]
    """T[:, :] ← the 4 × 4 pose of frame slot `slot` in the base frame.

    Forward kinematics oM_i = oM_λ(i) · placement_i · X_J(q_i) (Featherstone 2008, ch. 4;
    Pinocchio's `forwardKinematics` + `updateFramePlacement`), then oM_f = oM_i · placement_f.
    """
    n = ints[I_N]
    _frame_pose(floats, ints, ws, q, slot)
    out = W_STRIDE * n
    for r in range(3):
        for c in range(3):
            T[r, c] = ws[out + 3 * r + c]
        T[r, 3] = ws[out + 9 + r]
        T[3, r] = 0.0
    T[3, 3] = 1.0


@_kernel
def frame_jacobian(floats, ints, ws, q, slot, J):  # type: ignore[no-untyped-def]
    """J[:, :] ← the 6 × n Jacobian of frame slot `slot`, rows (v; ω) in base axes.

    Pinocchio's `computeFrameJacobian(..., LOCAL_WORLD_ALIGNED)`: the velocity of the frame
    origin p_f and the angular velocity, both in base axes. Column j, for j an ancestor of
    the frame's joint, is S_j moved from the base origin to p_f: (S_j,lin + S_j,ang × p_f,
    S_j,ang) (Featherstone 2008, ch. 2 and 4); other columns are zero.
    """
    n = ints[I_N]
    j = _frame_pose(floats, ints, ws, q, slot)
    p = W_STRIDE * n + 9
    px, py, pz = ws[p], ws[p + 1], ws[p + 2]
    for r in range(6):
        for c in range(n):
            J[r, c] = 0.0
    while j >= 0:
        s = W_STRIDE * j + W_S
        ox, oy, oz = ws[s + 3], ws[s + 4], ws[s + 5]
        J[0, j] = ws[s] + oy * pz - oz * py
        J[1, j] = ws[s + 1] + oz * px - ox * pz
        J[2, j] = ws[s + 2] + ox * py - oy * px
        J[3, j], J[4, j], J[5, j] = ox, oy, oz
        j = ints[I_HEAD + 2 * j]


@_kernel
def add_frame_wrench(floats, ints, ws, q, slot, wrench, out):  # type: ignore[no-untyped-def]
    """out[:] += J(q)ᵀ (f, m), a wrench in base axes applied at frame slot `slot`'s origin.

    The wrench is moved to the base origin, (f, m + p_f × f), and projected on each
    ancestor joint, τ_j = S_jᵀ (f, m + p_f × f) (Featherstone 2008, ch. 2), which is
    `frame_jacobian(...).T @ wrench` without forming J.
    """
    n = ints[I_N]
    j = _frame_pose(floats, ints, ws, q, slot)
    p = W_STRIDE * n + 9
    px, py, pz = ws[p], ws[p + 1], ws[p + 2]
    fx, fy, fz = wrench[0], wrench[1], wrench[2]
    mx = wrench[3] + py * fz - pz * fy
    my = wrench[4] + pz * fx - px * fz
    mz = wrench[5] + px * fy - py * fx
    while j >= 0:
        s = W_STRIDE * j + W_S
        out[j] += (
            ws[s] * fx
            + ws[s + 1] * fy
            + ws[s + 2] * fz
            + ws[s + 3] * mx
            + ws[s + 4] * my
            + ws[s + 5] * mz
        )
        j = ints[I_HEAD + 2 * j]


@_kernel
def solve_mass(floats, ints, ws, A, b):  # type: ignore[no-untyped-def]
    """b ← A⁻¹ b by LU with partial pivoting (a tree's M has no structure to exploit)."""
    _linalg_solve(A, b)


@_kernel
def forward_dynamics(floats, ints, ws, q, dq, force, acc, bias):  # type: ignore[no-untyped-def]
    """acc ← M⁻¹ (force − C q̇ − G), bias ← C q̇ + G (M in the workspace's last n²)."""
    n = q.shape[0]
    base = ws.shape[0] - n * n
    M = ws[base:].reshape((n, n))
    mass_matrix_and_bias(floats, ints, ws, q, dq, M, bias)
    for j in range(n):
        acc[j] = force[j] - bias[j]
    _linalg_solve(M, acc)
