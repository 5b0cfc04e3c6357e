"""A fifth gesture in a few lines (a registry entry, a motion, an indicator), run end to end:
dataset -> train -> imitate -> evaluate (without the observer's rendering)."""

from __future__ import annotations

import json
from dataclasses import dataclass

import numpy as np
import pytest

from gest_drake.core.gestures import GESTURES, PLOT_PATH, Gesture
from gest_drake.demonstrator.gestures import MOTIONS, periodic_motion


@dataclass(frozen=True)
class LineFit:
    score: float
    centre: np.ndarray
    direction: np.ndarray


def line_fit(path_xy, size, times, config) -> LineFit:
    """Pushing's indicator: 100 x the share of the path's variance along its principal axis."""
    centre = path_xy.mean(axis=0)
    _, spread, axes = np.linalg.svd(path_xy - centre, full_matrices=False)
    return LineFit(float(100 * spread[0] ** 2 / max(np.sum(spread ** 2), 1e-12)), centre, axes[0])


def line_curve(fit: LineFit) -> list[np.ndarray]:
    return [fit.centre + np.outer([-40.0, 40.0], fit.direction)]


PUSHING = Gesture(5, "pushing", "pushing", motion="forearm_push", fit=line_fit, plot=PLOT_PATH, curves=line_curve,
                  shape="a straight line")
# the forearm, raised in front, pushes forward and back (elbow extension with some shoulder flexion)
PUSH = periodic_motion(pose=[0.9, 0.3, 0.0, 1.3, 0.0, 0.0], amplitude=[0.25, 0.0, 0.0, 0.55, 0.0, 0.0])


@pytest.fixture(scope="module")
def fifth_gesture():
    with pytest.MonkeyPatch.context() as patch, GESTURES.added(PUSHING):
        patch.setitem(MOTIONS, "forearm_push", PUSH)
        yield PUSHING
    assert 5 not in GESTURES and "forearm_push" not in MOTIONS


@pytest.fixture(scope="module")
def five_gesture_run(fifth_gesture, tmp_path_factory):
    from gest_drake.core.presets import DEFAULT
    from gest_drake.demonstrator.dataset import write_dataset
    from gest_drake.training import train_model

    root = tmp_path_factory.mktemp("fifth")
    # 3 training takes per gesture: 15 takes give a 3 x 3 SOM, room for five gestures' nodes
    write_dataset(root / "dataset", per_gesture=4, train_per_gesture=3, random=0, size=(64, 48), fps=10.0,
                  progress=False)
    model, observations = train_model(root / "dataset", root / "model", preset=DEFAULT, progress=False)
    return root, model, observations


def test_the_dataset_renders_the_fifth_gesture(five_gesture_run):
    import cv2

    from gest_drake.demonstrator.dataset import load_take, read_manifest
    from gest_drake.demonstrator.gestures import joint_trajectory
    from gest_drake.demonstrator.take import TakeSpec

    root, _, _ = five_gesture_run
    takes = read_manifest(root / "dataset")["takes"]
    assert [t["id"] for t in takes if t["gesture"] == 5] == ["g5_000", "g5_001", "g5_002", "g5_003"]
    _, truth = load_take(root / "dataset", "g5_000")
    spec = TakeSpec.from_json(takes[[t["id"] for t in takes].index("g5_000")]["demonstrator"])
    # the demonstrator performed the registered motion: its own joint angles, moving the elbow most
    np.testing.assert_allclose(truth["joint_angles"], joint_trajectory(5, spec.motion, truth["times"]))
    assert np.argmax(np.ptp(truth["joint_angles"], axis=0)) == 3
    preview = cv2.imread(str(root / "dataset" / "preview.png"))
    assert preview.shape[0] == 5 * (2 * 48 + 2)  # a row per gesture


def test_the_model_learns_five_gestures(five_gesture_run):
    _, model, observations = five_gesture_run
    assert sorted(model.gesture_grnns) == [1, 2, 3, 4, 5]
    assert sorted(model.recogniser.som.classes_.tolist()) == [1, 2, 3, 4, 5]
    assert 5 in model.recogniser.som.node_labels_[model.recogniser.som.node_labelled_]


def test_imitating_a_fifth_gesture_take(five_gesture_run):
    from gest_drake.core.presets import TRAJECTORY
    from gest_drake.core.ssga import SSGA2Config
    from gest_drake.imitation import imitate

    root, model, _ = five_gesture_run
    result = imitate(root / "dataset" / "videos" / "g5_003.avi", model, mode=TRAJECTORY,
                     ssga_config=SSGA2Config(evaluations_per_configuration=10))
    assert result.joint_trajectory.shape == (result.frames, 6) and np.all(np.isfinite(result.joint_trajectory))
    assert result.gesture_name == GESTURES.name(result.gesture or 0)


def test_evaluate_reports_the_fifth_gesture(five_gesture_run):
    from gest_drake.evaluation import evaluate

    root, model, observations = five_gesture_run
    results = evaluate(root / "dataset", root / "model", root / "report", progress=False, ssga_budget=10,
                       observer=False, train_observations=observations)
    assert json.loads((root / "report" / "results.json").read_text()) == results
    for preset in ("default", "paper"):
        section = results["presets"][preset]
        assert np.array(section["human_confusion"]).shape == (5, 6)
        assert set(section["human_recognition"]) == {g.slug for g in GESTURES}
        for mode in ("visuomotor", "trajectory"):
            table1 = section["modes"][mode]["table1"]
            assert set(table1) == {g.slug for g in GESTURES} | {"mean"}
            # pushing's takes are scored by its own indicator
            scores = [s for s, label in zip(section["modes"][mode]["indicator_per_take"], results["labels"])
                      if label == 5]
            assert len(scores) == 1 and 0 <= scores[0] <= 100
    # the paper has no figures for it
    assert "pushing" not in results["paper"]["table1"] and results["paper"]["table1"]["rotating"] == 71.8
    report = (root / "report" / "report.md").read_text()
    assert "| pushing |" in report and "a straight line" in report
    assert (root / "report" / "paths_pushing.png").stat().st_size > 5000
