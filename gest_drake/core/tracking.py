"""The hand-tracker interface, and its implementations: SSGA-1 and the ground truth's mask.

A tracker turns frames into hand observations, one frame at a time, with its memory held in an explicit,
immutable state (so a Drake LeafSystem keeps it in its context and the same frames give the same
observations):

- ``initial_state()``: the state before the first frame.
- ``step(frame_rgb, state) -> (HandObservation, next_state)``: one H x W x 3 uint8 RGB frame; ``state``
  is not modified. The observation (gest_drake.core.hand.HandObservation) is what every later stage
  reads: ``found``, ``centroid`` (image frame: x right, y up, origin at the image centre, px; never NaN),
  ``area`` (mask pixels) and ``mask`` (H x W bool).

:class:`SSGA1Tracker` adapts gest_drake.core.hand.HandTracker (seed 001, sec. 2.1), the default.
:class:`MaskTracker` reads hand masks that are known already (the truth of a synthetic take): a second
tracker, for measuring how much of an error is the tracker's. A tracker of your own needs only the two
methods; :class:`gest_drake.core.perception.PerceptionConfig` says which one every job uses.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any, Protocol, runtime_checkable

import cv2
import numpy as np

from gest_drake.core.camera import pixel_to_image
from gest_drake.core.hand import ColourModel, HandConfig, HandObservation, HandTracker
from gest_drake.errors import GestDrakeError, InvalidArgument


@runtime_checkable
class Tracker(Protocol):
    """What the hand segmenter (gest_drake.systems.perception.HandSegmenter) needs of a tracker."""

    def initial_state(self) -> Any:
        """The state before the first frame (treated as immutable)."""

    def step(self, frame_rgb: np.ndarray, state: Any) -> tuple[HandObservation, Any]:
        """One frame: its observation and the next state (``state`` unchanged)."""


def grey_frame(frame_rgb: np.ndarray) -> np.ndarray:
    """The H x W uint8 grey image of an RGB frame, as the trackers and the affine flow see it."""
    return cv2.cvtColor(np.ascontiguousarray(frame_rgb[..., :3]), cv2.COLOR_RGB2GRAY)


class SSGA1Tracker:
    """SSGA-1 (gest_drake.core.hand.HandTracker) behind the :class:`Tracker` interface.

    Args:
        config: its parameters (HandConfig; None: the defaults).
        colour: the target colour model (None: skin).
        seed: seed of its randomness.
    """

    def __init__(self, config: HandConfig | None = None, colour: ColourModel | None = None, seed: int = 0):
        self.tracker = HandTracker(config, colour, seed)

    def initial_state(self):
        return self.tracker.initial_state()

    def initial_state_with_face(self, face, searched: bool):
        """The state before the first frame when its face was looked for beforehand (optional; the segmenter
        hands over what its working view found, so the first frame is not searched twice): ``face`` a
        gest_drake.core.face.FaceBox in the tracker's frames' pixel coordinates, or None."""
        return self.tracker.initial_state(face, searched)

    def step(self, frame_rgb: np.ndarray, state) -> tuple[HandObservation, Any]:
        return self.tracker.step(frame_rgb, state)

    @staticmethod
    def person(state):
        """The person's face (gest_drake.core.face.FaceBox, pixel coordinates of the frames given) after the
        frames so far, or None: optional, the segmenter's ``body`` output reads it."""
        return state.face

    @staticmethod
    def grey(state) -> np.ndarray | None:
        """The grey image of the last frame stepped (optional: saves the segmenter converting it again)."""
        return state.previous_grey


def observation_of_mask(mask: np.ndarray) -> HandObservation:
    """A HandObservation of a known hand mask: found when it has a pixel, centroid in the image frame."""
    mask = np.asarray(mask, bool)
    height, width = mask.shape
    area = int(mask.sum())
    if not area:
        return HandObservation.not_found(height, width)
    rows, cols = np.nonzero(mask)
    centroid = pixel_to_image(cols.mean(), rows.mean(), width, height)
    return HandObservation(True, np.asarray(centroid, float), area, mask.copy())


class MaskTracker:
    """A tracker that knows the answer: frame k's hand is ``masks[k]`` (T x H x W bool), e.g. the
    ``hand_mask`` truth of a synthetic take. Its state is the index of the next frame; frames past the
    end are refused."""

    def __init__(self, masks: np.ndarray, name: str = "masks"):
        masks = np.asarray(masks)
        if masks.ndim != 3 or len(masks) == 0:
            raise InvalidArgument("masks", f"must be T x H x W hand masks, not shape {masks.shape}")
        self.masks = masks.astype(bool, copy=False)
        self.name = name

    @classmethod
    def of_take(cls, video: os.PathLike | str) -> "MaskTracker":
        """The truth of a dataset video: DATASET/videos/<id>.avi -> DATASET/truth/<id>.npz's hand_mask."""
        video = Path(video)
        truth = video.parent.parent / "truth" / f"{video.stem}.npz"
        if not truth.is_file():
            raise GestDrakeError(f"{video}: no ground truth at {truth} (MaskTracker needs a dataset take)")
        with np.load(truth, allow_pickle=False) as arrays:
            return cls(arrays["hand_mask"], name=str(truth))

    def initial_state(self) -> int:
        return 0

    def step(self, frame_rgb: np.ndarray, state: int) -> tuple[HandObservation, int]:
        if state >= len(self.masks):
            raise GestDrakeError(f"{self.name} holds {len(self.masks)} masks; frame {state} has none")
        if frame_rgb.shape[:2] != self.masks.shape[1:]:
            raise GestDrakeError(f"{self.name}: masks are {self.masks.shape[2]}x{self.masks.shape[1]}, the frames "
                                 f"{frame_rgb.shape[1]}x{frame_rgb.shape[0]}")
        return observation_of_mask(self.masks[state]), state + 1
