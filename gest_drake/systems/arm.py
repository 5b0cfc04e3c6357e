"""The imitator arm in a diagram: joint positions -> MultibodyPlant geometry -> SceneGraph -> Meshcat.

The arm is driven kinematically (seed 000 and 001 both command joint angles): a 6-vector of joint
positions (radians, gest_drake.robot.models.JOINT_NAMES order) is turned into geometry poses by
``MultibodyPositionToGeometryPose``; no dynamics is simulated, so playback costs almost nothing.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.geometry import MeshcatVisualizer, MeshcatVisualizerParams, Role, SceneGraph
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.rendering import MultibodyPositionToGeometryPose

from gest_drake.robot.kinematics import add_imitator


@dataclass
class ArmSystems:
    """What :func:`add_arm` put in the builder."""

    plant: MultibodyPlant
    scene_graph: SceneGraph
    to_poses: MultibodyPositionToGeometryPose
    visualizer: MeshcatVisualizer | None


def add_arm(builder, joint_positions_port, X_WB=None, meshcat=None, fps: float = 30.0) -> ArmSystems:
    """Adds the imitator (welded at X_WB, default at the demonstrator's shoulder) driven by
    ``joint_positions_port`` (6, radians), and a MeshcatVisualizer publishing at ``fps`` when a Meshcat
    is given (illustration geometry)."""
    scene_graph = builder.AddNamedSystem("arm_scene_graph", SceneGraph())
    plant = MultibodyPlant(0.0)
    plant.set_name("imitator_plant")
    plant.RegisterAsSourceForSceneGraph(scene_graph)
    add_imitator(plant, X_WB)
    plant.Finalize()
    to_poses = builder.AddNamedSystem("arm_joints_to_poses", MultibodyPositionToGeometryPose(plant))
    builder.Connect(joint_positions_port, to_poses.get_input_port())
    builder.Connect(to_poses.get_output_port(), scene_graph.get_source_pose_port(plant.get_source_id()))
    visualizer = None
    if meshcat is not None:
        params = MeshcatVisualizerParams()
        params.publish_period = 1.0 / fps
        params.role = Role.kIllustration
        params.prefix = "imitator"
        visualizer = MeshcatVisualizer.AddToBuilder(builder, scene_graph, meshcat, params)
    return ArmSystems(plant, scene_graph, to_poses, visualizer)


def joint_limits(plant: MultibodyPlant) -> tuple[np.ndarray, np.ndarray]:
    """(lower, upper) joint position limits of the arm, radians."""
    return plant.GetPositionLowerLimits(), plant.GetPositionUpperLimits()


def add_trajectory_player(builder, trajectory: np.ndarray, fps: float, name: str = "trajectory_player"):
    """Adds a TrajectorySource playing ``trajectory`` (T x 6) one configuration per video frame:
    configuration k from t_k = k / fps (zero-order hold; the last one holds after the end)."""
    from pydrake.systems.primitives import TrajectorySource
    from pydrake.trajectories import PiecewisePolynomial

    q = np.asarray(trajectory, dtype=float)
    times = np.arange(len(q)) / fps
    # A zero-order hold needs two breaks at least: the last configuration also spans one frame period.
    hold = PiecewisePolynomial.ZeroOrderHold(np.append(times, times[-1] + 1.0 / fps), np.vstack([q, q[-1:]]).T)
    return builder.AddNamedSystem(name, TrajectorySource(hold))
