"""Datasets of simulated demonstrations: plan the takes, render them, write and read the files.

A dataset folder (../../DESIGN.md, "Data formats")::

    manifest.json          format, version, settings, complete, and one entry per take
    videos/<id>.avi        Motion-JPEG video, RGB frames of the simulated camera
    truth/<id>.npz         ground truth per frame (joint_angles, hand_px, hand_area_px, hand_cam,
                           hand_mask, fps, times, ...), loadable with allow_pickle=False

Every file is written under a temporary name and renamed (gest_drake.store); a take's truth file is
renamed last, so a take is complete exactly when its truth file (and its video) exist. Running the
same command again renders only what is missing, which makes an interrupted run resumable. Each take
depends only on its :class:`TakeSpec`, so the dataset is the same whatever the number of jobs.
"""

from __future__ import annotations

import json
import math
import os
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from gest_drake.core.gestures import GESTURES
from gest_drake.demonstrator.gestures import RANDOM
from gest_drake.demonstrator.negatives import NEGATIVE_KINDS, NONE, WEBCAM_NEGATIVE_KINDS
from gest_drake.demonstrator.take import (DEFAULT_FPS, DEFAULT_SIZE, TakeSpec, sample_negative_take, sample_take,
                                          take_seed)
from gest_drake.errors import GestDrakeError, InvalidArgument
from gest_drake.parallel import available_memory_bytes
from gest_drake.store import (atomic_path, load_npz, prepare_output_folder, read_json_object, remove_stale_temps,
                              save_npz_atomic, write_json_atomic)
from gest_drake.video import DEFAULT_CODEC, _check_frame_count, read_video, write_video

FORMAT = "gest-drake-dataset"
VERSION = 1
MANIFEST = "manifest.json"
PREVIEW = "preview.png"  # gest_drake.demonstrator.preview: a contact sheet of the dataset
VIDEO_DIR = "videos"
TRUTH_DIR = "truth"
VIDEO_EXTENSION = ".avi"
# The bounds of the settings live in gest_drake.bounds (light enough for the command line to check
# them while parsing); they are re-exported here.
from gest_drake.bounds import (FPS_RANGE, MAX_SIZE, MAX_TAKES, MIN_SIZE, PAPER_PER_GESTURE,  # noqa: E402
                               PAPER_TRAIN_PER_GESTURE, RENDER_BYTES_PER_PIXEL, parse_size)


@dataclass(frozen=True)
class DatasetSettings:
    """Everything that decides a dataset's content; stored in its manifest.

    Attributes:
        per_gesture: takes of each of the four gestures.
        train_per_gesture: how many of those (the first ones) are for training; the rest validate.
        random: extra validation takes of random (non-gesture) motion.
        seed: the dataset's seed; each take's seed derives from it (take.take_seed).
        width, height: video size in pixels.
        fps: frame rate.
        glove: the demonstrator wears a blue glove (seed 001) instead of showing bare skin.
        codec: FourCC of the videos.
        realism: the takes look like webcam footage (gest_drake.demonstrator.webcam).
        mixed_format: each take draws its size (160x120 to 640x480) and frame rate (15-30 fps) in
            place of width, height and fps (with realism only).
        negatives: takes of motions that are none of the gestures (gest_drake.demonstrator.negatives),
            gesture "none" (label 0), the kinds in turn; the same share of them as of the gestures trains.
    """

    per_gesture: int = PAPER_PER_GESTURE
    train_per_gesture: int = PAPER_TRAIN_PER_GESTURE
    random: int = 0
    seed: int = 0
    width: int = DEFAULT_SIZE[0]
    height: int = DEFAULT_SIZE[1]
    fps: float = DEFAULT_FPS
    glove: bool = False
    codec: str = DEFAULT_CODEC
    realism: bool = False
    mixed_format: bool = False
    negatives: int = 0

    def to_json(self) -> dict:
        """The settings as the manifest stores them (the options added since version 1 only when set,
        so a default dataset's manifest is what it always was)."""
        data = asdict(self)
        for key in ("realism", "mixed_format", "negatives"):
            if not data[key]:
                del data[key]
        return data

    @property
    def negatives_train(self) -> int:
        """How many of the negatives (the first ones) are for training."""
        return self.negatives * self.train_per_gesture // self.per_gesture


@dataclass(frozen=True)
class DatasetSummary:
    """What :func:`write_dataset` did.

    Attributes:
        planned: takes in the dataset.
        written: takes rendered and written by this call.
        skipped: takes that were complete already.
        elapsed_s: wall-clock seconds.
        out_dir: the dataset folder.
    """

    planned: int
    written: int
    skipped: int
    elapsed_s: float
    out_dir: Path


def _check_count(name: str, value, minimum: int, maximum: int | None = None) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise InvalidArgument(name, f"must be a whole number, not {value!r}")
    if value < minimum:
        raise InvalidArgument(name, f"must be at least {minimum}, not {value}")
    if maximum is not None and value > maximum:
        raise InvalidArgument(name, f"must be at most {maximum}, not {value}")
    return int(value)


def check_render_memory(takes: list[TakeSpec], jobs: int) -> int:
    """Refuses a dataset whose longest ``jobs`` takes, rendered at once, would not fit in memory.

    Returns:
        The estimated peak in bytes.

    Raises:
        InvalidArgument: naming --size (and --fps, --jobs), the estimate and what is available.
    """
    if not takes:
        return 0
    # Takes may differ in size and rate (mixed_format): the jobs largest ones at once, pixels x frames.
    largest = sorted(takes, key=lambda spec: spec.num_frames * spec.width * spec.height, reverse=True)[:jobs]
    needed = sum(spec.num_frames * spec.width * spec.height for spec in largest) * RENDER_BYTES_PER_PIXEL
    available = available_memory_bytes()
    if available is not None and needed > 0.8 * available:
        spec = largest[0]
        raise InvalidArgument("size", f"{spec.width}x{spec.height} at {spec.fps:g} fps needs about "
                                      f"{needed / 2**30:.1f} GiB to render {len(largest)} take(s) at once "
                                      f"(--jobs {jobs}; the largest has {spec.num_frames} frames), and "
                                      f"{available / 2**30:.1f} GiB are available: lower --size, --fps or --jobs")
    return needed


def make_settings(per_gesture: int = PAPER_PER_GESTURE, train_per_gesture: int = PAPER_TRAIN_PER_GESTURE,
                  random: int = 0, seed: int = 0, size=DEFAULT_SIZE, fps: float = DEFAULT_FPS,
                  glove: bool = False, codec: str = DEFAULT_CODEC, realism: bool = False,
                  mixed_format: bool = False, negatives: int = 0) -> DatasetSettings:
    """Validates the arguments of :func:`plan_dataset` / :func:`write_dataset`.

    Raises:
        InvalidArgument: naming the first bad argument.
    """
    per_gesture = _check_count("per_gesture", per_gesture, 1, MAX_TAKES)
    train_per_gesture = _check_count("train_per_gesture", train_per_gesture, 0, MAX_TAKES)
    if train_per_gesture > per_gesture:
        raise InvalidArgument("train_per_gesture",
                              f"({train_per_gesture}) must not exceed the takes per gesture ({per_gesture})")
    random = _check_count("random", random, 0, MAX_TAKES)
    seed = _check_count("seed", seed, 0, 2**32 - 1)
    width, height = parse_size(size)
    try:
        fps = float(fps)
    except (TypeError, ValueError):
        raise InvalidArgument("fps", f"must be a number of frames per second, not {fps!r}") from None
    if not (math.isfinite(fps) and FPS_RANGE[0] <= fps <= FPS_RANGE[1]):
        raise InvalidArgument("fps", f"must be from {FPS_RANGE[0]:g} to {FPS_RANGE[1]:g} frames per second, "
                                     f"not {fps:g}")
    if not (isinstance(codec, str) and len(codec) == 4):
        raise InvalidArgument("codec", f"must be a four-character code such as MJPG, not {codec!r}")
    negatives = _check_count("negatives", negatives, 0, MAX_TAKES)
    if mixed_format and not realism:
        raise InvalidArgument("mixed_format", "works only with realism (--realism: the webcam look)")
    return DatasetSettings(per_gesture, train_per_gesture, random, seed, width, height, fps, bool(glove), codec,
                           bool(realism), bool(mixed_format), negatives)


def plan_takes(settings: DatasetSettings) -> list[TakeSpec]:
    """The takes of a dataset with ``settings``, in manifest order (each gesture in id order, random,
    negatives)."""
    takes = []
    look = dict(realism=settings.realism, mixed_format=settings.mixed_format)
    for gesture in GESTURES.ids:
        for index in range(settings.per_gesture):
            split = "train" if index < settings.train_per_gesture else "validation"
            takes.append(sample_take(f"g{gesture}_{index:03d}", gesture, split,
                                     take_seed(settings.seed, gesture, index), settings.width,
                                     settings.height, settings.fps, settings.glove, **look))
    for index in range(settings.random):
        takes.append(sample_take(f"random_{index:03d}", RANDOM, "validation",
                                 take_seed(settings.seed, RANDOM, index), settings.width, settings.height,
                                 settings.fps, settings.glove, **look))
    # Realistic takes cycle through the webcam kinds (with the shrug), default ones through the first five.
    kinds = WEBCAM_NEGATIVE_KINDS if settings.realism else NEGATIVE_KINDS
    for index in range(settings.negatives):
        split = "train" if index < settings.negatives_train else "validation"
        takes.append(sample_negative_take(f"none_{index:03d}", kinds[index % len(kinds)], split,
                                          take_seed(settings.seed, NONE, index), settings.width, settings.height,
                                          settings.fps, settings.glove, **look))
    return takes


def plan_dataset(per_gesture: int = PAPER_PER_GESTURE, train_per_gesture: int = PAPER_TRAIN_PER_GESTURE,
                 random: int = 0, seed: int = 0, size=DEFAULT_SIZE, fps: float = DEFAULT_FPS,
                 glove: bool = False, realism: bool = False, mixed_format: bool = False,
                 negatives: int = 0) -> list[TakeSpec]:
    """The takes of a dataset, without rendering anything.

    Take ``i`` of gesture ``g`` is named ``g{g}_{i:03d}``, is for training when ``i <
    train_per_gesture`` and has seed ``take_seed(seed, g, i)``, so adding takes never changes the
    existing ones. Random takes are named ``random_{i:03d}`` and are all for validation.

    Args:
        per_gesture: takes of each gesture (the paper: 35).
        train_per_gesture: how many of them are for training (the paper: 12).
        random: extra validation takes of random motion.
        seed: the dataset's seed.
        size: (width, height) in pixels, or "WIDTHxHEIGHT".
        fps: frame rate.
        glove: blue glove instead of bare skin.
        realism: takes that look like webcam footage (gest_drake.demonstrator.webcam).
        mixed_format: with realism, each take draws its size and frame rate.
        negatives: takes of motions that are none of the gestures, named ``none_{i:03d}``.

    Returns:
        One :class:`TakeSpec` per take.

    Raises:
        InvalidArgument: for a bad argument.
    """
    return plan_takes(make_settings(per_gesture, train_per_gesture, random, seed, size, fps, glove,
                                    realism=realism, mixed_format=mixed_format, negatives=negatives))


def _video_name(take_id: str) -> str:
    """The video's path relative to the dataset folder, as the manifest records it."""
    return f"{VIDEO_DIR}/{take_id}{VIDEO_EXTENSION}"


def _truth_name(take_id: str) -> str:
    """The truth file's path relative to the dataset folder, as the manifest records it."""
    return f"{TRUTH_DIR}/{take_id}.npz"


def video_path(dataset_dir: os.PathLike | str, take_id: str) -> Path:
    """Where the video of take ``take_id`` lives in a dataset folder."""
    return Path(dataset_dir) / _video_name(take_id)


def truth_path(dataset_dir: os.PathLike | str, take_id: str) -> Path:
    """Where the ground truth of take ``take_id`` lives in a dataset folder."""
    return Path(dataset_dir) / _truth_name(take_id)


def is_take_complete(dataset_dir: os.PathLike | str, take_id: str) -> bool:
    """True when both files of the take exist under their final names (the truth is renamed last)."""
    return truth_path(dataset_dir, take_id).is_file() and video_path(dataset_dir, take_id).is_file()


def _manifest(settings: DatasetSettings, takes: list[TakeSpec], complete: bool) -> dict:
    return {
        "format": FORMAT,
        "version": VERSION,
        "complete": complete,
        "settings": settings.to_json(),
        "takes": [{
            "id": spec.take_id,
            "gesture": spec.gesture,
            "split": spec.split,
            "video": _video_name(spec.take_id),
            "truth": _truth_name(spec.take_id),
            "frames": spec.num_frames,
            "demonstrator": spec.to_json(),
        } for spec in takes],
    }


def _as_json(obj) -> dict:
    # What reading the object back from JSON gives (tuples become lists), for comparing with a manifest.
    return json.loads(json.dumps(obj))


def _check_existing_dataset(out_dir: Path, expected: dict) -> None:
    """Fails if ``out_dir`` already holds a different dataset (other settings or other takes)."""
    if not (out_dir / MANIFEST).exists():
        return
    try:
        existing = read_manifest(out_dir)
    except GestDrakeError as error:
        raise GestDrakeError(f"{error}; pick another folder for the dataset") from None
    expected = _as_json(expected)
    if existing["settings"] != expected["settings"]:
        differences = ", ".join(
            f"{key} {existing['settings'].get(key)!r} there, {value!r} now"
            for key, value in expected["settings"].items() if existing["settings"].get(key) != value)
        raise GestDrakeError(f"{out_dir} already holds a dataset with other settings ({differences}); "
                             "pick another folder, or delete that one")
    if existing["takes"] != expected["takes"]:
        raise GestDrakeError(f"{out_dir} holds a dataset with the same settings but different takes "
                             "(made by another version of gest-drake?); pick another folder, or delete that one")


def render_take_files(spec_json: dict, codec: str = DEFAULT_CODEC) -> dict:
    """Renders one take into the bytes of its video file and its truth arrays, writing nothing that stays:
    a task for any worker (a cluster's need not see the dataset folder).

    Args:
        spec_json: ``TakeSpec.to_json()`` of the take.
        codec: FourCC of the video.

    Returns:
        ``dict(take_id=..., frames=T, video=bytes of the video file, truth=name -> array)``.
    """
    import tempfile

    from gest_drake.demonstrator.scene import render_take  # pydrake: imported only when rendering

    spec = TakeSpec.from_json(spec_json)
    rendered = render_take(spec)
    frames = np.asarray(rendered.frames)
    lengths = {name: len(np.asarray(rendered.truth[name])) for name in ("joint_angles", "hand_px", "hand_mask")}
    if not all(length == len(frames) for length in lengths.values()):
        raise RuntimeError(f"take {spec.take_id}: {len(frames)} frames but truth lengths {lengths}")
    with tempfile.TemporaryDirectory(prefix="gest-drake-take-") as folder:
        encoded = Path(folder) / f"{spec.take_id}{VIDEO_EXTENSION}"
        write_video(encoded, frames, spec.fps, codec)
        video = encoded.read_bytes()
    return dict(take_id=spec.take_id, frames=len(frames), video=video,
                truth={name: np.asarray(value) for name, value in rendered.truth.items()})


def store_take(out_dir: os.PathLike | str, files: dict) -> str:
    """Writes what :func:`render_take_files` returned into the dataset folder: the video, then the truth
    (its rename marks the take complete), each atomically. Returns the take's id."""
    take_id = files["take_id"]

    def whole(temp: Path) -> None:
        if temp.read_bytes() != files["video"]:
            raise ValueError("its bytes do not read back")
        _check_frame_count(temp, files["frames"])

    with atomic_path(video_path(out_dir, take_id), verify=whole) as temp:
        temp.write_bytes(files["video"])
    save_npz_atomic(truth_path(out_dir, take_id), **files["truth"])
    return take_id


def write_take(spec_json: dict, out_dir: str, codec: str = DEFAULT_CODEC) -> str:
    """Renders one take and writes its video, then its truth (the truth's rename marks it complete).

    Args:
        spec_json: ``TakeSpec.to_json()`` of the take.
        out_dir: the dataset folder (its videos/ and truth/ folders exist).
        codec: FourCC of the video.

    Returns:
        The take's id.
    """
    return store_take(out_dir, render_take_files(spec_json, codec))


def _render_all(todo: list[TakeSpec], out_dir: Path, codec: str, executor, progress: bool) -> None:
    if todo:
        # The workers render, this process writes each take as it arrives: an error or Ctrl-C leaves the
        # takes written so far, each complete (gest_drake.cluster).
        executor.map(render_take_files, [(spec.to_json(), codec) for spec in todo], progress, "rendering takes",
                     "take", on_result=lambda index, files: store_take(out_dir, files))


def write_dataset(out_dir: os.PathLike | str, per_gesture: int = PAPER_PER_GESTURE,
                  train_per_gesture: int = PAPER_TRAIN_PER_GESTURE, random: int = 0, seed: int = 0,
                  size=DEFAULT_SIZE, fps: float = DEFAULT_FPS, jobs: int = 1, glove: bool = False,
                  progress: bool = True, codec: str = DEFAULT_CODEC, realism: bool = False,
                  mixed_format: bool = False, negatives: int = 0, scheduler: str | None = None,
                  executor=None) -> DatasetSummary:
    """Renders a dataset of simulated demonstrations into ``out_dir``, or completes an interrupted one.

    All arguments are checked before anything is written. Takes that are complete already are
    skipped, so running the same call again finishes an interrupted run.

    Args:
        out_dir: the dataset folder; created if missing.
        per_gesture, train_per_gesture, random, seed, size, fps, glove, realism, mixed_format, negatives:
            see :func:`plan_dataset`.
        jobs: worker processes rendering takes in parallel (the result does not depend on it).
        progress: show a progress bar on stderr.
        codec: FourCC of the videos.
        scheduler: the address of a Dask cluster's scheduler to render on, in place of ``jobs``
            (gest_drake.cluster; the result does not depend on it).
        executor: a gest_drake.cluster executor to render on, in place of ``jobs`` and ``scheduler``.

    Returns:
        A :class:`DatasetSummary`.

    Raises:
        InvalidArgument: for a bad argument or an unusable ``out_dir``.
        GestDrakeError: if ``out_dir`` holds a dataset with other settings.
    """
    started = time.perf_counter()
    settings = make_settings(per_gesture, train_per_gesture, random, seed, size, fps, glove, codec, realism,
                             mixed_format, negatives)
    jobs = _check_count("jobs", jobs, 1)
    takes = plan_takes(settings)
    if executor is None and not scheduler:  # a cluster's workers render on their own machines
        check_render_memory(takes, jobs)
    if executor is None and scheduler:
        from gest_drake.cluster import check_scheduler_address

        scheduler = check_scheduler_address(scheduler)  # before anything is written
    out_dir = prepare_output_folder(out_dir, "dataset", argument="out_dir")
    manifest = _manifest(settings, takes, complete=False)
    _check_existing_dataset(out_dir, manifest)

    for folder in (out_dir, out_dir / VIDEO_DIR, out_dir / TRUTH_DIR):
        folder.mkdir(parents=True, exist_ok=True)
    for folder in (out_dir / VIDEO_DIR, out_dir / TRUTH_DIR):  # prepare_output_folder did out_dir's own
        remove_stale_temps(folder)
    todo = [spec for spec in takes if not is_take_complete(out_dir, spec.take_id)]
    from gest_drake.cluster import executor_for

    with executor_for(executor, jobs, scheduler, announce=progress, tasks=len(todo)) as executor:
        if todo:
            # Written first, so that the takes of a run in progress (or interrupted) are discoverable.
            write_json_atomic(out_dir / MANIFEST, manifest)
        _render_all(todo, out_dir, settings.codec, executor, progress)
    final = _manifest(settings, takes, complete=True)
    if not (out_dir / MANIFEST).exists() or read_manifest(out_dir) != _as_json(final):
        write_json_atomic(out_dir / MANIFEST, final)
    if todo or not (out_dir / PREVIEW).exists():
        from gest_drake.demonstrator.preview import write_preview

        write_preview(out_dir, _preview_takes(out_dir))
    return DatasetSummary(planned=len(takes), written=len(todo), skipped=len(takes) - len(todo),
                          elapsed_s=time.perf_counter() - started, out_dir=out_dir)


def _preview_takes(dataset_dir: Path):
    """(label, frames, truth) of the first complete take of each gesture (and of random motion), loaded
    one at a time, for the contact sheet."""
    seen = set()
    for entry in read_manifest(dataset_dir)["takes"]:
        gesture = entry["gesture"]
        if gesture in seen or not is_take_complete(dataset_dir, entry["id"]):
            continue
        seen.add(gesture)
        name = (GESTURES[gesture].name if gesture in GESTURES
                else "none of the gestures" if gesture == NONE else "random motion")
        yield (f"{entry['id']}: {name}", *load_take(dataset_dir, entry["id"]))


def read_manifest(dataset_dir: os.PathLike | str) -> dict:
    """Reads and checks a dataset's ``manifest.json``.

    Returns:
        The manifest as written by :func:`write_dataset`.

    Raises:
        GestDrakeError: if the folder is not a gest-drake dataset, the manifest is corrupt, or it was
            written by a newer gest-drake.
    """
    path = Path(dataset_dir) / MANIFEST
    if not path.is_file():
        raise GestDrakeError(f"{dataset_dir} is not a gest-drake dataset: {path} does not exist")
    manifest = read_json_object(path, FORMAT, "gest-drake dataset manifest")
    version = manifest.get("version")
    if not isinstance(version, int) or version > VERSION:
        raise GestDrakeError(f"{path} has format version {version!r}; this gest-drake reads up to {VERSION}: "
                             "upgrade gest-drake")
    if not isinstance(manifest.get("takes"), list) or not isinstance(manifest.get("settings"), dict):
        raise GestDrakeError(f"{path} is corrupt (no takes or settings)")
    _check_take_paths(Path(dataset_dir), path, manifest["takes"])
    return manifest


def _check_take_paths(dataset_dir: Path, manifest_path: Path, takes: list) -> None:
    """Refuses a manifest whose take files leave the dataset folder: it is trusted only inside it.

    Each take's ``video`` and ``truth`` must be relative paths without "..", and must stay inside the
    folder once symlinks are followed.
    """
    root = Path(os.path.realpath(dataset_dir))
    for entry in takes:
        if not isinstance(entry, dict) or not isinstance(entry.get("id"), str):
            raise GestDrakeError(f"{manifest_path} is corrupt (a take without an id)")
        for field in ("video", "truth"):
            name = entry.get(field)
            if not isinstance(name, str) or not name:
                raise GestDrakeError(f"{manifest_path} is corrupt (take {entry['id']} has no {field} path)")
            relative = Path(name)
            inside = not relative.is_absolute() and ".." not in relative.parts and "\\" not in name
            if inside:
                inside = Path(os.path.realpath(root / relative)).is_relative_to(root)
            if not inside:
                raise GestDrakeError(f"{manifest_path}: take {entry['id']}'s {field} path {name!r} leaves the "
                                     "dataset folder; a manifest may only name files inside it")


def load_take(dataset_dir: os.PathLike | str, take_id: str) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """Loads one take of a dataset.

    Args:
        dataset_dir: the dataset folder.
        take_id: the take's id in the manifest (e.g. ``"g1_000"``).

    Returns:
        (frames, truth): the decoded video as RGB uint8 (T x H x W x 3) and the truth arrays.

    Raises:
        GestDrakeError: if the take is unknown, incomplete, or a file is missing or corrupt.
    """
    dataset_dir = Path(dataset_dir)
    entries = {entry["id"]: entry for entry in read_manifest(dataset_dir)["takes"]}
    if take_id not in entries:
        known = ", ".join(list(entries)[:8]) + (", ..." if len(entries) > 8 else "")
        raise GestDrakeError(f"{dataset_dir} has no take {take_id!r} (it has {known})")
    entry = entries[take_id]
    truth_file = dataset_dir / entry["truth"]
    if not truth_file.is_file():
        raise GestDrakeError(f"take {take_id} of {dataset_dir} is not complete ({truth_file} is missing); "
                             "run the same `gest-drake dataset` command again to finish it")
    truth = load_npz(truth_file)
    frames = read_video(dataset_dir / entry["video"])
    expected = len(truth["joint_angles"]) if "joint_angles" in truth else entry["frames"]
    if len(frames) != expected:
        raise GestDrakeError(f"{dataset_dir / entry['video']} has {len(frames)} frames, its truth {expected} "
                             "(truncated?); delete both files of the take and run the dataset command again")
    return frames, truth
