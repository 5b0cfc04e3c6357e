"""Writes tests/data/realistic_train_observations.npz: the observations of a realistic dataset's training
takes (what `gest-drake train` observes), which tests/test_recognition_floor.py trains a synthetic-only
model on to recognise the shared real clips without rendering anything.

    gest-drake dataset W --realism --size 320x180 --fps 30 --per-gesture 16 --train-per-gesture 10 --negatives 36
    python tests/data/make_realistic_observations.py W tests/data/realistic_train_observations.npz

Per frame, concatenated over the takes in manifest order (``offsets``: where each take starts): found,
centroid, area, theta, histogram, direction, body (the perception chain's outputs, float32) and the truth's
joint angles; per take: label (1-4, 0 for a negative), fps, image size, the take's id and track_on_hand (the share
of the frames where the tracker found a hand that lie within one rendered hand size of the rendered hand:
gest_drake.training.with_track_truth, what `gest-drake train` gives the classifier).
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

PER_FRAME = ("centroid", "area", "theta", "histogram", "direction", "body")


def main(dataset: str, out: str, cache: str | None = None) -> None:
    from gest_drake.observe import observe_videos
    from gest_drake.store import load_npz, save_npz_atomic
    from gest_drake.model import TRACK_ON_HAND
    from gest_drake.training import dataset_perception, dataset_takes, with_track_truth

    takes = dataset_takes(dataset, "train")
    if cache:  # observations saved earlier (one CACHE/<take id>.npz per take, as observe_videos returned them)
        observations = [load_npz(Path(cache) / f"{take_id}.npz") for take_id in takes.ids]
    else:
        observations = observe_videos(takes.video_paths(), jobs=2, perception=dataset_perception(dataset))
    joint_angles = takes.joint_angles()
    observations = with_track_truth(takes, observations)
    lengths = [len(o["found"]) for o in observations]
    arrays = dict(
        offsets=np.concatenate([[0], np.cumsum(lengths)]).astype(np.int64),
        labels=np.asarray(takes.labels, np.int64), ids=np.asarray(takes.ids),
        fps=np.asarray([float(o["fps"]) for o in observations]),
        image_size=np.asarray([o["image_size"] for o in observations], np.int64),
        track_on_hand=np.asarray([float(o[TRACK_ON_HAND]) for o in observations]),
        found=np.concatenate([np.asarray(o["found"], bool) for o in observations]),
        joint_angles=np.concatenate(joint_angles).astype(np.float32))
    for key in PER_FRAME:
        arrays[key] = np.concatenate([np.asarray(o[key], float) for o in observations]).astype(np.float32)
    save_npz_atomic(Path(out), **arrays)


if __name__ == "__main__":
    main(*sys.argv[1:4])
