"""Imitating one video (or one simulated take): observe, recognise, generate the arm's motion, record.

Two modes (issue 4):

- ``visuomotor`` (seed 000, section 2.2.3): the arm takes the GRNN's joint angles frame by frame, in
  the same diagram as perception (one pass).
- ``trajectory`` (seed 001, section 2.3): a first pass observes the whole take and classifies it; the
  observed hand path is retargeted onto the robot's workspace; SSGA-2 plans the trajectory from seeds
  (the knowledge database's best trajectory of the SOM node, the Drake IK solution of the retargeted
  path and the GRNN's output); the knowledge database keeps the better trajectory; a second pass plays
  the plan on the arm (perception and the classifier run beside it again, as in one diagram).

In trajectory mode SSGA-2 also matches the hand's apparent size (ours, beside seed 001's Eq. 4; see
gest_drake.core.ssga): a point target leaves the orientation of the robot's hand to its redundant joints,
but the observer sees the skin-coloured mitt's projected area, which for a flat ellipsoid changes by up
to a factor 4 as it turns. The retargeted path carries the observed hand's log size relative to its
median (gest_drake.core.retarget: the depth takes only part of it), and the planner asks the mitt's
modelled apparent size (:func:`mitt_view`: its ellipsoid projected by the demonstrator's camera) to
change the same way, about the level of the Drake IK seed.

``end_effector_px`` is the end effector as the demonstrator's camera sees it (the robot stands where
the person's right shoulder was): by default the dataset's nominal camera at the video's size, or the
take's own camera when a TakeSpec is given. The hand path is retargeted along the rays of that same
camera (gest_drake.core.retarget), so the robot's hand is planned to be seen where the person's was.
"""

from __future__ import annotations

import dataclasses
import functools
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from gest_drake.core.mhi import PAPER_DURATION
from gest_drake.core.gestures import GESTURES
from gest_drake.core.presets import TRAJECTORY, VISUOMOTOR, Mode, mode_of
from gest_drake.errors import InvalidArgument
# draw_paths and write_html are part of this module's interface (the recording); they live in playback
from gest_drake.playback import PlaybackPage, draw_paths, frame_views, loop_recording, set_view, write_html  # noqa: F401
from gest_drake.scoring import imitation_indicator, observe_imitation, project_to_camera  # noqa: F401

MIN_FRAMES = PAPER_DURATION  # a take shorter than the MHI's memory carries no usable history


@dataclass
class ImitationResult:
    """What one imitation produced (all arrays per video frame, T frames)."""

    gesture: int | None                # a gesture id (gest_drake.core.gestures), or None when unidentified
    gesture_name: str
    som_node: int
    som_distance: float
    frames: int
    mode: str
    joint_trajectory: np.ndarray       # T x 6, radians
    end_effector_world: np.ndarray     # T x 3, metres
    end_effector_px: np.ndarray        # T x 2, image frame of the demonstrator's camera
    hand_targets_world: np.ndarray     # T x 3, the retargeted observed hand path
    observation: dict                  # the perception outputs (gest_drake.diagrams.run_perception)
    grnn_joint_angles: np.ndarray      # T x 6
    ssga: object | None = None         # gest_drake.core.ssga.SSGA2Result in trajectory mode
    seeded_from_knowledge: bool = False
    html: str | None = None
    timings_s: dict = field(default_factory=dict)
    page: PlaybackPage | None = None    # the recorded page's title, legend and side view (with Meshcat)
    indicator: float | None = None      # Table 1's indicator of the recognised gesture (None: unidentified)
    observer_gesture: int | None = None  # the automated observer's verdict (0: unidentified; None: not run)
    recognised_gesture: int = 0         # the classifier's verdict (0: unidentified), whatever was imitated
    gesture_given: bool = False          # True: the user gave the gesture (imitate(gesture=...))
    gesture_path: GesturePath | None = None  # what the planned imitation followed when it followed the gesture

    def to_json(self) -> dict:
        """The ``gest-drake imitate --json`` object."""
        out = dict(gesture=self.gesture, gesture_name=self.gesture_name, som_node=self.som_node,
                   som_distance=self.som_distance, frames=self.frames, mode=self.mode,
                   joint_trajectory=self.joint_trajectory.tolist(), end_effector_px=self.end_effector_px.tolist(),
                   hand_found_fraction=float(np.mean(self.observation["found"])), html=self.html,
                   face_found_fraction=(None if "body" not in self.observation else
                                        float(np.mean(np.asarray(self.observation["body"])[:, 0] > 0.5))),
                   timings_s=self.timings_s, recognised_gesture=self.recognised_gesture or None,
                   recognised_gesture_name=GESTURES.name(self.recognised_gesture),
                   gesture_given=bool(self.gesture_given),
                   followed="gesture" if self.gesture_path is not None else "path",
                   gesture_path=None if self.gesture_path is None else self.gesture_path.to_json())
        out["indicator"] = None if self.indicator is None else dict(gesture_name=self.gesture_name,
                                                                     value=self.indicator)
        out["observer"] = None if self.observer_gesture is None else dict(
            gesture=self.observer_gesture or None, gesture_name=GESTURES.name(self.observer_gesture),
            agrees=bool(self.gesture) and self.observer_gesture == self.gesture)
        if self.ssga is not None:
            out["ssga2"] = dict(best_cost=self.ssga.best_cost, f_p=self.ssga.f_p, f_d=self.ssga.f_d,
                                evaluations=int(self.ssga.n_evaluations), seeded_from_knowledge=self.seeded_from_knowledge)
        return out


def nominal_take_spec(width: int, height: int, fps: float | None = None):
    """The default TakeSpec (nominal person, camera and room) at another image size and frame rate: the
    camera assumed for videos that come without one."""
    from gest_drake.demonstrator.take import TakeSpec

    spec = dataclasses.replace(TakeSpec(take_id="nominal", gesture=1, split="validation", seed=0),
                               width=int(width), height=int(height))
    return spec if fps is None else dataclasses.replace(spec, fps=float(fps))


def demonstrator_camera(width: int, height: int, spec=None):
    """(X_WC RigidTransform, K 3x3) of the demonstrator's camera: ``spec``'s, or the nominal one."""
    from gest_drake.core.camera import intrinsics
    from gest_drake.demonstrator.scene import camera_pose

    if spec is None:
        spec = nominal_take_spec(width, height)
    return camera_pose(spec), intrinsics(spec.width, spec.height, np.deg2rad(spec.fov_y_deg))


def source_camera(source):
    """(X_WC, K) of the camera that filmed a frame source (gest_drake.sources): its own pose and
    intrinsics where it knows them, else the nominal demonstrator camera at its size."""
    width, height = source.size
    X_WC, K = demonstrator_camera(width, height)
    pose, intrinsics = source.camera_pose, source.intrinsics
    return (X_WC if pose is None else pose), (K if intrinsics is None else np.asarray(intrinsics, float))


def retarget_observation(observation: dict, X_WB: np.ndarray, camera):
    """The observed hand path of an observation (gest_drake.diagrams.run_perception) as end-effector
    targets for the arm based at X_WB, on the rays of ``camera`` = (X_WC RigidTransform, K), the camera
    that filmed it (:func:`demonstrator_camera`; gest_drake.core.retarget, default RetargetConfig)."""
    from gest_drake.core.retarget import retarget_hand_path

    X_WC, K = camera
    found = np.asarray(observation["found"], bool)
    return retarget_hand_path(observation["centroid"], np.where(found, observation["area"], 1.0), found,
                              observation["image_size"], K, X_WC.GetAsMatrix4(), X_WB)


# Per gesture: the signals its rhythm is measured on (0: x, 1: y, 2: the log size), the harmonics of the
# periodic fit and, for strokes, (u, v): v is a parabola of u on every stroke (Table 1: greeting y = f(x),
# fanning x = f(y)), so v is fitted as one parabola of u and the strokes follow it. A circle is an ellipse,
# the fundamental alone; closer/away is the hand's size over time. A gesture registered without an entry:
# every signal, 2 harmonics, no stroke.
GESTURE_RHYTHM = {1: ((0,), 2, (0, 1)), 2: ((1,), 2, (1, 0)), 3: ((0, 1), 1, None), 4: ((2,), 2, None)}


@dataclass(frozen=True)
class GesturePath:
    """The hand path a known gesture's imitation follows (:func:`gesture_path`), and what was measured.

    Attributes:
        observation: the observation with ``found``, ``centroid`` and ``area`` replaced by the path the arm
            is to follow (every frame found), for :func:`retarget_observation`.
        frequency_hz, cycles: the person's rhythm (the fit's fundamental) and the cycles in the take.
        amplitude_body: the path's extent (x, y) in body units (the person's hand widths).
        body_unit_px: the person's body unit, px (the median width, sqrt(area), of the tracked hand).
        robot_unit_px: the robot's body unit seen by the camera (its mitt's median width, px).
        inliers: the share of the frames the fit kept (found and not outliers).
        explained: the share of the kept frames' variance the periodic fit explains.
        arm_frequency_hz: the tempo the arm performs it at (``tempo_range_hz`` of :func:`gesture_path`).
    """

    observation: dict
    frequency_hz: float
    cycles: float
    amplitude_body: tuple
    body_unit_px: float
    robot_unit_px: float
    inliers: float
    explained: float
    arm_frequency_hz: float

    def to_json(self) -> dict:
        return dict(frequency_hz=self.frequency_hz, arm_frequency_hz=self.arm_frequency_hz, cycles=self.cycles,
                    amplitude_body=[float(v) for v in self.amplitude_body], body_unit_px=self.body_unit_px,
                    robot_unit_px=self.robot_unit_px, inliers=self.inliers, explained=self.explained)


# The tempo range the arm performs a gesture in: the demonstrator's (gest_drake.demonstrator.gestures
# sample_motion draws 0.6-1.2 Hz), the rhythms the classifier has learnt. Measured with the synthetic-only
# model of README's small dataset, the automated observer takes the nominal fanning for unidentified below
# 0.45 Hz and the nominal rotating below 0.6 Hz; the real clips' people fan at 0.2-0.25 Hz.
LEARNT_TEMPO_HZ = (0.6, 1.2)


def gesture_path(observation: dict, gesture: int, chain, camera,
                 tempo_range_hz: tuple | None = LEARNT_TEMPO_HZ, learnt_amplitude: bool = True) -> GesturePath:
    """The person's performance of a known ``gesture`` carried over to the arm's own place and size.

    The observed hand path (a real one is noisy: the tracker loses the hand, jumps to the face or the
    other hand for a few frames) is measured in body units, the person's hand widths (the median sqrt of
    the tracked hand's area), and fitted by one periodic motion (gest_drake.core.retarget.fit_periodic on
    x, y and the log size; the rhythm measured on the signals and harmonics of :data:`GESTURE_RHYTHM`), which
    drops the outlying frames and fills the gaps. The fitted motion keeps the person's rhythm (frequency,
    phase, cycles), amplitude in body units, shape and sense of rotation as the camera saw them; it is
    performed where the arm performs the gesture: centred on the image position of the demonstrator's
    nominal performance of the gesture (gest_drake.demonstrator.gestures, played on the arm, seen by
    ``camera``) and scaled by the robot's body unit (its mitt's apparent width there) over the person's.
    So the person's distance to the camera, the side of the body they gesture on and the framing do not
    change the arm's motion; a person twice as far away gives the same imitation. The arm keeps the
    person's tempo within ``tempo_range_hz`` (default :data:`LEARNT_TEMPO_HZ`, the tempos its classifier
    and the automated observer know the gesture at) and takes the nearest end of it otherwise; None keeps
    the person's tempo whatever it is. Likewise the extent of the motion (the diagonal of its bounding box
    in body units) stays within the range the demonstrator performs the gesture at (its nominal
    performance's extent times the Motion's amplitude_range, 0.75-1.25 for the periodic gestures) with
    ``learnt_amplitude``; a person's vertical arm wave spans 4 hand widths where the demonstrator's fanning
    spans 1.5-2.5.

    Args:
        observation: an observation (gest_drake.diagrams.run_perception) with the hand found on enough
            frames.
        gesture: the gesture (recognised, or given by the user).
        chain: the arm's kinematic chain (gest_drake.robot.kinematics.load_arm_chain).
        camera: (X_WC RigidTransform, K) of the camera the arm is seen by.

    Raises:
        InvalidArgument: the hand was found on too few frames for the fit.
    """
    from gest_drake.core.camera import project  # noqa: F401  (the camera model of project_to_camera)
    from gest_drake.core.kinematics import forward_kinematics
    from gest_drake.core.retarget import fit_periodic
    from gest_drake.demonstrator.gestures import joint_trajectory, motion_of
    from gest_drake.demonstrator.motion import MotionParams

    GESTURES.check(gesture)
    found = np.asarray(observation["found"], bool)
    if not found.any():
        raise InvalidArgument("video", "shows no hand on any frame: nothing to imitate")
    area = np.asarray(observation["area"], float)
    unit = float(np.sqrt(np.median(area[found])))
    centroid = np.asarray(observation["centroid"], float)
    values = np.column_stack([centroid / unit, 0.5 * np.log(np.where(found, area, 1.0) / unit ** 2)])
    columns, harmonics, stroke = GESTURE_RHYTHM.get(int(gesture), ((0, 1, 2), 2, None))
    fps = float(observation["fps"])
    fit = fit_periodic(values, found, fps, harmonics=harmonics, rhythm_columns=columns)
    # The arm's own place and size for the gesture: one cycle of the demonstrator's nominal performance.
    X_WC, K = camera
    width, height = (int(v) for v in observation["image_size"])
    times = np.linspace(0.0, 1.0, 48, endpoint=False)
    q_nominal = np.clip(joint_trajectory(int(gesture), MotionParams(1.0, 1.0, 1.0, 0.0), times),
                        chain.position_lower, chain.position_upper)
    nominal = project_to_camera(forward_kinematics(chain, q_nominal), X_WC, K, width, height)
    place = nominal.mean(axis=0)
    robot_unit = float(np.exp(np.median(mitt_view(chain, X_WC, K)(q_nominal)[:, 3])))
    tempo = fit.frequency_hz if tempo_range_hz is None else float(np.clip(fit.frequency_hz, *tempo_range_hz))
    performed = fit.at(np.arange(len(found)) / fps, tempo)
    if stroke is not None:  # every stroke on the person's parabola v = f(u), fitted on the kept frames
        u, v = stroke
        parabola = np.polynomial.Polynomial.fit(values[fit.inliers, u], values[fit.inliers, v], 2)
        performed[:, v] = parabola(performed[:, u])
    motion = performed[:, :2] - performed[:, :2].mean(axis=0)
    if learnt_amplitude:
        extent = float(np.hypot(*np.ptp(motion, axis=0)))
        learnt = float(np.hypot(*np.ptp(nominal, axis=0))) / robot_unit * np.asarray(motion_of(int(gesture)).amplitude_range)
        if extent > 0:
            motion = motion * (float(np.clip(extent, *learnt)) / extent)
    path = place + robot_unit * motion
    size = (robot_unit * np.exp(performed[:, 2] - np.median(performed[:, 2]))) ** 2
    followed = dict(observation, found=np.ones(len(found), bool), centroid=path, area=size)
    return GesturePath(followed, fit.frequency_hz, fit.cycles, tuple(np.ptp(fit.fitted[:, :2], axis=0)), unit,
                       robot_unit, float(fit.inliers.mean()), fit.explained, tempo)


def mitt_view(chain, X_WC, K: np.ndarray, semi_axes: np.ndarray | None = None):
    """The robot's hand as a camera sees it, for SSGA-2's size-matching cost.

    Returns a function mapping (N, 6) configurations to (N, 4): the end effector's world position
    (metres) and the log of the mitt's apparent size, log sqrt(area / px^2). The mitt is an ellipsoid
    centred on the end effector with semi-axes ``semi_axes`` (tool frame x, y, z; default
    gest_drake.demonstrator.robot_scene.mitt_semi_axes()); its silhouette seen along the unit direction n
    (in the mitt's axes) has area pi sqrt((b c n_1)^2 + (a c n_2)^2 + (a b n_3)^2), scaled to pixels by
    f_x f_y / depth^2 (a small object; occlusion by the arm is not modelled).
    """
    from gest_drake.core.kinematics import directions_in_tool, forward_kinematics

    if semi_axes is None:
        from gest_drake.demonstrator.robot_scene import mitt_semi_axes

        semi_axes = mitt_semi_axes()
    a, b, c = (float(v) for v in semi_axes)
    face_areas = np.array([b * c, a * c, a * b])  # the silhouette's area factors along each axis
    X_CW = X_WC.inverse()
    R_CW, p_CW = X_CW.rotation().matrix(), X_CW.translation()
    pixel_area = float(K[0, 0] * K[1, 1])

    def view(q: np.ndarray) -> np.ndarray:
        position = forward_kinematics(chain, q)
        in_camera = position @ R_CW.T + p_CW
        depth = np.maximum(in_camera[:, 2], 1e-3)
        ray_world = (in_camera / np.linalg.norm(in_camera, axis=1, keepdims=True)) @ R_CW  # camera -> mitt
        n = directions_in_tool(chain, q, ray_world)  # the ray in the mitt's axes
        silhouette = np.pi * np.sqrt(np.einsum("ni,i->n", n * n, face_areas ** 2))
        return np.column_stack([position, 0.5 * np.log(silhouette * pixel_area / depth ** 2)])

    return view


def _resample(trajectory: np.ndarray, frames: int) -> np.ndarray:
    """A stored trajectory of another length, stretched in time to ``frames`` configurations."""
    trajectory = np.asarray(trajectory, dtype=float)
    if len(trajectory) == frames:
        return trajectory
    old = np.linspace(0.0, 1.0, len(trajectory))
    new = np.linspace(0.0, 1.0, frames)
    return np.stack([np.interp(new, old, trajectory[:, j]) for j in range(trajectory.shape[1])], axis=1)


FOLLOW_CHOICES = ("auto", "gesture", "path")


def gesture_node(model, observation: dict, gesture: int, verdict_node: int) -> int:
    """The SOM node (the knowledge database's key) of ``gesture`` for an observation: the classifier's own
    node when it is labelled ``gesture``, else the nearest node labelled ``gesture`` (a gesture the user
    gave), else the classifier's node."""
    som = model.recogniser.som
    labels = np.asarray(som.node_labels_)
    if labels[verdict_node] == gesture or not np.any(labels == gesture):
        return int(verdict_node)
    distances = som._node_distances(model.take_features(observation)[None, :])[0]  # noqa: SLF001 (one row)
    return int(np.flatnonzero(labels == gesture)[np.argmin(distances[labels == gesture])])


def follows_gesture(follow: str, gesture: int, camera_known: bool) -> bool:
    """Whether the planned imitation follows the gesture's path (:func:`gesture_path`) rather than the
    observed hand path along the camera's rays: ``follow`` "gesture" or "path", or "auto": the gesture's
    path when a gesture is known (recognised or given) and the camera that filmed the video is not (a
    video file: the person's size and distance are unknown, so the motion is carried over in body units);
    a frame source with its own camera (the simulated demonstrator) is followed along its exact rays."""
    if follow not in FOLLOW_CHOICES:
        raise InvalidArgument("follow", f"must be one of {', '.join(FOLLOW_CHOICES)}, not {follow!r}")
    if not gesture or follow == "path":
        return False
    return follow == "gesture" or not camera_known


def imitate(video, model, mode: Mode | str = TRAJECTORY, html: os.PathLike | str | None = None, meshcat=None,
            knowledge=None, seed: int = 0, progress: bool = False, ssga_config=None,
            perception=None, observer: bool = False, gesture: int | None = None,
            follow: str = "auto") -> ImitationResult:
    """Imitates one video with a trained model.

    Args:
        video: a video file, or any frame source with a frame count (gest_drake.sources: a VideoFile,
            FrameArray, or DemonstratorCamera(spec): the simulated demonstrator as the camera, whose pose
            and intrinsics then place the retargeted path).
        model: a gest_drake.model.GestureModel.
        mode: a gest_drake.core.presets.Mode or its name: TRAJECTORY (the default: the automated observer
            recognises 91-100% of its imitations in the README's evaluation, against 4-87% for VISUOMOTOR) or
            VISUOMOTOR (module doc).
        html: write the Meshcat recording as one self-contained HTML file here (atomically).
        meshcat: a pydrake Meshcat to draw in (live); one is made (localhost) when ``html`` is given.
        knowledge: a gest_drake.knowledge.KnowledgeBase (trajectory mode: seeds SSGA-2, keeps the best).
        seed: seed of the tracker and of SSGA-2.
        progress: progress bars on stderr.
        ssga_config: gest_drake.core.ssga.SSGA2Config (default: the paper's settings).
        perception: gest_drake.core.perception.PerceptionConfig (default: the model's,
            PerceptionConfig.of_model); its tracker seed is replaced by ``seed``.
        observer: also run the automated observer (gest_drake.scoring.observe_imitation): the imitation
            rendered by the source's camera (the simulated demonstrator's, or the nominal demonstrator
            camera and room at the video's size and rate), observed with ``perception`` and classified by
            ``model``.
        gesture: the gesture to imitate (1-4), given by the user, in place of the one the classifier
            recognises (which the result still reports as ``recognised_gesture``); None: the recognised one.
        follow: trajectory mode: "auto", "gesture" or "path" (:func:`follows_gesture`): the arm follows the
            known gesture performed with the person's rhythm and amplitude in body units
            (:func:`gesture_path`), or the observed hand path along the camera's rays.

    Returns:
        An :class:`ImitationResult`.
    """
    import time

    from gest_drake.diagrams import build_imitation_diagram, observation_from_records

    mode = mode_of(mode)
    given = gesture is not None
    if given:
        if isinstance(gesture, bool) or not isinstance(gesture, (int, np.integer)) or gesture not in GESTURES:
            raise InvalidArgument("gesture", f"must be one of {', '.join(f'{g.id} ({g.name})' for g in GESTURES)}, "
                                             f"not {gesture!r}")
        gesture = int(gesture)
    follows_gesture(follow, 0, False)  # checks the choice before any work
    from gest_drake.core.perception import PerceptionConfig
    from gest_drake.sources import as_frame_source

    source = as_frame_source(video)
    if source.num_frames is None:
        raise InvalidArgument("video", f"{source.name} has no end (a live camera): use gest_drake.live.imitate_live")
    perception = (perception or PerceptionConfig.of_model(model)).with_seed(seed)
    if html is not None:
        from gest_drake.store import check_output_file

        html = Path(html)
        check_output_file(html, "html", (".html", ".htm"))
        if meshcat is None:
            meshcat = new_meshcat()
    timings = {}
    started = time.perf_counter()
    first = build_imitation_diagram(source, model, None if mode.plans_trajectory else meshcat, VISUOMOTOR,
                                    perception=perception)
    if first.num_frames < MIN_FRAMES:
        raise InvalidArgument("video", f"has {first.num_frames} frame(s); at least {MIN_FRAMES} (the motion "
                                       "history's memory) are needed")
    records, verdict = _observe_and_classify(first, meshcat is not None and not mode.plans_trajectory, progress)
    timings["observe"] = time.perf_counter() - started
    observation = observation_from_records(records, first.fps, first.image_size)
    from gest_drake.observe import check_hand_found

    check_hand_found(observation, video if isinstance(video, (str, os.PathLike)) else source.name)
    width, height = first.image_size
    X_WC, K = source_camera(source)
    from gest_drake.robot.kinematics import default_robot_base, load_arm_chain

    X_WB = default_robot_base()
    retargeted = retarget_observation(observation, X_WB, (X_WC, K))
    chain = load_arm_chain(X_WB)
    recognised, node, distance = int(verdict[0]), int(verdict[1]), float(verdict[2])
    if gesture is None:
        gesture = recognised
    elif gesture != recognised:
        node = gesture_node(model, observation, gesture, node)
    ssga_result, seeded, followed = None, False, None
    if not mode.plans_trajectory:
        q = records["grnn_joint_angles"]
    else:
        started = time.perf_counter()
        targets = retargeted.targets_with_size
        if follows_gesture(follow, gesture, source.camera_pose is not None):
            followed = gesture_path(observation, gesture, chain, (X_WC, K))
            targets = retarget_observation(followed.observation, X_WB, (X_WC, K)).targets_with_size
        ssga_result, seeded, _ = plan_trajectory(targets, records["grnn_joint_angles"], chain,
                                                 node, gesture, knowledge, seed, ssga_config, progress=progress,
                                                 camera=(X_WC, K))
        q = ssga_result.best
        timings["plan"] = time.perf_counter() - started
        started = time.perf_counter()
        second = build_imitation_diagram(source, model, meshcat, TRAJECTORY, trajectory=q,
                                         perception=perception)
        _observe_and_classify(second, meshcat is not None, progress)
        timings["playback"] = time.perf_counter() - started
    from gest_drake.core.kinematics import forward_kinematics

    end_effector = forward_kinematics(chain, q)
    # The imitation's own scores: Table 1's indicator of the recognised gesture on the end effector as
    # the demonstrator's camera sees it, and (optionally) the automated observer's verdict
    indicator = imitation_indicator(gesture, chain, q, (X_WC, K), width, height, first.fps) if gesture else None
    observer_gesture = None
    if observer:
        started = time.perf_counter()
        shown_to = getattr(source, "spec", None) or nominal_take_spec(width, height, first.fps)
        observer_gesture = observe_imitation(shown_to, q, [model], perception)[0]
        timings["observer"] = time.perf_counter() - started
    written, page = None, None
    if meshcat is not None:
        from gest_drake.core.kinematics import forward_kinematics_frames

        page = _record_scene(meshcat, X_WC, forward_kinematics_frames(chain, q), retargeted.targets_world, end_effector,
                             GESTURES.name(gesture), mode.name, _video_name(video, source),
                             score_lines(GESTURES.name(gesture), indicator, observer_gesture))
        if html is not None:
            write_html(meshcat, html, page)
            written = str(html)
    return ImitationResult(
        gesture=gesture or None, gesture_name=GESTURES.name(gesture), som_node=node,
        som_distance=distance, frames=first.num_frames, mode=mode.name, joint_trajectory=q,
        end_effector_world=end_effector, end_effector_px=project_to_camera(end_effector, X_WC, K, width, height),
        hand_targets_world=retargeted.targets_world, observation=observation,
        grnn_joint_angles=records["grnn_joint_angles"], ssga=ssga_result, seeded_from_knowledge=seeded,
        html=written, timings_s=timings, page=page, indicator=indicator, observer_gesture=observer_gesture,
        recognised_gesture=recognised, gesture_given=given, gesture_path=followed)


def _observe_and_classify(built, record: bool, progress: bool):
    """Plays the diagram over the take; returns the recorded ports and the classifier's final verdict."""
    from gest_drake.diagrams import perception_readers, record_frames

    diagram = built.diagram
    readers = perception_readers(diagram)
    grnn, gesture = diagram.GetOutputPort("grnn_joint_angles"), diagram.GetOutputPort("gesture")
    readers["grnn_joint_angles"] = lambda context: grnn.Eval(context)
    visualizer = built.arm.visualizer
    if record and visualizer is not None:
        visualizer.StartRecording(False)
    # The classifier's verdict is on the take so far: read once, after the last frame.
    records = record_frames(diagram, built.fps, built.num_frames, readers, progress, desc="imitating",
                            final={"gesture": lambda context: gesture.Eval(context)})
    if record and visualizer is not None:
        visualizer.StopRecording()
        loop_recording(visualizer)
        visualizer.PublishRecording()
    return records, records["gesture"]


def plan_trajectory(targets: np.ndarray, grnn_q: np.ndarray, chain, node: int, gesture: int, knowledge=None,
                    seed: int = 0, config=None, ik: np.ndarray | None = None, progress: bool = False,
                    camera=None):
    """SSGA-2 for a retargeted hand path (seed 001, sec. 2.3), through the knowledge database.

    Seeds, best first: the knowledge database's best trajectory for SOM ``node`` (when the take was
    identified as a gesture; resampled to the path's length), the Drake IK solution of the path (``ik``
    when the caller has it) and the GRNN's joint angles. The result is offered to the database and the
    trial recorded, when there is one and the gesture was identified.

    Args:
        targets: (T, 3) retargeted hand path (world, metres: ``RetargetedPath.targets_world``), or (T, 4)
            with the observed hand's relative log size as the 4th column (``targets_with_size``): the
            mitt's modelled apparent size (:func:`mitt_view`) is then asked to change the same way
            (module doc), about the median level of the IK seed.
        camera: (X_WC, K) of the camera the size is modelled for; None: the nominal demonstrator camera.

    Returns:
        (SSGA2Result, seeded from the database, the IK seed T x 6).
    """
    from gest_drake.core.kinematics import forward_kinematics
    from gest_drake.core.ssga import check_targets, ssga2
    from gest_drake.robot.ik import solve_path_ik

    targets = check_targets(targets)  # before slicing: SSGA-2's own check
    positions = targets[:, :3]
    lower, upper = chain.position_lower, chain.position_upper
    seeds, seeded = [], False
    if knowledge is not None and gesture:
        stored = knowledge.best(node)
        if stored is not None:
            seeds.append(np.clip(_resample(stored.trajectory, len(targets)), lower, upper))
            seeded = True
    if ik is None:
        ik = solve_path_ik(positions).q
    seeds += [ik, np.clip(grnn_q, lower, upper)]
    if targets.shape[1] == 4:
        view = mitt_view(chain, *(camera if camera is not None else demonstrator_camera(160, 120)))
        # The change is the person's; the level (any constant, a log) is the IK seed's median.
        level = float(np.median(view(ik)[:, 3] - targets[:, 3]))
        targets = np.column_stack([positions, level + targets[:, 3]])
    else:
        view = functools.partial(forward_kinematics, chain)
    bar = None
    if progress:
        from gest_drake.progress import progress_bar

        bar = progress_bar(total=1, desc="SSGA-2", unit="eval", leave=False)

    def report(done, total, best):
        if bar is not None:  # update() redraws at most every mininterval; SSGA-2 reports every step
            bar.total = total
            bar.set_postfix(best=f"{best:.4f}", refresh=False)
            bar.update(done - bar.n)

    result = ssga2(targets, view, lower, upper, seeds=seeds, config=config, seed=seed, progress=report)
    if bar is not None:
        bar.close()
    if knowledge is not None and gesture:
        knowledge.offer(node, gesture, result.best, result.best_cost)
        knowledge.record_trial(node, gesture, result.evaluations, result.best_cost_curve, result.best_cost, seeded)
    return result, seeded, ik


def new_meshcat():
    """A Meshcat server on localhost (a free port), with the arm seen from the demonstrator's camera side."""
    from pydrake.geometry import Meshcat, MeshcatParams

    import logging

    logging.getLogger("drake").setLevel(logging.WARNING)  # not "Meshcat listening..." on every run
    params = MeshcatParams()
    params.host = "localhost"
    meshcat = Meshcat(params)
    meshcat.SetProperty("/Axes", "visible", False)  # the world triad's red and green would read as the arm
    meshcat.SetCameraPose(np.array([-0.2, -2.6, 1.5]), np.array([-0.2, 0.0, 1.2]))
    return meshcat


def _video_name(video, source) -> str:
    """How the page names what was imitated: a file's name, else the frame source's name."""
    if isinstance(video, (str, os.PathLike)):
        return Path(video).name
    return Path(str(source.name)).name or "video"


def followed_line(result: ImitationResult) -> tuple[str, ...]:
    """What the planned imitation followed, in words (``imitate``'s output)."""
    path = result.gesture_path
    if path is None:
        return ("followed the observed hand path along the camera's rays",) if result.ssga is not None else ()
    tempo = (f"{path.frequency_hz:.2f} Hz" if abs(path.arm_frequency_hz - path.frequency_hz) < 5e-3 else
             f"{path.frequency_hz:.2f} Hz -> {path.arm_frequency_hz:.2f} Hz (the learnt tempos)")
    return (f"followed the gesture: rhythm {tempo}, {path.cycles:.1f} cycles, extent "
            f"{path.amplitude_body[0]:.1f} x {path.amplitude_body[1]:.1f} hand widths, fit on "
            f"{path.inliers:.0%} of the frames",)


def score_lines(gesture_name: str, indicator: float | None, observer_gesture: int | None) -> tuple[str, ...]:
    """The imitation's scores in words (``imitate``'s output and the recorded page)."""
    shown = gesture_name
    lines = [f"Table 1 indicator ({shown}): {indicator:.1f} of 100" if indicator is not None
             else "Table 1 indicator: none (the gesture was not recognised)"]
    if observer_gesture is not None:
        seen = GESTURES.name(observer_gesture)
        lines.append(f"automated observer: sees {seen}" + (" (agrees)" if seen == shown and observer_gesture else ""))
    return tuple(lines)


def _record_scene(meshcat, X_WC, arm_points: np.ndarray, hand_targets_world: np.ndarray, end_effector_world: np.ndarray,
                  gesture_name: str, mode: str, video_name: str, scores: tuple[str, ...] = ()) -> PlaybackPage:
    """Frames Meshcat's camera where the demonstrator's camera stood, draws both paths and the camera's
    line of sight (a point from there, a line from the side); returns the page's annotations."""
    from gest_drake.playback import END_EFFECTOR_RGB, LINE_OF_SIGHT_RGB, OBSERVED_HAND_RGB

    # the framing holds the whole arm (every joint origin over the motion) and both paths
    points = np.vstack([np.reshape(arm_points, (-1, 3)), hand_targets_world, end_effector_world])
    person, side, towards = frame_views(X_WC, points)
    set_view(meshcat, person)
    eye = np.asarray(X_WC.translation(), float)
    towards_eye = (eye - person.target) / np.linalg.norm(eye - person.target)
    reach = 0.6 * float(np.linalg.norm(points - person.target, axis=1).max())
    draw_paths(meshcat, hand_targets_world, end_effector_world,
               line_of_sight=(person.target - reach * towards_eye, person.target + reach * towards_eye))
    shown = gesture_name
    towards_text = "towards the camera \u2192" if towards == "right" else "\u2190 towards the camera"
    return PlaybackPage(
        title=f"{shown}, {mode} mode: {video_name}",
        details=(*scores, "seen from the demonstrator's camera; the recording loops"),
        legend=(("end effector path (the robot's hand)", END_EFFECTOR_RGB),
                ("observed hand path (the person's, retargeted)", OBSERVED_HAND_RGB),
                ("the camera's line of sight (side view)", LINE_OF_SIGHT_RGB)),
        side_view=side, side_caption=f"side view: {towards_text}")
