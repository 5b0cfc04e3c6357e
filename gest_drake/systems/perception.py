"""The perception stages as thin Drake LeafSystems over the numpy cores.

Working view (gest_drake.core.view.WorkingView): the segmenter looks at each input frame inside its black
bars and at the working resolution chosen for the video (the input itself at the synthetic default); the
flow and the neurons work on those working frames. Every vector output is in the INPUT image frame (x right,
y up, origin at the input image's centre, input px): hand_state, body and theta; hand_mask is input-sized.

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
from gest_drake.core.view import WorkingView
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


class FlowField:
    """The smoothed affine flow field of one frame on the hand: u, v (H x W, image frame, px/frame) and
    the hand mask it is meaningful on.

    The affine flow gives it on the hand's bounding box only (:meth:`on_box`): ``box`` (rows, cols slices)
    and ``u_box``, ``v_box`` the field there, which is what the neurons read; ``u`` and ``v`` (zero outside
    the box) are then made only when read. ``FlowField(u, v, mask)`` holds whole H x W fields (the box is
    the whole frame).
    """

    __slots__ = ("mask", "box", "u_box", "v_box", "_full")

    def __init__(self, u: np.ndarray, v: np.ndarray, mask: np.ndarray):
        self.mask = mask
        self.box = (slice(0, u.shape[0]), slice(0, u.shape[1]))
        self.u_box, self.v_box = u, v
        self._full = (u, v)

    @classmethod
    def on_box(cls, box: tuple[slice, slice], u_box: np.ndarray, v_box: np.ndarray, mask: np.ndarray) -> "FlowField":
        """The field that is ``u_box``, ``v_box`` on ``box`` of the image and zero elsewhere."""
        field = cls.__new__(cls)
        field.mask, field.box, field.u_box, field.v_box, field._full = mask, box, u_box, v_box, None
        return field

    def _whole(self) -> tuple[np.ndarray, np.ndarray]:
        if self._full is None:
            self._full = flow_core.whole_field(self.box, self.u_box, self.v_box, self.mask.shape)
        return self._full

    @property
    def u(self) -> np.ndarray:
        return self._whole()[0]

    @property
    def v(self) -> np.ndarray:
        return self._whole()[1]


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
    HSV colour model by default, seed 001 section 2.1), on the working view of the input frames.

    Input port ``image`` (ImageRgba8U, RGB camera frame, input size). Output ports, all reflecting the last
    frame taken (frame k from t_k + 0.1 / fps), no direct feedthrough:
        hand_state (4): [found (0/1), centroid x, centroid y (input image frame, px), area (input px)];
            zeros when no hand is found.
        hand_mask (input H x W bool ndarray).
        body (5): [found (0/1), face centre x, y (input image frame, px), face width, height (input px)]:
            the person's face as the tracker knows it at frame k (its last detection); zeros while none
            is known or when the tracker reports no face (a tracker reports one through an optional
            ``person(state)`` returning a gest_drake.core.face.FaceBox in the frame it was given).
        segmented_frames (:class:`SegmentedFrames`): the last two grey frames and masks at the WORKING size,
            for the flow.

    Args:
        width, height, fps: the input frames' size and rate.
        config, colour, seed: SSGA-1's settings, when ``tracker`` is None.
        tracker: the tracker (anything with ``initial_state()`` and ``step(frame_rgb, state)``).
        view: the working view (default: the input itself).
    """

    def __init__(self, width: int, height: int, fps: float, config: HandConfig | None = None,
                 colour: ColourModel | None = None, seed: int = 0, tracker: Tracker | None = None,
                 view: WorkingView | None = None):
        super().__init__()
        self._size = (int(width), int(height))
        self._view = view if view is not None else WorkingView.of_input(width, height)
        if self._view.input_size != self._size:
            raise ValueError(f"hand_segmenter: the working view is of {self._view.input_size} frames, "
                             f"not {self._size}")
        self._tracker = tracker if tracker is not None else SSGA1Tracker(config, colour, seed)
        self._person = getattr(self._tracker, "person", None)
        self._grey = getattr(self._tracker, "grey", None)
        work_w, work_h = self._view.size
        self._not_found = HandObservation.not_found(work_h, work_w)
        empty = self._not_found.mask
        self._empty_input = np.zeros((int(height), int(width)), bool)
        start = _Taken(self._initial_tracker_state(), None, None, 0)
        initial = _SegmenterMemory(start, start)
        self._image = self.DeclareAbstractInputPort("image", AbstractValue.Make(ImageRgba8U(width, height)))
        self._memory = self.DeclareAbstractState(AbstractValue.Make(initial))
        state_only = {self.abstract_state_ticket(self._memory)}
        self.DeclareVectorOutputPort("hand_state", BasicVector(4), self._calc_hand_state,
                                     prerequisites_of_calc=state_only)
        self.DeclareAbstractOutputPort("hand_mask", lambda: AbstractValue.Make(self._empty_input), self._calc_mask,
                                       prerequisites_of_calc=state_only)
        self.DeclareVectorOutputPort("body", BasicVector(5), self._calc_body, prerequisites_of_calc=state_only)
        self.DeclareAbstractOutputPort("segmented_frames",
                                       lambda: AbstractValue.Make(SegmentedFrames(None, None, empty, empty, 0)),
                                       self._calc_frames, prerequisites_of_calc=state_only)
        self.DeclarePeriodicUnrestrictedUpdateEvent(1.0 / fps, SEGMENT_OFFSET / fps, self._segment)

    @property
    def tracker(self) -> Tracker:
        return self._tracker

    def _initial_tracker_state(self):
        """The tracker's initial state; given the face its working view found on the first frame (or that it
        found none), when the tracker takes it (``initial_state_with_face``, optional)."""
        with_face = getattr(self._tracker, "initial_state_with_face", None)
        if with_face is None or not self._view.face_searched:
            return self._tracker.initial_state()
        face = self._view.face
        return with_face(None if face is None else self._view.face_to_working(face), True)

    @property
    def view(self) -> WorkingView:
        return self._view

    def last_step(self, root_context) -> tuple:
        """(observation, tracker state) of the last frame taken, as the tracker's ``step`` returned them (in
        the working view), from the diagram's root context; the observation is None before the first frame.
        E.g. the causal pass that the offline hand track (gest_drake.core.backtrack) starts from."""
        taken = self._current(self.GetMyContextFromRoot(root_context))
        return taken.observation, taken.tracker

    def _segment(self, context, state) -> None:
        image = self._image.Eval(context)
        if (image.width(), image.height()) != self._size:
            raise ValueError(f"hand_segmenter expects {self._size[0]}x{self._size[1]} frames, "
                             f"got {image.width()}x{image.height()}")
        memory = context.get_abstract_state(self._memory).get_value()
        current = memory.current
        rgb = self._view.working_rgb(image.data)
        observation, tracker = self._tracker.step(rgb, current.tracker)
        grey = self._grey(tracker) if self._grey is not None else None
        taken = _Taken(tracker, observation, grey if grey is not None else grey_frame(rgb), current.count + 1)
        state.get_mutable_abstract_state(self._memory).set_value(
            _SegmenterMemory(current, taken))

    def _observation_of(self, taken: _Taken) -> HandObservation:
        return taken.observation if taken.observation is not None else self._not_found

    def _current(self, context) -> _Taken:
        return context.get_abstract_state(self._memory).get_value().current

    def _calc_hand_state(self, context, output) -> None:
        o = self._observation_of(self._current(context))
        if not o.found:
            output.SetFromVector(np.zeros(4))
            return
        x, y = self._view.point_xy_to_input(o.centroid[0], o.centroid[1])
        output.SetFromVector([1.0, x, y, self._view.area_to_input(o.area)])

    def _calc_mask(self, context, output) -> None:
        output.set_value(self._view.mask_to_input(self._observation_of(self._current(context)).mask))

    def _calc_body(self, context, output) -> None:
        taken = self._current(context)
        face = self._person(taken.tracker) if self._person is not None and taken.count else None
        if face is None:
            output.SetFromVector(np.zeros(5))
            return
        column, row = face.centre
        x, y = self._view.pixel_xy_to_input(column, row)
        width, height = self._view.length_to_input(face.width, face.height)
        output.SetFromVector([1.0, x, y, width, height])

    def _calc_frames(self, context, output) -> None:
        memory = context.get_abstract_state(self._memory).get_value()
        output.set_value(SegmentedFrames(memory.previous.grey, memory.current.grey,
                                         self._observation_of(memory.previous).mask,
                                         self._observation_of(memory.current).mask, memory.current.count))


class AffineFlow(LeafSystem):
    """Affine optical flow of the hand pixels (seed 000, Eq. 1-2), on the working frames.

    Input port ``segmented_frames`` (:class:`SegmentedFrames`, working size). Output ports (direct
    feedthrough; the motion from frame k-1 to frame k):
        theta (6): [v0, vx, vy, u0, ux, uy] in the INPUT image frame, input px/frame; zeros when the hand
            was not found in frame k-1 or the estimate is degenerate (never NaN).
        flow_field (:class:`FlowField`): the flow in the working frame (working px/frame), on frame k-1's
            hand pixels (the neurons' input): computed on their bounding box, zero outside it.

    Args:
        width, height: the WORKING frames' size (``view.size``).
        config: the flow's settings.
        view: the working view (default: the identity of ``width`` x ``height``).
    """

    def __init__(self, width: int, height: int, config: flow_core.FlowConfig | None = None,
                 view: WorkingView | None = None):
        super().__init__()
        self._size = (int(width), int(height))
        self._view = view if view is not None else WorkingView.of_input(width, height)
        if self._view.size != self._size:
            raise ValueError(f"affine_flow: the working view's size is {self._view.size}, not {self._size}")
        self._config = config or flow_core.FlowConfig()
        empty = np.zeros((height, width), bool)
        self._frames = self.DeclareAbstractInputPort(
            "segmented_frames", AbstractValue.Make(SegmentedFrames(None, None, empty, empty, 0)))
        # Functions of the input alone: without this, Drake would also recompute them whenever time moves.
        input_only = {self._frames.ticket()}
        self._working_theta = self.DeclareCacheEntry(
            "working theta", ValueProducer(lambda: AbstractValue.Make(np.zeros(6)), self._calc_working_theta),
            input_only)
        self.DeclareVectorOutputPort("theta", BasicVector(6), self._calc_theta,
                                     prerequisites_of_calc={self._working_theta.ticket()})
        zeros = np.zeros((height, width))
        self.DeclareAbstractOutputPort("flow_field", lambda: AbstractValue.Make(FlowField(zeros, zeros, empty)),
                                       self._calc_field, prerequisites_of_calc=input_only)

    def _calc_working_theta(self, context, value) -> None:
        frames = self._frames.Eval(context)
        if frames.previous_grey is None or not frames.previous_mask.any():
            value.set_value(np.zeros(6))
        else:
            value.set_value(flow_core.affine_flow(frames.previous_grey, frames.grey, frames.previous_mask,
                                                  self._config))

    def _calc_theta(self, context, output) -> None:
        output.SetFromVector(self._view.theta_to_input(self._working_theta.Eval(context)))

    def _calc_field(self, context, output) -> None:
        mask = self._frames.Eval(context).previous_mask
        output.set_value(FlowField.on_box(*flow_core.affine_flow_field_box(self._working_theta.Eval(context), mask), mask))


class TunedNeurons(LeafSystem):
    """Gaussian-tuned V1/MT direction and MST pattern neurons over receptive fields (seed 000, Eq. 3).

    Input port ``flow_field`` (:class:`FlowField`, working frame). The preferred speeds are per second:
    with ``fps`` given, the flow (px/frame) is scaled by ``fps / config.reference_fps`` (px per reference frame) before the tuning,
    so the same motion at 15 and at 60 fps gives the same responses (at 30 fps the factor is 1). Output
    ports (direct feedthrough, same frame as the flow), arrays (3 speeds, 12 angles, N receptive fields)
    in [0, 1]:
        v1_mt: direction channels (0 = +x, counterclockwise, 30 degrees apart).
        mst: pattern-angle channels (expansion 0, clockwise 90, contraction 180, counterclockwise 270).
    """

    def __init__(self, width: int, height: int, config: neuron_core.NeuronConfig | None = None,
                 fps: float | None = None):
        super().__init__()
        self.fields = neuron_core.ReceptiveFields(width, height, config)
        self._config = self.fields.config
        # The tuning is per second (NeuronConfig.reference_fps): the flow, px per frame of this video, is
        # scaled to px per reference frame. 1 at the reference rate (and when fps is not given).
        self._speed_factor = 1.0 if fps is None else float(fps) / self._config.reference_fps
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
        u, v = field.u_box, field.v_box  # the flow on the hand's box: the neurons read nothing else
        if self._speed_factor != 1.0:
            u, v = u * self._speed_factor, v * self._speed_factor
        value.set_value(neuron_core.neuron_responses_on_box(u, v, field.box, field.mask, self.fields, self._config))

    def _calc_v1_mt(self, context, output) -> None:
        output.set_value(self._responses.Eval(context).v1_mt)

    def _calc_mst(self, context, output) -> None:
        output.set_value(self._responses.Eval(context).mst)


class MotionHistoryImage(LeafSystem):
    """Motion history image of the MST channels and its Eq. 4 histogram (seed 000, section 2.2.2).

    Input port ``mst`` (3 x 12 x N responses). State: the history, a discrete state vector (the
    flattened 3 x 12 x N array), updated at t_k + 0.2 / fps with mhi_step. The memory is per second:
    ``duration`` frames at ``reference_fps`` (5 at 30 fps: 1/6 s, seed 000), i.e. ``duration * fps /
    reference_fps`` frames of this video (fractional allowed).
    A discrete update, unlike an unrestricted one, leaves the segmenter's abstract state and everything
    computed from it (flow, neurons) valid in the cache, so they are not computed twice per frame.
    Output ports (state only, frame k from t_k + 0.2 / fps): ``history`` (3 x 12 x N ndarray) and
    ``histogram`` (36, speed-major: speed 0 angles 0..330, then speed 1, then speed 2).
    """

    def __init__(self, shape: tuple[int, int, int], fps: float, duration: float = mhi_core.PAPER_DURATION,
                 reference_fps: float = mhi_core.REFERENCE_FPS):
        super().__init__()
        self._duration = mhi_core.frames_of_memory(duration, fps, reference_fps)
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
