"""VideoSource: the frames of a video file or an in-memory array, as a camera would emit them."""

from __future__ import annotations

import os

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import BasicVector, EventStatus, LeafSystem
from pydrake.systems.sensors import ImageRgba8U

from gest_drake.errors import GestDrakeError
from gest_drake.systems.timing import END_OFFSET
from gest_drake.video import check_colour_frames, read_video, video_fps


class VideoSource(LeafSystem):
    """Plays frames at their frame rate.

    Output ports:
        image (ImageRgba8U): frame k = floor(t * fps) (the last frame after the end), RGB, alpha 255.
        frame_index (1): k.
        frame_time (1): k / fps, seconds.

    No inputs, no state. A periodic publish event at (T - 1 + 0.9) / fps returns
    ``EventStatus.ReachedTermination``, so ``Simulator.AdvanceTo(np.inf)`` stops cleanly after the
    last frame has been processed (gest_drake.systems.timing).
    """

    def __init__(self, frames: np.ndarray, fps: float, name: str = "video"):
        super().__init__()
        if not (np.isfinite(fps) and fps > 0):
            raise GestDrakeError(f"{name}: frame rate must be positive, not {fps}")
        rgb = check_colour_frames(frames, name)
        self._fps = float(fps)
        self._num_frames, height, width = rgb.shape[:3]
        rgba = np.concatenate([rgb, np.full(rgb.shape[:3] + (1,), 255, np.uint8)], axis=-1)
        self._images = [self._to_image(frame) for frame in rgba]
        self.DeclareAbstractOutputPort("image", lambda: AbstractValue.Make(ImageRgba8U(width, height)),
                                       self._calc_image, prerequisites_of_calc={self.time_ticket()})
        self.DeclareVectorOutputPort("frame_index", BasicVector(1), self._calc_index,
                                     prerequisites_of_calc={self.time_ticket()})
        self.DeclareVectorOutputPort("frame_time", BasicVector(1), self._calc_time,
                                     prerequisites_of_calc={self.time_ticket()})
        self.DeclarePeriodicPublishEvent(1.0 / self._fps, END_OFFSET / self._fps, self._check_end)

    @classmethod
    def from_file(cls, path: os.PathLike | str, fps: float | None = None) -> "VideoSource":
        """Loads every frame of a video file (its own frame rate unless ``fps`` is given)."""
        frames = read_video(path)
        return cls(frames, fps or video_fps(path), name=str(path))

    def copy(self) -> "VideoSource":
        """A new VideoSource playing the same frames (a system can belong to one diagram only)."""
        frames = np.stack([image.data[:, :, :3] for image in self._images])
        return VideoSource(frames, self._fps, name=self.get_name() or "video")

    @staticmethod
    def _to_image(rgba: np.ndarray) -> ImageRgba8U:
        image = ImageRgba8U(rgba.shape[1], rgba.shape[0])
        image.mutable_data[:] = rgba
        return image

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
        output.set_value(self._images[self.frame_at(context.get_time())])

    def _calc_index(self, context, output) -> None:
        output.SetAtIndex(0, self.frame_at(context.get_time()))

    def _calc_time(self, context, output) -> None:
        output.SetAtIndex(0, self.frame_at(context.get_time()) / self._fps)

    def _check_end(self, context) -> EventStatus:
        if context.get_time() >= self.duration - 1e-9:
            return EventStatus.ReachedTermination(self, "the video has ended")
        return EventStatus.Succeeded()
