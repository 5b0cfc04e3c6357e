"""The robot's imitation filmed by the demonstrator's camera: the input of the automated observer.

Seed 000 (section 3, Tables 2-3) asks people which gesture the robot performed; gest-drake's stand-in
renders the robot's imitation with the SAME camera, room, lights and sensor noise as the take it imitates,
so that the perception diagram and the gesture classifier trained on human takes can "watch" it.

Diagram (``build_robot_camera_diagram``)::

    trajectory_player (zero-order hold, configuration k from t_k = k / fps)
      -> joints_to_poses (MultibodyPositionToGeometryPose) -> scene_graph
      -> camera (RgbdSensor, VTK "main" renderer) -> sensor_noise -> color_image
      -> hand_camera (RgbdSensor, VTK "hand_only" renderer: the mitt alone)

The perception finds the hand by skin colour (gest_drake.core.hand), so for this rendering only the
imitator wears a skin-coloured "mitt" on its ``tool`` link: the demonstrator's own hand ellipsoid (shape,
size and orientation read from models/demonstrator.sdf through
:func:`gest_drake.demonstrator.body.demonstrator_sdf`), in the take's hand colour (skin, glove or a test's
flat colour), centred on the imitator's ``end_effector`` frame. The mitt is named ``hand``, so it gets
:data:`gest_drake.demonstrator.scene.HAND_LABEL` in the label image. There is no person in the scene; the
room (wall in the take's background colour, its clutter) is the take's.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass

import numpy as np
from pydrake.geometry import SceneGraph
from pydrake.math import RigidTransform
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.rendering import MultibodyPositionToGeometryPose
from pydrake.systems.sensors import RgbdSensor

from gest_drake.core.camera import intrinsics, project
from gest_drake.demonstrator.body import DRAKE_NS, MAIN_RENDERER, demonstrator_sdf
from gest_drake.demonstrator.scene import (RenderedTake, add_take_cameras, add_take_renderers,
                                           camera_pose, render_frames, take_room_sdf)
from gest_drake.demonstrator.take import TakeSpec
from gest_drake.errors import InvalidArgument
from gest_drake.robot.kinematics import BASE_BODY, END_EFFECTOR_FRAME, position_indices, resolve_base_pose
from gest_drake.robot.models import JOINT_NAMES, configure_parser, model_path
from gest_drake.systems.arm import add_trajectory_player

MITT_VISUAL = "hand"  # the demonstrator's hand visual's name: scene.label_of_visual maps it to HAND_LABEL
MITT_FRAME = "mitt_center"  # frame on the imitator's tool link at the mitt's centre
# The tool's palm box (0.03 x 0.08 x 0.108 m) is wider than the mitt ellipsoid at its corners and would
# show through it in orange stripes; the mitt is worn over it, so this rendering drops that one visual.
_COVERED_VISUALS = ("tool_palm_visual",)


def imitator_with_mitt_sdf(hand_rgb) -> str:
    """The imitator's SDF (models/imitator_arm.sdf) wearing the mitt, its visuals tagged for the renderers.

    The mitt is the demonstrator's hand visual at the shipped hand size (the robot has one hand, whatever
    the take's person), coloured ``hand_rgb``, its centre on the ``end_effector`` frame, with the frame
    :data:`MITT_FRAME` there. Every visual accepts the ``main`` renderer; the mitt also ``hand_only``.

    Args:
        hand_rgb: the mitt's colour, 3 numbers in [0, 1].
    """
    rgb = np.asarray(hand_rgb, dtype=np.float64)
    if rgb.shape != (3,) or not np.all(np.isfinite(rgb)) or np.any(rgb < 0.0) or np.any(rgb > 1.0):
        raise InvalidArgument("hand_rgb", f"must be 3 numbers in [0, 1], not {hand_rgb!r}")
    # The person's SDF with this colour: its hand visual is already recoloured and renderer-tagged.
    person = ET.fromstring(demonstrator_sdf(hand_rgb=tuple(rgb)))
    mitt = person.find("model/link[@name='right_hand']/visual[@name='hand']")
    if mitt is None:  # a broken model file, not user input
        raise ValueError("models/demonstrator.sdf has no visual 'hand' on link 'right_hand'")
    ET.register_namespace("drake", DRAKE_NS)
    tree = ET.parse(model_path("imitator_arm.sdf"))
    model = tree.getroot().find("model")
    tool = model.find("link[@name='tool']")
    end_effector = model.find(f"frame[@name='{END_EFFECTOR_FRAME}']")
    if tool is None or end_effector is None or end_effector.get("attached_to") != "tool":
        raise ValueError("models/imitator_arm.sdf has no link 'tool' carrying the end_effector frame")
    for link in model.findall("link"):
        for visual in link.findall("visual"):
            if visual.get("name") in _COVERED_VISUALS:
                link.remove(visual)
            else:
                ET.SubElement(visual, f"{{{DRAKE_NS}}}accepting_renderer").text = MAIN_RENDERER
    # Centred on the end effector (not at the person's wrist-to-hand offset): the wrist ball (radius
    # 0.04 m) would hide the top of a mitt that starts at the wrist, and the hand seen by perception then
    # marks the point whose image path the evaluation scores.
    mitt.find("pose").text = end_effector.findtext("pose")
    tool.append(mitt)
    centre = ET.SubElement(model, "frame", name=MITT_FRAME, attached_to="tool")
    ET.SubElement(centre, "pose").text = end_effector.findtext("pose")
    return ET.tostring(tree.getroot(), encoding="unicode")


def mitt_semi_axes() -> np.ndarray:
    """(3,) semi-axes of the mitt ellipsoid along the tool link's x, y, z (metres): the demonstrator's hand
    visual at the shipped hand size (models/demonstrator.sdf), worn without rotation (its pose in
    :func:`imitator_with_mitt_sdf` is the end effector's, which has none). The planner models the mitt's
    apparent size with it (gest_drake.imitation)."""
    person = ET.fromstring(demonstrator_sdf())
    mitt = person.find("model/link[@name='right_hand']/visual[@name='hand']")
    pose = np.array(mitt.findtext("pose").split(), dtype=float)
    scale = np.array(mitt.findtext("geometry/mesh/scale").split(), dtype=float)
    if np.any(pose[3:] != 0.0):  # a broken model file, not user input
        raise ValueError("models/demonstrator.sdf's hand visual is rotated; the mitt model assumes it is not")
    return scale  # of a unit sphere mesh (meshes/sphere_fine.obj)


@dataclass
class RobotCameraDiagram:
    """The built diagram and what a caller needs to interpret its outputs."""

    diagram: object
    plant: MultibodyPlant          # kinematic model of the imitator and the room (not simulated)
    scene_graph: SceneGraph
    camera: RgbdSensor
    hand_camera: RgbdSensor
    X_WC: RigidTransform
    K: np.ndarray                  # camera intrinsics (3 x 3)
    X_WB: np.ndarray               # the robot's base pose (4 x 4)
    trajectory: np.ndarray         # (T, 6) joint angles, radians, JOINT_NAMES order
    times: np.ndarray              # (T,) t_k = k / fps, when configuration k is shown


def check_trajectory(trajectory) -> np.ndarray:
    """The trajectory as a (T, 6) float64 array, T >= 1, finite; else InvalidArgument."""
    try:
        q = np.array(trajectory, dtype=np.float64)
    except (TypeError, ValueError):
        raise InvalidArgument("trajectory", f"must be a (T, {len(JOINT_NAMES)}) array of joint angles") from None
    if q.ndim != 2 or q.shape[1] != len(JOINT_NAMES) or q.shape[0] < 1:
        raise InvalidArgument("trajectory", f"must have shape (T, {len(JOINT_NAMES)}) with T >= 1, not {q.shape}")
    if not np.all(np.isfinite(q)):
        raise InvalidArgument("trajectory", "must be finite (it has NaN or infinite values)")
    return q


def _check_spec(spec) -> None:
    if not isinstance(spec, TakeSpec):
        raise InvalidArgument("spec", f"must be a TakeSpec, not {type(spec).__name__}")


def _robot_plant(spec: TakeSpec, X_WB: np.ndarray, scene_graph: SceneGraph | None = None):
    """The finalised kinematic plant: the imitator in its mitt welded at X_WB and, when rendered, the room."""
    plant = MultibodyPlant(0.0)
    if scene_graph is not None:
        plant.RegisterAsSourceForSceneGraph(scene_graph)
    parser = Parser(plant)
    configure_parser(parser)
    (instance,) = parser.AddModelsFromString(imitator_with_mitt_sdf(spec.hand_rgb), "sdf")
    plant.WeldFrames(plant.world_frame(), plant.GetFrameByName(BASE_BODY, instance), RigidTransform(X_WB))
    if scene_graph is not None:
        parser.AddModelsFromString(take_room_sdf(spec), "sdf")  # a realistic take's furnished room too
    plant.Finalize()
    # The trajectory feeds the plant's positions directly: they must be the arm's joints in JOINT_NAMES order.
    if plant.num_positions() != len(JOINT_NAMES) or not np.array_equal(
            position_indices(plant, instance), np.arange(len(JOINT_NAMES))):
        raise ValueError("the imitator's plant positions are not its joints in JOINT_NAMES order")
    return plant, instance


def build_robot_camera_diagram(spec: TakeSpec, trajectory, X_WB=None) -> RobotCameraDiagram:
    """Builds the diagram that films the imitator playing ``trajectory`` with the camera of ``spec``.

    Args:
        spec: the take imitated: camera, image size, fps, lights, wall colour, clutter, sensor noise and
            the hand colour (``spec.hand_rgb``) come from it; its person and gesture are not used.
        trajectory: (T, 6) joint angles, radians, JOINT_NAMES order; configuration k is shown from
            t_k = k / spec.fps (zero-order hold; the last one holds after the end). Joint limits are
            not enforced: the arm is posed, not simulated.
        X_WB: the robot's base pose (4 x 4 or RigidTransform); None: at the demonstrator's right shoulder.

    Returns:
        A :class:`RobotCameraDiagram`; exported ports: ``color_image`` (ImageRgba8U, with the take's
        sensor noise), ``label_image`` and ``hand_only_label_image`` (ImageLabel16I), ``joint_angles`` (6).
    """
    _check_spec(spec)
    q = check_trajectory(trajectory)
    X = resolve_base_pose(X_WB)
    builder = DiagramBuilder()
    scene_graph = builder.AddNamedSystem("scene_graph", SceneGraph())
    plant, _ = _robot_plant(spec, X, scene_graph)

    # Same label scheme as the demonstrator (scene.label_of_visual): the mitt is "hand", the arm "body".
    add_take_renderers(scene_graph, plant.get_source_id(), spec)
    source_id = plant.get_source_id()

    times = np.arange(len(q)) / spec.fps
    player = add_trajectory_player(builder, q, spec.fps)
    to_poses = builder.AddNamedSystem("joints_to_poses", MultibodyPositionToGeometryPose(plant))
    builder.Connect(player.get_output_port(), to_poses.get_input_port())
    builder.Connect(to_poses.get_output_port(), scene_graph.get_source_pose_port(source_id))

    X_WC, cameras = add_take_cameras(builder, scene_graph, spec)
    builder.ExportOutput(player.get_output_port(), "joint_angles")
    diagram = builder.Build()
    diagram.set_name("robot_camera")
    K = intrinsics(spec.width, spec.height, np.deg2rad(spec.fov_y_deg))
    return RobotCameraDiagram(diagram, plant, scene_graph, cameras[0], cameras[1], X_WC, K, X, q, times)


def imitation_kinematic_truth(spec: TakeSpec, trajectory, X_WB=None, built: RobotCameraDiagram | None = None) -> dict:
    """The ground truth of the robot's video that needs no rendering, from the plant's kinematics.

    Returns arrays (T = len(trajectory)): joint_angles (T x 6, rad), times (T, s), fps, hand_cam (T x 3,
    m, the mitt's centre in Drake's camera frame C), hand_px (T x 2, its projection, image frame),
    end_effector_cam / end_effector_px (the end_effector frame; the mitt is centred on it, so these equal
    hand_cam / hand_px), camera_K (3 x 3), X_WC (4 x 4), X_WB (4 x 4, robot base), image_size (W, H).
    """
    if built is None:
        _check_spec(spec)
        q, X = check_trajectory(trajectory), resolve_base_pose(X_WB)
        plant, _ = _robot_plant(spec, X)
        X_WC = camera_pose(spec)
    else:
        q, X, plant, X_WC = built.trajectory, built.X_WB, built.plant, built.X_WC
    W, H = spec.width, spec.height
    K = intrinsics(W, H, np.deg2rad(spec.fov_y_deg))
    context = plant.CreateDefaultContext()
    frames = (plant.GetFrameByName(MITT_FRAME), plant.GetFrameByName(END_EFFECTOR_FRAME))
    points_w = np.empty((len(frames), len(q), 3))
    for k, q_k in enumerate(q):  # one context update per frame (T ~ 100): cheap next to rendering
        plant.SetPositions(context, q_k)
        for i, frame in enumerate(frames):
            points_w[i, k] = frame.CalcPoseInWorld(context).translation()
    X_CW = X_WC.inverse()
    points_c = points_w @ X_CW.rotation().matrix().T + X_CW.translation()
    return dict(
        joint_angles=q, times=np.arange(len(q)) / spec.fps, fps=np.float64(spec.fps),
        hand_cam=points_c[0], hand_px=project(points_c[0], K, W, H),
        end_effector_cam=points_c[1], end_effector_px=project(points_c[1], K, W, H),
        camera_K=K, X_WC=X_WC.GetAsMatrix4(), X_WB=X.copy(), image_size=np.array([W, H]),
    )


def render_imitation(spec: TakeSpec, trajectory, X_WB=None, truth: bool = True) -> RenderedTake:
    """Renders the imitator playing ``trajectory`` (one configuration per frame) as ``spec``'s camera sees it.

    Args:
        spec: the take imitated (camera, room, lights, sensor noise, hand colour).
        trajectory: (T, 6) joint angles, radians, JOINT_NAMES order; T frames are rendered.
        X_WB: the robot's base pose; None: at the demonstrator's right shoulder.
        truth: also render the label images and compute the truth; False: the colour frames alone (the
            automated observer's input; the label renders cost half as much again as the colour ones),
            truth then empty.

    Returns:
        A RenderedTake: frames (T x H x W x 3 uint8 RGB with sensor noise) and truth: the arrays of
        :func:`imitation_kinematic_truth`, and hand_mask (T x H x W bool, the mitt's visible pixels),
        hand_area_px (T), hand_visible_fraction (T, visible / unoccluded mitt pixels), hand_fully_visible
        (T bool: not occluded and not cut by the image border).
    """
    built = build_robot_camera_diagram(spec, trajectory, X_WB)
    if not truth:
        context = built.diagram.CreateDefaultContext()
        colour = built.diagram.GetOutputPort("color_image")
        frames = np.empty((len(built.times), spec.height, spec.width, 3), np.uint8)
        for k, t in enumerate(built.times):
            context.SetTime(float(t))
            frames[k] = colour.Eval(context).data[:, :, :3]
        return RenderedTake(spec, frames, {})
    frames, hand = render_frames(built.diagram, built.times, spec.height, spec.width)
    truth = imitation_kinematic_truth(spec, None, built=built)
    truth.update(hand)
    return RenderedTake(spec, frames, truth)
