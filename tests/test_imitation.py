"""The imitation diagram end to end: both modes, the JSON of `gest-drake imitate`, the knowledge
database improving trial after trial, the recorded HTML opened in headless Chromium, bad input."""

from __future__ import annotations

import json
import shutil
import subprocess

import numpy as np
import pytest

from gest_drake.cli import main
from gest_drake.errors import InvalidArgument
from gest_drake.imitation import imitate
from gest_drake.knowledge import KnowledgeBase
from gest_drake.training import dataset_takes
from gest_drake.video import read_video, write_video

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")


@pytest.fixture(scope="module")
def rotating_video(small_dataset):
    takes = dataset_takes(small_dataset, "validation")
    return next(path for path, label in zip(takes.video_paths(), takes.labels) if label == 3)


def test_imitate_json_has_the_documented_fields(small_model, rotating_video, capsys):
    assert main(["imitate", str(rotating_video), "--model", str(small_model.folder), "--json", "--mode",
                 "visuomotor"]) == 0
    out = json.loads(capsys.readouterr().out)
    T = len(read_video(rotating_video))
    assert out["mode"] == "visuomotor" and out["frames"] == T
    assert out["observer"] is None  # not asked for
    assert out["gesture"] in (None, 1, 2, 3, 4)
    assert out["gesture_name"] in ("greeting", "fanning", "rotating", "closer/away", "unidentified")
    assert isinstance(out["som_node"], int)
    q, px = np.array(out["joint_trajectory"]), np.array(out["end_effector_px"])
    assert q.shape == (T, 6) and px.shape == (T, 2) and np.all(np.isfinite(q)) and np.all(np.isfinite(px))


def test_imitate_scores_its_imitation_trajectory_by_default(small_model, rotating_video, capsys):
    """The default mode is trajectory; the JSON and the text carry Table 1's indicator of the recognised
    gesture (computed here again from the end effector's projected path and its depth) and, with
    --observer, the automated observer's verdict."""
    from gest_drake.core.kinematics import forward_kinematics
    from gest_drake.core.gestures import indicator
    from gest_drake.imitation import demonstrator_camera
    from gest_drake.robot.kinematics import default_robot_base, load_arm_chain

    args = ["imitate", str(rotating_video), "--model", str(small_model.folder), "--no-knowledge", "--observer"]
    assert main(args + ["--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["mode"] == "trajectory"
    if out["gesture"] is None:
        assert out["indicator"] is None
    else:
        X_WC, K = demonstrator_camera(160, 120)
        world = forward_kinematics(load_arm_chain(default_robot_base()), np.array(out["joint_trajectory"]))
        depth = (world - X_WC.translation()) @ X_WC.rotation().matrix()[:, 2]
        size = np.pi * (K[0, 0] * 0.05 / depth) ** 2
        times = np.arange(out["frames"]) / 30.0
        expected = indicator(out["gesture"], np.array(out["end_effector_px"]), size, times)
        assert out["indicator"]["gesture_name"] == out["gesture_name"]
        assert out["indicator"]["value"] == pytest.approx(expected, abs=1e-9)
    observer = out["observer"]
    assert observer["gesture"] in (None, 1, 2, 3, 4)
    assert observer["agrees"] == (out["gesture"] is not None and observer["gesture"] == out["gesture"])
    assert main(args) == 0
    text = capsys.readouterr().out
    assert "mode trajectory" in text and "Table 1 indicator" in text and "automated observer: sees" in text


def test_visuomotor_mode_plays_the_grnn_and_the_end_effector_is_projected(small_model, rotating_video):
    from gest_drake.core.kinematics import forward_kinematics
    from gest_drake.robot.kinematics import load_arm_chain

    result = imitate(rotating_video, small_model, mode="visuomotor")
    # The arm shows exactly the GRNN's (limit-clipped) joint angles of the same frame.
    np.testing.assert_array_equal(result.joint_trajectory, result.grnn_joint_angles)
    chain = load_arm_chain()
    np.testing.assert_allclose(result.end_effector_world, forward_kinematics(chain, result.joint_trajectory))
    assert np.all(result.joint_trajectory >= chain.position_lower - 1e-12)
    assert np.all(result.joint_trajectory <= chain.position_upper + 1e-12)
    # The robot's base projects where the demonstrator's camera sees the person's right shoulder (the
    # truth of the nominal take, computed by the demonstrator's own plant).
    from gest_drake.demonstrator.scene import kinematic_truth
    from gest_drake.imitation import demonstrator_camera, nominal_take_spec, project_to_camera
    from gest_drake.robot.kinematics import default_robot_base

    truth = kinematic_truth(nominal_take_spec(160, 120))
    X_WC, K = demonstrator_camera(160, 120)
    shoulder = project_to_camera(default_robot_base()[:3, 3][None], X_WC, K, 160, 120)[0]
    np.testing.assert_allclose(shoulder, truth["shoulder_px"][0], atol=0.5)


def test_trajectory_mode_improves_through_the_knowledge_database(small_model, rotating_video, tmp_path):
    from gest_drake.core.ssga import SSGA2Config

    config = SSGA2Config(evaluations_per_configuration=60)  # a short budget keeps the test quick
    with KnowledgeBase(tmp_path / "knowledge.sqlite") as knowledge:
        first = imitate(rotating_video, small_model, mode="trajectory", knowledge=knowledge, ssga_config=config)
        second = imitate(rotating_video, small_model, mode="trajectory", knowledge=knowledge, ssga_config=config)
        assert not first.seeded_from_knowledge or first.gesture is None
        if first.gesture is not None:
            assert second.seeded_from_knowledge
            stored = knowledge.best(first.som_node)
            assert stored is not None and stored.cost == pytest.approx(min(first.ssga.best_cost, second.ssga.best_cost))
            assert second.ssga.best_cost <= first.ssga.best_cost + 1e-12
            assert len(knowledge.trials(first.som_node)) == 2
    assert np.all(np.diff(first.ssga.best_cost_curve) <= 1e-15)
    assert first.joint_trajectory.shape == (first.frames, 6)


def test_videos_shorter_than_the_motion_history_are_refused(small_model, rotating_video, tmp_path, capsys):
    short = tmp_path / "short.avi"
    write_video(short, read_video(rotating_video)[:4], 30.0)
    with pytest.raises(InvalidArgument, match="at least 5"):
        imitate(short, small_model)
    # A copy: trajectory mode opens (creates) the model's knowledge database before it looks at the video,
    # and the shared model folder stays as trained.
    model = shutil.copytree(small_model.folder, tmp_path / "model")
    assert main(["imitate", str(short), "--model", str(model)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "at least 5" in err[0]
    assert main(["imitate", str(rotating_video), "--model", str(tmp_path / "no_model")]) == 2
    assert "does not exist" in capsys.readouterr().err
    assert main(["imitate", str(rotating_video), "--model", str(small_model.folder), "--html",
                 str(tmp_path / "x.png")]) == 2
    assert "must name an .html file" in capsys.readouterr().err


def _chromium(page, tmp_path, name, *, screenshot: bool):
    """Loads the page in headless Chromium with software WebGL (SwiftShader) and a virtual-time budget
    long enough for Meshcat to replay its scene; returns the screenshot (H x W x 3, 0-255) or the DOM."""
    shot = tmp_path / f"{name}.png"
    output = [f"--screenshot={shot}"] if screenshot else ["--dump-dom"]
    done = subprocess.run([CHROMIUM, "--headless", "--no-sandbox", "--use-angle=swiftshader",
                           "--enable-unsafe-swiftshader", "--disable-background-networking",
                           "--disable-component-update", "--disable-sync", "--no-first-run",
                           f"--user-data-dir={tmp_path / ('profile-' + name)}", "--window-size=1000,700",
                           "--virtual-time-budget=15000", *output, page.as_uri()],
                          check=True, timeout=180, capture_output=True, text=not screenshot)
    if not screenshot:
        return done.stdout
    import matplotlib.image

    return matplotlib.image.imread(shot)[..., :3] * 255


def _colours(image) -> dict[str, int]:
    """Pixels of the arm's orange links, the end effector path's blue and the observed path's green."""
    r, g, b = image[..., 0], image[..., 1], image[..., 2]
    return dict(orange=int(((r > 170) & (g > 50) & (g < 150) & (b < 80)).sum()),
                blue=int(((b > 150) & (b > r + 80) & (b > g + 50)).sum()),
                green=int(((g > 110) & (g > r + 50) & (g > b + 40)).sum()))


@pytest.mark.skipif(CHROMIUM is None, reason="headless Chromium is not installed (apt-get install chromium)")
def test_recorded_html_shows_the_arm_and_both_paths_in_chromium(small_model, rotating_video, tmp_path):
    import base64
    import re

    from gest_drake.imitation import new_meshcat, write_html

    html = tmp_path / "imitation.html"
    meshcat = new_meshcat()
    result = imitate(rotating_video, small_model, mode="visuomotor", html=html, meshcat=meshcat)
    assert result.html == str(html) and html.stat().st_size > 100_000
    text = html.read_text(encoding="utf-8")
    # The tab's title names the gesture, the mode and the video
    title = re.search(r"<title>(.*?)</title>", text).group(1)
    assert result.gesture_name.replace("_", "/") in title and "visuomotor" in title and rotating_video.name in title
    # The recording loops: three.js LoopRepeat (2201) with 2^31 - 1 repetitions, in the msgpack of the
    # page's set_animation command
    blobs = b"".join(base64.b64decode(s) for s in re.findall(r"octet-binary;base64,([A-Za-z0-9+/=]+)", text))
    assert b"\xabrepetitions\xce\x7f\xff\xff\xff" in blobs and b"\xa8loopMode\xcd\x08\x99" in blobs
    # The page's own script made the side viewer (a WebGL canvas in its pane) and shows the heading
    dom = _chromium(html, tmp_path, "dom", screenshot=False)
    side = dom[dom.index('id="gest-drake-side-pane"'):]
    assert "<canvas" in side[:2000]
    assert re.search(r"<h1>[^<]*visuomotor mode", dom)
    shown = _colours(image := _chromium(html, tmp_path, "page", screenshot=True))
    height, width = image.shape[:2]
    side_view = _colours(image[int(height * 0.62):, int(width * 0.68):])
    # The same page without the arm and the paths: the counts must drop (the legend's swatches stay),
    # so the test can fail.
    for path in ("/drake/imitator", "/drake/end_effector_path", "/drake/observed_hand_path"):
        meshcat.Delete(path)
    bare = tmp_path / "bare.html"
    write_html(meshcat, bare, result.page)
    bare_image = _chromium(bare, tmp_path, "bare", screenshot=True)
    bare_shown, bare_side = _colours(bare_image), _colours(bare_image[int(height * 0.62):, int(width * 0.68):])
    assert shown["orange"] > 2000 and bare_shown["orange"] < shown["orange"] / 20  # the arm, framed
    assert shown["blue"] > bare_shown["blue"] + 300 and shown["green"] > bare_shown["green"] + 300  # both paths
    assert side_view["orange"] > 100 and bare_side["orange"] < side_view["orange"] / 20  # the side view's arm
