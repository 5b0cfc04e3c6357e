"""A user's own labelled clips: the labels file (train --videos, evaluate --real), none-clips as negatives
of the SOM classifier, the leave-one-condition-out split and train --videos end to end."""

from __future__ import annotations

import hashlib
import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from gest_drake.errors import GestDrakeError
from gest_drake.labelled_clips import leave_one_condition_out, read_labels


def _clip_folder(tmp_path: Path, names=("a/one.avi", "a/two.avi", "b/three.avi", "four.avi")) -> Path:
    """A folder of small readable videos at the given paths."""
    from gest_drake.video import write_video

    frames = np.random.default_rng(0).integers(0, 255, (4, 48, 64, 3), dtype=np.uint8)
    for name in names:
        (tmp_path / name).parent.mkdir(parents=True, exist_ok=True)
        write_video(tmp_path / name, frames, 20.0)
    return tmp_path


def _labels(folder: Path, text: str, name: str = "labels.csv") -> Path:
    path = folder / name
    path.write_text(text)
    return path


def test_labels_file_is_read_with_paths_relative_to_its_folder(tmp_path):
    folder = _clip_folder(tmp_path)
    # The shared clips' own layout (an extra column, blank = none), names and numbers as gestures.
    labels = _labels(folder, "path,motion,gesture\na/one.avi,vertical,2\na/two.avi,circle_cw,\n"
                             "b/three.avi,x,closer/away\nfour.avi,none,none\n")
    clips = read_labels(labels)
    assert [(c.path, c.gesture, c.line) for c in clips] == [("a/one.avi", 2, 2), ("a/two.avi", 0, 3),
                                                             ("b/three.avi", 4, 4), ("four.avi", 0, 5)]
    assert clips[0].file == folder / "a" / "one.avi"
    assert [c.condition for c in clips] == ["a", "a", "b", "four.avi"]
    expected = hashlib.sha256((folder / "b" / "three.avi").read_bytes()).hexdigest()
    assert clips[2].to_json() == dict(path="b/three.avi", sha256=expected, gesture=4)
    # columns in another order, "0" for none, names in any case
    other = _labels(folder, "gesture,path\n0,a/one.avi\nRotating,a/two.avi\n", "other.csv")
    assert [c.gesture for c in read_labels(other)] == [0, 3]


def test_the_shared_clips_labels_file_is_accepted_as_it_is():
    from gest_drake.realclips import real_data_dir

    labels = real_data_dir() / "dynamic-gestures" / "labels.csv"
    if not labels.is_file():
        pytest.skip(f"real clips not found at {labels.parent}")
    clips = read_labels(labels)
    assert len(clips) == 20
    assert sorted(c.gesture for c in clips) == [0] * 12 + [2] * 4 + [3] * 4
    assert {c.condition for c in clips} == {"2m_Clear", "2m_Cluttered", "3m_Clear", "3m_Cluttered"}


@pytest.mark.parametrize("text, message", [
    ("path,gesture\na/one.avi,2\nmissing.avi,1\n", "line 3: video missing.avi does not exist"),
    ("path,gesture\na/one.avi,wave\n", "line 2: unknown gesture 'wave' for a/one.avi (allowed: 1 (greeting)"),
    ("path,gesture\na/one.avi,5\n", "unknown gesture '5'"),
    ("path,gesture\na/one.avi,2,extra\n", "line 2: 3 fields where the header has 2"),
    ("path,gesture\na/one.avi\n", "line 2: 1 fields where the header has 2"),
    ('path,gesture\n"a/one.avi,2\n', "malformed CSV"),
    ("file,label\na/one.avi,2\n", "no column 'path'"),
    ("path,motion\na/one.avi,2\n", "no column 'gesture'"),
    ("", "is empty"),
    ("path,gesture\n", "lists no clips"),
    ("path,gesture\n,2\n", "line 2: the path is blank"),
    ("path,gesture\na/one.avi,2\na/one.avi,3\n", "line 3: a/one.avi is listed twice (also on line 2)"),
    ("path,gesture\nnotvideo.txt,2\n", "line 2: "),
])
def test_bad_labels_files_are_one_line_errors_naming_the_file_and_line(tmp_path, text, message):
    folder = _clip_folder(tmp_path)
    (folder / "notvideo.txt").write_text("not a video")
    labels = _labels(folder, text)
    with pytest.raises(GestDrakeError) as error:
        read_labels(labels)
    assert message in str(error.value)
    assert str(labels) in str(error.value) and "\n" not in str(error.value)


def test_bad_bytes_and_a_missing_labels_file(tmp_path):
    with pytest.raises(GestDrakeError, match="does not exist"):
        read_labels(tmp_path / "nothing.csv")
    binary = tmp_path / "binary.csv"
    binary.write_bytes(b"path,gesture\n\xff\xfe,1\n")
    with pytest.raises(GestDrakeError, match="not UTF-8"):
        read_labels(binary)


def test_train_cli_refuses_a_bad_labels_file_in_one_line_before_any_work(tmp_path, capsys, small_dataset):
    from gest_drake.cli import main

    folder = _clip_folder(tmp_path / "clips")
    labels = _labels(folder, "path,gesture\na/one.avi,3\nb/gone.avi,1\n")
    out = tmp_path / "model"
    assert main(["train", str(small_dataset), "--out", str(out), "--videos", str(labels), "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "line 3: video b/gone.avi does not exist" in err
    assert not out.exists()


def test_leave_one_condition_out_holds_out_exactly_each_conditions_clips(tmp_path):
    folder = _clip_folder(tmp_path)
    clips = read_labels(_labels(folder, "path,gesture\na/one.avi,2\nb/three.avi,\na/two.avi,3\nfour.avi,1\n"))
    splits = leave_one_condition_out(clips)
    assert [(name, held, kept) for name, held, kept in splits] == [
        ("a", [0, 2], [1, 3]), ("b", [1], [0, 2, 3]), ("four.avi", [3], [0, 1, 2])]


def test_none_samples_teach_the_som_to_say_unidentified_on_fresh_draws():
    """Hand-made clusters: four gestures, and a negative cluster beside gesture 1. Without distance
    rejection (reject_factor inf), a map trained on the gestures alone names its points a gesture; with
    negatives of that cluster (label 0) in training, fresh points of it fall on nodes labelled 0
    (unidentified) and fresh gesture points keep their gesture."""
    from gest_drake.core.som import SOMClassifier

    rng = np.random.default_rng(0)
    centres = {1: (0, 0), 2: (10, 0), 3: (0, 10), 4: (10, 10)}
    negative_centre = np.array([2.5, 0.0])

    def draw(centre, n):
        return np.asarray(centre, float) + 0.6 * rng.standard_normal((n, 2))

    X = np.vstack([draw(c, 12) for c in centres.values()])
    y = np.repeat(list(centres), 12)
    negatives = draw(negative_centre, 12)
    fresh_gestures = {g: draw(c, 20) for g, c in centres.items()}
    fresh_negatives = draw(negative_centre, 20)

    plain = SOMClassifier(rows=4, cols=4, seed=0, reject_factor=np.inf).fit(X, y)
    with_negatives = SOMClassifier(rows=4, cols=4, seed=0, reject_factor=np.inf).fit(
        np.vstack([X, negatives]), np.concatenate([y, np.zeros(12, int)]))
    assert np.all(plain.predict(fresh_negatives) > 0)  # the map without them names them a gesture
    assert np.mean(with_negatives.predict(fresh_negatives) == 0) >= 0.9
    assert 0 in with_negatives.node_labels_[with_negatives.node_labelled_]
    for gesture, points in fresh_gestures.items():
        assert np.mean(with_negatives.predict(points) == gesture) >= 0.9
    # the threshold is the gestures' alone: negatives far away do not widen it
    far = SOMClassifier(rows=4, cols=4, seed=0).fit(np.vstack([X, draw((60, 60), 12)]),
                                                    np.concatenate([y, np.zeros(12, int)]))
    gestures_only = SOMClassifier(rows=4, cols=4, seed=0).fit(X, y)
    assert far.threshold_ < 2 * gestures_only.threshold_
    with pytest.raises(Exception, match="at least one gesture"):
        SOMClassifier(rows=2, cols=2).fit(negatives, np.zeros(12, int))


def test_train_videos_adds_clips_to_the_classifier_and_records_them(small_dataset, tmp_path):
    """Rendered takes treated as a user's clips with known labels: the validation takes, labelled none.
    The model trained with them names them unidentified (the model without them names them gestures),
    its GRNN is unchanged (clips have no joint angles), and its manifest records each clip. (On this
    2 x 2 map a none-clip shares a node with the training take of its gesture, and the tie goes to 0.)"""
    from gest_drake.demonstrator.dataset import read_manifest
    from gest_drake.model import GestureModel
    from gest_drake.observe import observe_videos
    from gest_drake.training import train_model

    clips_dir = tmp_path / "clips"
    clips_dir.mkdir()
    takes = [t for t in read_manifest(small_dataset)["takes"] if t["split"] == "validation"]
    rows = ["path,gesture"]
    for take in takes:
        shutil.copy(small_dataset / take["video"], clips_dir / Path(take["video"]).name)
        rows.append(f"{Path(take['video']).name},")
    (clips_dir / "labels.csv").write_text("\n".join(rows) + "\n")
    plain, observations = train_model(small_dataset, None, progress=False)
    model, _ = train_model(small_dataset, tmp_path / "model", progress=False, observations=observations,
                           videos=clips_dir / "labels.csv")
    clip_observations = observe_videos([clips_dir / Path(t["video"]).name for t in takes], progress=False,
                                       perception=None)
    assert [model.classify(o).gesture for o in clip_observations] == [0] * len(takes)
    assert any(plain.classify(o).gesture for o in clip_observations)
    np.testing.assert_array_equal(model.grnn.X_, plain.grnn.X_)
    manifest = json.loads((tmp_path / "model" / "manifest.json").read_text())
    recorded = manifest["info"]["videos"]
    assert recorded["labels"] == str((clips_dir / "labels.csv").resolve())
    assert recorded["clips"] == [dict(path=Path(t["video"]).name, gesture=0,
                                      sha256=hashlib.sha256((small_dataset / t["video"]).read_bytes()).hexdigest())
                                 for t in takes]
    loaded = GestureModel.load(tmp_path / "model")
    assert [loaded.classify(o).gesture for o in clip_observations] == [0] * len(takes)


def test_counts_keep_labelled_clips_and_none_clips_apart():
    from gest_drake.labelled_clips import count_verdicts, k_of_n

    labels = [2, 2, 3, 3, 0, 0, 0]
    counts = count_verdicts(labels, [2, 0, 3, 1, 0, 2, 0])  # by hand: 2 of 4 named right, 2 of 3 none unidentified
    assert (counts["recognised"], counts["unidentified"]) == (dict(k=2, n=4), dict(k=2, n=3))
    assert counts["per_gesture"] == {"fanning": dict(k=1, n=2), "rotating": dict(k=1, n=2)}
    assert counts["verdicts"] == ["right", "wrong", "right", "wrong", "right", "wrong", "right"]
    always_unidentified = count_verdicts(labels, [0] * 7)
    assert k_of_n(always_unidentified["recognised"]) == "0 of 4"  # a blended share would say 3 of 7
    assert k_of_n(always_unidentified["unidentified"]) == "3 of 3"
    assert count_verdicts(labels, labels)["recognised"] == dict(k=4, n=4)


def test_evaluate_real_reports_k_of_n_per_model_and_per_clip(small_dataset, small_model, tmp_path):
    """Rendered validation takes as 'real' clips in two condition folders: each preset's synthetic-only
    and leave-one-condition-out verdicts are counted apart, the report shows them as tables, and the
    old blended share is gone."""
    from gest_drake.demonstrator.dataset import read_manifest
    real = tmp_path / "real"
    takes = [t for t in read_manifest(small_dataset)["takes"] if t["split"] == "validation"]
    rows = ["path,motion,gesture"]
    for k, take in enumerate(takes):
        name = f"{'cA' if k % 2 else 'cB'}/{take['id']}.avi"
        (real / name).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy(small_dataset / take["video"], real / name)
        rows.append(f"{name},x,{'' if k == 0 else take['gesture']}")  # the first one labelled none
    (real / "labels.csv").write_text("\n".join(rows) + "\n")
    # The real-clips stage alone (the synthetic stages are the rest of evaluate), on the given model.
    from gest_drake.core.perception import PerceptionConfig
    from gest_drake.evaluation import _evaluate_real, _Run
    from gest_drake.labelled_clips import read_labels
    from gest_drake.observe import observe_videos
    from gest_drake.report import _real_markdown
    from gest_drake.training import dataset_takes

    perception = PerceptionConfig.of_model(small_model)
    run = _Run(small_dataset, tmp_path, None, 1, 0, False, 10, {}, perception)
    run.train_observations = observe_videos(dataset_takes(small_dataset, "train").video_paths(), progress=False,
                                            perception=perception)
    section = _evaluate_real(run, real, read_labels(real / "labels.csv"), {"default": str(small_model.folder)})
    labels = section["labels"]
    assert section["conditions"] == ["cB", "cA", "cB", "cA"][:len(takes)]
    for preset in ("default",):
        for key in ("synthetic", "leave_one_condition_out"):
            counts = section["presets"][preset][key]
            predicted = counts["predicted"]
            assert counts["recognised"] == dict(k=sum(p == g for p, g in zip(predicted, labels) if g),
                                                n=sum(1 for g in labels if g))
            assert counts["unidentified"] == dict(k=sum(p == 0 for p, g in zip(predicted, labels) if not g), n=1)
    # the imitations of the labelled clips: the label's, the synthetic-only and the leave-one-condition-out
    # verdicts' gestures, each scored by the label's indicator and the observer; k of n counts the passes
    imitation = section["presets"]["default"]["imitation"]
    labelled = [k for k, g in enumerate(labels) if g]
    for source, entry in imitation.items():
        assert entry["n"] == len(labelled) and entry["k"] == sum(bool(entry["passed"][k]) for k in labelled)
        for k in labelled:
            assert entry["passed"][k] == (entry["indicator"][k] >= 85 and entry["observer"][k] == labels[k])
    assert [imitation["labels"]["gesture"][k] for k in labelled] == [labels[k] for k in labelled]
    assert all(imitation["labels"]["followed"][k] == "gesture" for k in labelled)
    section["presets"]["paper"] = section["presets"]["default"]  # the report shows both presets
    report = "\n".join(_real_markdown(section))
    assert "recognised (labelled clips)" in report and "leave-one-condition-out" in report
    assert "Share classified" not in report
    assert "Imitations of the labelled real clips" in report and "the label (as given)" in report
