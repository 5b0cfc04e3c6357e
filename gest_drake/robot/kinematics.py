"""The imitator arm as a Drake MultibodyPlant, and the numbers the numpy FK needs, read from that plant.

- :func:`add_imitator` / :func:`build_arm_plant`: parse ``models/imitator_arm.sdf`` (by package URL) and
  weld its base at X_WB.
- :func:`load_arm_chain`: a :class:`gest_drake.core.kinematics.ChainModel` whose every number (joint
  frames, axes, limits, the ``end_effector`` frame) comes from the plant, none copied from the SDF.
- :func:`plant_forward_kinematics` and :func:`plant_forward_kinematics_frames`: the same quantities from
  the plant's own kinematics, the reference the numpy FK is tested against.
- :func:`demonstrator_shoulder_pose` and ``DEFAULT_ROBOT_BASE``: where the evaluation puts the robot, at
  the demonstrator's right shoulder (models/demonstrator.sdf), identity rotation (both face -y).
"""

from __future__ import annotations

import functools

import numpy as np
from pydrake.math import RigidTransform
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph, MultibodyPlant
from pydrake.multibody.tree import RevoluteJoint
from pydrake.systems.framework import DiagramBuilder

from gest_drake.core.kinematics import ChainModel, check_pose
from gest_drake.errors import InvalidArgument
from gest_drake.robot.models import DEMONSTRATOR_URL, IMITATOR_URL, JOINT_NAMES, configure_parser

BASE_BODY = "base"  # the imitator's base link; its origin is the shoulder centre
END_EFFECTOR_FRAME = "end_effector"  # the tool tip, the robot's "middle finger" (seed 000, sec. 2.3.2)
# The demonstrator's right-shoulder joint (models/demonstrator.sdf names the right arm's joints like the
# imitator's); its frame on the torso is the shoulder centre.
DEMONSTRATOR_SHOULDER_JOINT = "shoulder_flexion"


def resolve_base_pose(X_WB) -> np.ndarray:
    """X_WB as a validated 4x4 array; None means :data:`DEFAULT_ROBOT_BASE`; a RigidTransform is accepted."""
    if X_WB is None:
        return default_robot_base()
    if isinstance(X_WB, RigidTransform):
        X_WB = X_WB.GetAsMatrix4()
    return check_pose(X_WB, "X_WB")


def add_imitator(builder_or_plant, X_WB=None):
    """Adds the imitator arm, welded to the world at X_WB, to an unfinalised plant (or a diagram builder).

    Args:
        builder_or_plant: a ``MultibodyPlant`` not yet finalised, or a ``DiagramBuilder``: then the system
            named "plant" in it is used, or a MultibodyPlant + SceneGraph pair (continuous, named "plant"
            and "scene_graph") is added to it first. The caller finalises the plant.
        X_WB: the base's pose in the world, 4x4 array or RigidTransform; None: :data:`DEFAULT_ROBOT_BASE`.

    Returns:
        The imitator's ModelInstanceIndex.
    """
    X = resolve_base_pose(X_WB)
    if isinstance(builder_or_plant, DiagramBuilder):
        builder = builder_or_plant
        if builder.HasSubsystemNamed("plant"):
            plant = builder.GetSubsystemByName("plant")
        else:
            plant, _ = AddMultibodyPlantSceneGraph(builder, 0.0)
    elif isinstance(builder_or_plant, MultibodyPlant):
        plant = builder_or_plant
    else:
        raise InvalidArgument("builder_or_plant", f"must be a MultibodyPlant or a DiagramBuilder, not "
                                                  f"{type(builder_or_plant).__name__}")
    if plant.is_finalized():
        raise InvalidArgument("builder_or_plant", "must not be finalised yet (the arm is added to it)")
    parser = Parser(plant)
    configure_parser(parser)
    (instance,) = parser.AddModels(url=IMITATOR_URL)
    plant.WeldFrames(plant.world_frame(), plant.GetFrameByName(BASE_BODY, instance), RigidTransform(X))
    return instance


def build_arm_plant(X_WB=None, time_step: float = 0.0, builder: DiagramBuilder | None = None):
    """A finalised MultibodyPlant holding only the imitator arm, welded at X_WB.

    Args:
        X_WB: base pose (4x4 or RigidTransform); None: :data:`DEFAULT_ROBOT_BASE`.
        time_step: the plant's time step, seconds (0: continuous).
        builder: if given, the plant is added to it together with a SceneGraph (for a diagram).

    Returns:
        (plant, model_instance).
    """
    if not (np.isfinite(time_step) and time_step >= 0.0):
        raise InvalidArgument("time_step", f"must be a finite number >= 0, not {time_step!r}")
    if builder is not None:
        plant, _ = AddMultibodyPlantSceneGraph(builder, float(time_step))
    else:
        plant = MultibodyPlant(float(time_step))
    instance = add_imitator(plant, X_WB)
    plant.Finalize()
    return plant, instance


@functools.lru_cache(maxsize=8)
def _shared_arm_plant(pose_key: bytes):
    return build_arm_plant(np.frombuffer(pose_key).reshape(4, 4))


def shared_arm_plant(X_WB=None):
    """Like :func:`build_arm_plant` (continuous, no SceneGraph) but cached per base pose: parsing the SDF
    costs ~80 ms. The plant is finalised, hence immutable; callers make their own contexts.

    Returns:
        (plant, model_instance).
    """
    return _shared_arm_plant(resolve_base_pose(X_WB).tobytes())


def arm_joints(plant, instance) -> list:
    """The imitator's joints in :data:`JOINT_NAMES` order, checked to form one chain from the base."""
    joints = [plant.GetJointByName(name, instance) for name in JOINT_NAMES]
    expected_parent = plant.GetBodyByName(BASE_BODY, instance).index()
    for joint in joints:
        if not isinstance(joint, RevoluteJoint):
            raise ValueError(f"joint {joint.name()} of the imitator is not revolute")  # a broken model file
        if joint.parent_body().index() != expected_parent:
            raise ValueError(f"joint {joint.name()} does not continue the chain of the imitator")
        expected_parent = joint.child_body().index()
    return joints


def position_indices(plant, instance) -> np.ndarray:
    """Where each joint of :data:`JOINT_NAMES` sits in the plant's full position vector."""
    return np.array([joint.position_start() for joint in arm_joints(plant, instance)])


def load_arm_chain(X_WB=None) -> ChainModel:
    """The imitator's kinematic chain for the numpy FK, every number read from a MultibodyPlant.

    Joint i's fixed transform is X_{M_{i-1} F_i} = X_{C M_{i-1}}^-1 X_{C F_i}, with C the body between
    joints i-1 and i (the base for i = 0), F and M the joints' frame_on_parent / frame_on_child.

    Args:
        X_WB: base pose (4x4 or RigidTransform); None: :data:`DEFAULT_ROBOT_BASE`.
    """
    return _chain_at_identity().with_base_pose(resolve_base_pose(X_WB))


@functools.cache
def _chain_at_identity() -> ChainModel:
    plant, instance = shared_arm_plant(np.eye(4))
    joints = arm_joints(plant, instance)
    rotations, translations, axes = [], [], []
    X_C_M = RigidTransform()  # the previous joint's moving frame in body C (identity: base body frame)
    for joint in joints:
        X_M_F = X_C_M.inverse() @ joint.frame_on_parent().GetFixedPoseInBodyFrame()
        rotations.append(X_M_F.rotation().matrix())
        translations.append(X_M_F.translation())
        axes.append(joint.revolute_axis())
        X_C_M = joint.frame_on_child().GetFixedPoseInBodyFrame()
    end_effector = plant.GetFrameByName(END_EFFECTOR_FRAME, instance)
    if end_effector.body().index() != joints[-1].child_body().index():
        raise ValueError("the imitator's end_effector frame is not on the last link")  # a broken model file
    tool = (X_C_M.inverse() @ end_effector.GetFixedPoseInBodyFrame()).translation()
    return ChainModel(
        joint_rotations=np.array(rotations), joint_translations=np.array(translations),
        joint_axes=np.array(axes), tool_offset=tool, base_pose=np.eye(4), joint_names=JOINT_NAMES,
        position_lower=np.array([j.position_lower_limits()[0] for j in joints]),
        position_upper=np.array([j.position_upper_limits()[0] for j in joints]))


def _check_q(q) -> np.ndarray:
    q = np.asarray(q, dtype=np.float64)
    if q.ndim != 2 or q.shape[1] != len(JOINT_NAMES):
        raise InvalidArgument("q", f"must have shape (N, {len(JOINT_NAMES)}), not {q.shape}")
    if not np.all(np.isfinite(q)):
        raise InvalidArgument("q", "must be finite (it has NaN or infinite values)")
    return q


def plant_forward_kinematics(q, X_WB=None) -> np.ndarray:
    """End-effector world positions (N, 3) from the plant's own kinematics (CalcPointsPositions).

    Slow (one context update per row); the reference for :func:`gest_drake.core.kinematics.forward_kinematics`.
    """
    q = _check_q(q)
    plant, instance = shared_arm_plant(X_WB)
    context = plant.CreateDefaultContext()
    indices = position_indices(plant, instance)
    end_effector = plant.GetFrameByName(END_EFFECTOR_FRAME, instance)
    world = plant.world_frame()
    positions = np.zeros(plant.num_positions())
    points = np.empty((q.shape[0], 3))
    origin = np.zeros(3)
    for row, q_row in enumerate(q):
        positions[indices] = q_row
        plant.SetPositions(context, positions)
        points[row] = plant.CalcPointsPositions(context, end_effector, origin, world)[:, 0]
    return points


def plant_forward_kinematics_frames(q, X_WB=None) -> np.ndarray:
    """Joint origins and the end effector, (N, 7, 3), world frame, from the plant (frame poses in world)."""
    q = _check_q(q)
    plant, instance = shared_arm_plant(X_WB)
    context = plant.CreateDefaultContext()
    joints = arm_joints(plant, instance)
    indices = position_indices(plant, instance)
    end_effector = plant.GetFrameByName(END_EFFECTOR_FRAME, instance)
    world = plant.world_frame()
    positions = np.zeros(plant.num_positions())
    points = np.empty((q.shape[0], len(joints) + 1, 3))
    for row, q_row in enumerate(q):
        positions[indices] = q_row
        plant.SetPositions(context, positions)
        for i, joint in enumerate(joints):
            points[row, i] = joint.frame_on_child().CalcPoseInWorld(context).translation()
        points[row, -1] = plant.CalcPointsPositions(context, end_effector, np.zeros(3), world)[:, 0]
    return points


@functools.cache
def _demonstrator_shoulder_pose() -> np.ndarray:
    plant = MultibodyPlant(0.0)
    parser = Parser(plant)
    configure_parser(parser)
    (instance,) = parser.AddModels(url=DEMONSTRATOR_URL)
    plant.Finalize()  # the SDF welds the torso to the world itself
    frame = plant.GetJointByName(DEMONSTRATOR_SHOULDER_JOINT, instance).frame_on_parent()
    pose = frame.CalcPoseInWorld(plant.CreateDefaultContext()).GetAsMatrix4()
    pose.setflags(write=False)
    return pose


def demonstrator_shoulder_pose() -> np.ndarray:
    """X_W,shoulder (4x4): the demonstrator's right-shoulder joint frame (on the torso) in the world.

    Read from models/demonstrator.sdf through a plant; the torso is welded, so it does not depend on q.
    """
    return _demonstrator_shoulder_pose().copy()


def default_robot_base() -> np.ndarray:
    """The robot's base pose in the evaluation (4x4): at the demonstrator's right shoulder, identity rotation."""
    X = np.eye(4)
    X[:3, 3] = _demonstrator_shoulder_pose()[:3, 3]
    return X


def __getattr__(name: str):
    # DEFAULT_ROBOT_BASE is computed on first use (it parses the demonstrator), not at import time.
    if name == "DEFAULT_ROBOT_BASE":
        return default_robot_base()
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
