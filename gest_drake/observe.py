"""Running the perception diagram over videos: one video, or many takes of a dataset in parallel.

An observation is the dict :func:`gest_drake.diagrams.run_perception` returns (per frame: found,
centroid, area, theta, histogram, direction; plus fps and image_size). Parallel runs use worker
processes started with "spawn" and give exactly the serial result: every video is observed with the
same tracker seed, so a take's observation does not depend on the other videos, their order or the
number of jobs.
"""

from __future__ import annotations

import os
from typing import Sequence

import numpy as np

from gest_drake.errors import InvalidArgument


def observe_frames(frames: np.ndarray, fps: float, seed: int = 0, name: str = "video", hand_config=None) -> dict:
    """Observes in-memory RGB frames (T x H x W x 3 uint8) with the perception diagram (``hand_config``: a
    gest_drake.core.hand.HandConfig, None for the defaults)."""
    from gest_drake.diagrams import build_perception_diagram, run_perception
    from gest_drake.systems.video_source import VideoSource

    return run_perception(build_perception_diagram(VideoSource(frames, fps, name=name), hand_config, seed=seed))


def observe_video(path: os.PathLike | str, seed: int = 0, progress: bool = False) -> dict:
    """Observes a video file (its own frame rate) with the perception diagram."""
    from gest_drake.diagrams import build_perception_diagram, run_perception
    from gest_drake.systems.video_source import VideoSource

    return run_perception(build_perception_diagram(VideoSource.from_file(path), seed=seed), progress=progress)


def _observe_job(path: str, seed: int) -> dict:
    return observe_video(path, seed=seed)


def observe_videos(paths: Sequence[os.PathLike | str], seed: int = 0, jobs: int = 1, progress: bool = True,
                   desc: str = "observing") -> list[dict]:
    """Observes several videos, in parallel over ``jobs`` processes; results in the order of ``paths``.

    Every video is observed with tracker seed ``seed``, so the result does not depend on ``jobs`` or on
    which other videos are in the call.
    """
    from gest_drake.parallel import map_in_processes

    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
        raise InvalidArgument("jobs", f"must be an integer >= 1, not {jobs!r}")
    return map_in_processes(_observe_job, [(str(path), seed) for path in paths], jobs, progress, desc, "video")

