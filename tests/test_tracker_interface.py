"""The tracker interface and the perception config: a second tracker (the ground truth's masks) plugged
into the perception diagram, training and evaluation; the config recorded in a model; the glove."""

from __future__ import annotations

import json

import numpy as np
import pytest

from gest_drake.core.perception import PerceptionConfig, mask_tracker_of_take
from gest_drake.core.tracking import MaskTracker, SSGA1Tracker, Tracker
from gest_drake.errors import GestDrakeError

# Source names every tracker factory below was called with (jobs = 1: the same process).
SEEN: list[str] = []


def recording_mask_tracker(config: PerceptionConfig, source_name: str):
    """A tracker factory: the truth's masks of each dataset video, noting which videos it tracked."""
    SEEN.append(source_name)
    return mask_tracker_of_take(config, source_name)


def truth_centroids(mask: np.ndarray) -> np.ndarray:
    """Centroids of T x H x W masks in the image frame (x right, y up, origin at the image centre), by hand."""
    T, H, W = mask.shape
    out = np.zeros((T, 2))
    for k in range(T):
        rows, cols = np.nonzero(mask[k])
        if rows.size:
            out[k] = [cols.mean() - (W - 1) / 2, (H - 1) / 2 - rows.mean()]
    return out


def test_both_trackers_satisfy_the_interface():
    assert isinstance(SSGA1Tracker(), Tracker)
    assert isinstance(MaskTracker(np.zeros((2, 20, 20), bool)), Tracker)


def test_the_mask_tracker_drives_the_perception_diagram(tiny_dataset):
    from gest_drake.demonstrator import load_take
    from gest_drake.diagrams import build_perception_diagram, run_perception

    frames, truth = load_take(tiny_dataset, "g3_000")
    video = tiny_dataset / "videos" / "g3_000.avi"
    perception = PerceptionConfig(tracker=mask_tracker_of_take)
    observed = run_perception(build_perception_diagram(video, perception))
    mask = truth["hand_mask"]
    area = mask.reshape(len(mask), -1).sum(axis=1)
    np.testing.assert_array_equal(observed["found"], area > 0)
    np.testing.assert_array_equal(observed["area"], area)
    np.testing.assert_allclose(observed["centroid"], truth_centroids(mask), atol=1e-9)
    # the affine flow runs on the truth's masks: frame k's theta is the flow from frame k-1 to k on
    # frame k-1's true hand pixels, computed here by the core directly
    import cv2

    from gest_drake.core.flow import affine_flow
    from gest_drake.video import read_video

    grey = [cv2.cvtColor(frame, cv2.COLOR_RGB2GRAY) for frame in read_video(video)]
    expected = [np.zeros(6)] + [affine_flow(grey[k - 1], grey[k], mask[k - 1]) if mask[k - 1].any() else np.zeros(6)
                                for k in range(1, len(grey))]
    np.testing.assert_array_equal(observed["theta"], np.array(expected))
    assert np.abs(observed["theta"]).sum() > 0


def test_train_and_evaluate_run_on_a_second_tracker(small_dataset, tmp_path):
    from gest_drake.evaluation import evaluate
    from gest_drake.model import GestureModel
    from gest_drake.training import train_model

    SEEN.clear()
    perception = PerceptionConfig(tracker=recording_mask_tracker)
    train_model(small_dataset, tmp_path / "model", preset="paper", progress=False, perception=perception)
    recorded = json.loads((tmp_path / "model" / "manifest.json").read_text())["info"]["perception"]
    assert recorded["tracker"] == f"{__name__}:recording_mask_tracker"
    trained_on = set(SEEN)
    SEEN.clear()
    results = evaluate(small_dataset, tmp_path / "model", tmp_path / "report", progress=False, ssga_budget=5,
                       observer=False, perception=perception)
    videos = {str(small_dataset / "videos" / f"g{g}_{k:03d}.avi") for g in (1, 2, 3, 4) for k in (0, 1)}
    assert trained_on == {v for v in videos if v.endswith("_000.avi")}
    # evaluate observed the training takes (for the other preset) and every validation take with it
    assert set(SEEN) == videos
    assert set(results["presets"]) == {"default", "paper"}
    # restored from the manifest: the default tracker (a custom one is recorded, not imported)
    assert PerceptionConfig.of_model(GestureModel.load(tmp_path / "model")).tracker is None


def test_perception_config_round_trips_through_json():
    import dataclasses

    from gest_drake.core.hand import HandConfig

    config = PerceptionConfig(hand=HandConfig(face_prior=False, population=100), colour="glove", mhi_duration=7)
    data = json.loads(json.dumps(config.to_json()))
    assert data == dict(colour="glove", mhi_duration=7, tracker="ssga1",
                        hand=dict(face_prior=False, population=100))
    restored = PerceptionConfig.from_json(data)
    assert restored == dataclasses.replace(config, seed=0)
    with pytest.raises(GestDrakeError, match="unknown"):
        PerceptionConfig.from_json(dict(hand=dict(no_such_setting=1)))
    with pytest.raises(GestDrakeError, match="purple"):
        PerceptionConfig.from_json(dict(colour="purple"))


def test_glove_is_tracked_only_with_the_glove_model(tmp_path, capsys):
    """A take rendered with the blue glove: `observe --glove` finds the hand where the truth sees it;
    the skin model does not."""
    from gest_drake.cli import main
    from gest_drake.demonstrator.scene import render_take
    from gest_drake.demonstrator.take import sample_take, take_seed
    from gest_drake.video import write_video

    take = render_take(sample_take("glove", 3, "validation", take_seed(0, 3, 0), glove=True))
    video = tmp_path / "glove.avi"
    write_video(video, take.frames, take.spec.fps)
    visible = take.truth["hand_mask"].reshape(len(take.frames), -1).sum(axis=1) > 0
    rates = {}
    for flag in ([], ["--glove"]):
        out = tmp_path / f"obs{len(flag)}.npz"
        status = main(["observe", str(video), "--out", str(out)] + flag)
        if status == 2 and not flag:  # the skin model found no hand at all: one line saying so
            assert "no hand (no person) was found" in capsys.readouterr().err
            rates[False] = 0.0
            continue
        assert status == 0
        with np.load(out) as observed:
            rates[bool(flag)] = observed["found"][visible].mean()
            if flag:
                near = np.linalg.norm(observed["centroid"] - take.truth["hand_px"], axis=1)[observed["found"]]
                assert np.median(near) < 5.0  # px, at 160 x 120
    capsys.readouterr()
    assert rates[True] > 0.9 and rates[False] < 0.5
