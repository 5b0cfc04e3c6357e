"""A user's own labelled clips: the labels file of ``gest-drake train --videos`` and ``evaluate --real``.

A labels file is a CSV with a header row holding at least the columns ``path`` and ``gesture`` (any
others, such as the shared clips' ``motion``, are ignored):

- ``path``: the video, relative to the labels file's folder (or absolute);
- ``gesture``: 1-4 or the gesture's name (greeting, fanning, rotating, closer_away or closer/away); blank, ``0`` or
  ``none``: none of the four (a negative: the classifier should say "unidentified" for it).

Each clip's condition is the first folder of its path (``2m_Clear/clip_1.avi`` -> ``2m_Clear``); a clip
directly beside the labels file is its own condition (leave-one-condition-out then leaves one clip out).

Every mistake in the file is one line naming the file, the line and what is allowed.
"""

from __future__ import annotations

import csv
import hashlib
import os
from dataclasses import dataclass
from pathlib import Path, PurePosixPath

from gest_drake.core.gestures import GESTURES, UNIDENTIFIED, none_of_them
from gest_drake.errors import GestDrakeError

LABELS_FILE = "labels.csv"
NONE_SPELLINGS = ("", "0", "none")
REQUIRED_COLUMNS = ("path", "gesture")


@dataclass(frozen=True)
class LabelledClip:
    """One row of a labels file.

    Attributes:
        path: the path as the labels file writes it (relative to its folder, '/'-separated).
        file: the video file (absolute).
        gesture: 1-4, or 0 for none of the four.
        line: the row's line in the labels file (the header is line 1).
    """

    path: str
    file: Path
    gesture: int
    line: int

    @property
    def condition(self) -> str:
        """The first folder of :attr:`path`, or the path itself when it has none (its own condition)."""
        parts = PurePosixPath(self.path.replace("\\", "/")).parts
        return parts[0] if len(parts) > 1 else self.path

    def sha256(self) -> str:
        digest = hashlib.sha256()
        with open(self.file, "rb") as handle:
            for block in iter(lambda: handle.read(1 << 20), b""):
                digest.update(block)
        return digest.hexdigest()

    def to_json(self) -> dict:
        """What a model's manifest records of the clip: its path, content hash and label."""
        return dict(path=self.path, sha256=self.sha256(), gesture=self.gesture)


def allowed_gestures() -> str:
    names = ", ".join(f"{g.id} ({g.name})" for g in GESTURES)
    return f"{names}, or blank / 0 / none for {none_of_them()}"


def parse_gesture(text: str) -> int | None:
    """1-4 for a gesture's number or name, 0 for blank / 0 / none; None for anything else."""
    value = text.strip().lower()
    if value in NONE_SPELLINGS:
        return UNIDENTIFIED
    for gesture in GESTURES:  # its name or slug: "closer/away", "closer_away", "closer away"
        spellings = {gesture.name.lower(), gesture.slug, gesture.slug.replace("_", " "), gesture.slug.replace("_", "-")}
        if value in spellings:
            return gesture.id
    try:
        number = float(value)
    except ValueError:
        return None
    return int(number) if number.is_integer() and int(number) in GESTURES else None


def read_labels(labels: os.PathLike | str, check_videos: bool = True) -> list[LabelledClip]:
    """The clips of a labels file (see the module docstring), in file order.

    Args:
        labels: the CSV file.
        check_videos: also refuse a row whose video is missing or not a readable video.

    Raises:
        GestDrakeError: one line naming the file (and the line) for: no such file, not UTF-8 text, a
            malformed CSV (unbalanced quotes, a row with more or fewer fields than the header), no
            ``path`` or ``gesture`` column, no rows, a blank path, an unknown gesture (saying what is
            allowed), the same video twice, a missing or unreadable video.
    """
    labels = Path(labels)
    if not labels.is_file():
        raise GestDrakeError(f"labels file {labels} does not exist" if not labels.exists()
                             else f"labels file {labels} is not a file")
    try:
        text = labels.read_text(encoding="utf-8-sig")
    except UnicodeDecodeError as error:
        raise GestDrakeError(f"labels file {labels} is not UTF-8 text (byte {error.start}); save it as CSV") from None
    except OSError as error:
        raise GestDrakeError(f"labels file {labels} cannot be read: {error.strerror or error}") from None
    if "\0" in text:
        raise GestDrakeError(f"labels file {labels} is not a CSV text file (it holds NUL bytes)")
    reader = csv.reader(text.splitlines(keepends=True), strict=True)
    try:
        rows = [(reader.line_num, row) for row in reader]
    except csv.Error as error:
        raise GestDrakeError(f"labels file {labels} line {reader.line_num}: malformed CSV ({error})") from None
    rows = [(line, row) for line, row in rows if any(cell.strip() for cell in row)]  # blank lines
    if not rows:
        raise GestDrakeError(f"labels file {labels} is empty (needs a header row with columns path, gesture)")
    header_line, header = rows[0]
    columns = [name.strip().lower() for name in header]
    missing = [name for name in REQUIRED_COLUMNS if name not in columns]
    if missing:
        raise GestDrakeError(f"labels file {labels} line {header_line}: no column {missing[0]!r} (the header row "
                             f"must name the columns path, gesture; it has {', '.join(header) or 'none'})")
    if len(set(columns)) != len(columns):
        repeated = next(name for name in columns if columns.count(name) > 1)
        raise GestDrakeError(f"labels file {labels} line {header_line}: column {repeated!r} appears twice")
    path_at, gesture_at = columns.index("path"), columns.index("gesture")
    if len(rows) == 1:
        raise GestDrakeError(f"labels file {labels} lists no clips (only its header row)")
    clips: list[LabelledClip] = []
    seen: dict[Path, int] = {}
    for line, row in rows[1:]:
        where = f"labels file {labels} line {line}"
        if len(row) != len(header):
            raise GestDrakeError(f"{where}: {len(row)} fields where the header has {len(header)} "
                                 "(a missing or extra comma?)")
        path_text, gesture_text = row[path_at].strip(), row[gesture_at]
        if not path_text:
            raise GestDrakeError(f"{where}: the path is blank")
        gesture = parse_gesture(gesture_text)
        if gesture is None:
            raise GestDrakeError(f"{where}: unknown gesture {gesture_text.strip()!r} for {path_text} (allowed: "
                                 f"{allowed_gestures()})")
        file = Path(path_text) if os.path.isabs(path_text) else labels.parent / path_text
        file = Path(os.path.abspath(file))
        if file in seen:
            raise GestDrakeError(f"{where}: {path_text} is listed twice (also on line {seen[file]})")
        seen[file] = line
        if check_videos:
            _check_video(file, path_text, where)
        clips.append(LabelledClip(path_text, file, gesture, line))
    return clips


def _check_video(file: Path, path_text: str, where: str) -> None:
    from gest_drake.video import check_video_file

    if not file.exists():
        raise GestDrakeError(f"{where}: video {path_text} does not exist (looked for {file})")
    if not file.is_file():
        raise GestDrakeError(f"{where}: video {path_text} is not a file ({file})")
    try:
        check_video_file(file, argument=None)
    except GestDrakeError as error:
        raise GestDrakeError(f"{where}: {error}") from None


def labels_of_folder(folder: os.PathLike | str) -> Path:
    """The labels file of a folder of clips (``evaluate --real DIR``): ``DIR/labels.csv``.

    Raises:
        GestDrakeError: the folder or its labels file is missing.
    """
    folder = Path(folder)
    if not folder.is_dir():
        raise GestDrakeError(f"real clips folder {folder} does not exist" if not folder.exists()
                             else f"real clips folder {folder} is not a folder")
    labels = folder / LABELS_FILE
    if not labels.is_file():
        raise GestDrakeError(f"real clips folder {folder} has no {LABELS_FILE} (columns path, gesture; see "
                             "`gest-drake train --help`)")
    return labels


def conditions(clips: list[LabelledClip]) -> list[str]:
    """The distinct conditions of ``clips``, in order of first appearance."""
    return list(dict.fromkeys(clip.condition for clip in clips))


def leave_one_condition_out(clips: list[LabelledClip]) -> list[tuple[str, list[int], list[int]]]:
    """Per condition: (condition, indices of the clips held out, indices of the clips trained on)."""
    return [(condition, [k for k, c in enumerate(clips) if c.condition == condition],
             [k for k, c in enumerate(clips) if c.condition != condition]) for condition in conditions(clips)]


def count_verdicts(labels, predicted) -> dict:
    """The labelled clips and the none-clips counted apart, never blended.

    Args:
        labels: (n,) each clip's label (1-4, 0 for none of the four).
        predicted: (n,) what the classifier named each clip (0: unidentified).

    Returns:
        ``{"recognised": {"k", "n"}`` (labelled clips named as their gesture), ``"unidentified": {"k",
        "n"}`` (none-clips named unidentified), ``"per_gesture": {slug: {"k", "n"}}`` (each gesture's
        clips named as it), ``"verdicts": ["right" | "wrong", ...]`` per clip}.
    """
    import numpy as np

    labels, predicted = np.asarray(labels, int), np.asarray(predicted, int)
    if labels.shape != predicted.shape or labels.ndim != 1:
        raise GestDrakeError(f"count_verdicts: {labels.shape} labels against {predicted.shape} verdicts")
    right = labels == predicted
    gestures, nones = labels != UNIDENTIFIED, labels == UNIDENTIFIED
    return dict(recognised=dict(k=int(right[gestures].sum()), n=int(gestures.sum())),
                unidentified=dict(k=int(right[nones].sum()), n=int(nones.sum())),
                per_gesture={g.slug: dict(k=int(right[labels == g.id].sum()), n=int((labels == g.id).sum()))
                             for g in GESTURES if (labels == g.id).any()},
                verdicts=["right" if r else "wrong" for r in right])


def k_of_n(count: dict) -> str:
    """"k of n" of one of :func:`count_verdicts`' counts."""
    return f"{count['k']} of {count['n']}"
