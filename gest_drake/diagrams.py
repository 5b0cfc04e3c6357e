"""The DiagramBuilder wiring of gest-drake, reading like the data flow of DESIGN.md."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

from gest_drake.core.features import direction_distribution
from gest_drake.core.opencv_threads import one_thread
from gest_drake.core.perception import PerceptionConfig
from gest_drake.core.presets import VISUOMOTOR, Mode, mode_of
from gest_drake.core.view import WorkingView, choose_view
from gest_drake.sources import FrameSource, as_frame_source
from gest_drake.systems.perception import AffineFlow, HandSegmenter, MotionHistoryImage, TunedNeurons
from gest_drake.systems.timing import frame_read_time


@dataclass
class PerceptionSystems:
    """The perception stages added to a builder (see :func:`add_perception`)."""

    segmenter: HandSegmenter
    flow: AffineFlow
    neurons: TunedNeurons
    history: MotionHistoryImage


@dataclass
class PerceptionDiagram:
    """The perception diagram (see :func:`build_perception_diagram`) and the source it plays."""

    diagram: object
    source: FrameSource
    segmenter: HandSegmenter
    flow: AffineFlow
    neurons: TunedNeurons
    history: MotionHistoryImage

    @property
    def fps(self) -> float:
        return self.source.fps

    @property
    def num_frames(self) -> int | None:
        return self.source.num_frames

    @property
    def image_size(self) -> tuple[int, int]:
        return self.source.size


PERCEPTION_OUTPUTS = (("segmenter", "hand_state"), ("segmenter", "hand_mask"), ("segmenter", "body"), ("flow", "theta"),
                      ("neurons", "v1_mt"), ("neurons", "mst"), ("history", "history"), ("history", "histogram"))


def add_perception(builder: DiagramBuilder, image_port, width: int, height: int, fps: float,
                   perception: PerceptionConfig | None = None, tracker=None,
                   view: WorkingView | None = None) -> PerceptionSystems:
    """Adds hand_segmenter -> affine_flow -> tuned_neurons -> motion_history to ``builder``, fed by
    ``image_port`` (an ImageRgba8U output: any frame source's, gest_drake.sources) of ``width`` x
    ``height`` frames at ``fps``, with the settings of ``perception`` (default: PerceptionConfig()),
    ``tracker`` (default: the one ``perception`` makes) and working ``view`` (gest_drake.core.view;
    default: the input frames themselves)."""
    perception = perception or PerceptionConfig()
    if tracker is None:
        tracker = perception.make_tracker()
    view = view if view is not None else WorkingView.of_input(width, height)
    work_w, work_h = view.size
    segmenter = builder.AddNamedSystem("hand_segmenter", HandSegmenter(width, height, fps, tracker=tracker,
                                                                       view=view))
    flow = builder.AddNamedSystem("affine_flow", AffineFlow(work_w, work_h, perception.flow, view=view))
    neurons = builder.AddNamedSystem("tuned_neurons", TunedNeurons(work_w, work_h, perception.neurons, fps=fps))
    shape = neurons.GetOutputPort("mst").Allocate().get_value().shape
    history = builder.AddNamedSystem("motion_history", MotionHistoryImage(shape, fps, perception.mhi_duration))
    builder.Connect(image_port, segmenter.GetInputPort("image"))
    builder.Connect(segmenter.GetOutputPort("segmented_frames"), flow.GetInputPort("segmented_frames"))
    builder.Connect(flow.GetOutputPort("flow_field"), neurons.GetInputPort("flow_field"))
    builder.Connect(neurons.GetOutputPort("mst"), history.GetInputPort("mst"))
    return PerceptionSystems(segmenter, flow, neurons, history)


def _add_source_and_perception(builder: DiagramBuilder, source, perception: PerceptionConfig | None):
    """The frame source's system and the perception stages after it (the tracker made for this source)."""
    perception = perception or PerceptionConfig()
    view = working_view(source, perception)
    image_port = source.add_to(builder)
    width, height = source.size
    stages = add_perception(builder, image_port, width, height, source.fps, perception,
                            perception.make_tracker(source.name), view)
    return image_port, stages


def working_view(source, perception: PerceptionConfig | None = None) -> WorkingView:
    """The working view (gest_drake.core.view.choose_view) the perception chain uses for ``source``: from
    its first frame when the source can show one (``first_frame()``: files and arrays), with a face search
    only when the tracker's settings expect a face (``hand.face_prior`` and ``hand.face_detector``)."""
    perception = perception or PerceptionConfig()
    first = getattr(source, "first_frame", None)
    frame = first() if first is not None else None
    config = perception.view
    if not (perception.hand.face_prior and perception.hand.face_detector) and config.use_face:
        config = dataclasses.replace(config, use_face=False)
    return choose_view(frame, *source.size, config)


def build_perception_diagram(source, perception: PerceptionConfig | None = None,
                             seed: int | None = None) -> PerceptionDiagram:
    """frame source -> hand_segmenter -> affine_flow -> tuned_neurons -> motion_history.

    Args:
        source: any frame source (gest_drake.sources: a VideoFile, FrameArray, DemonstratorCamera or
            LiveCamera), or a video file's path.
        perception: the perception settings and tracker (default: PerceptionConfig(): SSGA-1, skin).
        seed: the tracker's seed, in place of ``perception.seed``.

    Exported output ports: image, hand_state (4), hand_mask, body (5), theta (6), v1_mt, mst, history,
    histogram (36).
    """
    source = as_frame_source(source)
    builder = DiagramBuilder()
    image_port, stages = _add_source_and_perception(builder, source, (perception or PerceptionConfig()).with_seed(seed))
    builder.ExportOutput(image_port, "image")
    for stage, port in PERCEPTION_OUTPUTS:
        builder.ExportOutput(getattr(stages, stage).GetOutputPort(port), port)
    diagram = builder.Build()
    diagram.set_name("perception")
    return PerceptionDiagram(diagram, source, stages.segmenter, stages.flow, stages.neurons, stages.history)


def record_frames(diagram, fps: float, count: int, readers: dict, progress: bool = False,
                  desc: str = "observing", final: dict | None = None) -> dict:
    """Simulates ``diagram`` frame by frame and reads outputs once per frame, at frame_read_time.

    Args:
        diagram: a Diagram whose stages follow gest_drake.systems.timing.
        fps, count: the frame rate and the number of frames to play.
        readers: name -> function(context) returning that frame's value (an array).
        progress: show a tqdm bar.
        final: name -> function(context), read once, after the last frame (e.g. a verdict on the take).

    Returns:
        name -> stacked array (count x ...) for ``readers``, and name -> value for ``final``.
    """
    simulator = Simulator(diagram)
    simulator.set_target_realtime_rate(0)
    context = simulator.get_mutable_context()
    values = {name: [] for name in readers}
    frames = range(count)
    if progress:
        from gest_drake.progress import progress_bar

        frames = progress_bar(frames, desc=desc, unit="frame")
    with one_thread():  # the perception cores run OpenCV on one thread: set it once, not per call
        for k in frames:
            simulator.AdvanceTo(frame_read_time(k, fps))
            for name, read in readers.items():
                values[name].append(np.array(read(context), copy=True))
    out = {name: np.stack(value) if value else np.zeros((0,)) for name, value in values.items()}
    out.update({name: np.array(read(context), copy=True) for name, read in (final or {}).items()})
    return out


def perception_readers(diagram, keep_mst: bool = False) -> dict:
    """Readers (for :func:`record_frames`) of the exported perception ports of ``diagram``."""
    ports = {name: diagram.GetOutputPort(name) for name in ("hand_state", "body", "theta", "histogram", "mst",
                                                            "v1_mt")}
    readers = {
        "hand_state": lambda context: ports["hand_state"].Eval(context),
        "body": lambda context: ports["body"].Eval(context),
        "theta": lambda context: ports["theta"].Eval(context),
        "histogram": lambda context: ports["histogram"].Eval(context),
        "direction": lambda context: direction_distribution(ports["v1_mt"].Eval(context)),
    }
    if keep_mst:
        readers["mst"] = lambda context: ports["mst"].Eval(context)
    return readers


def observation_from_records(records: dict, fps: float, image_size: tuple[int, int]) -> dict:
    """The observation dict (see :func:`run_perception`) from recorded perception ports."""
    hand = records["hand_state"].reshape(-1, 4)
    result = dict(found=hand[:, 0] > 0.5, centroid=hand[:, 1:3], area=hand[:, 3],
                  theta=records["theta"].reshape(-1, 6), histogram=records["histogram"].reshape(-1, 36),
                  direction=records["direction"].reshape(-1, 12), fps=np.float64(fps),
                  image_size=np.array(image_size))
    if "body" in records:
        result["body"] = records["body"].reshape(-1, 5)
    if "mst" in records:
        result["mst"] = records["mst"]
    return result


def run_perception(perception: PerceptionDiagram, keep_mst: bool = False, progress: bool = False) -> dict:
    """Simulates the perception diagram over the whole video, reading every output once per frame.

    Returns arrays per frame (T = number of frames): found (T), centroid (T x 2, image frame), area (T),
    body (T x 5: the person's face, gest_drake.systems.perception.HandSegmenter), theta (T x 6), histogram (T x 36), direction (T x 12, the V1/MT direction distribution,
    gest_drake.core.features.direction_distribution), and with ``keep_mst`` the MST population
    (T x 3 x 12 x N); plus fps and image_size [width, height].
    """
    records = record_frames(perception.diagram, perception.fps, perception.num_frames,
                            perception_readers(perception.diagram, keep_mst), progress)
    return observation_from_records(records, perception.fps, perception.image_size)


def observe_frame(perception: PerceptionDiagram, frame: int) -> dict:
    """Simulates the perception diagram up to frame ``frame`` and returns what it holds for that frame:
    image (H x W x 3 uint8), hand_mask (H x W bool), v1_mt and mst (3 x 12 x N) and hand_state (4).

    Raises:
        InvalidArgument: ``frame`` is outside the video.
    """
    from gest_drake.errors import InvalidArgument

    count = perception.num_frames
    if isinstance(frame, bool) or not isinstance(frame, (int, np.integer)) or not 0 <= frame < count:
        raise InvalidArgument("frame", f"must be a frame index from 0 to {count - 1}, not {frame!r}")
    diagram = perception.diagram
    simulator = Simulator(diagram)
    simulator.set_target_realtime_rate(0)
    simulator.AdvanceTo(frame_read_time(int(frame), perception.fps))
    context = simulator.get_context()
    value = {name: diagram.GetOutputPort(name).Eval(context) for name in ("hand_mask", "v1_mt", "mst", "hand_state")}
    value["image"] = diagram.GetOutputPort("image").Eval(context).data[:, :, :3].copy()
    return value


@dataclass
class ImitationDiagram:
    """The imitation diagram (see :func:`build_imitation_diagram`)."""

    diagram: object
    fps: float
    num_frames: int
    image_size: tuple[int, int]
    perception: PerceptionSystems | None
    visuomotor: object | None
    classifier: object | None
    arm: object
    source: FrameSource | None = None
    source_port: object | None = None  # the frame source system's image output port


def build_imitation_diagram(source, model, meshcat=None, mode: Mode | str = VISUOMOTOR, trajectory=None,
                            X_WB=None, perception: PerceptionConfig | None = None,
                            seed: int | None = None) -> ImitationDiagram:
    """Perception -> GRNN visuo-motor map -> imitator arm (-> Meshcat), with the gesture classifier beside.

    Args:
        source: any frame source (gest_drake.sources): a video file, frames in memory, the simulated
            demonstrator's camera (DemonstratorCamera), a live camera; or a video file's path.
        model: a trained gest_drake.model.GestureModel.
        meshcat: a pydrake Meshcat to draw the arm in, or None.
        mode: a gest_drake.core.presets.Mode or its name. VISUOMOTOR: the arm follows the GRNN's joint
            angles frame by frame (seed 000);
            TRAJECTORY: the arm plays ``trajectory`` (T x 6, e.g. the SSGA-2 plan, seed 001) frame by
            frame, one configuration per video frame, while perception and the classifier run beside it.
        trajectory: T x 6 joint angles for mode TRAJECTORY.
        X_WB: the arm's base pose (default: at the demonstrator's shoulder).
        perception: the perception settings and tracker (default: PerceptionConfig()).
        seed: the tracker's seed, in place of ``perception.seed``.

    Exported output ports: the perception ports (hand_state, hand_mask, theta, v1_mt, mst, history,
    histogram), grnn_joint_angles (6), joint_angles (6, what the arm shows), pulses (25),
    take_features, gesture (3).
    """
    from gest_drake.systems.arm import add_arm, add_trajectory_player, joint_limits
    from gest_drake.systems.recognition import GestureClassifier, VisuomotorMap

    mode = mode_of(mode)
    source = as_frame_source(source)
    builder = DiagramBuilder()
    image_port, stages = _add_source_and_perception(builder, source,
                                                    (perception or PerceptionConfig()).with_seed(seed))
    (width, height), fps, count = source.size, source.fps, source.num_frames
    neuron_shape = stages.neurons.GetOutputPort("mst").Allocate().get_value().shape
    # Limits come from the arm model itself (the cached bare plant; the diagram's own is built below).
    from gest_drake.robot.kinematics import shared_arm_plant

    lower, upper = joint_limits(shared_arm_plant(X_WB)[0])
    visuomotor = builder.AddNamedSystem("visuomotor_map", VisuomotorMap(model.grnn, model.preset, height, neuron_shape,
                                                                         lower, upper, fps,
                                                                         gesture_grnns=model.gesture_grnns))
    builder.Connect(stages.history.GetOutputPort("histogram"), visuomotor.GetInputPort("histogram"))
    builder.Connect(stages.neurons.GetOutputPort("v1_mt"), visuomotor.GetInputPort("v1_mt"))
    builder.Connect(stages.flow.GetOutputPort("theta"), visuomotor.GetInputPort("theta"))
    builder.Connect(stages.segmenter.GetOutputPort("hand_state"), visuomotor.GetInputPort("hand_state"))
    classifier = builder.AddNamedSystem("gesture_classifier",
                                        GestureClassifier(model.recogniser, (width, height), neuron_shape, fps))
    builder.Connect(stages.segmenter.GetOutputPort("hand_state"), classifier.GetInputPort("hand_state"))
    builder.Connect(stages.neurons.GetOutputPort("v1_mt"), classifier.GetInputPort("v1_mt"))
    builder.Connect(stages.history.GetOutputPort("histogram"), classifier.GetInputPort("histogram"))
    builder.Connect(stages.segmenter.GetOutputPort("body"), classifier.GetInputPort("body"))
    # The map reads the verdict so far (a state output of the classifier: no algebraic loop).
    builder.Connect(classifier.GetOutputPort("gesture"), visuomotor.GetInputPort("gesture"))
    if not mode.plans_trajectory:
        joints_port = visuomotor.GetOutputPort("joint_angles")
    else:
        joints_port = add_trajectory_player(builder, trajectory, fps).get_output_port()
    arm = add_arm(builder, joints_port, X_WB, meshcat, fps)
    for stage, port in PERCEPTION_OUTPUTS:
        builder.ExportOutput(getattr(stages, stage).GetOutputPort(port), port)
    builder.ExportOutput(visuomotor.GetOutputPort("joint_angles"), "grnn_joint_angles")
    builder.ExportOutput(joints_port, "joint_angles")
    for port in ("pulses", "take_features", "gesture"):
        builder.ExportOutput(classifier.GetOutputPort(port), port)
    diagram = builder.Build()
    diagram.set_name(f"imitation_{mode}")
    return ImitationDiagram(diagram, fps, count, (width, height), stages, visuomotor, classifier, arm, source,
                            image_port)
