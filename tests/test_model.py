"""The trained model and its folder: round trip, clear errors for damaged, foreign, newer-format folders,
empty datasets; the GRNN inside predicts what Nadaraya-Watson predicts on its own training rows."""

from __future__ import annotations

import json
import shutil

import numpy as np
import pytest

from gest_drake.cli import main
from gest_drake.errors import GestDrakeError, InvalidArgument
from gest_drake.model import FORMAT_VERSION, GestureModel, read_model_manifest
from gest_drake.observe import observe_video
from gest_drake.training import dataset_takes


def _validation_observations(dataset):
    takes = dataset_takes(dataset, "validation")
    return takes, [observe_video(path) for path in takes.video_paths()]


def test_saved_model_predicts_exactly_what_the_trained_one_does(small_model, small_dataset, tmp_path):
    loaded = GestureModel.load(small_model.folder)
    takes, observations = _validation_observations(small_dataset)
    for observation in observations:
        np.testing.assert_array_equal(loaded.joint_angles(observation), small_model.joint_angles(observation))
        assert loaded.classify(observation) == small_model.classify(observation)
    manifest = json.loads((small_model.folder / "manifest.json").read_text())
    assert manifest["format_version"] == FORMAT_VERSION and manifest["preset"] == "default"
    assert manifest["info"]["train_takes"] == ["g1_000", "g2_000", "g3_000", "g4_000"]


def test_model_outputs_are_finite_and_in_range(small_model, small_dataset):
    _, observations = _validation_observations(small_dataset)
    for observation in observations:
        q = small_model.joint_angles(observation)
        assert q.shape == (len(observation["found"]), 6) and np.all(np.isfinite(q))
        verdict = small_model.classify(observation)
        assert verdict.gesture in (0, 1, 2, 3, 4) and 0 <= verdict.node < 36 and np.isfinite(verdict.distance)


def _copy(model, tmp_path):
    folder = tmp_path / "model"
    shutil.copytree(model.folder, folder)
    return folder


def test_default_model_maps_each_frame_with_the_grnn_of_the_gesture_recognised_so_far(small_model, small_dataset):
    """Frame k goes to the GRNN trained on the frames of the gesture the classifier names after frames 0..k
    (checked against the classifier run on each cut of the take), the GRNN of all gestures before that."""
    from gest_drake.model import observation_frame_features

    assert sorted(small_model.gesture_grnns) == [1, 2, 3, 4]
    for gesture, grnn in small_model.gesture_grnns.items():  # each trained on its gesture's frames only
        assert 0 < len(grnn.X_) < len(small_model.grnn.X_)
    _, observations = _validation_observations(small_dataset)
    observation = observations[0]
    T = len(observation["found"])
    features = observation_frame_features("default", observation)
    q = small_model.joint_angles(observation)
    gestures = small_model.running_gestures(observation)
    assert gestures[-1] == small_model.classify(observation).gesture
    for k in sorted({0, T // 3, T - 1} | set(np.flatnonzero(np.diff(gestures)) + 1)):
        cut = {name: (value[:k + 1] if np.ndim(value) and len(value) == T else value)
               for name, value in observation.items()}
        gesture = small_model.classify(cut).gesture
        assert gestures[k] == gesture
        grnn = small_model.gesture_grnns.get(gesture, small_model.grnn)
        np.testing.assert_allclose(q[k], grnn.predict(features[k:k + 1])[0], rtol=0, atol=1e-12)


def test_damaged_foreign_and_newer_model_folders_are_clear_errors(small_model, tmp_path):
    folder = _copy(small_model, tmp_path)
    grnn = folder / "grnn.npz"
    grnn.write_bytes(grnn.read_bytes()[: grnn.stat().st_size // 2])
    with pytest.raises(GestDrakeError, match="grnn.npz is truncated or corrupt"):
        GestureModel.load(folder)
    folder = _copy(small_model, tmp_path / "b")
    manifest = json.loads((folder / "manifest.json").read_text())
    manifest["format_version"] = FORMAT_VERSION + 1
    (folder / "manifest.json").write_text(json.dumps(manifest))
    with pytest.raises(GestDrakeError, match="upgrade gest-drake or train the model again"):
        GestureModel.load(folder)
    (folder / "manifest.json").write_text("{not json")
    with pytest.raises(GestDrakeError, match="manifest.json is corrupt"):
        GestureModel.load(folder)
    with pytest.raises(GestDrakeError, match="does not exist"):
        GestureModel.load(tmp_path / "nowhere")
    (tmp_path / "empty").mkdir()
    with pytest.raises(GestDrakeError, match="manifest.json is missing"):
        GestureModel.load(tmp_path / "empty")
    folder = _copy(small_model, tmp_path / "c")
    (folder / "som.npz").unlink()
    with pytest.raises(GestDrakeError, match="som.npz does not exist"):
        GestureModel.load(folder)
    folder = _copy(small_model, tmp_path / "d")
    (folder / "grnn_gesture_2.npz").unlink()
    with pytest.raises(GestDrakeError, match="grnn_gesture_2.npz does not exist"):
        GestureModel.load(folder)
    folder = _copy(small_model, tmp_path / "v2")  # a default-preset classifier of the version 2 take features
    manifest = json.loads((folder / "manifest.json").read_text())
    manifest.update(format_version=2)
    (folder / "manifest.json").write_text(json.dumps(manifest))
    with pytest.raises(GestDrakeError, match="default-preset model of the older format version 2.*train it again"):
        GestureModel.load(folder)
    # a paper-preset version 1 manifest (pulse sums only: unchanged features, no per-gesture GRNNs) still reads
    manifest.update(format_version=1, gesture_grnns=[], preset="paper")
    (folder / "manifest.json").write_text(json.dumps(manifest))
    assert read_model_manifest(folder)["format_version"] == 1
    manifest["format_version"] = 0
    (folder / "manifest.json").write_text(json.dumps(manifest))
    with pytest.raises(GestDrakeError, match="older format version 0; train it again"):
        GestureModel.load(folder)
    folder = _copy(small_model, tmp_path / "e")
    manifest = json.loads((folder / "manifest.json").read_text())
    manifest["gesture_grnns"] = [1, 7]
    (folder / "manifest.json").write_text(json.dumps(manifest))
    with pytest.raises(GestDrakeError, match="gesture_grnns must list gesture ids"):
        GestureModel.load(folder)


def test_train_refuses_an_empty_dataset_and_bad_arguments(small_dataset, tmp_path, capsys):
    empty = tmp_path / "empty"
    shutil.copytree(small_dataset, empty)
    manifest = json.loads((empty / "manifest.json").read_text())
    manifest["takes"] = [t for t in manifest["takes"] if t["split"] != "train"]
    (empty / "manifest.json").write_text(json.dumps(manifest))
    with pytest.raises(InvalidArgument, match="has no train takes"):
        dataset_takes(empty, "train")
    assert main(["train", str(empty), "--out", str(tmp_path / "m"), "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "has no train takes" in err[0]
    assert main(["train", str(tmp_path / "nothing"), "--out", str(tmp_path / "m"), "--quiet"]) == 2
    assert "is not a gest-drake dataset" in capsys.readouterr().err
    assert not (tmp_path / "m").exists()


def test_paper_preset_uses_the_histogram_and_sigma_one(small_dataset, tmp_path):
    from gest_drake.training import train_model

    model, observations = train_model(small_dataset, tmp_path / "paper", preset="paper", progress=False)
    assert model.preset.name == "paper" and model.grnn.sigma == 1.0 and model.grnn.n_features_in_ == 36
    assert model.recogniser.som.n_features_in_ == 25
    # The GRNN with sigma 1 on its own training rows equals a direct Nadaraya-Watson average.
    from gest_drake.model import observation_frame_features

    X = observation_frame_features("paper", observations[0])[:10]
    Z = (X - model.grnn.mean_) / model.grnn.scale_
    d2 = ((Z[:, None, :] - model.grnn.X_[None]) ** 2).sum(axis=2)
    w = np.exp(-(d2 - d2.min(axis=1, keepdims=True)) / 2.0)
    expected = w @ model.grnn.Y_ / w.sum(axis=1, keepdims=True)
    np.testing.assert_allclose(model.grnn.predict(X), expected, rtol=0, atol=1e-12)
    assert GestureModel.load(tmp_path / "paper").preset.name == "paper"


def test_negatives_train_the_classifier_only(small_dataset):
    """Takes labelled 0 (a dataset's --negatives) teach the SOM to say unidentified; the GRNNs and the
    SNN's weights learn the gestures alone, exactly as without them."""
    from gest_drake.training import train_model

    plain, observations = train_model(small_dataset, None, progress=False)
    train = dataset_takes(small_dataset, "train")
    validation, negatives = _validation_observations(small_dataset)
    angles = train.joint_angles() + validation.joint_angles()
    model = GestureModel.fit(observations + negatives, angles, train.labels + [0] * len(negatives), seed=0)
    np.testing.assert_array_equal(model.grnn.X_, plain.grnn.X_)
    np.testing.assert_array_equal(model.recogniser.snn.weights_, plain.recogniser.snn.weights_)
    assert sorted(model.gesture_grnns) == sorted(plain.gesture_grnns) == [1, 2, 3, 4]
    assert model.info["negative_takes"] == len(negatives) and model.info["takes"] == len(observations)
    som = model.recogniser.som
    assert 0 in som.classes_ and som.node_counts_[:, list(som.classes_).index(0)].sum() == len(negatives)
    # a take taught as a negative is named unidentified (it wins a node of its own or of label 0)
    assert sum(model.classify(o).gesture == 0 for o in negatives) >= len(negatives) - 1
    with pytest.raises(InvalidArgument, match="at least one gesture"):
        GestureModel.fit(negatives, validation.joint_angles(), [0] * len(negatives))


def test_takes_without_a_tracked_hand_do_not_train_the_classifier(small_dataset):
    """A take whose hand the tracker found on fewer than MIN_FOUND_SHARE of its frames (a realistic take
    filmed from 4 m, say) describes no motion: it does not train the SOM (else a "no hand" node answers
    its gesture), and the model says so in its info; a take found just often enough still trains it."""
    from gest_drake.model import MIN_FOUND_SHARE
    from gest_drake.training import train_model

    _, observations = train_model(small_dataset, None, progress=False)
    train = dataset_takes(small_dataset, "train")
    lost = dict(observations[1], found=np.zeros_like(np.asarray(observations[1]["found"], bool)))
    few = np.asarray(observations[2]["found"], bool).copy()
    few[: int(np.ceil(MIN_FOUND_SHARE * len(few)))] = True
    few[int(np.ceil(MIN_FOUND_SHARE * len(few))):] = False
    barely = dict(observations[2], found=few)  # found on exactly the share (rounded up): kept
    angles = train.joint_angles()
    model = GestureModel.fit(observations + [lost, barely], angles + [angles[1], angles[2]],
                             train.labels + [train.labels[1], train.labels[2]], seed=0)
    assert model.recogniser.som.node_counts_.sum() == len(observations) + 1  # every take but the lost one
    assert model.info["classifier_left_out"]["takes"] == 1
    assert model.info["classifier_left_out"]["labels"] == [train.labels[1]]
    plain = GestureModel.fit(observations, angles, train.labels, seed=0)
    assert "classifier_left_out" not in plain.info  # the default dataset's model manifest is unchanged
    with pytest.raises(InvalidArgument, match="25%"):
        plain.fit_classifier([lost], [train.labels[1]])


def test_takes_tracked_off_the_rendered_hand_do_not_train_the_classifier(small_dataset):
    """A training take whose track lies mostly off the rendered hand (the forearm, the face: realistic takes)
    does not train the SOM (MIN_TRACK_ON_HAND of the found frames, from the dataset's truth); the papers'
    demonstrator's takes are tracked on the hand, so they all still train it and the manifest says nothing."""
    from gest_drake.model import MIN_TRACK_ON_HAND, TRACK_ON_HAND, track_on_hand_share
    from gest_drake.store import load_npz
    from gest_drake.training import train_model

    # hand-derived: found on 3 of 4 frames, hand size sqrt(16) = 4 px; errors 0, 3 (within), 10 (off)
    toy = dict(found=np.array([1, 1, 1, 0], bool), centroid=np.array([[0, 0], [3, 0], [10, 0], [0, 0]], float))
    assert track_on_hand_share(toy, np.zeros((4, 2)), np.full(4, 16.0)) == pytest.approx(2 / 3)
    assert track_on_hand_share(dict(toy, found=np.zeros(4, bool)), np.zeros((4, 2)), np.full(4, 16.0)) == 0.0
    with pytest.raises(InvalidArgument):
        track_on_hand_share(toy, np.zeros((3, 2)), np.full(4, 16.0))

    plain, observations = train_model(small_dataset, None, progress=False)
    train = dataset_takes(small_dataset, "train")
    assert all(o[TRACK_ON_HAND] >= MIN_TRACK_ON_HAND for o in observations)
    assert "classifier_left_out_off_hand" not in plain.info
    # the same take with its track moved 3 hand sizes away from the rendered hand (a forearm's track)
    truth = load_npz(small_dataset / train.entries[1]["truth"])
    size = float(np.sqrt(np.median(truth["hand_area_px"])))
    moved = dict(observations[1], centroid=np.asarray(observations[1]["centroid"]) + [0.0, -3.0 * size])
    moved[TRACK_ON_HAND] = track_on_hand_share(moved, truth["hand_px"], truth["hand_area_px"])
    assert moved[TRACK_ON_HAND] < MIN_TRACK_ON_HAND
    angles = train.joint_angles()
    model = GestureModel.fit(observations + [moved], angles + [angles[1]], train.labels + [train.labels[1]], seed=0)
    assert model.recogniser.som.node_counts_.sum() == len(observations)
    assert model.info["classifier_left_out_off_hand"]["takes"] == 1
    assert model.info["classifier_left_out_off_hand"]["labels"] == [train.labels[1]]
    # without the truth's share (a user's clip) the same observation trains it
    unknown = {k: v for k, v in moved.items() if k != TRACK_ON_HAND}
    model = GestureModel.fit(observations + [unknown], angles + [angles[1]], train.labels + [train.labels[1]], seed=0)
    assert model.recogniser.som.node_counts_.sum() == len(observations) + 1
