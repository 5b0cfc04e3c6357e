"""Video files as RGB frame arrays (OpenCV), written atomically.

Frames are RGB, T x H x W x 3 uint8, as the renderer and Drake's ImageRgba8U hold them; OpenCV's BGR
order stays inside this module.
"""

from __future__ import annotations

import os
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
