"""Running the perception diagram over videos: one video, or many takes of a dataset in parallel.

An observation is the dict :func:`gest_drake.diagrams.run_perception` returns (per frame: found,
centroid, area, theta, histogram, direction; plus fps and image_size). Parallel runs use worker
processes started with "spawn" and give exactly the serial result: every video is observed with the
same tracker seed, so a take's observation does not depend on the other videos, their order or the
number of jobs.
"""

from __future__ import annotations

import concurrent.futures
import multiprocessing
import os
import signal
import sys
from typing import Sequence

import numpy as np

from gest_drake.errors import InvalidArgument

def observe_frames(frames: np.ndarray, fps: float, seed: int = 0, name: str = "video") -> dict:
    """Observes in-memory RGB frames (T x H x W x 3 uint8) with the perception diagram."""
    from gest_drake.diagrams import build_perception_diagram, run_perception
    from gest_drake.systems.video_source import VideoSource

    return run_perception(build_perception_diagram(VideoSource(frames, fps, name=name), seed=seed))


def observe_video(path: os.PathLike | str, seed: int = 0, progress: bool = False) -> dict:
    """Observes a video file (its own frame rate) with the perception diagram."""
    from gest_drake.diagrams import build_perception_diagram, run_perception
    from gest_drake.systems.video_source import VideoSource

    return run_perception(build_perception_diagram(VideoSource.from_file(path), seed=seed), progress=progress)


def _observe_job(path: str, seed: int) -> dict:
    return observe_video(path, seed=seed)


def _ignore_interrupts() -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def observe_videos(paths: Sequence[os.PathLike | str], seed: int = 0, jobs: int = 1, progress: bool = True,
                   desc: str = "observing") -> list[dict]:
    """Observes several videos, in parallel over ``jobs`` processes; results in the order of ``paths``.

    Every video is observed with tracker seed ``seed``, so the result does not depend on ``jobs`` or on
    which other videos are in the call.
    """
    from tqdm import tqdm

    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
        raise InvalidArgument("jobs", f"must be an integer >= 1, not {jobs!r}")
    paths = [str(path) for path in paths]
    results: list[dict | None] = [None] * len(paths)
    bar = tqdm(total=len(paths), desc=desc, unit="video", disable=not progress, file=sys.stderr)
    try:
        if jobs == 1 or len(paths) <= 1:
            for i, path in enumerate(paths):
                results[i] = _observe_job(path, seed)
                bar.update()
        else:
            context = multiprocessing.get_context("spawn")  # pydrake is not fork-safe once threads run
            with concurrent.futures.ProcessPoolExecutor(max_workers=min(jobs, len(paths)), mp_context=context,
                                                        initializer=_ignore_interrupts) as executor:
                futures = {executor.submit(_observe_job, path, seed): i for i, path in enumerate(paths)}
                try:
                    for future in concurrent.futures.as_completed(futures):
                        results[futures[future]] = future.result()
                        bar.update()
                except BaseException:
                    executor.shutdown(wait=True, cancel_futures=True)
                    raise
    finally:
        bar.close()
    return results  # type: ignore[return-value]

