"""Imitating a real person's clip: the known gesture's path (its rhythm and extent in body units, robust to a
noisy hand path), ``imitate --gesture``, and bad or odd input through the command line (a clip with no
person, a face never found, odd sizes, rates, codecs and black bars): one-line errors, never a traceback."""

from __future__ import annotations

import json

import cv2
import numpy as np
import pytest

from gest_drake.cli import main
from gest_drake.core.retarget import fit_periodic
from gest_drake.errors import InvalidArgument

SKIN_RGB = (224, 172, 140)  # the demonstrator's default skin tone family, which the default colour model takes


def _error_line(capsys) -> str:
    """The one error line on stderr (progress bars aside), and no traceback."""
    err = capsys.readouterr().err
    assert "Traceback" not in err
    lines = [line for line in err.strip().splitlines() if not line.startswith(("observing:", "imitating:", "SSGA-2"))]
    assert len(lines) == 1 and lines[0].startswith("gest-drake: error: "), lines
    return lines[0]


# ------------------------------------------------------------------------------------------ the fit

def test_periodic_fit_recovers_rhythm_and_shape_through_outliers_and_gaps():
    """Ground truth: an ellipse at 0.7 Hz sampled at 20 fps, with noise, 12 frames jumped to far away (the
    tracker on the face) and 15 frames lost. The fit finds the frequency within its grid step, drops the
    jumps and reproduces the ellipse within the noise."""
    rng = np.random.default_rng(0)
    fps, frames, f0 = 20.0, 100, 0.7
    t = np.arange(frames) / fps
    truth = np.column_stack([3.0 * np.cos(2 * np.pi * f0 * t + 0.4), 2.0 * np.sin(2 * np.pi * f0 * t + 0.4)])
    measured = truth + rng.normal(0, 0.15, truth.shape)
    jumps = rng.choice(frames, 12, replace=False)
    measured[jumps] = (-9.0, 7.0)
    found = np.ones(frames, bool)
    found[40:55] = False
    fit = fit_periodic(measured, found, fps, harmonics=1)
    step = 1.0 / (8 * frames / fps)
    assert abs(fit.frequency_hz - f0) <= step
    assert not fit.inliers[jumps].any() and not fit.inliers[~found].any()
    assert np.sqrt(np.mean(np.sum((fit.fitted - truth) ** 2, axis=1))) < 0.3
    # the same motion played at another tempo (1.75 cycles) keeps its extent and its place
    slower = fit.at(t, 0.5 * fit.frequency_hz)
    assert np.allclose(np.ptp(slower, axis=0), (6.0, 4.0), atol=0.3)
    assert np.allclose(fit.coefficients[0], 0.0, atol=0.1)


def test_periodic_fit_refuses_too_few_found_frames():
    with pytest.raises(InvalidArgument, match="found frame"):
        fit_periodic(np.zeros((30, 2)), np.r_[np.ones(3, bool), np.zeros(27, bool)], 20.0)


# ------------------------------------------------------------------------------------------ gesture path

def _circle_observation(scale: float, shift: tuple, frames: int = 100, fps: float = 20.0, f0: float = 0.5):
    """A counterclockwise circle of 3 hand widths made by a hand ``scale`` x 15 px wide, at ``shift``."""
    t = np.arange(frames) / fps
    hand = 15.0 * scale
    centroid = np.column_stack([shift[0] + 3 * hand * np.cos(2 * np.pi * f0 * t),
                                shift[1] + 3 * hand * np.sin(2 * np.pi * f0 * t)])
    return dict(found=np.ones(frames, bool), centroid=centroid, area=np.full(frames, hand ** 2), fps=np.float64(fps),
                image_size=np.array([320, 180]))


def test_gesture_path_does_not_depend_on_the_persons_distance_or_place():
    """A person twice as far (half the hand, half the motion) on the other side of the frame gives the same
    arm path: the motion is carried over in hand widths to the arm's place for the gesture."""
    from gest_drake.imitation import demonstrator_camera, gesture_path, nominal_take_spec
    from gest_drake.robot.kinematics import default_robot_base, load_arm_chain

    chain = load_arm_chain(default_robot_base())
    camera = demonstrator_camera(320, 180, nominal_take_spec(320, 180, 20.0))
    near = gesture_path(_circle_observation(1.0, (60.0, -10.0)), 3, chain, camera)
    far = gesture_path(_circle_observation(0.5, (-70.0, 20.0)), 3, chain, camera)
    assert np.allclose(near.observation["centroid"], far.observation["centroid"], atol=1e-6)
    assert near.frequency_hz == pytest.approx(0.5, abs=0.03) and near.arm_frequency_hz == pytest.approx(0.6)
    assert near.amplitude_body == pytest.approx((6.0, 6.0), abs=0.05)
    # the sense of rotation is kept: counterclockwise (positive signed area) as the camera saw it
    x, y = near.observation["centroid"].T
    assert 0.5 * np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y) > 0
    # the person's own tempo when asked
    own = gesture_path(_circle_observation(1.0, (0.0, 0.0)), 3, chain, camera, tempo_range_hz=None)
    assert own.arm_frequency_hz == pytest.approx(own.frequency_hz)


# ------------------------------------------------------------------------------------------ clips

def _write(path, frames_rgb: np.ndarray, fps: float, fourcc: str) -> None:
    height, width = frames_rgb.shape[1:3]
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*fourcc), fps, (width, height))
    assert writer.isOpened(), fourcc
    for frame in frames_rgb:
        writer.write(cv2.cvtColor(frame, cv2.COLOR_RGB2BGR))
    writer.release()


def _waving_hand(frames: int, width: int, height: int, bars: str | None = None) -> np.ndarray:
    """A grey room with a skin-coloured disc (a hand) moving up and down, optionally inside black bars
    (``pillarbox``: left and right, ``letterbox``: top and bottom)."""
    video = np.empty((frames, height, width, 3), np.uint8)
    video[:] = (95, 100, 110)
    x0, y0, x1, y1 = 0, 0, width, height
    if bars == "pillarbox":
        x0, x1 = width // 8, width - width // 8
    elif bars == "letterbox":
        y0, y1 = height // 8, height - height // 8
    inner_w, inner_h = x1 - x0, y1 - y0
    radius = max(3, inner_h // 12)
    for k in range(frames):
        cx = x0 + int(0.6 * inner_w)
        cy = y0 + int(inner_h * (0.5 + 0.25 * np.sin(2 * np.pi * k / 12)))
        cv2.circle(video[k], (cx, cy), radius, SKIN_RGB, -1)
    if bars == "pillarbox":
        video[:, :, :x0] = 0
        video[:, :, x1:] = 0
    elif bars == "letterbox":
        video[:, :y0] = 0
        video[:, y1:] = 0
    return video


@pytest.mark.parametrize("name, size, fps, fourcc, bars", [
    ("small.avi", (160, 120), 10.0, "MJPG", None),
    ("hd.mp4", (1280, 720), 60.0, "mp4v", None),
    ("pillar.avi", (320, 240), 20.0, "XVID", "pillarbox"),
    ("letter.avi", (320, 240), 30.0, "MJPG", "letterbox"),
])
def test_videos_of_odd_formats_are_observed(tmp_path, capsys, name, size, fps, fourcc, bars):
    video = tmp_path / name
    _write(video, _waving_hand(18, *size, bars=bars), fps, fourcc)
    out = tmp_path / "seen.npz"
    assert main(["observe", str(video), "--out", str(out)]) == 0, capsys.readouterr().err
    captured = capsys.readouterr()
    assert "Traceback" not in captured.err
    # a disc of skin is no face: the fallback is said in one line naming the file
    assert f"{video}: no face found on any frame: the hand tracker used its default skin colour" in captured.err
    from gest_drake.store import load_npz

    seen = load_npz(out)
    assert seen["found"].mean() > 0.5 and tuple(seen["image_size"]) == size
    assert float(seen["fps"]) == pytest.approx(fps, rel=0.02)


def test_imitate_plays_odd_formats_and_refuses_a_clip_with_no_person(tmp_path, capsys, small_model):
    """Imitate on a 160x120 10 fps MJPEG and on a pillarboxed XVID clip (exit 0, a gesture line), and on a
    room with no one in it: one line naming the file, exit 2, no traceback."""
    for name, size, fps, fourcc, bars in (("small.avi", (160, 120), 10.0, "MJPG", None),
                                          ("pillar.avi", (320, 240), 20.0, "XVID", "pillarbox")):
        video = tmp_path / name
        _write(video, _waving_hand(16, *size, bars=bars), fps, fourcc)
        assert main(["imitate", str(video), "--model", str(small_model.folder), "--mode", "visuomotor"]) == 0
        assert f"{video}: 16 frames, gesture" in capsys.readouterr().out
    empty_room = tmp_path / "room.avi"
    room = np.full((16, 120, 160, 3), (95, 100, 110), np.uint8)
    _write(empty_room, room, 20.0, "MJPG")
    for command in (["observe", str(empty_room)],
                    ["imitate", str(empty_room), "--model", str(small_model.folder), "--no-knowledge"]):
        assert main(command) == 2
        assert f"no hand (no person) was found in {empty_room} on any of its 16 frames" in _error_line(capsys)


def test_imitate_a_given_gesture_follows_it_and_reports_the_recognised_one(tmp_path, capsys, small_model,
                                                                          small_dataset):
    """``--gesture`` on a rendered take played as a plain video file: the gesture is imitated (its
    indicator reported) and the classifier's own verdict is still reported; a bad --gesture is one line."""
    from gest_drake.demonstrator.dataset import read_manifest

    take = next(t for t in read_manifest(small_dataset)["takes"] if t["split"] == "validation" and t["gesture"] == 3)
    video = small_dataset / take["video"]
    assert main(["imitate", str(video), "--model", str(small_model.folder), "--gesture", "rotating",
                 "--no-knowledge", "--json"]) == 0
    result = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert result["gesture"] == 3 and result["gesture_given"] is True and result["followed"] == "gesture"
    assert result["recognised_gesture_name"] in ("rotating", "unidentified", "greeting", "fanning", "closer/away")
    assert result["indicator"]["gesture_name"] == "rotating" and result["indicator"]["value"] >= 85
    assert result["gesture_path"]["arm_frequency_hz"] >= 0.6
    assert main(["imitate", str(video), "--model", str(small_model.folder), "--gesture", "wave"]) == 2
    assert "--gesture" in _error_line(capsys)


def test_face_fallback_is_one_line_naming_the_file():
    from gest_drake.observe import face_fallback_line

    seen = dict(found=np.ones(4, bool), body=np.zeros((4, 5)))
    line = face_fallback_line(seen, "clip.avi")
    assert line.startswith("clip.avi: no face found") and "default skin colour" in line and "\n" not in line
    seen["body"][2] = (1, 0, 40, 20, 24)
    assert face_fallback_line(seen, "clip.avi") is None
    assert face_fallback_line(dict(found=np.ones(4, bool)), "clip.avi") is None  # a chain that reports no face


def test_evaluate_real_refuses_a_labels_file_naming_a_missing_video_or_an_unknown_gesture(tmp_path, capsys):
    """Checked before any work (the dataset and model need not exist yet): one line, exit 2."""
    folder = tmp_path / "real"
    (folder / "a").mkdir(parents=True)
    _write(folder / "a" / "one.avi", _waving_hand(8, 160, 120), 20.0, "MJPG")
    for text, message in (("path,gesture\na/one.avi,2\na/gone.avi,3\n", "line 3: video a/gone.avi does not exist"),
                          ("path,gesture\na/one.avi,waving\n", "line 2: unknown gesture 'waving' for a/one.avi")):
        (folder / "labels.csv").write_text(text)
        assert main(["evaluate", str(tmp_path / "dataset"), "--model", str(tmp_path / "model"), "--out",
                     str(tmp_path / "report"), "--real", str(folder), "--quiet"]) == 2
        assert message in _error_line(capsys)
        assert not (tmp_path / "report").exists()
