"""The hand tracker on rendered takes, against the render's truth: how many frames the tracker (SSGA-1,
gest_drake.core.hand, as the perception chain runs it) finds the hand on, how many it is within one hand
size of the rendered hand on, how many it sits on the face instead, and how many it knows the person's
face on (the face calibrates the skin colour, is left out of the search and tells the arm from the hand).

Why: the classifier learns from rendered realistic takes (``gest-drake dataset --realism``) and is used
on real footage, where the tracker is within one hand width of the hand on ~94% of the moving frames
(``gest-drake bench tracker-real``). Where it is not on rendered takes, their features describe forearms,
walls or nothing. ``gest-drake bench tracker-rendered`` renders a few realistic takes and prints these
figures; ``examples/track_rendered.py DATASET`` measures a dataset already rendered.

Per frame where the hand is visible (truth ``hand_area_px`` > 0), with the hand size s = sqrt(hand_area_px):
- found: the tracker reports a hand;
- within one hand size: found and its centroid within s of the rendered hand's centre (``hand_px``);
- on the face: found, farther than s from the hand and within half a face width of the face's centre
  (face width from ``face_area_px``, the face ellipse's 0.15 x 0.22 m);
- face known: the tracker has found the face (any frame, visible hand or not);
- moving: the rendered hand moves by more than half a hand size within half a second either side of the
  frame (the rest of the visible frames are rest frames: the hand hanging at the start of most realistic
  takes, which the causal tracker lets go of by design, as on the real clips' rest frames).
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np

# The face ellipse's area over its width squared (0.15 m wide, 0.22 m high: pi/4 x 0.22/0.15).
_FACE_AREA_PER_WIDTH2 = np.pi / 4 * 0.22 / 0.15


@dataclass(frozen=True)
class TrackFigures:
    """Tracker against the render's truth over some takes.

    Attributes:
        takes: how many takes.
        frames: frames with the hand visible.
        found: share of them with a hand found.
        within_one: share with the track within one hand size of the rendered hand.
        on_face: how many of them the track sits on the face.
        face_known: share of all frames on which the tracker knows the face.
        moving: how many of the visible frames the hand moves on.
        moving_within_one: share of those with the track within one hand size.
    """

    takes: int
    frames: int
    found: float
    within_one: float
    on_face: int
    face_known: float
    moving: int = 0
    moving_within_one: float = float("nan")

    def to_json(self) -> dict:
        return dict(takes=self.takes, frames=self.frames, found=self.found, within_one=self.within_one,
                    on_face=self.on_face, face_known=self.face_known, moving=self.moving,
                    moving_within_one=self.moving_within_one)


@dataclass(frozen=True)
class TakeTrack:
    """Per frame of one take: found, within one hand size, on the face, hand visible, face known, hand moving
    (T bool each)."""

    found: np.ndarray
    within_one: np.ndarray
    on_face: np.ndarray
    visible: np.ndarray
    face_known: np.ndarray
    moving: np.ndarray


def track_take(frames: np.ndarray, truth: dict, seed: int = 0) -> TakeTrack:
    """Runs the tracker over a take's frames (T x H x W x 3 RGB uint8) as the perception chain does (its
    working view: gest_drake.core.view.choose_view of the first frame) and compares it with ``truth`` (the
    take's truth arrays: hand_px, hand_area_px, face_px, face_area_px; image frame, input px)."""
    from gest_drake.core.hand import HandTracker
    from gest_drake.core.opencv_threads import one_thread
    from gest_drake.core.view import choose_view

    frames = np.asarray(frames)
    height, width = frames.shape[1:3]
    view = choose_view(frames[0], width, height)
    tracker = HandTracker(seed=seed)
    state = tracker.initial_state(None if view.face is None else view.face_to_working(view.face), True)
    found = np.zeros(len(frames), bool)
    centroid = np.zeros((len(frames), 2))
    face_known = np.zeros(len(frames), bool)
    with one_thread():
        for k, frame in enumerate(frames):
            obs, state = tracker.step(view.working_rgb(frame), state)
            found[k] = obs.found
            if obs.found:
                centroid[k] = obs.centroid if view.identity else view.point_to_input(obs.centroid)
            face_known[k] = state.face is not None
    return compare(found, centroid, face_known, truth, float(truth["fps"]) if "fps" in truth else 30.0)


def compare(found: np.ndarray, centroid: np.ndarray, face_known: np.ndarray, truth: dict,
            fps: float = 30.0) -> TakeTrack:
    """A track (found (T,), centroid (T, 2) in the image frame, input px; face_known (T,)) against a take's
    truth arrays (hand_px, hand_area_px, face_px, face_area_px) at ``fps``, by the rules of the module doc."""
    found = np.asarray(found, bool)
    centroid = np.asarray(centroid, float)
    area = np.asarray(truth["hand_area_px"], float)
    visible = area > 0
    size = np.sqrt(np.maximum(area, 1.0))
    error = np.hypot(*(centroid - np.asarray(truth["hand_px"], float)).T)
    within = found & visible & (error <= size)
    face_width = np.sqrt(np.asarray(truth["face_area_px"], float) / _FACE_AREA_PER_WIDTH2)
    face_distance = np.hypot(*(centroid - np.asarray(truth["face_px"], float)).T)
    on_face = found & visible & ~within & (face_distance <= 0.5 * face_width)
    hand = np.asarray(truth["hand_px"], float)
    half = max(int(round(0.5 * fps)), 1)
    # each frame's window of frames k - half .. k + half, the ends padded with the first / last frame (already
    # in the shortened windows there, so the farthest point is the same)
    padded = np.pad(hand, ((half, half), (0, 0)), mode="edge")
    windows = np.lib.stride_tricks.sliding_window_view(padded, 2 * half + 1, axis=0)  # (T, 2, window)
    moving = np.hypot(*(windows - hand[:, :, None]).transpose(1, 0, 2)).max(axis=1) > 0.5 * size
    return TakeTrack(found & visible, within, on_face, visible, np.asarray(face_known, bool), moving & visible)


def figures(tracks: list[TakeTrack]) -> TrackFigures:
    """The figures over the takes' frames (see the module doc)."""
    visible = sum(int(t.visible.sum()) for t in tracks)
    frames = sum(len(t.visible) for t in tracks)

    def share(count: int, total: int) -> float:
        return count / total if total else float("nan")

    moving = sum(int(t.moving.sum()) for t in tracks)
    return TrackFigures(len(tracks), visible, share(sum(int(t.found.sum()) for t in tracks), visible),
                        share(sum(int(t.within_one.sum()) for t in tracks), visible),
                        sum(int(t.on_face.sum()) for t in tracks),
                        share(sum(int(t.face_known.sum()) for t in tracks), frames), moving,
                        share(sum(int((t.within_one & t.moving).sum()) for t in tracks), moving))


def measure_dataset(dataset_dir: os.PathLike | str, take_ids: list[str] | None = None,
                    seed: int = 0) -> tuple[TrackFigures, dict[str, TrackFigures]]:
    """The tracker against the truth of a rendered dataset's takes (all of them, or ``take_ids``): the figures
    over all their frames and per take.

    Raises:
        GestDrakeError: if a take is unknown or incomplete (gest_drake.demonstrator.dataset.load_take).
    """
    from gest_drake.demonstrator.dataset import load_take, read_manifest

    ids = take_ids if take_ids is not None else [entry["id"] for entry in read_manifest(dataset_dir)["takes"]]
    per_take = {}
    tracks = []
    for take_id in ids:
        frames, truth = load_take(dataset_dir, take_id)
        track = track_take(frames, truth, seed)
        tracks.append(track)
        per_take[take_id] = figures([track])
    return figures(tracks), per_take
