"""The shipped models: the imitator arm and the demonstrator body."""

import importlib.resources
import xml.etree.ElementTree as ET

import numpy as np
import pytest
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
from pydrake.systems.framework import DiagramBuilder
from pydrake.multibody.tree import RevoluteJoint

from gest_drake.demonstrator import gestures
from gest_drake.robot.models import (DEMONSTRATOR_URL, IMITATOR_URL, JOINT_NAMES, configure_parser, model_path,
                                     models_dir)


def load(url):
    plant, _ = AddMultibodyPlantSceneGraph(DiagramBuilder(), 0.0)
    parser = Parser(plant)
    configure_parser(parser)
    parser.AddModels(url=url)
    if url == IMITATOR_URL:
        plant.WeldFrames(plant.world_frame(), plant.GetFrameByName("base"))
    plant.Finalize()
    return plant


def revolute_joints(plant):
    joints = [plant.get_joint(index) for index in plant.GetJointIndices()]
    return [joint for joint in joints if joint.num_positions() > 0]


@pytest.mark.parametrize("url", [IMITATOR_URL, DEMONSTRATOR_URL])
def test_six_revolute_joints_with_limits_in_the_shared_order(url):
    plant = load(url)
    joints = revolute_joints(plant)
    assert plant.num_positions() == 6
    assert [joint.name() for joint in joints] == list(JOINT_NAMES)
    for joint in joints:
        assert isinstance(joint, RevoluteJoint)
        lower, upper = joint.position_lower_limits()[0], joint.position_upper_limits()[0]
        assert np.isfinite(lower) and np.isfinite(upper) and lower <= 0 <= upper and lower < upper, joint.name()
        assert 0 < joint.velocity_upper_limits()[0] < np.inf, joint.name()


def test_demonstrator_limits_are_the_gesture_limits():
    joints = revolute_joints(load(DEMONSTRATOR_URL))
    np.testing.assert_array_equal([j.position_lower_limits()[0] for j in joints], gestures.LOWER)
    np.testing.assert_array_equal([j.position_upper_limits()[0] for j in joints], gestures.UPPER)


def sdf_translation(root, tag, name):
    element = root.find(f"model/{tag}[@name='{name}']/pose")
    return np.array([float(v) for v in element.text.split()[:3]])


def test_imitator_forward_kinematics_agree_with_the_link_lengths_in_the_file():
    root = ET.parse(model_path("imitator_arm.sdf")).getroot()
    upper_arm = -sdf_translation(root, "joint", "elbow_flexion")[2]
    forearm = -sdf_translation(root, "joint", "wrist_pronation")[2]
    tool = -sdf_translation(root, "frame", "end_effector")[2]
    assert upper_arm > 0.2 and forearm > 0.2 and tool > 0.05
    plant = load(IMITATOR_URL)
    context = plant.CreateDefaultContext()
    ee = plant.GetFrameByName("end_effector")

    def tip(q):
        plant.SetPositions(context, q)
        return ee.CalcPoseInWorld(context).translation()

    # Home: the arm hangs straight down from the shoulder.
    np.testing.assert_allclose(tip(np.zeros(6)), [0, 0, -(upper_arm + forearm + tool)], atol=1e-12)
    # Elbow at 90 degrees: the forearm points forward (-y, towards the camera).
    np.testing.assert_allclose(tip([0, 0, 0, np.pi / 2, 0, 0]), [0, -(forearm + tool), -upper_arm], atol=1e-12)
    # Shoulder flexion 90 degrees: the whole arm points forward.
    np.testing.assert_allclose(tip([np.pi / 2, 0, 0, 0, 0, 0]), [0, -(upper_arm + forearm + tool), 0], atol=1e-12)
    # Abduction 90 degrees: the arm points sideways, away from the body (-x for a right arm).
    np.testing.assert_allclose(tip([0, np.pi / 2, 0, 0, 0, 0]), [-(upper_arm + forearm + tool), 0, 0], atol=1e-12)


def test_imitator_has_mass_collision_and_visual_geometry():
    plant = load(IMITATOR_URL)
    context = plant.CreateDefaultContext()
    moving = [plant.get_body(index) for index in plant.GetBodyIndices(plant.GetModelInstanceByName("imitator_arm"))]
    for body in moving:
        assert body.get_mass(context) > 0, body.name()
    assert len(plant.GetCollisionGeometriesForBody(plant.GetBodyByName("upper_arm"))) > 0
    assert len(plant.GetCollisionGeometriesForBody(plant.GetBodyByName("forearm"))) > 0
    assert len(plant.GetVisualGeometriesForBody(plant.GetBodyByName("tool"))) > 0


def test_robot_and_human_differ_in_body():
    human = ET.parse(model_path("demonstrator.sdf")).getroot()
    robot = ET.parse(model_path("imitator_arm.sdf")).getroot()
    human_upper = -sdf_translation(human, "joint", "elbow_flexion")[2]
    robot_upper = -sdf_translation(robot, "joint", "elbow_flexion")[2]
    assert abs(human_upper - robot_upper) > 0.02  # the correspondence problem, seed 000 section 2.1


def test_models_are_package_data():
    root = importlib.resources.files("gest_drake.models")
    for name in ("package.xml", "imitator_arm.sdf", "demonstrator.sdf", "meshes/sphere.obj", "meshes/cylinder.obj"):
        assert (root / name).is_file(), name
    assert (models_dir() / "package.xml").is_file()
