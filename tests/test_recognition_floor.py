"""Recognition floors that a classifier answering "unidentified" to everything fails (issue 14): on
rendered validation takes of the simulated demonstrator, and on the shared real clips (skipped, saying
where it looked, when they are not there).

The floors are the measured figures of this version (seeded, deterministic), not aspirations: the
README's recognition figures come from larger datasets and the real commands.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from conftest import real_data_missing, real_data_root


def test_default_model_recognises_rendered_validation_takes(small_dataset, small_model):
    # small_dataset: one training and one validation take per gesture. Measured: greeting and fanning
    # recognised, rotating and closer/away unidentified (one training take each is little).
    from gest_drake.core.perception import PerceptionConfig
    from gest_drake.observe import observe_videos
    from gest_drake.training import dataset_takes

    validation = dataset_takes(small_dataset, "validation")
    observations = observe_videos(validation.video_paths(), progress=False,
                                  perception=PerceptionConfig.of_model(small_model))
    predicted = np.array([small_model.classify(o).gesture for o in observations])
    labels = np.array(validation.labels)
    assert (labels > 0).all()
    recognised = int((predicted == labels).sum())
    assert recognised >= 2, f"recognised {recognised} of {len(labels)} rendered validation takes: {predicted}"
    # never a wrong gesture: what is not recognised is unidentified
    assert np.all((predicted == labels) | (predicted == 0))


REALISTIC_TRAIN = Path(__file__).parent / "data" / "realistic_train_observations.npz"
# What the default model of the stored realistic training takes (tests/data/README.md says how the file was
# made; remade at 00:10 on 2026-12-22 from the realistic set rendered with main 692060f, realtrack's render,
# observed with main d812b7d, face_target 20) does on the 20 shared clips, measured with this version (SOM
# seed 0: a committee of 15 SOMs, the takes tracked off the rendered hand left out; README "Recognition of the
# shared real clips"): synthetic-only it recognises 7 of the 8 labelled clips (fanning 3, rotating 4) and
# leaves 11 of the 12 none-clips unidentified (the issue asks >= 7 and >= 10); leave-one-condition-out
# (trained also with the other three conditions' clips) it recognises 8 of 8 and leaves 12 of 12
# unidentified (the issue asks 8 of 8 and >= 11). SOM seeds 1-4 (full-precision observations): synthetic-only
# 6, 6, 6, 7 of 8 and 11 of 12 each, leave-one-condition-out 8, 8, 7, 7 of 8 and 12 of 12 each: the floor is
# seed 0's, as measured. The previous classifier (one SOM, every found take) gave 2 / 7 and 7 / 11 on the
# earlier set.
SYNTHETIC_FLOOR = dict(recognised=7, unidentified=11)
LOCO_FLOOR = dict(recognised=8, unidentified=12)


def _stored_realistic_takes():
    """The observations, joint angles and labels of the realistic dataset's training takes stored in
    tests/data (tests/data/make_realistic_observations.py): no rendering in the test."""
    from gest_drake.model import TRACK_ON_HAND
    from gest_drake.store import load_npz

    data = load_npz(REALISTIC_TRAIN)
    offsets = data["offsets"]
    observations, joint_angles = [], []
    for k in range(len(data["labels"])):
        a, b = int(offsets[k]), int(offsets[k + 1])
        observation = {key: data[key][a:b].astype(float) for key in
                       ("centroid", "area", "theta", "histogram", "direction", "body")}
        observation.update(found=data["found"][a:b], fps=float(data["fps"][k]), image_size=data["image_size"][k])
        observation[TRACK_ON_HAND] = float(data["track_on_hand"][k])  # from the dataset's truth, as `train` has it
        observations.append(observation)
        joint_angles.append(data["joint_angles"][a:b].astype(float))
    return observations, joint_angles, data["labels"].astype(int).tolist()


def test_realistic_model_on_the_real_clips_synthetic_only_and_leave_one_condition_out():
    """Issue 14's headline, at the measured figures (SYNTHETIC_FLOOR, LOCO_FLOOR): a default model trained on
    the realistic demonstrator alone (no real clip), and again with the other conditions' clips, on the 20
    shared clips. An always-unidentified classifier fails both recognition floors."""
    clips_dir = real_data_root() / "dynamic-gestures"
    if not (clips_dir / "labels.csv").is_file():
        pytest.skip(real_data_missing("dynamic-gestures"))
    from gest_drake.labelled_clips import count_verdicts, leave_one_condition_out, read_labels
    from gest_drake.model import GestureModel
    from gest_drake.observe import observe_videos

    observations, joint_angles, labels = _stored_realistic_takes()
    model = GestureModel.fit(observations, joint_angles, labels, preset="default", seed=0)
    clips = read_labels(clips_dir / "labels.csv")
    real = observe_videos([c.file for c in clips], progress=False)
    clip_labels = [int(c.gesture or 0) for c in clips]
    predicted = [model.classify(o).gesture for o in real]
    counts = count_verdicts(clip_labels, predicted)
    assert (counts["recognised"]["n"], counts["unidentified"]["n"]) == (8, 12)
    assert counts["recognised"]["k"] >= SYNTHETIC_FLOOR["recognised"], f"synthetic-only: {predicted}"
    assert counts["unidentified"]["k"] >= SYNTHETIC_FLOOR["unidentified"], f"synthetic-only: {predicted}"
    held_out = [0] * len(clips)
    for _, test, train in leave_one_condition_out(clips):
        loco = model.with_clips(observations, labels, [real[k] for k in train], [clip_labels[k] for k in train])
        for k in test:
            held_out[k] = loco.classify(real[k]).gesture
    counts = count_verdicts(clip_labels, held_out)
    assert counts["recognised"]["k"] >= LOCO_FLOOR["recognised"], f"leave-one-condition-out: {held_out}"
    assert counts["unidentified"]["k"] >= LOCO_FLOOR["unidentified"], f"leave-one-condition-out: {held_out}"
