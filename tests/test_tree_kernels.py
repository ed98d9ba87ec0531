"""Compiled tree dynamics (`ndob.models.tree`) against Pinocchio, the reference.

Reference values: M (`crba`), bias (`nonLinearEffects`), G, C (`computeCoriolisMatrix`),
the LOCAL_WORLD_ALIGNED frame Jacobian and the frame placement, to 1e-10 relative to the
quantity's size, for every bundled Pinocchio robot and for random branching trees of every
supported joint type. Properties: M symmetric positive definite, Ṁ − 2C skew-symmetric,
C q̇ + G = bias, C equal to the Christoffel symbols of M. API: unsupported joints, bad
shapes, and kernels callable from (and allocation-free in) numba code.
"""

from __future__ import annotations

import numba
import numpy as np
import pinocchio as pin
import pytest

from ndob.errors import ConfigError, ModelError, ShapeError
from ndob.models import available, load
from ndob.models import tree_kernels as kernels
from ndob.models.tree import TreeArrays, TreeDynamics, pack_tree

STATES = 20
TOLERANCE = 1e-10
JOINT_TYPES = ("RX", "RY", "RZ", "RevoluteUnaligned", "PX", "PY", "PZ", "PrismaticUnaligned")
JOINT_TYPES += ("RUBZ",)


def _configuration(model: pin.Model, q: np.ndarray) -> np.ndarray:
    """Pinocchio's configuration for ndob's angles: (cos q, sin q) for nq = 2 joints."""
    out = np.empty(model.nq)
    for jid in range(1, model.njoints):
        joint = model.joints[jid]
        if joint.nq == 2:
            out[joint.idx_q : joint.idx_q + 2] = np.cos(q[joint.idx_v]), np.sin(q[joint.idx_v])
        else:
            out[joint.idx_q] = q[joint.idx_v]
    return out


def _assert_close(actual: np.ndarray, expected: np.ndarray, what: str) -> float:
    # eigenpy returns a 6 × 1 Jacobian of a one-joint model as a 1-D array.
    expected = np.reshape(expected, actual.shape)
    scale = max(1.0, float(np.abs(expected).max(initial=0.0)))
    error = float(np.abs(actual - expected).max(initial=0.0))
    assert error <= TOLERANCE * scale, f"{what}: error {error:.3g} (scale {scale:.3g})"
    return error / scale


def _assert_matches_pinocchio(model: pin.Model, frames: list[int], rng: np.random.Generator):
    tree = TreeDynamics.from_pinocchio(model, frames)
    data = model.createData()
    for _ in range(STATES):
        q = rng.uniform(-np.pi, np.pi, model.nv)
        dq = rng.uniform(-2.0, 2.0, model.nv)
        pq = _configuration(model, q)
        mass = pin.crba(model, data, pq).copy()
        mass = np.triu(mass) + np.triu(mass, 1).T
        _assert_close(tree.mass_matrix(q), mass, "mass matrix")
        _assert_close(tree.bias_forces(q, dq), pin.nonLinearEffects(model, data, pq, dq), "bias")
        _assert_close(tree.gravity(q), pin.computeGeneralizedGravity(model, data, pq), "gravity")
        coriolis = pin.computeCoriolisMatrix(model, data, pq, dq)
        _assert_close(tree.coriolis_matrix(q, dq), coriolis, "Coriolis matrix")
        momentum, transposed, grav = tree.momentum_terms(q, dq)
        np.testing.assert_array_equal(grav, tree.gravity(q))
        _assert_close(momentum, mass @ dq, "M q̇ of momentum_terms")
        _assert_close(transposed, coriolis.T @ dq, "Cᵀ q̇ of momentum_terms")
        pin.forwardKinematics(model, data, pq)
        for slot, fid in enumerate(frames):
            jac = pin.computeFrameJacobian(model, data, pq, fid, pin.LOCAL_WORLD_ALIGNED)
            _assert_close(tree.frame_jacobian(q, slot), jac, f"Jacobian of frame {fid}")
            pose = pin.updateFramePlacement(model, data, fid).homogeneous
            _assert_close(tree.frame_placement(q, slot), pose, f"placement of frame {fid}")


def _bundled(name: str):
    robot = load(name)
    if getattr(robot, "pin_model", None) is None:
        pytest.skip(f"{name} is a closed-form model")
    return robot.pin_model, [int(robot.pin_model.getFrameId(robot.tool_frame))]


@pytest.mark.parametrize("name", sorted(available()))
def test_bundled_robots_match_pinocchio(name):
    model, frames = _bundled(name)
    frames += [fid for fid in (0, 1, model.nframes - 1) if fid not in frames]
    _assert_matches_pinocchio(model, frames, np.random.default_rng(len(name)))


def _rotation(rng: np.random.Generator) -> np.ndarray:
    quaternion = rng.normal(size=4)
    return pin.Quaternion(*(quaternion / np.linalg.norm(quaternion))).toRotationMatrix()


def _placement(rng: np.random.Generator) -> pin.SE3:
    return pin.SE3(_rotation(rng), rng.uniform(-0.5, 0.5, 3))


def _unit(rng: np.random.Generator) -> np.ndarray:
    axis = rng.normal(size=3)
    return axis / np.linalg.norm(axis)


def _joint(kind: str, rng: np.random.Generator):
    if kind.endswith("Unaligned"):
        return getattr(pin, f"JointModel{kind}")(_unit(rng))
    return getattr(pin, f"JointModel{kind}")()


def random_tree(seed: int, depth_first: bool = True) -> tuple[pin.Model, list[int]]:
    """A random tree of 1-9 joints (random parents, types, placements, bodies, armature).

    Pinocchio's `crba` and `computeCoriolisMatrix` assume its parsers' depth-first joint
    order (each subtree's velocities contiguous), so by default a new joint's parent is on
    the path from the last joint to the root. `depth_first=False` takes any earlier joint.
    """
    rng = np.random.default_rng(seed)
    model = pin.Model()
    model.gravity = pin.Motion(np.concatenate([rng.normal(0.0, 5.0, 3), np.zeros(3)]))
    path = [0]
    for jid in range(1, int(rng.integers(1, 10)) + 1):
        kind = str(rng.choice(JOINT_TYPES))
        parent = int(rng.choice(path)) if depth_first else int(rng.integers(0, jid))
        path = [*path[: path.index(parent) + 1], jid] if parent in path else [0, jid]
        joint = model.addJoint(parent, _joint(kind, rng), _placement(rng), f"j{jid}_{kind}")
        principal = np.diag(rng.uniform(0.01, 0.2, 3))
        rotation = _rotation(rng)
        body = pin.Inertia(
            rng.uniform(0.1, 5.0), rng.uniform(-0.3, 0.3, 3), rotation @ principal @ rotation.T
        )
        model.appendBodyToJoint(joint, body, _placement(rng))
    model.armature = rng.uniform(0.0, 0.5, model.nv)
    frames = []
    for k, parent in enumerate((0, *rng.integers(1, model.njoints, 2))):
        frame = pin.Frame(f"f{k}", int(parent), _placement(rng), pin.FrameType.OP_FRAME)
        frames.append(int(model.addFrame(frame)))
    return model, frames


@pytest.mark.parametrize("seed", range(30))
def test_random_trees_match_pinocchio(seed):
    model, frames = random_tree(seed)
    _assert_matches_pinocchio(model, frames, np.random.default_rng(seed))


def test_random_trees_branch_and_cover_every_joint_type():
    models = [random_tree(seed)[0] for seed in range(30)]
    assert not list(random_tree(1, depth_first=False)[0].parents) == list(models[1].parents)
    branching = [m for m in models if len(set(m.parents[1:])) < m.njoints - 1]
    assert len(branching) >= 10
    kinds = {m.joints[j].shortname() for m in models for j in range(1, m.njoints)}
    assert kinds == {f"JointModel{kind}" for kind in JOINT_TYPES}


def test_any_parent_before_child_order():
    """The kernels need parents before children only; compare with RNEA, which agrees."""
    model, frames = random_tree(1, depth_first=False)
    tree = TreeDynamics.from_pinocchio(model, frames)
    data, n = model.createData(), model.nv
    rng = np.random.default_rng(11)
    for _ in range(5):
        q, dq = rng.uniform(-np.pi, np.pi, n), rng.uniform(-2.0, 2.0, n)
        pq, zero = _configuration(model, q), np.zeros(n)
        bias = pin.rnea(model, data, pq, dq, zero).copy()
        still = pin.rnea(model, data, pq, zero, zero).copy()
        # Pinocchio's RNEA includes the armature term armature ∘ q̈.
        mass = np.column_stack([pin.rnea(model, data, pq, zero, e) - still for e in np.eye(n)])
        _assert_close(tree.mass_matrix(q), mass, "mass matrix (RNEA columns)")
        _assert_close(tree.bias_forces(q, dq), bias, "bias")
        coriolis = tree.coriolis_matrix(q, dq)
        _assert_close(coriolis @ dq + tree.gravity(q), bias, "C q̇ + G")


def test_unaligned_continuous_joint_from_urdf(tmp_path):
    """URDF `continuous` with a tilted axis is Pinocchio's RevoluteUnboundedUnaligned."""
    link = '<link name="{0}"><inertial><origin xyz="0.1 0.02 0.03"/><mass value="{1}"/>'
    link += '<inertia ixx="0.02" ixy="0.001" ixz="0" iyy="0.03" iyz="0" izz="0.01"/>'
    link += "</inertial></link>"
    joint = '<joint name="{0}" type="{1}"><parent link="{2}"/><child link="{3}"/>'
    joint += '<origin xyz="0.3 0 0.1" rpy="0.2 0.1 0"/><axis xyz="{4}"/>{5}</joint>'
    limit = '<limit lower="-3" upper="3" effort="1" velocity="1"/>'
    urdf = (
        '<robot name="tilted"><link name="base"/>'
        + link.format("a", 2.0)
        + link.format("b", 1.0)
        + joint.format("j1", "continuous", "base", "a", "0 0.6 0.8", "")
        + joint.format("j2", "revolute", "a", "b", "0.48 0.6 0.64", limit)
        + "</robot>"
    )
    path = tmp_path / "tilted.urdf"
    path.write_text(urdf)
    model = pin.buildModelFromUrdf(str(path))
    assert model.joints[1].shortname() == "JointModelRevoluteUnboundedUnaligned"
    _assert_matches_pinocchio(model, [model.nframes - 1], np.random.default_rng(3))


def test_armature_is_added_to_the_diagonal_like_crba():
    model, frames = random_tree(4)
    model.armature = np.linspace(0.5, 2.0, model.nv)
    q = np.random.default_rng(0).uniform(-1.0, 1.0, model.nv)
    with_armature = TreeDynamics.from_pinocchio(model, frames).mass_matrix(q)
    crba = pin.crba(model, model.createData(), _configuration(model, q))
    np.testing.assert_allclose(np.triu(with_armature), np.triu(crba), rtol=0, atol=1e-12)
    model.armature = np.zeros(model.nv)
    without = TreeDynamics.from_pinocchio(model, frames).mass_matrix(q)
    np.testing.assert_allclose(with_armature - without, np.diag(np.linspace(0.5, 2.0, model.nv)))


def test_momentum_terms_with_armature_match_pinocchio():
    """p = M q̇ counts the armature (as `crba` does); Cᵀ q̇ does not (Ṁ has none)."""
    model, frames = random_tree(5)
    model.armature = np.linspace(0.5, 2.0, model.nv)
    tree = TreeDynamics.from_pinocchio(model, frames)
    data = model.createData()
    rng = np.random.default_rng(11)
    for _ in range(STATES):
        q, dq = rng.uniform(-np.pi, np.pi, model.nv), rng.uniform(-2.0, 2.0, model.nv)
        pq = _configuration(model, q)
        mass = pin.crba(model, data, pq).copy()
        mass = np.triu(mass) + np.triu(mass, 1).T
        coriolis = pin.computeCoriolisMatrix(model, data, pq, dq)
        momentum, transposed, grav = tree.momentum_terms(q, dq)
        np.testing.assert_array_equal(grav, tree.gravity(q))
        _assert_close(momentum, mass @ dq, "M q̇ with armature")
        _assert_close(transposed, coriolis.T @ dq, "Cᵀ q̇ with armature")


@pytest.mark.parametrize(
    "case", ["panda", "ur5", "stanford_geared", "scara_mujoco_twin", *range(5)], ids=str
)
def test_properties(case):
    """M SPD, Ṁ = C + Cᵀ by central differences, C q̇ + G = bias, C = Christoffel C."""
    model, frames = _bundled(case) if isinstance(case, str) else random_tree(case)
    tree = TreeDynamics.from_pinocchio(model, frames)
    rng = np.random.default_rng(7)
    step = 1e-6
    for _ in range(5):
        q, dq = rng.uniform(-np.pi, np.pi, tree.n), rng.uniform(-2.0, 2.0, tree.n)
        mass = tree.mass_matrix(q)
        assert np.array_equal(mass, mass.T)
        assert np.linalg.eigvalsh(mass).min() > 0.0
        coriolis = tree.coriolis_matrix(q, dq)
        mass_dot = (tree.mass_matrix(q + step * dq) - tree.mass_matrix(q - step * dq)) / (2 * step)
        skew = mass_dot - 2.0 * coriolis
        scale = np.abs(mass).max() * np.abs(dq).max() + np.abs(coriolis).max()
        assert np.abs(skew + skew.T).max() <= 1e-7 * scale
        bias = tree.bias_forces(q, dq)
        np.testing.assert_allclose(
            coriolis @ dq + tree.gravity(q), bias, rtol=0, atol=1e-10 * max(1, np.abs(bias).max())
        )
        # Γ_kjl = ½ (∂_l M_kj + ∂_j M_kl − ∂_k M_jl), C_kj = Σ_l Γ_kjl q̇_l.
        eye = np.eye(tree.n)
        dm = np.array(
            [
                (tree.mass_matrix(q + step * eye[l]) - tree.mass_matrix(q - step * eye[l]))
                / (2 * step)
                for l in range(tree.n)
            ]
        )
        christoffel = 0.5 * (dm.transpose(1, 2, 0) + dm.transpose(1, 0, 2) - dm) @ dq
        assert np.abs(christoffel - coriolis).max() <= 1e-7 * scale
        # ṗ = M q̈ + Ṁ q̇: at q̈ = 0, Cᵀ q̇ = Ṁ q̇ − C q̇ (central differences of M).
        momentum, transposed, grav = tree.momentum_terms(q, dq)
        np.testing.assert_array_equal(grav, tree.gravity(q))
        np.testing.assert_allclose(momentum, mass @ dq, rtol=0, atol=1e-12 * scale)
        assert np.abs(transposed - (mass_dot @ dq - coriolis @ dq)).max() <= 1e-6 * scale


def test_unsupported_joint_is_named():
    model = pin.Model()
    first = model.addJoint(0, pin.JointModelRZ(), pin.SE3.Identity(), "shoulder")
    model.addJoint(first, pin.JointModelSpherical(), pin.SE3.Identity(), "wrist_ball")
    with pytest.raises(ModelError, match=r"'wrist_ball'.*JointModelSpherical"):
        pack_tree(model, [])


def test_bad_models_and_frames_are_model_errors():
    with pytest.raises(ModelError, match="no joints"):
        pack_tree(pin.Model(), [])
    model, _ = random_tree(1)
    with pytest.raises(ModelError, match="frame id 999"):
        pack_tree(model, [999])
    tilted = pin.Model()
    tilted.addJoint(
        0, pin.JointModelRevoluteUnaligned(np.array([1.0, 2.0, 3.0])), pin.SE3.Identity(), "j"
    )
    with pytest.raises(ModelError, match="unit vector"):
        pack_tree(tilted, [])
    with pytest.raises(ModelError, match="pinocchio.Model"):
        pack_tree("panda", [])  # type: ignore[arg-type]


def test_packed_arrays():
    robot = load("panda")
    tool = robot.pin_model.getFrameId(robot.tool_frame)
    arrays = pack_tree(robot.pin_model, [tool, 0])
    assert isinstance(arrays, TreeArrays)
    assert (arrays.n, arrays.frames) == (7, (tool, 0))
    assert arrays.floats.dtype == np.float64 and arrays.ints.dtype == np.int64
    assert not arrays.floats.flags.writeable and not arrays.ints.flags.writeable
    assert arrays.workspace().shape == (arrays.workspace_size,)
    with pytest.raises(AttributeError):
        arrays.n = 3  # type: ignore[misc]


def test_python_wrapper_validates_inputs():
    tree = TreeDynamics.from_pinocchio(*random_tree(2))
    good = np.zeros(tree.n)
    with pytest.raises(ShapeError, match=r"^q must have shape"):
        tree.mass_matrix(np.zeros(tree.n + 1))
    with pytest.raises(ShapeError, match=r"^dq must be finite"):
        tree.bias_forces(good, np.full(tree.n, np.nan))
    with pytest.raises(ShapeError, match=r"^dq must have shape"):
        tree.coriolis_matrix(good, np.zeros((tree.n, 1)))
    with pytest.raises(ConfigError, match="slot"):
        tree.frame_jacobian(good, slot=len(tree.arrays.frames))


@numba.njit(cache=True)
def _call_all(floats, ints, ws, q, dq, wrench, reps):
    n = q.shape[0]
    mass, coriolis = np.empty((n, n)), np.empty((n, n))
    bias, grav, torque = np.empty(n), np.empty(n), np.zeros(n)
    jac, pose = np.empty((6, n)), np.empty((4, 4))
    both_mass, both_bias = np.empty((n, n)), np.empty(n)
    for _ in range(reps):
        kernels.mass_matrix_and_bias(floats, ints, ws, q, dq, both_mass, both_bias)
        kernels.mass_matrix(floats, ints, ws, q, mass)
        kernels.bias_forces(floats, ints, ws, q, dq, bias)
        kernels.gravity(floats, ints, ws, q, grav)
        kernels.coriolis_matrix(floats, ints, ws, q, dq, coriolis)
        kernels.frame_jacobian(floats, ints, ws, q, 0, jac)
        kernels.frame_placement(floats, ints, ws, q, 0, pose)
        kernels.add_frame_wrench(floats, ints, ws, q, 0, wrench, torque)
    return mass, bias, grav, coriolis, jac, pose, torque, both_mass, both_bias


def test_kernels_run_inside_numba_without_allocating():
    model, frames = random_tree(6)
    tree = TreeDynamics.from_pinocchio(model, frames)
    a = tree.arrays
    rng = np.random.default_rng(5)
    q, dq, wrench = rng.normal(size=tree.n), rng.normal(size=tree.n), rng.normal(size=6)
    mass, bias, grav, coriolis, jac, pose, torque, both_mass, both_bias = _call_all(
        a.floats, a.ints, a.workspace(), q, dq, wrench, 3
    )
    np.testing.assert_array_equal(both_mass, mass)
    np.testing.assert_array_equal(both_bias, bias)
    np.testing.assert_array_equal(mass, tree.mass_matrix(q))
    np.testing.assert_array_equal(bias, tree.bias_forces(q, dq))
    np.testing.assert_array_equal(grav, tree.gravity(q))
    np.testing.assert_array_equal(coriolis, tree.coriolis_matrix(q, dq))
    np.testing.assert_array_equal(jac, tree.frame_jacobian(q))
    np.testing.assert_array_equal(pose, tree.frame_placement(q))
    np.testing.assert_allclose(torque, 3 * tree.frame_jacobian(q).T @ wrench, rtol=1e-13)

    stats = pytest.importorskip("numba.core.runtime._nrt_python")
    from numba.core.runtime import rtsys

    stats.memsys_enable_stats()
    try:
        counts = []
        for reps in (1, 200):
            before = rtsys.get_allocation_stats().alloc
            _call_all(a.floats, a.ints, a.workspace(), q, dq, wrench, reps)
            counts.append(rtsys.get_allocation_stats().alloc - before)
    finally:
        stats.memsys_disable_stats()
    assert counts[0] == counts[1], f"allocations grow with the number of calls: {counts}"
