"""The DiagramBuilder wiring of gest-drake, reading like the data flow of DESIGN.md."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

from gest_drake.core.features import direction_distribution
from gest_drake.core.flow import FlowConfig
from gest_drake.core.hand import ColourModel, HandConfig
from gest_drake.core.neurons import NeuronConfig
from gest_drake.systems.perception import AffineFlow, HandSegmenter, MotionHistoryImage, TunedNeurons
from gest_drake.systems.timing import frame_read_time
from gest_drake.systems.video_source import VideoSource


@dataclass
class PerceptionDiagram:
    diagram: object
    source: VideoSource
    segmenter: HandSegmenter
    flow: AffineFlow
    neurons: TunedNeurons
    history: MotionHistoryImage


def build_perception_diagram(source: VideoSource, hand_config: HandConfig | None = None,
                             colour: ColourModel | None = None, flow_config: FlowConfig | None = None,
                             neuron_config: NeuronConfig | None = None, mhi_duration: int = 5,
                             seed: int = 0) -> PerceptionDiagram:
    """video_source -> hand_segmenter -> affine_flow -> tuned_neurons -> motion_history.

    Exported output ports: image, frame_index, hand_state (4), hand_mask, theta (6), v1_mt, mst,
    history, histogram (36).
    """
    builder = DiagramBuilder()
    image = source.GetOutputPort("image").Allocate().get_value()
    width, height = image.width(), image.height()
    builder.AddNamedSystem("video_source", source)
    segmenter = builder.AddNamedSystem("hand_segmenter", HandSegmenter(width, height, source.fps, hand_config,
                                                                       colour, seed))
    flow = builder.AddNamedSystem("affine_flow", AffineFlow(width, height, flow_config))
    neurons = builder.AddNamedSystem("tuned_neurons", TunedNeurons(width, height, neuron_config))
    shape = neurons.GetOutputPort("mst").Allocate().get_value().shape
    history = builder.AddNamedSystem("motion_history", MotionHistoryImage(shape, source.fps, mhi_duration))
    builder.Connect(source.GetOutputPort("image"), segmenter.GetInputPort("image"))
    builder.Connect(segmenter.GetOutputPort("segmented_frames"), flow.GetInputPort("segmented_frames"))
    builder.Connect(flow.GetOutputPort("flow_field"), neurons.GetInputPort("flow_field"))
    builder.Connect(neurons.GetOutputPort("mst"), history.GetInputPort("mst"))
    for system, port in [(source, "image"), (source, "frame_index"), (segmenter, "hand_state"),
                         (segmenter, "hand_mask"), (flow, "theta"), (neurons, "v1_mt"), (neurons, "mst"),
                         (history, "history"), (history, "histogram")]:
        builder.ExportOutput(system.GetOutputPort(port), port)
    diagram = builder.Build()
    diagram.set_name("perception")
    return PerceptionDiagram(diagram, source, segmenter, flow, neurons, history)


def run_perception(perception: PerceptionDiagram, keep_mst: bool = False, progress: bool = False) -> dict:
    """Simulates the perception diagram over the whole video, reading every output once per frame.

    Returns arrays per frame (T = number of frames): found (T), centroid (T x 2, image frame), area (T),
    theta (T x 6), histogram (T x 36), direction (T x 12, the V1/MT direction distribution,
    gest_drake.core.features.direction_distribution), and with ``keep_mst`` the MST population
    (T x 3 x 12 x N); plus fps and image_size [width, height].
    """
    diagram = perception.diagram
    simulator = Simulator(diagram)
    simulator.set_target_realtime_rate(0)
    context = simulator.get_mutable_context()
    fps, count = perception.source.fps, perception.source.num_frames
    ports = {name: diagram.GetOutputPort(name) for name in ("hand_state", "theta", "histogram", "mst", "v1_mt")}
    hand, theta, hist, mst = np.zeros((count, 4)), np.zeros((count, 6)), np.zeros((count, 36)), []
    direction = np.zeros((count, 12))
    frames = range(count)
    if progress:
        from tqdm import tqdm

        frames = tqdm(frames, desc="observing", unit="frame")
    for k in frames:
        simulator.AdvanceTo(frame_read_time(k, fps))
        hand[k] = ports["hand_state"].Eval(context)
        theta[k] = ports["theta"].Eval(context)
        hist[k] = ports["histogram"].Eval(context)
        direction[k] = direction_distribution(ports["v1_mt"].Eval(context))
        if keep_mst:
            mst.append(ports["mst"].Eval(context).copy())
    image = perception.source.GetOutputPort("image").Allocate().get_value()
    result = dict(found=hand[:, 0] > 0.5, centroid=hand[:, 1:3], area=hand[:, 3], theta=theta, histogram=hist,
                  direction=direction, fps=np.float64(fps), image_size=np.array([image.width(), image.height()]))
    if keep_mst:
        result["mst"] = np.stack(mst)
    return result


def observe_frame(perception: PerceptionDiagram, frame: int) -> dict:
    """Simulates the perception diagram up to frame ``frame`` and returns what it holds for that frame:
    image (H x W x 3 uint8), hand_mask (H x W bool), v1_mt and mst (3 x 12 x N) and hand_state (4).

    Raises:
        InvalidArgument: ``frame`` is outside the video.
    """
    from gest_drake.errors import InvalidArgument

    count = perception.source.num_frames
    if isinstance(frame, bool) or not isinstance(frame, (int, np.integer)) or not 0 <= frame < count:
        raise InvalidArgument("frame", f"must be a frame index from 0 to {count - 1}, not {frame!r}")
    diagram = perception.diagram
    simulator = Simulator(diagram)
    simulator.set_target_realtime_rate(0)
    simulator.AdvanceTo(frame_read_time(int(frame), perception.source.fps))
    context = simulator.get_context()
    value = {name: diagram.GetOutputPort(name).Eval(context) for name in ("hand_mask", "v1_mt", "mst", "hand_state")}
    value["image"] = diagram.GetOutputPort("image").Eval(context).data[:, :, :3].copy()
    return value
