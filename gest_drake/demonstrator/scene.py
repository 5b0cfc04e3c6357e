"""The simulated demonstrator as a Drake diagram, and the rendering of a take with its ground truth.

Diagram (``build_demonstrator_diagram``)::

    gesture_source (joint angles at t) -> joints_to_poses (MultibodyPositionToGeometryPose)
      -> scene_graph -> camera (RgbdSensor, VTK "main" renderer) -> sensor_noise -> color_image
                     -> hand_camera (RgbdSensor, VTK "hand_only" renderer: the right hand alone)

The diagram is kinematic: the arm is posed, not simulated, so any consumer that samples ``color_image``
at the take's frame times (a periodic event at ``fps``, or ``render_take`` below) sees the take's frames.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np
from pydrake.geometry import (ClippingRange, ColorRenderCamera, DepthRange, DepthRenderCamera,
                              MakeRenderEngineVtk, PerceptionProperties, RenderCameraCore,
                              RenderEngineVtkParams, RenderLabel, Rgba, Role, SceneGraph, LightParameter)
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.rendering import MultibodyPositionToGeometryPose
from pydrake.systems.sensors import CameraInfo, RgbdSensor

from gest_drake.core.camera import intrinsics, project
from gest_drake.robot.models import configure_parser
from gest_drake.demonstrator.body import HAND_ONLY_RENDERER, MAIN_RENDERER, clutter_sdf, demonstrator_sdf
from gest_drake.demonstrator.gestures import joint_trajectory
from gest_drake.demonstrator.take import TakeSpec
from gest_drake.systems.gesture_source import GestureJointSource
from gest_drake.systems.image_noise import ImageNoise

# Render labels of the label image (ARM_SKIN_LABEL: bare forearms of realistic short-sleeve takes).
HAND_LABEL, FACE_LABEL, OTHER_SKIN_LABEL, BODY_LABEL, ROOM_LABEL, ARM_SKIN_LABEL = 1, 2, 3, 4, 5, 6


def label_of_visual(name: str) -> int:
    role = name.split("::")[-1]
    if role == "hand":
        return HAND_LABEL
    if role == "skin_face" or role.startswith("face_"):
        return FACE_LABEL
    if role.startswith("skin_arm_"):
        return ARM_SKIN_LABEL
    if role.startswith("skin_"):
        return OTHER_SKIN_LABEL
    if role == "wall" or role.startswith("clutter_"):
        return ROOM_LABEL
    return BODY_LABEL


def camera_pose(spec: TakeSpec) -> RigidTransform:
    """X_WC: the camera (Drake camera frame: X right, Y down, Z forward) looking at ``spec.look_at``."""
    yaw, pitch = spec.camera_yaw, spec.camera_pitch
    back = np.array([np.sin(yaw) * np.cos(pitch), -np.cos(yaw) * np.cos(pitch), np.sin(pitch)])
    position = np.asarray(spec.look_at) + spec.camera_distance * back
    forward = -back
    right = np.cross(forward, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    down = np.cross(forward, right)
    return RigidTransform(RotationMatrix(np.column_stack([right, down, forward])), position)


@dataclass
class DemonstratorDiagram:
    """The built diagram and what a caller needs to interpret its outputs."""

    diagram: object
    plant: MultibodyPlant          # kinematic model of the demonstrator (not simulated)
    scene_graph: SceneGraph
    camera: RgbdSensor
    hand_camera: RgbdSensor
    X_WC: RigidTransform
    K: np.ndarray                  # camera intrinsics (3 x 3)


def renderer_params(spec: TakeSpec) -> RenderEngineVtkParams:
    params = RenderEngineVtkParams()
    params.default_clear_color = list(spec.background_rgb)
    light = Rgba(*spec.light_rgb, 1.0)
    params.lights = [
        LightParameter(type="directional", frame="world", color=light, intensity=spec.key_light_intensity,
                       direction=list(spec.key_light_direction)),
        LightParameter(type="directional", frame="camera", color=light, intensity=spec.fill_light_intensity,
                       direction=[0.0, 0.0, 1.0]),
    ]
    if spec.realism is not None:
        # Light bounced by the floor and the walls (one light, for speed): it lights the ceiling and a side wall.
        params.lights = list(params.lights) + [
            LightParameter(type="directional", frame="world", color=light,
                           intensity=1.0 * spec.key_light_intensity, direction=[-0.6, 0.25, 0.75])]
        params.cast_shadows = bool(spec.realism.shadows)
    return params


def take_room_sdf(spec: TakeSpec) -> str:
    """The room of a take: the wall and clutter of a default take, the furnished room of a realistic one."""
    if spec.realism is not None:
        from gest_drake.demonstrator.webcam import room_sdf

        return room_sdf(spec.realism)
    return clutter_sdf(spec.clutter, spec.background_rgb)


def take_body_sdf(spec: TakeSpec) -> str:
    """The person of a take (body.demonstrator_sdf; a realistic take's version of it)."""
    sdf = demonstrator_sdf(spec.arm_scale, spec.body_scale, spec.hand_scale, spec.skin_rgb, spec.shirt_rgb,
                           spec.hand_rgb)
    if spec.realism is not None:
        from gest_drake.demonstrator.webcam import realistic_body_sdf

        sdf = realistic_body_sdf(sdf, spec.realism, spec.body_scale, spec.arm_scale, spec.hand_scale, spec.skin_rgb)
    return sdf


def _demonstrator_plant(spec: TakeSpec, scene_graph: SceneGraph | None = None) -> MultibodyPlant:
    """The finalised kinematic plant of the person of ``spec`` (with the room's geometry, when it is to be
    rendered through ``scene_graph``)."""
    plant = MultibodyPlant(0.0)
    if scene_graph is not None:
        plant.RegisterAsSourceForSceneGraph(scene_graph)
    parser = Parser(plant)
    configure_parser(parser)
    parser.AddModelsFromString(take_body_sdf(spec), "sdf")
    if scene_graph is not None:
        parser.AddModelsFromString(take_room_sdf(spec), "sdf")
    plant.Finalize()
    return plant


def add_take_renderers(scene_graph: SceneGraph, source_id, spec: TakeSpec) -> None:
    """Adds the take's VTK renderers (the lit room, and the hand-only one) and gives every perception
    geometry of ``source_id`` its label (label_of_visual: hand, face, other skin, body, room)."""
    scene_graph.AddRenderer(MAIN_RENDERER, MakeRenderEngineVtk(renderer_params(spec)))
    scene_graph.AddRenderer(HAND_ONLY_RENDERER, MakeRenderEngineVtk(RenderEngineVtkParams()))
    inspector = scene_graph.model_inspector()
    for geometry_id in inspector.GetAllGeometryIds(Role.kPerception):
        properties = PerceptionProperties(inspector.GetPerceptionProperties(geometry_id))
        properties.UpdateProperty("label", "id", RenderLabel(label_of_visual(inspector.GetName(geometry_id))))
        # Perception roles cannot be replaced in place; removing and re-adding keeps the accepted renderers.
        scene_graph.RemoveRole(source_id, geometry_id, Role.kPerception)
        scene_graph.AssignRole(source_id, geometry_id, properties)


def add_take_cameras(builder: DiagramBuilder, scene_graph: SceneGraph, spec: TakeSpec):
    """Adds the take's camera (with its sensor noise, exported as ``color_image`` and ``label_image``)
    and the hand-only camera (``hand_only_label_image``). Returns (X_WC, [camera, hand_camera])."""
    X_WC = camera_pose(spec)
    info = CameraInfo(spec.width, spec.height, np.deg2rad(spec.fov_y_deg))
    cameras = []
    for name, renderer in (("camera", MAIN_RENDERER), ("hand_camera", HAND_ONLY_RENDERER)):
        core = RenderCameraCore(renderer, info, ClippingRange(0.05, 20.0), RigidTransform())
        sensor = builder.AddNamedSystem(name, RgbdSensor(
            scene_graph.world_frame_id(), X_WC, ColorRenderCamera(core, False), DepthRenderCamera(core, DepthRange(0.06, 19.0))))
        builder.Connect(scene_graph.get_query_output_port(), sensor.query_object_input_port())
        cameras.append(sensor)
    if spec.realism is None:
        noise = ImageNoise(spec.seed, spec.fps, spec.noise_sigma, spec.gain_jitter)
    else:
        from gest_drake.systems.webcam_look import WebcamLookSystem

        noise = WebcamLookSystem(spec.seed, spec.fps, spec.realism.look)
        builder.ExportOutput(cameras[0].color_image_output_port(), "clean_color_image")
    noise = builder.AddNamedSystem("sensor_noise", noise)
    builder.Connect(cameras[0].color_image_output_port(), noise.get_input_port())
    builder.ExportOutput(noise.get_output_port(), "color_image")
    builder.ExportOutput(cameras[0].label_image_output_port(), "label_image")
    builder.ExportOutput(cameras[1].label_image_output_port(), "hand_only_label_image")
    return X_WC, cameras


def build_demonstrator_diagram(spec: TakeSpec) -> DemonstratorDiagram:
    """Builds the demonstrator diagram of ``spec``; exported ports: ``color_image`` (ImageRgba8U, with
    sensor noise), ``label_image`` and ``hand_only_label_image`` (ImageLabel16I), ``joint_angles`` (6)."""
    builder = DiagramBuilder()
    scene_graph = builder.AddNamedSystem("scene_graph", SceneGraph())
    plant = _demonstrator_plant(spec, scene_graph)

    add_take_renderers(scene_graph, plant.get_source_id(), spec)
    source_id = plant.get_source_id()
    source = builder.AddNamedSystem("gesture_source", GestureJointSource(
        functools.partial(joint_trajectory, spec.gesture, spec.motion)))
    to_poses = builder.AddNamedSystem("joints_to_poses", MultibodyPositionToGeometryPose(plant))
    builder.Connect(source.get_output_port(), to_poses.get_input_port())
    builder.Connect(to_poses.get_output_port(), scene_graph.get_source_pose_port(source_id))

    X_WC, cameras = add_take_cameras(builder, scene_graph, spec)
    builder.ExportOutput(source.get_output_port(), "joint_angles")
    diagram = builder.Build()
    diagram.set_name("demonstrator")
    K = intrinsics(spec.width, spec.height, np.deg2rad(spec.fov_y_deg))
    return DemonstratorDiagram(diagram, plant, scene_graph, cameras[0], cameras[1], X_WC, K)


@dataclass
class RenderedTake:
    """A rendered take: ``frames`` (T x H x W x 3 uint8 RGB, with sensor noise) and ``truth`` (str -> array)."""

    spec: TakeSpec
    frames: np.ndarray
    truth: dict


def touches_border(mask: np.ndarray) -> bool:
    return bool(mask[0].any() or mask[-1].any() or mask[:, 0].any() or mask[:, -1].any())


def kinematic_truth(spec: TakeSpec, built: DemonstratorDiagram | None = None) -> dict:
    """The ground truth that needs no rendering: joint angles and the hand's and shoulder's positions.

    Returns arrays (T = spec.num_frames): joint_angles (T x 6, rad), times (T, s), fps, hand_cam (T x 3,
    m, centre of the hand in Drake's camera frame C), hand_px (T x 2, its projection, image frame),
    shoulder_cam / shoulder_px (the right shoulder), face_px (T x 2, centre of the face), camera_K
    (3 x 3), X_WC (4 x 4, camera pose in world), image_size (W, H).
    """
    times = spec.times
    T, H, W = len(times), spec.height, spec.width
    q = joint_trajectory(spec.gesture, spec.motion, times)
    # Kinematics only: a rendering diagram's plant when the caller has one, else a bare plant.
    plant = built.plant if built is not None else _demonstrator_plant(spec)
    X_WC = built.X_WC if built is not None else camera_pose(spec)
    K = intrinsics(spec.width, spec.height, np.deg2rad(spec.fov_y_deg))
    plant_context = plant.CreateDefaultContext()
    hand_frame = plant.GetFrameByName("hand_center")
    shoulder_frame = plant.GetFrameByName("right_shoulder_link1")
    hand_w = np.empty((T, 3))
    shoulder_w = np.empty((T, 3))
    for k in range(T):
        plant.SetPositions(plant_context, q[k])
        hand_w[k] = hand_frame.CalcPoseInWorld(plant_context).translation()
        shoulder_w[k] = shoulder_frame.CalcPoseInWorld(plant_context).translation()
    X_CW = X_WC.inverse()

    def to_camera(p_w):
        return p_w @ X_CW.rotation().matrix().T + X_CW.translation()

    hand_cam, shoulder_cam = to_camera(hand_w), to_camera(shoulder_w)
    face_cam = to_camera(plant.GetFrameByName("face_center").CalcPoseInWorld(plant_context).translation()[None])
    return dict(
        joint_angles=q, times=times, fps=np.float64(spec.fps),
        hand_cam=hand_cam, hand_px=project(hand_cam, K, W, H),
        shoulder_cam=shoulder_cam, shoulder_px=project(shoulder_cam, K, W, H),
        face_px=np.repeat(project(face_cam, K, W, H), T, axis=0),
        camera_K=K, X_WC=X_WC.GetAsMatrix4(), image_size=np.array([W, H]),
    )


def render_frames(diagram, times: np.ndarray, height: int, width: int) -> tuple[np.ndarray, dict]:
    """Evaluates a take diagram's cameras (color_image, label_image, hand_only_label_image) at ``times``.

    Returns:
        (frames T x H x W x 3 uint8, hand truth): hand_mask (T x H x W bool, visible hand pixels),
        hand_area_px (T), hand_visible_fraction (T, visible / unoccluded hand pixels) and
        hand_fully_visible (T bool: not occluded and not cut by the image border).
    """
    context = diagram.CreateDefaultContext()
    color_port = diagram.GetOutputPort("color_image")
    label_port = diagram.GetOutputPort("label_image")
    hand_only_port = diagram.GetOutputPort("hand_only_label_image")
    T = len(times)
    frames = np.empty((T, height, width, 3), np.uint8)
    hand_mask = np.empty((T, height, width), bool)
    unoccluded_area = np.empty(T, np.int64)
    at_border = np.empty(T, bool)
    for k, t in enumerate(times):
        context.SetTime(float(t))
        frames[k] = color_port.Eval(context).data[:, :, :3]
        hand_mask[k] = label_port.Eval(context).data[:, :, 0] == HAND_LABEL
        alone = hand_only_port.Eval(context).data[:, :, 0] == HAND_LABEL
        unoccluded_area[k] = alone.sum()
        at_border[k] = touches_border(alone)
    area = hand_mask.sum(axis=(1, 2))
    return frames, dict(
        hand_mask=hand_mask, hand_area_px=area.astype(np.int64),
        hand_visible_fraction=np.where(unoccluded_area > 0, area / np.maximum(unoccluded_area, 1), 0.0),
        hand_fully_visible=(unoccluded_area > 0) & (area == unoccluded_area) & ~at_border)


def render_take(spec: TakeSpec) -> RenderedTake:
    """Renders every frame of ``spec`` and computes its ground truth.

    Truth arrays: those of :func:`kinematic_truth`, and hand_mask (T x H x W bool, the right hand's
    visible pixels), hand_area_px (T), hand_visible_fraction (T, visible / unoccluded hand pixels),
    hand_fully_visible (T bool: not occluded and not cut by the image border).
    """
    built = build_demonstrator_diagram(spec)
    if spec.realism is None:
        frames, hand = render_frames(built.diagram, spec.times, spec.height, spec.width)
    else:
        frames, hand = render_realistic_frames(built, spec)
    truth = kinematic_truth(spec, built)
    truth.update(hand)
    return RenderedTake(spec, frames, truth)


def blur_sample_counts(built, spec) -> np.ndarray:
    """Sub-frames to average per frame (T ints, 1 to ``realism.blur_samples``): enough that the hand's
    image moves about 2 px (2 px x width / 320 above 320 px of width) or less between two of them over
    the exposure; 1 when it moves less than that."""
    from gest_drake.core.camera import project
    from gest_drake.demonstrator.gestures import joint_trajectory

    realism = spec.realism
    half = 0.5 * realism.shutter / spec.fps
    context = built.plant.CreateDefaultContext()
    hand = built.plant.GetFrameByName("hand_center")
    X_CW = built.X_WC.inverse()
    ends = []
    for shift in (-half, half):
        q = joint_trajectory(spec.gesture, spec.motion, spec.times + shift)
        points = np.empty((len(q), 3))
        for k in range(len(q)):
            built.plant.SetPositions(context, q[k])
            points[k] = hand.CalcPoseInWorld(context).translation()
        camera = points @ X_CW.rotation().matrix().T + X_CW.translation()
        ends.append(project(camera, built.K, spec.width, spec.height))
    travel = np.linalg.norm(ends[1] - ends[0], axis=1)
    travel = np.where(np.isfinite(travel), travel, 0.0)
    # Sub-frames 2 px apart up to 320 px of width; wider frames are softer (lens blur grows with the
    # width), so their sub-frames may be as far apart in the same share of the width.
    spacing = max(2.0, 2.0 * spec.width / 320.0)
    return np.clip(1 + np.floor(travel / spacing), 1, max(1, int(realism.blur_samples))).astype(int)


def render_realistic_frames(built, spec) -> tuple[np.ndarray, dict]:
    """Evaluates a realistic take's diagram (:class:`DemonstratorDiagram`) at the take's frame times, with
    motion blur.

    Each frame averages clean renders spread evenly over the exposure (``shutter`` frame intervals,
    centred on the frame's time, so the truth at the frame's time is the blur's centre; as many as
    :func:`blur_sample_counts` says), then goes through the webcam pipeline with the frame's own
    generator. The labels are rendered at the frame's time.

    Returns:
        (frames T x H x W x 3 uint8, truth): hand_mask, hand_area_px, hand_visible_fraction and
        hand_fully_visible as :func:`render_frames` gives them, and face_area_px (T, visible face
        pixels), arm_skin_area_px (T, visible bare-arm pixels: 0 with long sleeves) and blur_samples (T).
    """
    from gest_drake.core.noise import frame_rng
    from gest_drake.core.webcam import apply_webcam

    realism = spec.realism
    diagram = built.diagram
    times = spec.times
    T, H, W = len(times), spec.height, spec.width
    context = diagram.CreateDefaultContext()
    clean_port = diagram.GetOutputPort("clean_color_image")
    label_port = diagram.GetOutputPort("label_image")
    hand_only_port = diagram.GetOutputPort("hand_only_label_image")
    counts = blur_sample_counts(built, spec)
    frames = np.empty((T, H, W, 3), np.uint8)
    hand_mask = np.empty((T, H, W), bool)
    unoccluded, at_border = np.empty(T, np.int64), np.empty(T, bool)
    face_area, arm_area = np.empty(T, np.int64), np.empty(T, np.int64)
    accumulator = np.empty((H, W, 3), np.float32)
    for k, t in enumerate(times):
        n = int(counts[k])
        if n == 1:
            context.SetTime(float(t))
            clean = clean_port.Eval(context).data[:, :, :3]
        else:
            accumulator[:] = 0.0
            for offset in np.linspace(-0.5, 0.5, n) * realism.shutter / spec.fps:
                context.SetTime(float(t + offset))
                accumulator += clean_port.Eval(context).data[:, :, :3]
            clean = accumulator * np.float32(1.0 / n)
            context.SetTime(float(t))
        labels = label_port.Eval(context).data[:, :, 0]
        hand_mask[k] = labels == HAND_LABEL
        face_area[k] = np.count_nonzero(labels == FACE_LABEL)
        arm_area[k] = np.count_nonzero(labels == ARM_SKIN_LABEL)
        alone = hand_only_port.Eval(context).data[:, :, 0] == HAND_LABEL
        unoccluded[k] = alone.sum()
        at_border[k] = touches_border(alone)
        frames[k] = apply_webcam(clean, realism.look, frame_rng(spec.seed, k))
    area = hand_mask.sum(axis=(1, 2))
    return frames, dict(
        hand_mask=hand_mask, hand_area_px=area.astype(np.int64),
        hand_visible_fraction=np.where(unoccluded > 0, area / np.maximum(unoccluded, 1), 0.0),
        hand_fully_visible=(unoccluded > 0) & (area == unoccluded) & ~at_border,
        face_area_px=face_area, arm_skin_area_px=arm_area, blur_samples=counts)
