"""Video files as RGB frames (OpenCV): read whole, streamed frame by frame, written atomically.

Frames are RGB, T x H x W x 3 uint8, as the renderer and Drake's ImageRgba8U hold them; OpenCV's BGR
order stays inside this module. :class:`VideoFrames` streams a file: frames are decoded as they are
asked for and only the last few are kept, so memory does not grow with the video's length.
"""

from __future__ import annotations

import os
from collections import OrderedDict
from pathlib import Path

import cv2
import numpy as np

from gest_drake.errors import GestDrakeError
from gest_drake.store import atomic_path

DEFAULT_CODEC = "MJPG"
VIDEO_QUALITY = 95  # JPEG quality of each frame: high, so compression barely disturbs optical flow


def write_video(path: os.PathLike | str, frames: np.ndarray, fps: float, codec: str = DEFAULT_CODEC) -> None:
    """Writes RGB frames (T x H x W x 3, uint8) to a video file, atomically.

    Args:
        path: final file name; its extension chooses the container (``.avi`` for MJPG).
        frames: the frames, RGB.
        fps: frame rate stored in the file.
        codec: FourCC.

    Raises:
        GestDrakeError: if OpenCV cannot open a writer for this codec and file.
    """
    frames = np.asarray(frames)
    if frames.ndim != 4 or frames.shape[-1] != 3 or frames.dtype != np.uint8 or len(frames) == 0:
        raise ValueError(f"frames must be a non-empty T x H x W x 3 uint8 array, not {frames.shape} {frames.dtype}")
    height, width = frames.shape[1:3]
    fourcc = cv2.VideoWriter_fourcc(*codec)
    # OpenCV's writer reports no error on a full disk: reopen the file and count its frames.
    with atomic_path(path, verify=lambda temp: _check_frame_count(temp, len(frames))) as temp:
        # OpenCV's own Motion-JPEG writer honours the quality setting (FFmpeg's ignores it) and is
        # always built in; other codecs go to whatever backend supports them.
        backends = [cv2.CAP_OPENCV_MJPEG, cv2.CAP_ANY] if codec == "MJPG" else [cv2.CAP_ANY]
        writer = None
        for backend in backends:
            writer = cv2.VideoWriter(str(temp), backend, fourcc, float(fps), (int(width), int(height)))
            if writer.isOpened():
                break
        if writer is None or not writer.isOpened():
            raise GestDrakeError(f"OpenCV cannot write {codec} video to {path}; is opencv-python installed with "
                                 "video support?")
        writer.set(cv2.VIDEOWRITER_PROP_QUALITY, VIDEO_QUALITY)  # ignored where unsupported
        try:
            for frame in frames:
                writer.write(cv2.cvtColor(frame, cv2.COLOR_RGB2BGR))
        finally:
            writer.release()


def _check_frame_count(path: Path, expected: int) -> None:
    """Raises ValueError unless the video at ``path`` holds ``expected`` frames (grabbed, not decoded)."""
    capture = cv2.VideoCapture(str(path))
    count = 0
    try:
        while capture.isOpened() and capture.grab():
            count += 1
    finally:
        capture.release()
    if count != expected:
        raise ValueError(f"{count} of its {expected} frames read back")


def read_video(path: os.PathLike | str) -> np.ndarray:
    """Reads every frame of a video file as RGB (T x H x W x 3, uint8).

    Raises:
        GestDrakeError: if the file is missing or holds no readable frame.
    """
    path = Path(path)
    if not path.is_file():
        raise GestDrakeError(f"{path} does not exist")
    capture = cv2.VideoCapture(str(path))
    frames = []
    try:
        while capture.isOpened():
            ok, frame = capture.read()
            if not ok:
                break
            frames.append(cv2.cvtColor(frame, cv2.COLOR_BGR2RGB))
    finally:
        capture.release()
    if not frames:
        raise GestDrakeError(f"{path} is not a readable video (truncated or corrupt?); delete it and write it again")
    return np.stack(frames)


def video_fps(path: os.PathLike | str, default: float = 30.0) -> float:
    """The frame rate a video file declares, or ``default`` when it declares none (or nonsense)."""
    capture = cv2.VideoCapture(str(path))
    try:
        fps = float(capture.get(cv2.CAP_PROP_FPS))
    finally:
        capture.release()
    return fps if np.isfinite(fps) and 1.0 <= fps <= 1000.0 else float(default)


def check_colour_frames(frames: np.ndarray, name: str = "video") -> np.ndarray:
    """Validates frames for the perception chain: RGB uint8, T x H x W x 3, at least one frame, in colour.

    Args:
        frames: the frames (a T x H x W greyscale array is refused: hand segmentation needs colour).
        name: how the error messages name the source (a file name, say).

    Returns:
        The frames as a C-contiguous uint8 array.

    Raises:
        GestDrakeError: with one line naming ``name`` and what is wrong.
    """
    frames = np.asarray(frames)
    if frames.ndim == 3 or (frames.ndim == 4 and frames.shape[-1] == 1):
        raise GestDrakeError(f"{name} is greyscale (shape {frames.shape}); the hand segmenter needs colour frames")
    if frames.ndim != 4 or frames.shape[-1] not in (3, 4):
        raise GestDrakeError(f"{name} must be T x H x W x 3 RGB frames, not shape {frames.shape}")
    if frames.dtype != np.uint8:
        raise GestDrakeError(f"{name} must hold uint8 frames, not {frames.dtype}")
    if len(frames) == 0:
        raise GestDrakeError(f"{name} has no frames")
    if frames.shape[1] < 16 or frames.shape[2] < 16:
        raise GestDrakeError(f"{name} frames are {frames.shape[2]}x{frames.shape[1]}; at least 16x16 is needed")
    frames = np.ascontiguousarray(frames[..., :3])
    sample = frames[:: max(1, len(frames) // 8)].astype(np.int16)
    if not np.any(sample[..., 0] != sample[..., 1]) and not np.any(sample[..., 1] != sample[..., 2]):
        raise GestDrakeError(f"{name} is greyscale (its red, green and blue channels are equal); "
                             "the hand segmenter needs colour")
    return frames


def _colour_sample_is_grey(frames: np.ndarray) -> bool:
    sample = frames.astype(np.int16)
    return not np.any(sample[..., 0] != sample[..., 1]) and not np.any(sample[..., 1] != sample[..., 2])


def _frame_count(path: Path) -> int:
    """The number of decodable frames: the count the container declares, checked by seeking to its last
    frame (cheap), or else counted by grabbing every frame."""
    capture = cv2.VideoCapture(str(path))
    try:
        declared = int(capture.get(cv2.CAP_PROP_FRAME_COUNT))
        if declared > 0 and capture.set(cv2.CAP_PROP_POS_FRAMES, declared - 1) and capture.grab() \
                and not capture.grab():
            return declared
    finally:
        capture.release()
    capture = cv2.VideoCapture(str(path))
    try:
        count = 0
        while capture.grab():
            count += 1
        return count
    finally:
        capture.release()


class VideoFrames:
    """The frames of a video file, decoded as they are asked for (RGB, H x W x 3 uint8).

    Frames are decoded in order from the start of the file (the result is that of :func:`read_video`,
    frame for frame); the last ``buffer`` frames are kept, so asking again for a recent frame costs
    nothing, and asking for an earlier one reopens the file and decodes up to it. Memory: ``buffer``
    frames.

    Raises:
        GestDrakeError: the file is missing, holds no readable frame, is greyscale or too small (the
            checks of :func:`check_colour_frames`), or (from :meth:`frame`) a frame cannot be decoded.
    """

    def __init__(self, path: os.PathLike | str, buffer: int = 4):
        self._capture = None
        self.path = Path(path)
        if not self.path.is_file():
            raise GestDrakeError(f"{self.path} does not exist")
        self.name = str(path)
        self._buffer_size = max(1, int(buffer))
        self._capture = None
        self._next = 0
        self._buffer: OrderedDict[int, np.ndarray] = OrderedDict()
        self.num_frames = _frame_count(self.path)
        if self.num_frames == 0:
            raise GestDrakeError(f"{self.path} is not a readable video (truncated or corrupt?); delete it and "
                                 "write it again")
        first = self.frame(0)
        self.height, self.width = first.shape[:2]
        check_colour_frames(first[None] if not _colour_sample_is_grey(first) else self._sample(), self.name)

    def _sample(self) -> np.ndarray:
        """The frames :func:`check_colour_frames` samples of a whole video (decoded for the colour check,
        only when the first frame is grey)."""
        wanted = set(range(0, self.num_frames, max(1, self.num_frames // 8)))
        capture = cv2.VideoCapture(str(self.path))
        sample = []
        try:
            for k in range(max(wanted) + 1):
                ok, frame = capture.read()
                if not ok:
                    break
                if k in wanted:
                    sample.append(cv2.cvtColor(frame, cv2.COLOR_BGR2RGB))
        finally:
            capture.release()
        return np.stack(sample)

    def reopened(self) -> "VideoFrames":
        """Another reader of the same file (its own position and buffer)."""
        other = object.__new__(VideoFrames)
        other.__dict__.update(self.__dict__, _capture=None, _next=0, _buffer=OrderedDict())
        return other

    def frame(self, index: int) -> np.ndarray:
        """Frame ``index`` (0 <= index < num_frames), RGB; do not modify it."""
        frame = self._buffer.get(index)
        if frame is not None:
            return frame
        if not 0 <= index < self.num_frames:
            raise IndexError(f"{self.name} has frames 0 to {self.num_frames - 1}, not {index}")
        if self._capture is None or index < self._next:
            self.close()
            self._capture = cv2.VideoCapture(str(self.path))
            self._next = 0
        while self._next <= index:
            ok, bgr = self._capture.read()
            if not ok:
                raise GestDrakeError(f"{self.name}: frame {self._next} of {self.num_frames} cannot be decoded "
                                     "(truncated or corrupt?)")
            self._buffer[self._next] = cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)
            if len(self._buffer) > self._buffer_size:
                self._buffer.popitem(last=False)
            self._next += 1
        return self._buffer[index]

    def close(self) -> None:
        if self._capture is not None:
            self._capture.release()
            self._capture = None

    def __del__(self):
        if getattr(self, "_capture", None) is not None:
            self._capture.release()


# Largest frames a job reads (4K UHD): beyond it the perception's working set alone outgrows a laptop.
MAX_VIDEO_SIZE = (3840, 2160)


def check_video_file(path: os.PathLike | str, argument: str | None = "video") -> tuple[int, int, int]:
    """Checks a video given by the user before any work: a readable file and frames within
    :data:`MAX_VIDEO_SIZE` (the jobs stream its frames, see :class:`VideoFrames`, so its length is free).

    Returns:
        (width, height, frame count as the file declares it; 0 when it declares none).

    Raises:
        InvalidArgument (with ``argument``) or GestDrakeError: one line naming ``path``.
    """
    from gest_drake.errors import InvalidArgument
    from gest_drake.store import check_input_file

    path = check_input_file(path, argument, "video file")

    def refuse(problem: str) -> GestDrakeError:
        return InvalidArgument(argument, problem) if argument else GestDrakeError(problem)

    capture = cv2.VideoCapture(str(path))
    try:
        if not capture.isOpened():
            raise refuse(f"{path} is not a readable video (truncated or corrupt?)")
        width, height = int(capture.get(cv2.CAP_PROP_FRAME_WIDTH)), int(capture.get(cv2.CAP_PROP_FRAME_HEIGHT))
        count = max(0, int(capture.get(cv2.CAP_PROP_FRAME_COUNT)))
    finally:
        capture.release()
    if width > MAX_VIDEO_SIZE[0] or height > MAX_VIDEO_SIZE[1]:
        raise refuse(f"{path} has {width}x{height} frames; at most {MAX_VIDEO_SIZE[0]}x{MAX_VIDEO_SIZE[1]} are read")
    return width, height, count
