"""The perception stages as thin Drake LeafSystems over the numpy cores.

Timing (gest_drake.systems.timing): frame k is on the ``image`` input from t_k = k / fps.

- :class:`HandSegmenter` takes it at t_k + 0.1 / fps (a periodic unrestricted update) and keeps, in its
  context, its tracker's state (gest_drake.core.tracking: SSGA-1 by default), the observation and the
  last two grey frames.
- :class:`AffineFlow` and :class:`TunedNeurons` are stateless: their outputs are functions of the
  segmenter's state, so they too reflect frame k (the flow from frame k-1 to frame k) from t_k + 0.1 / fps.
- :class:`MotionHistoryImage` takes the MST responses at t_k + 0.2 / fps.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import BasicVector, LeafSystem, ValueProducer
from pydrake.systems.sensors import ImageRgba8U

from gest_drake.core import flow as flow_core
from gest_drake.core import mhi as mhi_core
from gest_drake.core import neurons as neuron_core
from gest_drake.core.hand import ColourModel, HandConfig, HandObservation
from gest_drake.core.tracking import SSGA1Tracker, Tracker, grey_frame
from gest_drake.systems.timing import HISTORY_OFFSET, SEGMENT_OFFSET


@dataclass(frozen=True)
class SegmentedFrames:
    """What the segmenter remembers of the last two frames (the affine flow's input).

    Attributes:
        previous_grey, grey: H x W uint8 greyscale frames k-1 and k (None before the first frame).
        previous_mask, mask: H x W bool hand pixels of frames k-1 and k.
        frame_count: how many frames have been segmented.
    """

    previous_grey: np.ndarray | None
    grey: np.ndarray | None
    previous_mask: np.ndarray
    mask: np.ndarray
    frame_count: int


@dataclass(frozen=True)
class FlowField:
    """The smoothed affine flow field of one frame on the hand: u, v (H x W, image frame, px/frame) and
    the hand mask it is meaningful on."""

    u: np.ndarray
    v: np.ndarray
    mask: np.ndarray


@dataclass(frozen=True)
class _Taken:
    """One frame as the segmenter took it: the tracker's state after it, its observation and grey image."""

    tracker: Any
    observation: HandObservation | None
    grey: np.ndarray | None
    count: int  # frames taken so far


@dataclass(frozen=True)
class _SegmenterMemory:
    """Frames k-1 and k as taken (the flow's input and the outputs derive from them)."""

    previous: _Taken
    current: _Taken

    def __deepcopy__(self, memo) -> "_SegmenterMemory":
        # Drake clones abstract state with copy.deepcopy on every update; nothing here is ever
        # modified in place (trackers return new states), so the copy can share it.
        return self


class HandSegmenter(LeafSystem):
    """Hand tracking on each frame through a tracker (gest_drake.core.tracking.Tracker; SSGA-1 with an
    HSV colour model by default, seed 001 section 2.1).

    Input port ``image`` (ImageRgba8U, RGB camera frame). Output ports, all reflecting the last frame
    taken (frame k from t_k + 0.1 / fps), no direct feedthrough:
        hand_state (4): [found (0/1), centroid x, centroid y (image frame, px), area (px)]; zeros when
            no hand is found.
        hand_mask (H x W bool ndarray).
        segmented_frames (:class:`SegmentedFrames`): the last two grey frames and masks, for the flow.

    Args:
        width, height, fps: the frames' size and rate.
        config, colour, seed: SSGA-1's settings, when ``tracker`` is None.
        tracker: the tracker (anything with ``initial_state()`` and ``step(frame_rgb, state)``).
    """

    def __init__(self, width: int, height: int, fps: float, config: HandConfig | None = None,
                 colour: ColourModel | None = None, seed: int = 0, tracker: Tracker | None = None):
        super().__init__()
        self._size = (int(width), int(height))
        self._tracker = tracker if tracker is not None else SSGA1Tracker(config, colour, seed)
        self._not_found = HandObservation.not_found(height, width)
        empty = self._not_found.mask
        start = _Taken(self._tracker.initial_state(), None, None, 0)
        initial = _SegmenterMemory(start, start)
        self._image = self.DeclareAbstractInputPort("image", AbstractValue.Make(ImageRgba8U(width, height)))
        self._memory = self.DeclareAbstractState(AbstractValue.Make(initial))
        state_only = {self.abstract_state_ticket(self._memory)}
        self.DeclareVectorOutputPort("hand_state", BasicVector(4), self._calc_hand_state,
                                     prerequisites_of_calc=state_only)
        self.DeclareAbstractOutputPort("hand_mask", lambda: AbstractValue.Make(empty), self._calc_mask,
                                       prerequisites_of_calc=state_only)
        self.DeclareAbstractOutputPort("segmented_frames",
                                       lambda: AbstractValue.Make(SegmentedFrames(None, None, empty, empty, 0)),
                                       self._calc_frames, prerequisites_of_calc=state_only)
        self.DeclarePeriodicUnrestrictedUpdateEvent(1.0 / fps, SEGMENT_OFFSET / fps, self._segment)

    @property
    def tracker(self) -> Tracker:
        return self._tracker

    def _segment(self, context, state) -> None:
        image = self._image.Eval(context)
        if (image.width(), image.height()) != self._size:
            raise ValueError(f"hand_segmenter expects {self._size[0]}x{self._size[1]} frames, "
                             f"got {image.width()}x{image.height()}")
        memory = context.get_abstract_state(self._memory).get_value()
        current = memory.current
        rgb = image.data[:, :, :3]
        observation, tracker = self._tracker.step(rgb, current.tracker)
        taken = _Taken(tracker, observation, grey_frame(rgb), current.count + 1)
        state.get_mutable_abstract_state(self._memory).set_value(
            _SegmenterMemory(current, taken))

    def _observation_of(self, taken: _Taken) -> HandObservation:
        return taken.observation if taken.observation is not None else self._not_found

    def _observation(self, context) -> HandObservation:
        return self._observation_of(context.get_abstract_state(self._memory).get_value().current)

    def _calc_hand_state(self, context, output) -> None:
        o = self._observation(context)
        output.SetFromVector([float(o.found), o.centroid[0], o.centroid[1], float(o.area)] if o.found
                             else np.zeros(4))

    def _calc_mask(self, context, output) -> None:
        output.set_value(self._observation(context).mask)

    def _calc_frames(self, context, output) -> None:
        memory = context.get_abstract_state(self._memory).get_value()
        output.set_value(SegmentedFrames(memory.previous.grey, memory.current.grey,
                                         self._observation_of(memory.previous).mask,
                                         self._observation_of(memory.current).mask, memory.current.count))


class AffineFlow(LeafSystem):
    """Affine optical flow of the hand pixels (seed 000, Eq. 1-2).

    Input port ``segmented_frames`` (:class:`SegmentedFrames`). Output ports (direct feedthrough; the
    motion from frame k-1 to frame k):
        theta (6): [v0, vx, vy, u0, ux, uy], image frame, px/frame; zeros when the hand was not found in
            frame k-1 or the estimate is degenerate (never NaN).
        flow_field (:class:`FlowField`): the flow theta implies, on frame k-1's hand pixels.
    """

    def __init__(self, width: int, height: int, config: flow_core.FlowConfig | None = None):
        super().__init__()
        self._size = (int(width), int(height))
        self._config = config or flow_core.FlowConfig()
        empty = np.zeros((height, width), bool)
        self._frames = self.DeclareAbstractInputPort(
            "segmented_frames", AbstractValue.Make(SegmentedFrames(None, None, empty, empty, 0)))
        # Functions of the input alone: without this, Drake would also recompute them whenever time moves.
        input_only = {self._frames.ticket()}
        self._theta_port = self.DeclareVectorOutputPort("theta", BasicVector(6), self._calc_theta,
                                                        prerequisites_of_calc=input_only)
        zeros = np.zeros((height, width))
        self.DeclareAbstractOutputPort("flow_field", lambda: AbstractValue.Make(FlowField(zeros, zeros, empty)),
                                       self._calc_field, prerequisites_of_calc=input_only)

    def _theta(self, context) -> np.ndarray:
        frames = self._frames.Eval(context)
        if frames.previous_grey is None or not frames.previous_mask.any():
            return np.zeros(6)
        return flow_core.affine_flow(frames.previous_grey, frames.grey, frames.previous_mask, self._config)

    def _calc_theta(self, context, output) -> None:
        output.SetFromVector(self._theta(context))

    def _calc_field(self, context, output) -> None:
        theta = self._theta_port.Eval(context)
        width, height = self._size
        u, v = flow_core.affine_flow_field(theta, height, width)
        output.set_value(FlowField(u, v, self._frames.Eval(context).previous_mask))


class TunedNeurons(LeafSystem):
    """Gaussian-tuned V1/MT direction and MST pattern neurons over receptive fields (seed 000, Eq. 3).

    Input port ``flow_field`` (:class:`FlowField`). Output ports (direct feedthrough, same frame as the
    flow), arrays (3 speeds, 12 angles, N receptive fields) in [0, 1]:
        v1_mt: direction channels (0 = +x, counterclockwise, 30 degrees apart).
        mst: pattern-angle channels (expansion 0, clockwise 90, contraction 180, counterclockwise 270).
    """

    def __init__(self, width: int, height: int, config: neuron_core.NeuronConfig | None = None):
        super().__init__()
        self.fields = neuron_core.ReceptiveFields(width, height, config)
        self._config = self.fields.config
        empty = np.zeros((height, width), bool)
        zeros = np.zeros((height, width))
        silent = np.zeros((len(self._config.speeds), len(self._config.directions_deg), self.fields.count))
        self._flow = self.DeclareAbstractInputPort("flow_field", AbstractValue.Make(FlowField(zeros, zeros, empty)))
        # Both outputs come from one evaluation of the neurons, cached until the flow field changes.
        self._responses = self.DeclareCacheEntry(
            "neuron responses",
            ValueProducer(lambda: AbstractValue.Make(neuron_core.NeuronResponses(silent, silent)),
                          self._calc_responses),
            {self._flow.ticket()})
        self.DeclareAbstractOutputPort("v1_mt", lambda: AbstractValue.Make(silent.copy()), self._calc_v1_mt,
                                       prerequisites_of_calc={self._responses.ticket()})
        self.DeclareAbstractOutputPort("mst", lambda: AbstractValue.Make(silent.copy()), self._calc_mst,
                                       prerequisites_of_calc={self._responses.ticket()})

    def _calc_responses(self, context, value) -> None:
        field = self._flow.Eval(context)
        value.set_value(neuron_core.neuron_responses(field.u, field.v, field.mask, self.fields, self._config))

    def _calc_v1_mt(self, context, output) -> None:
        output.set_value(self._responses.Eval(context).v1_mt)

    def _calc_mst(self, context, output) -> None:
        output.set_value(self._responses.Eval(context).mst)


class MotionHistoryImage(LeafSystem):
    """Motion history image of the MST channels and its Eq. 4 histogram (seed 000, section 2.2.2).

    Input port ``mst`` (3 x 12 x N responses). State: the history, a discrete state vector (the
    flattened 3 x 12 x N array), updated at t_k + 0.2 / fps with mhi_step (memory ``duration`` frames).
    A discrete update, unlike an unrestricted one, leaves the segmenter's abstract state and everything
    computed from it (flow, neurons) valid in the cache, so they are not computed twice per frame.
    Output ports (state only, frame k from t_k + 0.2 / fps): ``history`` (3 x 12 x N ndarray) and
    ``histogram`` (36, speed-major: speed 0 angles 0..330, then speed 1, then speed 2).
    """

    def __init__(self, shape: tuple[int, int, int], fps: float, duration: int = mhi_core.PAPER_DURATION):
        super().__init__()
        self._duration = int(duration)
        self._shape = tuple(int(n) for n in shape)
        zeros = np.zeros(self._shape)
        self._mst = self.DeclareAbstractInputPort("mst", AbstractValue.Make(zeros))
        self._history = self.DeclareDiscreteState(zeros.size)
        state_only = {self.discrete_state_ticket(self._history)}
        self.DeclareAbstractOutputPort("history", lambda: AbstractValue.Make(zeros), self._calc_history,
                                       prerequisites_of_calc=state_only)
        self.DeclareVectorOutputPort("histogram", BasicVector(self._shape[0] * self._shape[1]),
                                     self._calc_histogram, prerequisites_of_calc=state_only)
        self.DeclarePeriodicDiscreteUpdateEvent(1.0 / fps, HISTORY_OFFSET / fps, self._update)

    def _history_of(self, context) -> np.ndarray:
        return context.get_discrete_state(self._history).value().reshape(self._shape)

    def _update(self, context, discrete_state) -> None:
        new = mhi_core.mhi_step(self._history_of(context), self._mst.Eval(context), self._duration)
        discrete_state.get_mutable_vector(self._history).SetFromVector(new.reshape(-1))

    def _calc_history(self, context, output) -> None:
        output.set_value(self._history_of(context).copy())

    def _calc_histogram(self, context, output) -> None:
        output.SetFromVector(mhi_core.histogram(self._history_of(context)))
