"""Recognition of labelled real clips by a trained model, synthetic-only and leave-one-condition-out, without
the rest of `gest-drake evaluate --real` (no imitations): a minute where evaluate takes most of an hour.

    python examples/recognise_real_clips.py DATASET MODEL_DIR ../shared/data/real/dynamic-gestures

DATASET is the dataset MODEL_DIR was trained on (its training takes train the leave-one-condition-out
models with the other conditions' clips); the folder of clips has a labels.csv (path, gesture)."""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from gest_drake.labelled_clips import count_verdicts, k_of_n, leave_one_condition_out, read_labels
from gest_drake.model import GestureModel
from gest_drake.observe import observe_videos
from gest_drake.training import dataset_takes, with_track_truth


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("dataset")
    parser.add_argument("model")
    parser.add_argument("clips", help="a folder with labels.csv")
    args = parser.parse_args()
    clips = read_labels(Path(args.clips) / "labels.csv")
    observations = observe_videos([clip.file for clip in clips], progress=False)
    train = dataset_takes(args.dataset, "train")
    # with the truth's track-on-hand share, as `train` fits them (takes tracked off the hand train no classifier)
    train_observations = with_track_truth(train, observe_videos(train.video_paths(), progress=False))
    model = GestureModel.load(args.model)
    labels = np.array([clip.gesture for clip in clips], int)
    som_seed = int(model.info.get("som", {}).get("seed", 0))
    synthetic_only = [model.classify(o).gesture for o in observations]
    held_out = np.zeros(len(clips), int)
    for _, test, trained in leave_one_condition_out(clips):
        loco = model.with_clips(train_observations, train.labels, [observations[k] for k in trained],
                                labels[trained].tolist(), seed=som_seed)
        for k in test:
            held_out[k] = loco.classify(observations[k]).gesture
    for name, verdicts in (("synthetic-only", synthetic_only), ("leave-one-condition-out", held_out)):
        counts = count_verdicts(labels, verdicts)
        print(f"{name}: recognised {k_of_n(counts['recognised'])}, unidentified {k_of_n(counts['unidentified'])}")
    for clip, a, b in zip(clips, synthetic_only, held_out):
        print(f"  {clip.path}: label {clip.gesture}, synthetic-only {a}, leave-one-condition-out {b}")


if __name__ == "__main__":
    main()
