"""Frame sources as Drake systems: a video (a file streamed frame by frame, or an array) and a live camera.

Both emit ``image`` (ImageRgba8U, RGB, alpha 255) like a camera; gest_drake.sources describes the
sources that add them to a diagram (and the simulated demonstrator's camera).
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from typing import Protocol

import cv2
import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import BasicVector, EventStatus, LeafSystem
from pydrake.systems.sensors import ImageRgba8U

from gest_drake.errors import GestDrakeError
from gest_drake.systems.timing import END_OFFSET, LATCH_OFFSET
from gest_drake.video import VideoFrames, check_colour_frames, video_fps


class FrameReader(Protocol):
    """Random access to a video's frames (gest_drake.video.VideoFrames streams a file)."""

    name: str
    num_frames: int
    width: int
    height: int

    def frame(self, index: int) -> np.ndarray:
        """Frame ``index`` as H x W x 3 uint8 RGB."""

    def reopened(self) -> "FrameReader":
        """An independent reader of the same frames."""


class ArrayFrames:
    """A :class:`FrameReader` over frames in memory (T x H x W x 3 uint8 RGB, checked)."""

    def __init__(self, frames: np.ndarray, name: str = "video"):
        self.frames = check_colour_frames(frames, name)
        self.name = name
        self.num_frames, self.height, self.width = self.frames.shape[:3]

    def frame(self, index: int) -> np.ndarray:
        return self.frames[index]

    def reopened(self) -> "ArrayFrames":
        return self


def _to_image(rgb: np.ndarray) -> ImageRgba8U:
    image = ImageRgba8U(rgb.shape[1], rgb.shape[0])
    _write_image(rgb, image)
    return image


def _write_image(rgb: np.ndarray, image: ImageRgba8U) -> None:
    """Writes the RGB frame into ``image`` (same size), alpha 255."""
    # OpenCV writes RGB + alpha 255 straight into the image's buffer: 25x faster than numpy's strided
    # assignment of the three channels and the alpha (1.5 ms at 640 x 480)
    cv2.cvtColor(np.ascontiguousarray(rgb), cv2.COLOR_RGB2RGBA, dst=image.mutable_data)


def _output_frame(output, rgb: np.ndarray) -> None:
    """Writes the frame into an image output port's value in place: no second image and no copy of it into
    the port (set_value copies 1.2 MB per frame at 640 x 480). Drake recomputes the port only when it is
    evaluated after its prerequisites changed (once per frame in the perception diagram)."""
    image = output.get_mutable_value()
    if rgb.shape[:2] == (image.height(), image.width()):
        _write_image(rgb, image)
    else:  # a frame of another size (a camera that changed mode): a new image, which the segmenter refuses
        output.set_value(_to_image(rgb))


class VideoSource(LeafSystem):
    """Plays a video's frames at its frame rate.

    Output ports:
        image (ImageRgba8U): frame k = floor(t * fps) (the last frame after the end), RGB, alpha 255.
        frame_index (1): k.
        frame_time (1): k / fps, seconds.

    No inputs, no state. A publish event at (T - 1 + 0.9) / fps (the first of a periodic one) returns
    ``EventStatus.ReachedTermination``, so ``Simulator.AdvanceTo(np.inf)`` stops cleanly after the
    last frame has been processed (gest_drake.systems.timing).

    Args:
        frames: T x H x W x 3 uint8 RGB frames, or a :class:`FrameReader` (e.g. a streamed file:
            :meth:`from_file`); a reader's frames are fetched as the simulation reaches them and only
            the current one is held as an image.
        fps: frame rate.
        name: how error messages name the video.
    """

    def __init__(self, frames, fps: float, name: str = "video"):
        super().__init__()
        if not (np.isfinite(fps) and fps > 0):
            raise GestDrakeError(f"{name}: frame rate must be positive, not {fps}")
        self._reader = frames if hasattr(frames, "frame") else ArrayFrames(frames, name)
        self._fps = float(fps)
        self._num_frames = self._reader.num_frames
        width, height = self._reader.width, self._reader.height
        self._added = False
        self.DeclareAbstractOutputPort("image", lambda: AbstractValue.Make(ImageRgba8U(width, height)),
                                       self._calc_image, prerequisites_of_calc={self.time_ticket()})
        self.DeclareVectorOutputPort("frame_index", BasicVector(1), self._calc_index,
                                     prerequisites_of_calc={self.time_ticket()})
        self.DeclareVectorOutputPort("frame_time", BasicVector(1), self._calc_time,
                                     prerequisites_of_calc={self.time_ticket()})
        # The end, once: a publish event at the end time alone (then every period after it, never reached),
        # not one per frame (each costs the simulator a step and a Python call).
        self.DeclarePeriodicPublishEvent(1.0 / self._fps, self.duration, self._check_end)

    @classmethod
    def from_file(cls, path: os.PathLike | str, fps: float | None = None) -> "VideoSource":
        """Streams a video file (its own frame rate unless ``fps`` is given)."""
        reader = VideoFrames(path)
        return cls(reader, fps or video_fps(path), name=str(path))

    def copy(self) -> "VideoSource":
        """A new VideoSource playing the same frames (a system can belong to one diagram only)."""
        return VideoSource(self._reader.reopened(), self._fps, name=self._reader.name)

    # A VideoSource is a frame source too (gest_drake.sources.FrameSource): it adds itself to the first
    # diagram, and a copy to the next ones.
    intrinsics = None
    camera_pose = None

    @property
    def name(self) -> str:
        return self._reader.name

    @property
    def size(self) -> tuple[int, int]:
        return self._reader.width, self._reader.height

    def add_to(self, builder):
        system = self.copy() if self._added else self
        self._added = True
        builder.AddNamedSystem("video_source", system)
        return system.GetOutputPort("image")

    @property
    def fps(self) -> float:
        return self._fps

    @property
    def num_frames(self) -> int:
        return self._num_frames

    @property
    def duration(self) -> float:
        """Simulated time by which the last frame has been processed: (T - 1 + 0.9) / fps."""
        return (self._num_frames - 1 + END_OFFSET) / self._fps

    def frame_at(self, time: float) -> int:
        """The index of the frame shown at ``time`` (clamped to the video)."""
        return int(np.clip(np.floor(time * self._fps + 1e-9), 0, self._num_frames - 1))

    def _calc_image(self, context, output) -> None:
        k = self.frame_at(context.get_time())
        _output_frame(output, self._reader.frame(k))

    def _calc_index(self, context, output) -> None:
        output.SetAtIndex(0, self.frame_at(context.get_time()))

    def _calc_time(self, context, output) -> None:
        output.SetAtIndex(0, self.frame_at(context.get_time()) / self._fps)

    def _check_end(self, context) -> EventStatus:
        if context.get_time() >= self.duration - 1e-9:
            return EventStatus.ReachedTermination(self, "the video has ended")
        return EventStatus.Succeeded()


@dataclass(frozen=True)
class _Latched:
    """The frame a live source holds: its RGB pixels, number and delivery time."""

    rgb: np.ndarray
    index: int
    captured: float

    def __deepcopy__(self, memo) -> "_Latched":
        return self  # never modified in place (Drake deep-copies abstract state on every update)


class LiveCameraSource(LeafSystem):
    """The newest frame of a live camera, taken once per frame period.

    At t_k + 0.05 / fps (before the hand segmenter, gest_drake.systems.timing) an unrestricted update
    asks ``camera`` (gest_drake.sources.NewestFrame) for a frame newer than the one it holds, waiting
    for one if need be; frames that arrived in between are dropped, so the diagram never falls behind
    the camera. When the camera has ended (or was asked to stop) the update returns
    ``EventStatus.ReachedTermination``.

    Output ports (state: the frame taken at t_k + 0.05 / fps):
        image (ImageRgba8U): that frame, RGB, alpha 255.
        frame_index (1): its number among the frames the camera delivered (0 = the first).
        capture_time (1): when it was delivered, seconds on ``time.monotonic()``.
    """

    def __init__(self, camera, fps: float, width: int, height: int):
        super().__init__()
        self._camera = camera
        self._latched = self.DeclareAbstractState(
            AbstractValue.Make(_Latched(np.zeros((height, width, 3), np.uint8), -1, 0.0)))
        state = {self.abstract_state_ticket(self._latched)}
        self.DeclareAbstractOutputPort("image", lambda: AbstractValue.Make(ImageRgba8U(width, height)),
                                       self._calc_image, prerequisites_of_calc=state)
        self.DeclareVectorOutputPort("frame_index", BasicVector(1), self._calc_index, prerequisites_of_calc=state)
        self.DeclareVectorOutputPort("capture_time", BasicVector(1), self._calc_capture_time,
                                     prerequisites_of_calc=state)
        self.DeclarePeriodicUnrestrictedUpdateEvent(1.0 / fps, LATCH_OFFSET / fps, self._take)

    def _take(self, context, state):
        held = context.get_abstract_state(self._latched).get_value()
        newest = self._camera.newer_than(held.index)
        if newest is None:
            return EventStatus.ReachedTermination(self, "the camera stopped")
        index, rgb, captured = newest
        state.get_mutable_abstract_state(self._latched).set_value(_Latched(rgb, index, captured))
        return EventStatus.Succeeded()

    def _latched_value(self, context):
        return context.get_abstract_state(self._latched).get_value()

    def _calc_image(self, context, output) -> None:
        latched = self._latched_value(context)
        _output_frame(output, latched.rgb)

    def _calc_index(self, context, output) -> None:
        output.SetAtIndex(0, self._latched_value(context).index)

    def _calc_capture_time(self, context, output) -> None:
        output.SetAtIndex(0, self._latched_value(context).captured)
