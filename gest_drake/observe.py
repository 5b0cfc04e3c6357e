"""Running the perception diagram over videos: one video, or many takes of a dataset in parallel.

Every function takes a gest_drake.core.perception.PerceptionConfig (the colour model, tracker and
settings; default: PerceptionConfig()) and reads frames as it goes (a video file is streamed).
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

from gest_drake.core.perception import PerceptionConfig
from gest_drake.errors import GestDrakeError, InvalidArgument


def observe(source, perception: PerceptionConfig | None = None, seed: int | None = None, keep_mst: bool = False,
            progress: bool = False, offline=None) -> dict:
    """Observes any frame source (gest_drake.sources) or video file with the perception diagram.

    Args:
        source: a frame source or a video file's path (streamed).
        perception: the perception settings and tracker (default: PerceptionConfig()).
        seed: the tracker's seed, in place of ``perception.seed``.
        keep_mst, progress: see gest_drake.diagrams.run_perception.
        offline: a gest_drake.core.backtrack.BacktrackConfig (or True for its defaults) to add the offline
            hand track of a recorded source (:func:`offline_hand`) under ``offline_hand`` (T x 4: found, x,
            y, area, as the causal ``found``/``centroid``/``area``) and ``offline_source`` (T: where each frame
            came from, gest_drake.core.backtrack.SOURCES). The observation's ``found``, ``centroid``,
            ``area`` and everything computed from the hand (theta, histogram, features) stay the causal
            tracker's; ``hand_track`` says so ("causal"; without ``offline`` there is no such key and they are
            the causal tracker's as well). :func:`with_offline_hand` swaps them.
    """
    from gest_drake.diagrams import (build_perception_diagram, observation_from_records, perception_readers,
                                     record_frames, run_perception)
    from gest_drake.sources import as_frame_source

    source = as_frame_source(source)
    built = build_perception_diagram(source, perception, seed)
    if offline is None or offline is False:
        return run_perception(built, keep_mst=keep_mst, progress=progress)
    _check_offline_source(source, perception)
    # The diagram's causal track (the tracker's observation and state on every frame) is the offline pass's
    # forward pass: recorded here, not run again. A frame without a hand starts no segment, so its tracker
    # state is let go (the last frame's is kept: the offline pass reads the face and colour found by then).
    steps = []

    def record_step(context) -> np.ndarray:
        if steps and not steps[-1][0].found:
            steps[-1] = (steps[-1][0], None)
        steps.append(built.segmenter.last_step(context))
        return np.zeros(0)

    readers = perception_readers(built.diagram, keep_mst)
    readers["tracker_step"] = record_step
    records = record_frames(built.diagram, built.fps, built.num_frames, readers, progress)
    observation = observation_from_records(records, built.fps, built.image_size)
    observation["hand_track"] = "causal"
    track = offline_hand(source, perception, seed, None if offline is True else offline, causal=steps)
    observation["offline_hand"] = track.hand_state()
    observation["offline_source"] = track.source.astype(np.int8)
    return observation


def _check_offline_source(source, perception: PerceptionConfig | None) -> None:
    """Raises GestDrakeError unless the offline hand track can be made of ``source`` with ``perception``."""
    from gest_drake.sources import FrameArray, VideoFile

    if (perception or PerceptionConfig()).tracker is not None:
        raise GestDrakeError("the offline hand track runs SSGA-1 (the default tracker), not a tracker of "
                             "perception.tracker")
    if not isinstance(source, (VideoFile, FrameArray)):
        raise GestDrakeError(f"{getattr(source, 'name', source)}: the offline hand track needs a recorded video "
                             "(a file or frames in memory), not a live source")


def offline_hand(source, perception: PerceptionConfig | None = None, seed: int | None = None, backtrack=None,
                 causal=None):
    """The offline hand track of a recorded source (gest_drake.core.backtrack.offline_track: the causal
    SSGA-1 track run backwards from the performing hand and held where it rests), with the perception
    chain's tracker settings, seed and working view. Reads the frames again (all in memory).

    Args:
        source: a video file's path, a gest_drake.sources.VideoFile or FrameArray.
        perception, seed: as :func:`observe`'s.
        backtrack: a gest_drake.core.backtrack.BacktrackConfig (default: its defaults).
        causal: the causal pass of the perception diagram built of the same source, perception and seed
            (per frame, HandSegmenter.last_step: :func:`observe` records it), or None to run it here.

    Raises:
        GestDrakeError: a source that is not recorded (a live camera, the simulated camera) or a tracker
            other than SSGA-1 (``perception.tracker``).
    """
    from gest_drake.core.backtrack import offline_track
    from gest_drake.diagrams import working_view
    from gest_drake.sources import VideoFile, as_frame_source
    from gest_drake.video import read_video

    perception = perception or PerceptionConfig()
    source = as_frame_source(source)
    _check_offline_source(source, perception)
    frames = read_video(source.path) if isinstance(source, VideoFile) else source.frames
    colour = None if isinstance(perception.colour, str) and perception.colour == "skin" else perception.colour_model()
    return offline_track(frames, perception.hand, perception.seed if seed is None else seed,
                         working_view(source, perception), colour, backtrack, causal)


def with_offline_hand(observation: dict) -> dict:
    """A copy of ``observation`` whose ``found``, ``centroid`` and ``area`` are its offline hand track
    (``offline_hand``, from :func:`observe` with ``offline``), ``hand_track`` "offline". theta, histogram and
    direction stay the causal chain's (the flow is computed in the causal hand's mask).

    Raises:
        GestDrakeError: the observation has no ``offline_hand``.
    """
    if "offline_hand" not in observation:
        raise GestDrakeError("the observation has no offline hand track (observe with offline=True)")
    hand = np.asarray(observation["offline_hand"], float)
    out = dict(observation)
    out["found"] = hand[:, 0] > 0.5
    out["centroid"] = hand[:, 1:3].copy()
    out["area"] = hand[:, 3].copy()
    out["hand_track"] = "offline"
    return out


def check_hand_found(observation: dict, name) -> None:
    """Raises GestDrakeError (one line naming ``name``) when the hand was found on no frame: a clip with no
    person in view, or a colour model that does not match the hand (skin against a glove)."""
    found = np.asarray(observation["found"], bool)
    if not found.any():
        raise GestDrakeError(f"no hand (no person) was found in {name} on any of its {found.size} frames: is a "
                             "person with a bare hand (or, with --glove, the blue glove) in view?")


def face_fallback_line(observation: dict, name) -> str | None:
    """One line saying which fallback was used when the person's face was never found (the perception
    chain reports the face per frame in ``body``, gest_drake.systems.perception; None when a face was found
    or the chain reports none): the tracker's default skin colour, not calibrated on a face, and the
    imitation's body unit from the hand's width."""
    body = observation.get("body")
    if body is None or np.asarray(body).size == 0:
        return None
    if np.any(np.asarray(body)[:, 0] > 0.5):
        return None
    return (f"{name}: no face found on any frame: the hand tracker used its default skin colour (not "
            "calibrated on a face) and body units are the tracked hand's width")


def observe_frames(frames: np.ndarray, fps: float, seed: int | None = None, name: str = "video", hand_config=None,
                   perception: PerceptionConfig | None = None) -> dict:
    """Observes in-memory RGB frames (T x H x W x 3 uint8) with the perception diagram (``hand_config``: a
    gest_drake.core.hand.HandConfig in place of ``perception.hand``)."""
    from gest_drake.sources import FrameArray

    perception = perception or PerceptionConfig()
    if hand_config is not None:
        perception = perception.replace(hand=hand_config)
    return observe(FrameArray(frames, fps, name=name), perception, seed)


def observe_video(path: os.PathLike | str, seed: int | None = None, progress: bool = False,
                  perception: PerceptionConfig | None = None) -> dict:
    """Observes a video file (streamed, at its own frame rate) with the perception diagram."""
    from gest_drake.sources import VideoFile

    return observe(VideoFile(path), perception, seed, progress=progress)


def _observe_job(video, seed: int | None, perception: PerceptionConfig | None) -> dict:
    """One video in a worker: ``video`` a gest_drake.cluster.file_payload (a path, or the file's bytes)."""
    from gest_drake.cluster import local_file

    with local_file(video) as path:
        return observe_video(path, seed=seed, perception=perception)


def observe_videos(paths: Sequence[os.PathLike | str], seed: int | None = None, jobs: int = 1,
                   progress: bool = True, desc: str = "observing",
                   perception: PerceptionConfig | None = None, executor=None) -> list[dict]:
    """Observes several videos, in parallel over ``jobs`` processes (or on ``executor``, a
    gest_drake.cluster executor, when given: a Dask cluster's workers receive the videos' bytes); results
    in the order of ``paths``.

    Every video is observed with the same settings (``perception``, tracker seed ``seed`` in place of
    its own when given), so the result does not depend on ``jobs``, the executor or on which other videos
    are in the call.
    """
    from gest_drake.cluster import executor_for, file_payload

    if executor is None and (isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1):
        raise InvalidArgument("jobs", f"must be an integer >= 1, not {jobs!r}")
    with executor_for(executor, jobs, tasks=len(paths)) as executor:
        return executor.map(_observe_job, [(file_payload(path, executor), seed, perception) for path in paths],
                            progress, desc, "video")
