"""Training a model on a dataset of the simulated demonstrator (``gest-drake train``)."""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from gest_drake.core.gestures import GESTURES, UNIDENTIFIED
from gest_drake.core.presets import DEFAULT, Preset, preset_of
from gest_drake.errors import GestDrakeError, InvalidArgument

NEGATIVE = "none"  # a negative take's gesture in a dataset's manifest (gest_drake.demonstrator.negatives.NONE)


@dataclass
class DatasetTakes:
    """The takes of one split of a dataset, with their observations once observed."""

    dataset: Path
    entries: list[dict]

    @property
    def ids(self) -> list[str]:
        return [entry["id"] for entry in self.entries]

    @property
    def labels(self) -> list[int]:
        """The gesture id of each take, UNIDENTIFIED (0) for random motion and the negatives."""
        return [entry["gesture"] if entry["gesture"] in GESTURES else UNIDENTIFIED for entry in self.entries]

    def video_paths(self) -> list[Path]:
        return [self.dataset / entry["video"] for entry in self.entries]

    def joint_angles(self) -> list[np.ndarray]:
        from gest_drake.store import load_npz

        return [load_npz(self.dataset / entry["truth"])["joint_angles"] for entry in self.entries]


def with_track_truth(takes: DatasetTakes, observations: list[dict]) -> list[dict]:
    """The training takes' observations, each a shallow copy with gest_drake.model.TRACK_ON_HAND: the share of
    the frames where the tracker found a hand that lie within one rendered hand size of the rendered hand
    (the take's truth hand_px and hand_area_px; gest_drake.model.track_on_hand_share). A take whose
    truth lacks those is left as it is (it trains the classifier, as before). The classifier leaves out
    takes whose track is mostly off the hand (gest_drake.model.MIN_TRACK_ON_HAND)."""
    from gest_drake.model import TRACK_ON_HAND, track_on_hand_share
    from gest_drake.store import load_npz

    out = []
    for entry, observation in zip(takes.entries, observations, strict=True):
        truth = load_npz(takes.dataset / entry["truth"], names=("hand_px", "hand_area_px"))
        observation = dict(observation)
        if "hand_px" in truth and "hand_area_px" in truth and len(truth["hand_px"]) == len(observation["found"]):
            observation[TRACK_ON_HAND] = np.float64(track_on_hand_share(observation, truth["hand_px"],
                                                                        truth["hand_area_px"]))
        out.append(observation)
    return out


def check_take_lengths(takes: DatasetTakes, observations: list[dict], joint_angles: list[np.ndarray]) -> None:
    """Refuses a take whose video and truth disagree on its number of frames (a truncated or replaced
    video), naming the take and both files.

    Raises:
        GestDrakeError: for the first such take.
    """
    for entry, observation, q in zip(takes.entries, observations, joint_angles):
        frames = len(observation["found"])
        if frames != len(q):
            raise GestDrakeError(f"take {entry['id']} of {takes.dataset}: its video {entry['video']} has {frames} "
                                 f"frames, its truth {entry['truth']} {len(q)} (truncated?); delete both files of "
                                 "the take and run the same `gest-drake dataset` command again")


def dataset_takes(dataset: os.PathLike | str, split: str, gestures_only: bool = True) -> DatasetTakes:
    """The complete takes of ``split`` ("train" or "validation") of a dataset folder.

    ``gestures_only``: the takes of gestures and the negatives (``--negatives``: motions that are none
    of the four, label 0, which teach the classifier to say unidentified), not random motion; False:
    every take.

    Raises:
        GestDrakeError / InvalidArgument: not a dataset, or no such takes (an empty dataset).
    """
    from gest_drake.demonstrator.dataset import is_take_complete, read_manifest

    dataset = Path(dataset)
    manifest = read_manifest(dataset)
    entries = [entry for entry in manifest["takes"] if entry["split"] == split
               and (not gestures_only or entry["gesture"] in GESTURES or entry["gesture"] == NEGATIVE)]
    missing = [entry["id"] for entry in entries if not is_take_complete(dataset, entry["id"])]
    if missing:
        raise GestDrakeError(f"{dataset} is not complete (take {missing[0]} and {len(missing) - 1} more are "
                             "missing); run the same `gest-drake dataset` command again to finish it")
    if not entries:
        raise InvalidArgument("dataset", f"{dataset} has no {split} takes of gestures {GESTURES.describe()}")
    return DatasetTakes(dataset, entries)


def dataset_perception(dataset: os.PathLike | str):
    """The default perception config for a dataset's videos: the glove's colour model when it was
    rendered with a glove (``settings.glove`` in its manifest), else skin."""
    from gest_drake.core.perception import PerceptionConfig
    from gest_drake.demonstrator.dataset import read_manifest

    glove = bool(read_manifest(Path(dataset)).get("settings", {}).get("glove", False))
    return PerceptionConfig(colour="glove" if glove else "skin")


def train_model(dataset: os.PathLike | str, out_dir: os.PathLike | str | None = None, preset: Preset | str = DEFAULT,
                jobs: int = 1, seed: int = 0, progress: bool = True, observations: list[dict] | None = None,
                force: bool = False, perception=None, videos: os.PathLike | str | None = None,
                clip_observations: list[dict] | None = None, scheduler: str | None = None):
    """Observes the dataset's training takes and fits a :class:`gest_drake.model.GestureModel`.

    Args:
        dataset: a dataset folder (``gest-drake dataset``).
        out_dir: where to write the model folder (atomically); None: do not write.
        preset: a Preset or its name (gest_drake.core.presets).
        jobs: processes observing takes in parallel (the result does not depend on it).
        seed: seed of the trackers and the SOM.
        progress: progress bars on stderr.
        observations: the training takes' observations, when the caller has them already.
        force: replace a model folder at ``out_dir`` (its knowledge database included); a folder
            holding anything else is refused whatever ``force`` (gest_drake.store.prepare_output_folder).
        perception: gest_drake.core.perception.PerceptionConfig (default: the defaults, with the glove's
            colour model when the dataset was rendered with a glove); its tracker seed is replaced by
            ``seed``. Recorded in the model (``info["perception"]``).
        videos: a labels file of the user's own clips (gest_drake.labelled_clips: columns path, gesture),
            observed with the same perception and added to the classifier's training (they have no joint
            angles); recorded in the model (``info["videos"]``: the labels file and each clip's path,
            SHA-256 and label).
        clip_observations: the clips' observations, when the caller has them already.
        scheduler: the address of a Dask cluster's scheduler to observe the takes on, in place of ``jobs``
            (gest_drake.cluster; the result does not depend on it).

    Returns:
        (model, observations of the training takes, with the truth's TRACK_ON_HAND: :func:`with_track_truth`).
    """
    from gest_drake.model import GestureModel
    from gest_drake.observe import observe_videos

    preset = preset_of(preset)
    clips = []
    if videos is not None:  # checked before any work: a bad labels file leaves nothing behind
        from gest_drake.labelled_clips import read_labels

        clips = read_labels(videos)
    if scheduler:
        from gest_drake.cluster import check_scheduler_address

        scheduler = check_scheduler_address(scheduler)  # before anything is written
    if out_dir is not None:
        from gest_drake.store import prepare_output_folder

        prepare_output_folder(out_dir, "model", force)
    takes = dataset_takes(dataset, "train")
    perception = (perception or dataset_perception(dataset)).with_seed(seed)
    if observations is None or (clips and clip_observations is None):
        from gest_drake.cluster import executor_for

        videos_to_observe = (len(takes.entries) if observations is None else 0) + len(clips)
        with executor_for(None, jobs, scheduler, announce=progress, tasks=videos_to_observe) as executor:
            if observations is None:
                observations = observe_videos(takes.video_paths(), executor=executor, progress=progress,
                                              desc="observing training takes", perception=perception)
            if clips and clip_observations is None:
                clip_observations = observe_videos([clip.file for clip in clips], executor=executor,
                                                   progress=progress, desc="observing labelled clips",
                                                   perception=perception)
    # No timings in the model's manifest: the same dataset and seed give the same model folder, bit for bit.
    info = dict(dataset=str(Path(dataset).resolve()), train_takes=takes.ids, seed=int(seed),
                perception=perception.to_json())
    if clips:
        info["videos"] = dict(labels=str(Path(videos).resolve()), clips=[clip.to_json() for clip in clips])
    joint_angles = takes.joint_angles()
    check_take_lengths(takes, observations, joint_angles)
    observations = with_track_truth(takes, observations)
    model = GestureModel.fit(observations, joint_angles, takes.labels, preset=preset, seed=seed, info=info,
                             clip_observations=clip_observations or [], clip_labels=[clip.gesture for clip in clips])
    if out_dir is not None:
        model.save(out_dir)
    return model, observations
