"""Frame sources: where the perception diagram's frames come from.

A frame source describes a camera and, on :meth:`FrameSource.add_to`, adds a system emitting its frames
(``ImageRgba8U``, RGB) to a DiagramBuilder, a new one on every call (a system belongs to one diagram).
gest_drake.diagrams.build_perception_diagram and build_imitation_diagram take any of them:

- :class:`VideoFile`: a video file, streamed (decoded frame by frame as the simulation reaches it, the
  last few frames kept: memory does not grow with the video's length).
- :class:`FrameArray`: frames in memory (T x H x W x 3 uint8 RGB).
- :class:`DemonstratorCamera`: the simulated demonstrator's camera rendering a take (a TakeSpec) live,
  with that camera's pose and intrinsics.
- :class:`LiveCamera`: a camera (``cv2.VideoCapture(index)``): the newest frame at each frame period,
  frames dropped rather than falling behind; no frame count.

Files, arrays and live cameras also show their first frame (``first_frame()``, optional): the perception
chain chooses its working view from it (gest_drake.core.view). What every source tells: ``name``, ``fps``, ``num_frames`` (None when not known: a live camera),
``size`` (width, height), ``intrinsics`` (the 3 x 3 camera matrix K, None when not known) and
``camera_pose`` (X_WC, a RigidTransform in the demonstrator's world, None when not known; imitation then
assumes the nominal demonstrator camera). A new source needs these and ``add_to``.

The live camera's capture device is made by ``cv2.VideoCapture(index)`` unless the environment
variable ``GEST_DRAKE_CAPTURE`` names another factory as ``module:callable`` (called with the index;
it returns an object with cv2.VideoCapture's ``isOpened``, ``read``, ``get`` and ``release``):
the seam the tests use to put a :class:`FakeCapture` in front of ``gest-drake imitate --camera``.
"""

from __future__ import annotations

import importlib
import os
import threading
import time
from pathlib import Path
from typing import Callable, Protocol, runtime_checkable

import numpy as np

from gest_drake.errors import GestDrakeError, InvalidArgument

CAPTURE_ENVIRONMENT = "GEST_DRAKE_CAPTURE"


@runtime_checkable
class FrameSource(Protocol):
    """The frame-source interface (module doc)."""

    name: str
    fps: float
    num_frames: int | None
    size: tuple[int, int]
    intrinsics: np.ndarray | None
    camera_pose: object | None

    def add_to(self, builder):
        """Adds a new system emitting the frames to ``builder``; returns its ImageRgba8U output port."""


def as_frame_source(video) -> FrameSource:
    """``video`` if it is a frame source, else a :class:`VideoFile` of the path it names."""
    if hasattr(video, "add_to"):
        return video
    if isinstance(video, (str, os.PathLike)):
        return VideoFile(video)
    raise InvalidArgument("video", f"must be a video file or a frame source (gest_drake.sources), "
                                   f"not {type(video).__name__}")


class _Recorded:
    """Shared by the sources with a known frame count: a VideoSource system over a frame reader."""

    intrinsics = None
    camera_pose = None

    def __init__(self, reader, fps: float, name: str):
        if not (np.isfinite(fps) and fps > 0):
            raise GestDrakeError(f"{name}: frame rate must be positive, not {fps}")
        self._reader, self._used = reader, False
        self.name, self.fps = name, float(fps)
        self.num_frames = reader.num_frames
        self.size = (reader.width, reader.height)

    def add_to(self, builder):
        from gest_drake.systems.video_source import VideoSource

        # The first diagram plays the reader opened here; later ones get readers of their own.
        reader = self._reader.reopened() if self._used else self._reader
        self._used = True
        system = builder.AddNamedSystem("video_source", VideoSource(reader, self.fps, name=self.name))
        return system.GetOutputPort("image")

    def first_frame(self) -> np.ndarray:
        """Frame 0 (H x W x 3 uint8 RGB): what the perception chain chooses its working view from."""
        return self._reader.frame(0)


class VideoFile(_Recorded):
    """A video file, streamed (gest_drake.video.VideoFrames), at its own frame rate unless ``fps`` is given.

    Raises:
        GestDrakeError: a missing, unreadable, greyscale or too small video (one line naming it).
    """

    def __init__(self, path: os.PathLike | str, fps: float | None = None, buffer: int = 4):
        from gest_drake.video import VideoFrames, video_fps

        self.path = Path(path)
        super().__init__(VideoFrames(path, buffer), fps or video_fps(path), str(path))


class FrameArray(_Recorded):
    """Frames in memory: T x H x W x 3 uint8 RGB at ``fps``."""

    def __init__(self, frames: np.ndarray, fps: float, name: str = "video"):
        from gest_drake.systems.video_source import ArrayFrames

        super().__init__(ArrayFrames(frames, name), fps, name)

    @property
    def frames(self) -> np.ndarray:
        """The frames (T x H x W x 3 uint8 RGB, as checked on construction; not a copy)."""
        return self._reader.frames


class DemonstratorCamera:
    """The simulated demonstrator performing a take (gest_drake.demonstrator.take.TakeSpec), filmed by
    the take's camera: rendered as the simulation runs, with that camera's pose and intrinsics."""

    def __init__(self, spec):
        from gest_drake.core.camera import intrinsics

        self.spec = spec
        self.name = spec.take_id
        self.fps = float(spec.fps)
        self.num_frames = int(spec.num_frames)
        self.size = (int(spec.width), int(spec.height))
        self.intrinsics = intrinsics(spec.width, spec.height, np.deg2rad(spec.fov_y_deg))

    @property
    def camera_pose(self):
        from gest_drake.demonstrator.scene import camera_pose

        return camera_pose(self.spec)

    def add_to(self, builder):
        from pydrake.common.value import AbstractValue
        from pydrake.systems.primitives import ZeroOrderHold
        from pydrake.systems.sensors import ImageRgba8U

        from gest_drake.demonstrator.scene import build_demonstrator_diagram

        demonstrator = builder.AddNamedSystem("demonstrator", build_demonstrator_diagram(self.spec).diagram)
        # Frame k is the scene at t_k = k / fps, as the take's video holds it (the stages after the
        # source take it later within the frame period, gest_drake.systems.timing).
        hold = builder.AddNamedSystem("frame_hold", ZeroOrderHold(1.0 / self.fps,
                                                                  AbstractValue.Make(ImageRgba8U(*self.size))))
        builder.Connect(demonstrator.GetOutputPort("color_image"), hold.get_input_port())
        return hold.get_output_port()


# ------------------------------------------------------------------------------------------- live camera

def capture_factory() -> Callable:
    """What makes a capture device from a camera index: ``cv2.VideoCapture``, or the ``module:callable``
    named by the environment variable GEST_DRAKE_CAPTURE (module doc)."""
    named = os.environ.get(CAPTURE_ENVIRONMENT)
    if not named:
        import cv2

        return cv2.VideoCapture
    module, _, attribute = named.partition(":")
    try:
        return getattr(importlib.import_module(module), attribute)
    except (ImportError, AttributeError, ValueError) as error:
        raise GestDrakeError(f"{CAPTURE_ENVIRONMENT}={named}: cannot import it as module:callable ({error})") from None


class NewestFrame:
    """Reads a capture device on a thread of its own and keeps only its newest frame.

    :meth:`newer_than` hands the newest frame to the diagram (waiting for one newer than the last it
    took), so frames that arrive while the diagram is busy are dropped, not queued. Counts what was
    delivered and what was taken.
    """

    def __init__(self, capture, first_bgr: np.ndarray, name: str):
        self.name = name
        self._capture = capture
        self._condition = threading.Condition()
        self._newest = (0, self._rgb(first_bgr), time.monotonic())
        self.delivered = 1
        self.taken = 0
        self.ended = False
        self.stop_requested = False
        self._thread = threading.Thread(target=self._run, name=f"capture {name}", daemon=True)
        self._started = False

    @staticmethod
    def _rgb(bgr: np.ndarray) -> np.ndarray:
        import cv2

        return cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)

    def start(self) -> None:
        if not self._started:
            self._started = True
            self._thread.start()

    def _run(self) -> None:
        while not self.stop_requested:
            try:
                ok, bgr = self._capture.read()
            except Exception:  # a device that fails mid-stream ends the stream, as read() -> False does
                ok, bgr = False, None
            if not ok or bgr is None:
                break
            frame = self._rgb(bgr)
            with self._condition:
                self._newest = (self.delivered, frame, time.monotonic())
                self.delivered += 1
                self._condition.notify_all()
        with self._condition:
            self.ended = True
            self._condition.notify_all()

    def newer_than(self, index: int):
        """The newest frame (index, H x W x 3 RGB, monotonic delivery time) if newer than ``index``,
        waiting for one; None once the stream has ended or a stop was requested. The frame read on
        opening (to learn the size) is old by the time a diagram asks: never handed out."""
        self.start()
        index = max(index, 0)
        with self._condition:
            while not self.stop_requested and self._newest[0] <= index and not self.ended:
                self._condition.wait(0.1)
            if self.stop_requested or self._newest[0] <= index:
                return None
            self.taken += 1
            return self._newest

    def stop(self) -> None:
        """Asks the stream to end (safe from a signal handler: it only sets a flag)."""
        self.stop_requested = True

    def close(self) -> None:
        self.stop()
        if self._started:
            self._thread.join(timeout=2.0)
        self._capture.release()


class LiveCamera:
    """A live camera: ``capture(index)`` (default: cv2.VideoCapture or GEST_DRAKE_CAPTURE's factory).

    The diagram takes the newest frame once per frame period (gest_drake.systems.video_source.
    LiveCameraSource) and never falls behind; ``num_frames`` is None. Close it when done
    (a context manager).

    Raises:
        InvalidArgument: no camera at ``index`` (one line naming it), or it delivers no frame.
    """

    intrinsics = None
    camera_pose = None
    num_frames = None

    def __init__(self, index: int, capture: Callable | None = None, fps: float | None = None):
        import cv2

        if isinstance(index, bool) or not isinstance(index, (int, np.integer)) or index < 0:
            raise InvalidArgument("camera", f"must be a camera index (0, 1, ...), not {index!r}")
        logging = cv2.utils.logging
        level = logging.getLogLevel()
        logging.setLogLevel(logging.LOG_LEVEL_SILENT)  # OpenCV warns on stderr of a missing device: one line here
        try:
            device = (capture or capture_factory())(int(index))
        finally:
            logging.setLogLevel(level)
        if device is None or not device.isOpened():
            if device is not None:
                device.release()
            raise InvalidArgument("camera", f"{index}: no camera with this index can be opened")
        ok, first = device.read()
        if not ok or first is None:
            device.release()
            raise InvalidArgument("camera", f"{index}: the camera opened but delivered no frame")
        from gest_drake.video import check_colour_frames

        self.name = f"camera {index}"
        declared = float(device.get(cv2.CAP_PROP_FPS) or 0.0)
        self.fps = float(fps) if fps else (declared if np.isfinite(declared) and 1.0 <= declared <= 240.0 else 30.0)
        self.size = (int(first.shape[1]), int(first.shape[0]))
        self.frames = NewestFrame(device, first, self.name)
        self._first = self.frames._newest[1]
        try:
            check_colour_frames(self.frames._newest[1][None], self.name)
        except GestDrakeError:
            self.frames.close()
            raise

    def first_frame(self) -> np.ndarray:
        """The first frame the camera delivered (H x W x 3 uint8 RGB)."""
        return self._first

    def add_to(self, builder):
        from gest_drake.systems.video_source import LiveCameraSource

        system = builder.AddNamedSystem("camera", LiveCameraSource(self.frames, self.fps, *self.size))
        return system.GetOutputPort("image")

    def stop(self) -> None:
        self.frames.stop()

    def close(self) -> None:
        self.frames.close()

    def __enter__(self) -> "LiveCamera":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


class FakeCapture:
    """A stand-in for ``cv2.VideoCapture`` delivering frames at a set rate, as a camera does: frame n is
    due n / fps seconds after the first read; ``read()`` waits for the next frame if it is not due yet,
    and returns the frame due now if the caller is late (the ones in between are gone), as BGR. After
    the last frame it returns (False, None), or it starts again with ``loop``.

    Args:
        frames: T x H x W x 3 uint8 RGB frames, or a video file's path (read whole: keep it short).
        fps: the delivery rate.
        loop: start again after the last frame.
        limit: end after delivering this many frames (None: no limit).
        clock, sleep: time functions (tests may replace them).
    """

    def __init__(self, frames, fps: float = 30.0, loop: bool = False, limit: int | None = None,
                 clock=time.monotonic, sleep=time.sleep):
        import cv2

        if isinstance(frames, (str, os.PathLike)):
            from gest_drake.video import read_video

            frames = read_video(frames)
        self._frames = [cv2.cvtColor(np.ascontiguousarray(f), cv2.COLOR_RGB2BGR) for f in np.asarray(frames)]
        self._fps, self._loop, self._limit = float(fps), bool(loop), limit
        self._clock, self._sleep = clock, sleep
        self.delivered = 0
        self._next = 0
        self._start = None
        self._open = True

    def isOpened(self) -> bool:  # noqa: N802 (cv2.VideoCapture's names)
        return self._open

    def read(self):
        if not self._open or (self._limit is not None and self.delivered >= self._limit):
            return False, None
        now = self._clock()
        if self._start is None:
            self._start = now
        # The frame due now; frames that fell due while nobody read are gone, as with a camera.
        due_now = int(np.floor((now - self._start) * self._fps + 1e-9))
        index = max(self._next, due_now)
        if index >= len(self._frames) and not self._loop:
            return False, None
        due = self._start + index / self._fps
        if due > now:
            self._sleep(due - now)
        self._next = index + 1
        self.delivered += 1
        return True, self._frames[index % len(self._frames)].copy()

    def get(self, prop: int) -> float:
        import cv2

        height, width = self._frames[0].shape[:2]
        return {cv2.CAP_PROP_FPS: self._fps, cv2.CAP_PROP_FRAME_WIDTH: float(width),
                cv2.CAP_PROP_FRAME_HEIGHT: float(height)}.get(prop, 0.0)

    def release(self) -> None:
        self._open = False
