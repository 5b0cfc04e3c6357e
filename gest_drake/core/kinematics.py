"""Batch forward kinematics of a serial chain of revolute joints (numpy only; no pydrake).

The chain is described the way Drake describes a joint (:class:`ChainModel`): joint i has a fixed frame
F_i (``frame_on_parent``) and a moving frame M_i (``frame_on_child``) that rotates about a unit axis by the
joint angle q_i, X_{F_i M_i}(q_i) = Rot(axis_i, q_i). Between joints everything is fixed, so the chain is::

    X_W,E(q) = X_WB  T_0  Rot_0(q_0)  T_1  Rot_1(q_1) ... T_5  Rot_5(q_5)  E

with T_0 the pose of F_0 in the base body B, T_i (i >= 1) the pose of F_i in M_{i-1}, and E the end
effector's offset from M_5. ``gest_drake.robot.kinematics.load_arm_chain`` reads every number from a
Drake MultibodyPlant.

This FK is the inner loop of the SSGA-2 planner (seed 001, sec. 2.3: population x T configurations per
generation), so it is written for speed:

- :func:`forward_kinematics` (end effector only) never forms a 3x3 matrix. It pushes the tool offset
  backwards through the chain, ``v <- t_i + R_i Rot_i(q_i) v``, on three contiguous (N,) component
  arrays. A rotation about a coordinate axis (all six joints of the imitator) mixes two components (four
  multiplications); a general axis uses Rodrigues' formula. Fixed rotations that are the identity and
  translation components that are exactly zero are skipped (detected once, in ``__post_init__``), and
  constants stay Python floats until a joint mixes them in.
- :func:`forward_kinematics_frames` (every joint origin and the end effector) composes R_W,M_i forwards,
  kept as three columns of (N,) components, again mixing two columns per coordinate-axis joint.
- Both take cos and sin of all angles from one half-angle tangent (see :func:`_sincos`) and work through
  the batch in blocks of :data:`_BLOCK_ROWS` rows so that the temporaries stay in cache.

Both are exact rewritings of the product above (tests compare them with Drake's MultibodyPlant to 1e-9
and with a 4x4-matrix product for general axes and fixed rotations to 1e-12).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from gest_drake.errors import InvalidArgument

# Below this a fixed rotation's deviation from the identity (or an axis component's from 0) is treated as
# exact and the multiplication skipped: 1e-14 rad contributes < 1e-14 m over a 1 m chain.
_EXACT_TOLERANCE = 1e-14
# Rigid-transform sanity checks on input (orthonormality and unit axes), loose enough for SDF round-offs.
_ORTHONORMAL_TOLERANCE = 1e-9
# Rows per block of the batch FK: the dozen (rows,) temporaries of a block stay in the L2 cache (measured
# on 1e5 configurations: ~5 ms in blocks of 8192 against ~8 ms in one block).
_BLOCK_ROWS = 8192


def _as_float_array(value, name: str, shape: tuple) -> np.ndarray:
    array = np.array(value, dtype=np.float64)  # a private copy: the model is immutable
    if array.shape != shape:
        raise InvalidArgument(name, f"must have shape {shape}, not {array.shape}")
    if not np.all(np.isfinite(array)):
        raise InvalidArgument(name, "must be finite (it has NaN or infinite values)")
    return array


def _check_rotations(rotations: np.ndarray, name: str) -> None:
    gram = np.einsum("...ji,...jk->...ik", rotations, rotations)
    if np.max(np.abs(gram - np.eye(3))) > _ORTHONORMAL_TOLERANCE or np.any(np.linalg.det(rotations) < 0):
        raise InvalidArgument(name, "must be proper rotation matrices (orthonormal, determinant +1)")


def check_pose(X, name: str = "X_WB") -> np.ndarray:
    """Validates a rigid transform given as a 4x4 homogeneous matrix and returns it as float64 (a copy).

    Raises:
        InvalidArgument: not 4x4, not finite, not a proper rotation, or a last row other than (0, 0, 0, 1).
    """
    X = _as_float_array(X, name, (4, 4))
    if np.max(np.abs(X[3] - (0.0, 0.0, 0.0, 1.0))) > _ORTHONORMAL_TOLERANCE:
        raise InvalidArgument(name, "must be a homogeneous transform (last row 0 0 0 1)")
    _check_rotations(X[:3, :3], name)
    return X


@dataclass(frozen=True, eq=False)
class ChainModel:
    """A serial chain of revolute joints ending in an end-effector point, with its base pose in the world.

    Attributes:
        joint_rotations: (J, 3, 3) rotation of joint frame F_i in the previous joint's moving frame M_{i-1}
            (in the base body frame B for i = 0); with a child-body frame that coincides with M (the usual
            SDF case) this is the fixed pose in the parent body.
        joint_translations: (J, 3) position of F_i's origin in M_{i-1} (in B for i = 0), metres.
        joint_axes: (J, 3) unit rotation axis of joint i, in F_i (equal in M_i).
        tool_offset: (3,) the end-effector point in the last joint's moving frame M_{J-1}, metres.
        base_pose: (4, 4) X_WB, the base body's pose in the world.
        joint_names: the joints' names, in the order of the columns of q.
        position_lower, position_upper: (J,) joint limits, radians (-inf / +inf when unlimited).
    """

    joint_rotations: np.ndarray
    joint_translations: np.ndarray
    joint_axes: np.ndarray
    tool_offset: np.ndarray
    base_pose: np.ndarray = field(default_factory=lambda: np.eye(4))
    joint_names: tuple = ()
    position_lower: np.ndarray | None = None
    position_upper: np.ndarray | None = None
    # Precomputed once from the fields above (see module doc); not part of the model's identity.
    _plan: tuple = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        rotations = np.array(self.joint_rotations, dtype=np.float64)
        if rotations.ndim != 3 or rotations.shape[1:] != (3, 3) or rotations.shape[0] < 1:
            raise InvalidArgument("joint_rotations", f"must have shape (J, 3, 3) with J >= 1, not {rotations.shape}")
        num_joints = rotations.shape[0]
        rotations = _as_float_array(rotations, "joint_rotations", (num_joints, 3, 3))
        _check_rotations(rotations, "joint_rotations")
        translations = _as_float_array(self.joint_translations, "joint_translations", (num_joints, 3))
        axes = _as_float_array(self.joint_axes, "joint_axes", (num_joints, 3))
        if np.max(np.abs(np.linalg.norm(axes, axis=1) - 1.0)) > _ORTHONORMAL_TOLERANCE:
            raise InvalidArgument("joint_axes", "must be unit vectors")
        tool = _as_float_array(self.tool_offset, "tool_offset", (3,))
        base = check_pose(self.base_pose, "base_pose")
        names = tuple(str(n) for n in self.joint_names) or tuple(f"joint_{i}" for i in range(num_joints))
        if len(names) != num_joints:
            raise InvalidArgument("joint_names", f"must name all {num_joints} joints, not {len(names)}")
        lower = np.full(num_joints, -np.inf) if self.position_lower is None else np.array(self.position_lower, float)
        upper = np.full(num_joints, np.inf) if self.position_upper is None else np.array(self.position_upper, float)
        if lower.shape != (num_joints,) or upper.shape != (num_joints,) or np.any(np.isnan(lower)) \
                or np.any(np.isnan(upper)) or np.any(lower > upper):
            raise InvalidArgument("position_lower", f"and position_upper must be ({num_joints},) with lower <= upper")
        for array in (rotations, translations, axes, tool, base, lower, upper):
            array.setflags(write=False)
        for name, value in (("joint_rotations", rotations), ("joint_translations", translations),
                            ("joint_axes", axes), ("tool_offset", tool), ("base_pose", base),
                            ("joint_names", names), ("position_lower", lower), ("position_upper", upper)):
            object.__setattr__(self, name, value)
        object.__setattr__(self, "_plan", _make_plan(rotations, translations, axes, tool, base))

    @property
    def num_joints(self) -> int:
        return self.joint_axes.shape[0]

    def with_base_pose(self, X_WB) -> "ChainModel":
        """Returns the same chain welded at another base pose X_WB (4x4)."""
        return replace(self, base_pose=X_WB)

    def random_configurations(self, num: int, rng: np.random.Generator) -> np.ndarray:
        """Draws ``num`` configurations uniformly within the joint limits (which must be finite), (num, J)."""
        if not (np.all(np.isfinite(self.position_lower)) and np.all(np.isfinite(self.position_upper))):
            raise InvalidArgument("position_lower", "must be finite to sample within the limits")
        return rng.uniform(self.position_lower, self.position_upper, size=(int(num), self.num_joints))


def _axis_kind(axis: np.ndarray):
    """(k, sign) when ``axis`` is +-e_k (within the exactness tolerance), else None (general axis)."""
    k = int(np.argmax(np.abs(axis)))
    others = np.delete(axis, k)
    if np.all(np.abs(others) <= _EXACT_TOLERANCE):
        return k, 1.0 if axis[k] > 0 else -1.0
    return None


def _make_plan(rotations, translations, axes, tool, base) -> tuple:
    """(steps, tool, R_W,F0, R_W,F0 or None if identity, p_W,F0), steps[i] = (axis kind, axis, fixed
    rotation or None if identity, translation as floats).

    Joint 0's fixed part is folded into the base: R_W,F0 = R_WB R_0, p_W,F0 = p_WB + R_WB t_0.
    """
    eye = np.eye(3)
    steps = []
    for i in range(axes.shape[0]):
        rotation = None if np.max(np.abs(rotations[i] - eye)) <= _EXACT_TOLERANCE else rotations[i]
        translation = tuple(float(x) for x in translations[i])
        steps.append((_axis_kind(axes[i]), axes[i], rotation, translation))
    base_rotation = base[:3, :3] @ rotations[0]
    base_origin = base[:3, 3] + base[:3, :3] @ translations[0]
    base_rotation_or_none = None if np.max(np.abs(base_rotation - eye)) <= _EXACT_TOLERANCE else base_rotation
    return tuple(steps), tuple(float(x) for x in tool), base_rotation, base_rotation_or_none, base_origin


def _check_q(q, num_joints: int) -> np.ndarray:
    q = np.asarray(q, dtype=np.float64)
    if q.ndim < 1 or q.shape[-1] != num_joints:
        raise InvalidArgument("q", f"must have shape (..., {num_joints}), not {q.shape}")
    if not np.all(np.isfinite(q)):
        raise InvalidArgument("q", "must be finite (it has NaN or infinite values)")
    return q


def _sincos(q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """cos and sin of q (N, J) as (J, N) contiguous rows, so each joint's values are one contiguous run.

    Through the half-angle tangent t = tan(q / 2): cos q = 2 / (1 + t^2) - 1, sin q = 2 t / (1 + t^2).
    One transcendental instead of two, and numpy vectorises float64 tan with SIMD but not sin/cos
    (measured: tan 0.9 ms, cos 6.3 ms, sin 5.2 ms per 6e5 values). Absolute error ~1e-16 for every q
    (at q = pi, t ~ 1.6e16 still gives cos = -1, sin ~ 1e-16).
    """
    t = np.multiply(q.T, 0.5, order="C")
    np.tan(t, out=t)
    half_cos = np.multiply(t, t)
    half_cos += 1.0
    np.divide(2.0, half_cos, out=half_cos)  # 2 / (1 + t^2) = 1 + cos q
    sin = np.multiply(t, half_cos, out=t)  # 2 t / (1 + t^2)
    cos = half_cos
    cos -= 1.0
    return cos, sin


def _mix(c, a, s, b, sign: float):
    """c*a + sign*s*b for components that are (N,) arrays or Python floats; exact zeros are skipped."""
    first = None if isinstance(a, float) and a == 0.0 else c * a
    second = None if isinstance(b, float) and b == 0.0 else s * b
    if second is None:
        return 0.0 if first is None else first
    if first is None:
        return second if sign > 0 else -second
    if sign > 0:
        first += second
    else:
        first -= second
    return first


def _rotate_vector(v: list, kind, axis: np.ndarray, c: np.ndarray, s: np.ndarray) -> list:
    """Rot(axis, q) v on components (each an (N,) array or a float)."""
    if kind is not None:
        k, sign = kind
        a, b = (k + 1) % 3, (k + 2) % 3  # cyclic: Rot(+e_k) maps e_a -> c e_a + s e_b
        va, vb = v[a], v[b]
        out = list(v)
        # Rot(sign e_k, q) = Rot(e_k, sign q): va' = c va - sign s vb, vb' = sign s va + c vb.
        out[a] = _mix(c, va, s, vb, -sign)
        out[b] = _mix(c, vb, s, va, sign)
        return out
    # Rodrigues: v' = c v + s (k x v) + (1 - c) (k . v) k.
    kx, ky, kz = (float(x) for x in axis)
    x, y, z = (np.asarray(component, dtype=np.float64) for component in v)
    dot_one_minus_c = (kx * x + ky * y + kz * z) * (1.0 - c)
    return [c * x + s * (ky * z - kz * y) + kx * dot_one_minus_c,
            c * y + s * (kz * x - kx * z) + ky * dot_one_minus_c,
            c * z + s * (kx * y - ky * x) + kz * dot_one_minus_c]


def _apply_fixed(v: list, rotation, translation) -> list:
    """t + R v on components; R None means the identity, zero translation components are skipped."""
    if rotation is not None:
        v = [sum(float(rotation[r, j]) * v[j] for j in range(3)) for r in range(3)]
    out = []
    for component, offset in zip(v, translation):
        if offset != 0.0:
            if isinstance(component, np.ndarray):
                component += offset  # every component array is a fresh product owned by this call chain
            else:
                component = component + offset
        out.append(component)
    return out


def forward_kinematics(chain: ChainModel, q) -> np.ndarray:
    """World position of the end effector for a batch of configurations.

    Args:
        chain: the kinematic chain (with its base pose).
        q: joint angles (..., J), radians, columns in ``chain.joint_names`` order; finite.

    Returns:
        (..., 3) float64 end-effector positions in the world frame, metres.
    """
    q = _check_q(q, chain.num_joints)
    flat = q.reshape(-1, chain.num_joints)
    out = np.empty((flat.shape[0], 3))
    for start in range(0, flat.shape[0], _BLOCK_ROWS):
        _end_effector_block(chain._plan, flat[start:start + _BLOCK_ROWS], out[start:start + _BLOCK_ROWS])
    return out.reshape(q.shape[:-1] + (3,))


def _end_effector_block(plan: tuple, q: np.ndarray, out: np.ndarray) -> None:
    cos, sin = _sincos(q)
    steps, tool, _, base_rotation, base_origin = plan
    v = list(tool)
    # Backwards: v <- t_i + R_i Rot_i(q_i) v for i = J-1 .. 1, then Rot_0, then the base.
    for i in range(len(steps) - 1, -1, -1):
        kind, axis, rotation, translation = steps[i]
        v = _rotate_vector(v, kind, axis, cos[i], sin[i])
        if i > 0:
            v = _apply_fixed(v, rotation, translation)
    v = _apply_fixed(v, base_rotation, tuple(float(x) for x in base_origin))
    for j in range(3):
        out[:, j] = v[j]  # a float broadcasts (a component that no joint moves)


def _rotate_columns(columns: list, kind, axis: np.ndarray, c: np.ndarray, s: np.ndarray) -> list:
    """R Rot(axis, q) with R given as three columns of components (each an (N,) array or a float)."""
    if kind is not None:
        k, sign = kind
        a, b = (k + 1) % 3, (k + 2) % 3
        out = list(columns)
        # R Rot(e_k, sign q): column a -> c col_a + sign s col_b, column b -> c col_b - sign s col_a.
        out[a] = [_mix(c, columns[a][r], s, columns[b][r], sign) for r in range(3)]
        out[b] = [_mix(c, columns[b][r], s, columns[a][r], -sign) for r in range(3)]
        return out
    # Rodrigues, Rot = c I + s [k]x + (1 - c) k k^T, entry by entry; column j of R Rot = sum_m col_m Rot[m, j].
    kx, ky, kz = (float(x) for x in axis)
    k = (kx, ky, kz)
    cross = ((0.0, -kz, ky), (kz, 0.0, -kx), (-ky, kx, 0.0))
    one_minus_c = 1.0 - c
    rot = [[(c if m == j else 0.0) + s * cross[m][j] + one_minus_c * (k[m] * k[j]) for j in range(3)]
           for m in range(3)]
    return [[sum(np.asarray(columns[m][r]) * rot[m][j] for m in range(3)) for r in range(3)] for j in range(3)]


def _fixed_columns(columns: list, rotation) -> list:
    """R R_fixed on columns; R_fixed None is the identity."""
    if rotation is None:
        return columns
    return [[sum(columns[m][r] * float(rotation[m, j]) for m in range(3)) for r in range(3)] for j in range(3)]


def forward_kinematics_frames(chain: ChainModel, q) -> np.ndarray:
    """World positions of every joint origin and of the end effector (for drawing, elbow-aware costs).

    Args:
        chain: the kinematic chain (with its base pose).
        q: joint angles (..., J), radians; finite.

    Returns:
        (..., J + 1, 3) float64: points 0 .. J-1 are the joint origins (origin of F_i, which a revolute
        joint shares with M_i), point J is the end effector; world frame, metres.
    """
    q = _check_q(q, chain.num_joints)
    flat = q.reshape(-1, chain.num_joints)
    points = np.empty((flat.shape[0], chain.num_joints + 1, 3))
    for start in range(0, flat.shape[0], _BLOCK_ROWS):
        _frames_block(chain._plan, flat[start:start + _BLOCK_ROWS], points[start:start + _BLOCK_ROWS])
    return points.reshape(q.shape[:-1] + (chain.num_joints + 1, 3))


def _advance(origin: list, columns: list, offset: tuple) -> list:
    """origin + R offset, R as columns of components; zero offset components are skipped."""
    for j, t_j in enumerate(offset):
        if t_j != 0.0:
            origin = [origin[r] + columns[j][r] * t_j for r in range(3)]
    return origin


def _frames_block(plan: tuple, q: np.ndarray, points: np.ndarray) -> None:
    cos, sin = _sincos(q)
    steps, tool, base_rotation, _, base_origin = plan
    # Forwards, R_W,M_i as three world-frame columns of components; constants stay floats until a joint
    # mixes them, so the first joints cost a few multiplications only.
    columns = [[float(base_rotation[r, j]) for r in range(3)] for j in range(3)]
    origin = [float(x) for x in base_origin]
    for i, (kind, axis, rotation, translation) in enumerate(steps):
        if i > 0:
            origin = _advance(origin, columns, translation)
            columns = _fixed_columns(columns, rotation)
        for r in range(3):
            points[:, i, r] = origin[r]
        columns = _rotate_columns(columns, kind, axis, cos[i], sin[i])
    origin = _advance(origin, columns, tool)
    for r in range(3):
        points[:, -1, r] = origin[r]


def directions_in_tool(chain, q: np.ndarray, directions_world: np.ndarray) -> np.ndarray:
    """(N, 3) world directions (N, 3) expressed in the axes of the chain's last moving frame (the imitator's
    tool link) for (N, 6) configurations: the transpose of its world rotation
    R_WT = R_WB R_0 Rot_0(q_0) ... R_5 Rot_5(q_5) applied to them, R_WT^T v = Rot_5^T R_5^T ... Rot_0^T (R_WB R_0)^T v,
    with the forward kinematics' own specialised rotations (a joint about a coordinate axis costs 4
    products; Rot^T is Rot at -q), which keeps it cheap in SSGA-2's inner loop."""
    q = _check_q(q, chain.num_joints).reshape(-1, chain.num_joints)
    v = np.asarray(directions_world, dtype=float).reshape(-1, 3) @ chain._plan[2]  # (R_WB R_0)^T v, as rows
    cos, sin = _sincos(q)
    components = [v[:, 0].copy(), v[:, 1].copy(), v[:, 2].copy()]
    for i, (kind, axis, rotation, _) in enumerate(chain._plan[0]):
        if i > 0 and rotation is not None:  # R_i^T v
            components = [sum(float(rotation[j, r]) * components[j] for j in range(3)) for r in range(3)]
        components = _rotate_vector(components, kind, axis, cos[i], -sin[i])
    return np.column_stack([np.broadcast_to(c, (len(q),)) for c in components])
