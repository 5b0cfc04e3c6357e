"""The hand tracker measured against hand annotations of the shared real clips (issue 14, item 3).

The annotations (``tests/data/real_hand_points.csv``, how they were made: ``tests/data/README.md``) give the
performing hand's palm centre on every 5th frame of the 20 clips of ``dynamic-gestures``, in the image
frame (x right, y up, origin at the image centre, pixels; ``gest_drake.core.camera``), with the hand's width
in pixels; ``tests/data/real_face_boxes.csv`` gives each clip's face box in the same frame.

Where the clips are: the folder in the environment variable ``GEST_DRAKE_REAL_DATA`` (the folder that holds
``dynamic-gestures/``), otherwise ``../shared/data/real`` beside the checkout.

Figures per condition (the clips' four folders) and overall, on the visible annotated frames:

- found: share of them on which the tracker reports a hand;
- median / p90 error: the tracked centroid's distance to the annotation in hand widths, over the found ones;
- within 1 hand width: share of the visible annotated frames (found or not) whose error is at most one
  hand width;
- on the face: frames of the clip (all of them, not only the annotated ones) whose tracked centroid lies
  inside the clip's face box.

The same figures on the subset where the hand is not hanging at rest by the side (``at_rest`` 0: the
gesture is under way) are reported as "moving".
"""

from __future__ import annotations

import csv
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np

from gest_drake.errors import GestDrakeError

CHECKOUT = Path(__file__).resolve().parents[1]
CONDITIONS = ("2m_Clear", "2m_Cluttered", "3m_Clear", "3m_Cluttered")


def _checkouts() -> list[Path]:
    """Where the project's checkout may be: the package's parent (an editable install) and the current
    folder (``pip install .`` puts the package in site-packages, away from the checkout it was run from)."""
    return list(dict.fromkeys([CHECKOUT, Path.cwd().resolve()]))


def _project_file(relative: str) -> Path:
    """A file kept in the checkout (not in the installed package): the first of :func:`_checkouts` that has it."""
    candidates = [root / relative for root in _checkouts()]
    return next((path for path in candidates if path.exists()), candidates[0])


ANNOTATIONS = _project_file("tests/data/real_hand_points.csv")
FACE_BOXES = _project_file("tests/data/real_face_boxes.csv")


def real_data_dir() -> Path:
    """The folder of the shared real clips: ``$GEST_DRAKE_REAL_DATA``, else ``../shared/data/real`` beside the
    checkout (the package's, or the current folder's when the package is installed elsewhere); it may not
    exist (callers check)."""
    configured = os.environ.get("GEST_DRAKE_REAL_DATA")
    if configured:
        return Path(configured)
    candidates = [root.parent / "shared" / "data" / "real" for root in _checkouts()]
    return next((path for path in candidates if path.is_dir()), candidates[0])


@dataclass(frozen=True)
class HandPoint:
    """One annotated frame: clip path relative to ``dynamic-gestures/``, frame index, visibility, the palm
    centre in the image frame (pixels), the hand's width (pixels) and whether it hangs at rest."""

    clip: str
    frame: int
    visible: bool
    xy: tuple[float, float]
    hand_width: float
    at_rest: bool


def _rows(path: Path, columns: tuple[str, ...]) -> list[dict]:
    if not path.is_file():
        raise GestDrakeError(f"{path} does not exist (the annotations of the real clips)")
    with open(path, newline="") as f:
        reader = csv.DictReader(f)
        missing = [c for c in columns if c not in (reader.fieldnames or [])]
        if missing:
            raise GestDrakeError(f"{path} has no column {missing[0]!r} (needs {', '.join(columns)})")
        return list(reader)


def load_hand_points(path: os.PathLike | str = ANNOTATIONS) -> list[HandPoint]:
    """The annotated frames of ``path`` (CSV: clip, frame, visible, x, y, hand_width_px, at_rest)."""
    path = Path(path)
    points = []
    for k, row in enumerate(_rows(path, ("clip", "frame", "visible", "x", "y", "hand_width_px", "at_rest")), 2):
        try:
            visible = row["visible"] == "1"
            xy = (float(row["x"]), float(row["y"])) if visible else (np.nan, np.nan)
            point = HandPoint(row["clip"], int(row["frame"]), visible, xy, float(row["hand_width_px"]),
                              row["at_rest"] == "1")
        except ValueError as error:
            raise GestDrakeError(f"{path} line {k}: {error}") from None
        if point.hand_width <= 0 or (visible and not np.all(np.isfinite(point.xy))):
            raise GestDrakeError(f"{path} line {k}: needs a positive hand width and finite x, y")
        points.append(point)
    return points


def load_face_boxes(path: os.PathLike | str = FACE_BOXES) -> dict[str, tuple[float, float, float, float]]:
    """Face box per clip, ``(x_min, x_max, y_min, y_max)`` in the image frame (pixels)."""
    path = Path(path)
    boxes = {}
    for k, row in enumerate(_rows(path, ("clip", "x_min", "x_max", "y_min", "y_max")), 2):
        try:
            boxes[row["clip"]] = tuple(float(row[c]) for c in ("x_min", "x_max", "y_min", "y_max"))
        except ValueError as error:
            raise GestDrakeError(f"{path} line {k}: {error}") from None
    return boxes


@dataclass(frozen=True)
class TrackerFigures:
    """The figures of one group of clips (see the module docstring)."""

    visible: int
    found: float
    median_error: float
    p90_error: float
    within_one: float
    on_face: int

    def to_json(self) -> dict:
        return dict(visible=self.visible, found=self.found, median_error=self.median_error,
                    p90_error=self.p90_error, within_one=self.within_one, on_face=self.on_face)


def _figures(errors: np.ndarray, on_face: int) -> TrackerFigures:
    """``errors``: hand widths per visible annotated frame, inf where not found."""
    found = np.isfinite(errors)
    n = len(errors)
    return TrackerFigures(
        n, float(found.mean()) if n else float("nan"),
        float(np.median(errors[found])) if found.any() else float("nan"),
        float(np.percentile(errors[found], 90)) if found.any() else float("nan"),
        float((errors <= 1.0).mean()) if n else float("nan"), int(on_face))


def default_segmenter(frames: np.ndarray) -> list:
    """The tracker as the perception chain runs it on a clip: ``segment_video`` with the default
    configuration, seed 0, on the clip's working view (gest_drake.core.view.choose_view of its first frame:
    inside the black bars, scaled by the face), observations in the input frame."""
    from gest_drake.core.hand import segment_video
    from gest_drake.core.view import choose_view

    return segment_video(frames, seed=0, view=choose_view(frames[0], frames.shape[2], frames.shape[1]))


@dataclass(frozen=True)
class _TrackedFrame:
    found: bool
    centroid: np.ndarray


def offline_segmenter(frames: np.ndarray, hand: str = "either") -> list:
    """The offline track of a recorded clip (gest_drake.core.backtrack.offline_track: the causal tracker of
    :func:`default_segmenter`, run backwards from the performing hand and held where it rests; ``hand``: the
    person's hand named, BacktrackConfig.hand), one observation (found, centroid in the input image frame)
    per frame."""
    from gest_drake.core.backtrack import BacktrackConfig, offline_track
    from gest_drake.core.view import choose_view

    track = offline_track(frames, seed=0, view=choose_view(frames[0], frames.shape[2], frames.shape[1]),
                          backtrack=BacktrackConfig(hand=hand))
    return [_TrackedFrame(bool(f), c) for f, c in zip(track.found, track.centroid)]


def offline_left_segmenter(frames: np.ndarray) -> list:
    """:func:`offline_segmenter` with the person's left hand named: the hand that performs in every shared
    clip (tests/data/README.md), and the one annotated in the no-gesture clips."""
    return offline_segmenter(frames, "left")


#: the trackers `gest-drake bench tracker-real` measures
SEGMENTERS = {"causal": default_segmenter, "offline": offline_segmenter, "offline, left hand named": offline_left_segmenter}


def track_clips(clips: list[str], segment: Callable[[np.ndarray], list] = default_segmenter,
                data_dir: os.PathLike | str | None = None) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Runs ``segment`` (frames -> one observation per frame with ``found`` and ``centroid``) on each clip;
    returns per clip (found (T,), centroid (T, 2) in the image frame)."""
    from gest_drake.video import read_video

    folder = Path(data_dir) if data_dir is not None else real_data_dir()
    folder = folder / "dynamic-gestures"
    out = {}
    for clip in clips:
        observations = segment(read_video(folder / clip))
        out[clip] = (np.array([o.found for o in observations]), np.array([o.centroid for o in observations], float))
    return out


def measure(tracks: dict[str, tuple[np.ndarray, np.ndarray]], points: list[HandPoint],
            faces: dict[str, tuple[float, float, float, float]]) -> dict[str, dict[str, TrackerFigures]]:
    """Figures per condition and ``"all"``, each as ``{"all frames": ..., "moving": ...}``."""
    by_group: dict[str, dict[str, list]] = {}
    on_face: dict[str, int] = {}
    for clip, (found, centroid) in tracks.items():
        x0, x1, y0, y1 = faces[clip]
        inside = found & (centroid[:, 0] >= x0) & (centroid[:, 0] <= x1) & (centroid[:, 1] >= y0) & (centroid[:, 1] <= y1)
        for group in (clip.split("/")[0], "all"):
            on_face[group] = on_face.get(group, 0) + int(inside.sum())
    for p in points:
        if not p.visible or p.clip not in tracks:
            continue
        found, centroid = tracks[p.clip]
        if p.frame >= len(found):
            raise GestDrakeError(f"annotation of {p.clip} frame {p.frame}: the clip has {len(found)} frames")
        error = np.hypot(*(centroid[p.frame] - p.xy)) / p.hand_width if found[p.frame] else np.inf
        for group in (p.clip.split("/")[0], "all"):
            lists = by_group.setdefault(group, {"all frames": [], "moving": []})
            lists["all frames"].append(error)
            if not p.at_rest:
                lists["moving"].append(error)
    return {group: {subset: _figures(np.array(errors, float), on_face.get(group, 0) if subset == "all frames" else 0)
                    for subset, errors in lists.items()}
            for group, lists in sorted(by_group.items(), key=lambda item: (item[0] == "all", item[0]))}


def no_gesture_clips(data_dir: os.PathLike | str | None = None) -> set[str]:
    """The clips that ``dynamic-gestures/labels.csv`` labels motion "none" (no gesture: the person shrugs,
    both hands move, and the annotated hand is only one of them)."""
    folder = Path(data_dir) if data_dir is not None else real_data_dir()
    rows = _rows(folder / "dynamic-gestures" / "labels.csv", ("path", "motion"))
    return {row["path"] for row in rows if row["motion"].strip() == "none"}


def measure_tracker(segment: Callable[[np.ndarray], list] = default_segmenter,
                    data_dir: os.PathLike | str | None = None,
                    annotations: os.PathLike | str = ANNOTATIONS,
                    face_boxes: os.PathLike | str = FACE_BOXES) -> dict[str, dict[str, dict[str, TrackerFigures]]]:
    """Tracks every annotated clip with ``segment`` and measures it (see :func:`measure`), over all clips
    (``"all clips"``) and over the gesture clips (``"gesture clips"``: all but the no-gesture ones).

    Raises:
        GestDrakeError: if the annotations, the labels or a clip are missing or malformed.
    """
    points = load_hand_points(annotations)
    faces = load_face_boxes(face_boxes)
    clips = sorted({p.clip for p in points})
    missing = [c for c in clips if c not in faces]
    if missing:
        raise GestDrakeError(f"{face_boxes} has no face box for {missing[0]}")
    tracks = track_clips(clips, segment, data_dir)
    none = no_gesture_clips(data_dir)
    gestures = {clip: track for clip, track in tracks.items() if clip not in none}
    return {"all clips": measure(tracks, points, faces),
            "gesture clips": measure(gestures, [p for p in points if p.clip in gestures], faces)}


def format_figures(figures: dict[str, dict[str, TrackerFigures]]) -> str:
    """A plain-text table of :func:`measure`'s figures."""
    lines = [f"{'condition':<13} {'frames':<10} {'n':>4} {'found':>6} {'median':>7} {'p90':>6} {'<=1 hw':>7} {'on face':>8}"]
    for group, subsets in figures.items():
        for subset, f in subsets.items():
            face = f"{f.on_face:>8d}" if subset == "all frames" else f"{'':>8}"
            lines.append(f"{group:<13} {subset:<10} {f.visible:>4d} {100 * f.found:>5.1f}% {f.median_error:>7.2f} "
                         f"{f.p90_error:>6.2f} {100 * f.within_one:>6.1f}% {face}")
    return "\n".join(lines)


if __name__ == "__main__":  # python -m gest_drake.realclips: the trackers against the annotations
    for tracker, segment in SEGMENTERS.items():
        for name, figures in measure_tracker(segment).items():
            print(f"{tracker} tracker, {name}:\n{format_figures(figures)}\n")
