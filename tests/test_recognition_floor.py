"""Recognition floors that a classifier answering "unidentified" to everything fails (issue 14): on
rendered validation takes of the simulated demonstrator, and on the shared real clips (skipped, saying
where it looked, when they are not there).

The floors are the measured figures of this version (seeded, deterministic), not aspirations: the
README's recognition figures come from larger datasets and the real commands.
"""

from __future__ import annotations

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


def test_real_clips_are_recognised_with_one_other_conditions_clips_in_training(small_dataset, small_model):
    """The 3 m clips (10 of the 20): the small model's classifier trained again with the 3m_Clear clips
    added (as ``train --videos`` does) names the 3m_Cluttered clips. Measured: the fanning clip
    recognised (the rotating one taken for fanning), the three none-clips unidentified."""
    clips_dir = real_data_root() / "dynamic-gestures"
    if not (clips_dir / "labels.csv").is_file():
        pytest.skip(real_data_missing("dynamic-gestures"))
    from gest_drake.core.perception import PerceptionConfig
    from gest_drake.labelled_clips import count_verdicts, read_labels
    from gest_drake.observe import observe_videos
    from gest_drake.training import dataset_takes

    clips = [c for c in read_labels(clips_dir / "labels.csv") if c.condition in ("3m_Clear", "3m_Cluttered")]
    perception = PerceptionConfig.of_model(small_model)
    observations = observe_videos([c.file for c in clips], progress=False, perception=perception)
    train = [k for k, c in enumerate(clips) if c.condition == "3m_Clear"]
    test = [k for k, c in enumerate(clips) if c.condition == "3m_Cluttered"]
    takes = dataset_takes(small_dataset, "train")
    take_observations = observe_videos(takes.video_paths(), progress=False, perception=perception)
    model = small_model.with_clips(take_observations, takes.labels, [observations[k] for k in train],
                                   [clips[k].gesture for k in train])
    labels = [clips[k].gesture for k in test]
    predicted = [model.classify(observations[k]).gesture for k in test]
    counts = count_verdicts(labels, predicted)
    assert counts["recognised"]["n"] == 2 and counts["unidentified"]["n"] == 3
    assert counts["recognised"]["k"] >= 1, f"recognised none of the labelled 3m_Cluttered clips: {predicted}"
    assert counts["unidentified"]["k"] >= 3, f"a none-clip taken for a gesture: {predicted}"
