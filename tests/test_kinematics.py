"""Batch forward kinematics (gest_drake.core.kinematics) against Drake's MultibodyPlant and by hand."""

import xml.etree.ElementTree as ET

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from gest_drake.core.kinematics import ChainModel, _sincos, forward_kinematics, forward_kinematics_frames
from gest_drake.errors import InvalidArgument
from gest_drake.robot import kinematics as robot_kinematics
from gest_drake.robot.kinematics import (default_robot_base, demonstrator_shoulder_pose, load_arm_chain,
                                         plant_forward_kinematics, plant_forward_kinematics_frames)
from gest_drake.robot.models import JOINT_NAMES, model_path

ARM_LENGTH = 0.27 + 0.25 + 0.12  # models/imitator_arm.sdf, for the hand-derived poses


def tilted_base() -> np.ndarray:
    X = np.eye(4)
    X[:3, :3] = Rotation.from_euler("xyz", [0.4, -0.9, 2.1]).as_matrix()
    X[:3, 3] = [0.7, -1.3, 0.9]
    return X


@pytest.fixture(scope="module")
def chain():
    return load_arm_chain()


@pytest.mark.parametrize("X_WB", [None, tilted_base()], ids=["default_base", "tilted_base"])
def test_batch_fk_agrees_with_the_multibody_plant(X_WB):
    chain = load_arm_chain(X_WB)
    q = chain.random_configurations(250, np.random.default_rng(11))
    assert np.all((q >= chain.position_lower) & (q <= chain.position_upper))
    np.testing.assert_allclose(forward_kinematics(chain, q), plant_forward_kinematics(q, X_WB), rtol=0, atol=1e-9)
    np.testing.assert_allclose(forward_kinematics_frames(chain, q), plant_forward_kinematics_frames(q, X_WB),
                               rtol=0, atol=1e-9)


def test_end_effector_of_the_frames_equals_the_fast_path(chain):
    q = chain.random_configurations(50, np.random.default_rng(2))
    np.testing.assert_allclose(forward_kinematics_frames(chain, q)[:, -1], forward_kinematics(chain, q),
                               rtol=0, atol=1e-12)


def test_hand_derived_poses_of_the_imitator():
    chain = load_arm_chain(np.eye(4))
    q = np.zeros((3, 6))
    q[1, 0] = np.pi / 2  # shoulder flexion raises the straight arm forward, towards the camera (-y)
    q[2, 1] = np.pi / 2  # shoulder abduction raises it sideways, away from the body (-x for the right arm)
    expected = np.array([[0, 0, -ARM_LENGTH], [0, -ARM_LENGTH, 0], [-ARM_LENGTH, 0, 0]])
    np.testing.assert_allclose(forward_kinematics(chain, q), expected, atol=1e-12)
    # Elbow flexion pi/2 with the arm hanging: elbow 0.27 below the shoulder, forearm pointing forward.
    frames = forward_kinematics_frames(chain, np.array([0, 0, 0, np.pi / 2, 0, 0]))
    np.testing.assert_allclose(frames[3], [0, 0, -0.27], atol=1e-12)
    np.testing.assert_allclose(frames[-1], [0, -0.37, -0.27], atol=1e-12)


def reference_fk(rotations, translations, axes, tool, base, q):
    """The chain product of 4x4 transforms, one configuration at a time (scipy rotations)."""
    points = []
    for q_row in q:
        X = base.copy()
        for R, p, axis, angle in zip(rotations, translations, axes, q_row):
            fixed = np.eye(4)
            fixed[:3, :3], fixed[:3, 3] = R, p
            joint = np.eye(4)
            joint[:3, :3] = Rotation.from_rotvec(axis * angle).as_matrix()
            X = X @ fixed @ joint
        points.append(X[:3, :3] @ tool + X[:3, 3])
    return np.array(points)


def test_general_axes_and_fixed_rotations_match_the_matrix_product():
    rng = np.random.default_rng(5)
    num_joints = 5
    rotations = Rotation.random(num_joints, random_state=7).as_matrix()
    rotations[2] = np.eye(3)  # a mix of identity and general fixed rotations
    translations = rng.normal(size=(num_joints, 3)) * 0.2
    translations[1] = 0.0
    axes = rng.normal(size=(num_joints, 3))
    axes[3] = [0, 0, -1]  # a coordinate axis among general ones
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    tool = np.array([0.05, -0.02, 0.1])
    base = tilted_base()
    chain = ChainModel(rotations, translations, axes, tool, base)
    q = rng.uniform(-4, 4, size=(40, num_joints))
    expected = reference_fk(rotations, translations, axes, tool, base, q)
    np.testing.assert_allclose(forward_kinematics(chain, q), expected, rtol=0, atol=1e-12)
    np.testing.assert_allclose(forward_kinematics_frames(chain, q)[:, -1], expected, rtol=0, atol=1e-12)
    # Joint origins: the chain product truncated before each joint's rotation.
    for i in range(num_joints):
        truncated = ChainModel(rotations[: i + 1], translations[: i + 1], axes[: i + 1], np.zeros(3), base)
        np.testing.assert_allclose(forward_kinematics_frames(chain, q)[:, i],
                                   forward_kinematics(truncated, q[:, : i + 1]), rtol=0, atol=1e-12)


def test_batch_shapes_are_kept(chain):
    q = chain.random_configurations(12, np.random.default_rng(0)).reshape(3, 4, 6)
    flat = forward_kinematics(chain, q.reshape(-1, 6))
    assert forward_kinematics(chain, q).shape == (3, 4, 3)
    np.testing.assert_array_equal(forward_kinematics(chain, q).reshape(-1, 3), flat)
    assert forward_kinematics(chain, q[0, 0]).shape == (3,)
    assert forward_kinematics_frames(chain, q).shape == (3, 4, 7, 3)
    # More rows than one internal block: blocks must join seamlessly.
    many = chain.random_configurations(20000, np.random.default_rng(1))
    np.testing.assert_allclose(forward_kinematics(chain, many)[-5:],
                               plant_forward_kinematics(many[-5:]), rtol=0, atol=1e-9)


def test_half_angle_sine_and_cosine_match_numpy():
    q = np.random.default_rng(3).uniform(-20, 20, size=(1000, 6))
    q[:6, 0] = [0.0, np.pi, -np.pi, np.pi / 2, 3 * np.pi, 1e-12]
    cos, sin = _sincos(q)
    np.testing.assert_allclose(cos, np.cos(q.T), rtol=0, atol=1e-14)
    np.testing.assert_allclose(sin, np.sin(q.T), rtol=0, atol=1e-14)


def test_bad_configurations_are_refused(chain):
    with pytest.raises(InvalidArgument, match="^q "):
        forward_kinematics(chain, np.zeros((4, 5)))
    q = np.zeros((4, 6))
    q[2, 3] = np.nan
    with pytest.raises(InvalidArgument, match="finite"):
        forward_kinematics(chain, q)
    with pytest.raises(InvalidArgument, match="finite"):
        forward_kinematics_frames(chain, q)


def test_bad_chains_are_refused(chain):
    with pytest.raises(InvalidArgument, match="joint_axes"):
        ChainModel(chain.joint_rotations, chain.joint_translations, chain.joint_axes * 2, chain.tool_offset)
    with pytest.raises(InvalidArgument, match="base_pose"):
        chain.with_base_pose(np.diag([1.0, 1.0, -1.0, 1.0]))  # a reflection is no rigid transform


def test_chain_numbers_are_read_from_the_model_file(chain):
    """Axes and limits as the SDF states them (parsed here with ElementTree, independently of Drake)."""
    root = ET.parse(model_path("imitator_arm.sdf")).getroot()
    joints = {j.get("name"): j for j in root.iter("joint")}
    for i, name in enumerate(JOINT_NAMES):
        axis = joints[name].find("axis")
        np.testing.assert_array_equal(chain.joint_axes[i], [float(v) for v in axis.find("xyz").text.split()])
        assert chain.position_lower[i] == float(axis.find("limit/lower").text)
        assert chain.position_upper[i] == float(axis.find("limit/upper").text)
    frame = next(f for f in root.iter("frame") if f.get("name") == "end_effector")
    np.testing.assert_array_equal(chain.tool_offset, [float(v) for v in frame.find("pose").text.split()[:3]])
    assert chain.joint_names == JOINT_NAMES


def test_default_base_is_the_demonstrators_right_shoulder():
    root = ET.parse(model_path("demonstrator.sdf")).getroot()
    joint = next(j for j in root.iter("joint") if j.get("name") == "shoulder_flexion")
    assert joint.find("pose").get("relative_to") == "torso"  # and the torso is welded at the world origin
    shoulder = [float(v) for v in joint.find("pose").text.split()[:3]]
    np.testing.assert_allclose(demonstrator_shoulder_pose()[:3, 3], shoulder, atol=1e-12)
    expected = np.eye(4)
    expected[:3, 3] = shoulder
    np.testing.assert_allclose(default_robot_base(), expected, atol=1e-12)
    np.testing.assert_allclose(robot_kinematics.DEFAULT_ROBOT_BASE, expected, atol=1e-12)
    np.testing.assert_allclose(load_arm_chain().base_pose, expected, atol=1e-12)


def test_the_arm_joins_a_diagram_and_a_plant_with_other_models():
    from pydrake.multibody.parsing import Parser
    from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
    from pydrake.systems.framework import DiagramBuilder

    from gest_drake.robot.kinematics import END_EFFECTOR_FRAME, add_imitator, build_arm_plant
    from gest_drake.robot.models import DEMONSTRATOR_URL, configure_parser

    builder = DiagramBuilder()
    plant, instance = build_arm_plant(builder=builder)
    assert plant.geometry_source_is_registered() and plant.is_finalized()
    diagram = builder.Build()
    context = plant.GetMyContextFromRoot(diagram.CreateDefaultContext())
    tip = plant.GetFrameByName(END_EFFECTOR_FRAME, instance).CalcPoseInWorld(context).translation()
    np.testing.assert_allclose(tip, default_robot_base()[:3, 3] + [0, 0, -ARM_LENGTH], atol=1e-12)

    # A builder that already holds a plant (with the demonstrator): the arm goes into that plant.
    builder = DiagramBuilder()
    plant, _ = AddMultibodyPlantSceneGraph(builder, 0.0)
    parser = Parser(plant)
    configure_parser(parser)
    parser.AddModels(url=DEMONSTRATOR_URL)
    instance = add_imitator(builder)
    plant.Finalize()
    assert plant.num_positions() == 12 and plant.GetModelInstanceName(instance) == "imitator_arm"
    with pytest.raises(InvalidArgument, match="finalised"):
        add_imitator(plant)
