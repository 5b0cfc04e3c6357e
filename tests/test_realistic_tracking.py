"""What makes realistic takes trackable like the shared real clips (gest_drake.demonstrator.webcam,
gest_drake.core.webcam) and the measurement of the tracker against a render's truth
(gest_drake.demonstrator.tracking_check). Cheap: no rendering."""

from __future__ import annotations

import numpy as np
import pytest

from gest_drake.core.webcam import WebcamLook, apply_webcam, auto_exposure_gain
from gest_drake.demonstrator.take import sample_take, take_seed
from gest_drake.demonstrator.tracking_check import compare, figures
from gest_drake.demonstrator.webcam import DISTANCE_M, FACE_WIDTH_M, HEAD_SCALE, MIN_FACE_PX


def _realistic(count: int, mixed_format: bool, size=(320, 180)):
    return [sample_take(f"g{1 + k % 4}", 1 + k % 4, "train", take_seed(3, 1 + k % 4, k), width=size[0],
                        height=size[1], realism=True, mixed_format=mixed_format) for k in range(count)]


def _face_px(spec) -> float:
    """The face ellipse's width in pixels at the camera's distance (pinhole: f = H / 2 / tan(fov / 2))."""
    return _face_px_at(spec, spec.camera_distance)


def _face_px_at(spec, distance: float) -> float:
    focal = spec.height / 2 / np.tan(np.deg2rad(spec.fov_y_deg) / 2)
    return FACE_WIDTH_M * HEAD_SCALE * spec.body_scale * focal / distance


@pytest.mark.parametrize("mixed_format", [False, True])
def test_takes_are_never_filmed_from_where_the_face_is_too_small_to_find(mixed_format):
    # Before: 1.5-4 m whatever the frame size, so at 320 x 180 half the takes had faces of 9-14 px, which the
    # cascade does not find (as it does not find real ones that small): the tracker then ran uncalibrated.
    specs = _realistic(60, mixed_format)
    for spec in specs:
        assert DISTANCE_M[0] <= spec.camera_distance <= DISTANCE_M[1]
        # a frame too small for such a face even at the nearest distance (160 x 120) keeps the drawn distance
        assert _face_px(spec) >= MIN_FACE_PX - 1e-6 or _face_px_at(spec, DISTANCE_M[0]) < MIN_FACE_PX
    small = [s.camera_distance for s in specs if _face_px_at(s, DISTANCE_M[0]) < MIN_FACE_PX]
    assert not small or np.ptp(small) > 1.5
    distances = np.array([s.camera_distance for s in specs])
    assert np.ptp(distances) > (1.5 if mixed_format else 1.0)  # the range is still used (2-3 m: the real clips')
    if mixed_format:  # big frames are still filmed from up to 4 m
        assert max(s.camera_distance for s in specs if s.height >= 360) > 3.3


def test_auto_exposure_brings_the_mean_level_to_its_target():
    rng = np.random.default_rng(0)
    frame = np.clip(rng.normal(90, 30, (60, 80, 3)), 0, 255).astype(np.uint8)
    for target in (95.0, 150.0):
        look = WebcamLook(auto_exposure=target, jpeg_quality=95)
        out = apply_webcam(frame, look, np.random.default_rng(1))
        grey = out.astype(float) @ np.array([0.299, 0.587, 0.114])
        assert abs(grey.mean() - target) < 3.0
    # the gain is a gain: twice the light (linear) metered, half the gain (2.2 the render's gamma)
    bright = np.clip(np.rint(255 * ((frame / 255.0) ** 2.2 * 2) ** (1 / 2.2)), 0, 255).astype(np.uint8)
    look = WebcamLook(auto_exposure=120.0)
    assert auto_exposure_gain(bright, look, 120.0) == pytest.approx(auto_exposure_gain(frame, look, 120.0) / 2,
                                                                    rel=0.06)
    assert WebcamLook().to_json() == WebcamLook.from_json(WebcamLook().to_json()).to_json()
    assert "auto_exposure" not in WebcamLook().to_json()  # takes rendered before it keep their JSON


def test_no_realistic_look_clips_a_white_wall():
    # A room lit so its white wall renders at 235 of 255 with a person (a third of the picture) at 110:
    # before, the look's fixed +0-1 stop pushed the wall to 255 in most takes, and with an over-exposed face
    # the calibrated skin model took the whole wall for skin (50-80% of the background of such takes).
    frame = np.full((90, 160, 3), 235, np.uint8)
    frame[20:80, 55:110] = (150, 110, 95)
    clipped = []
    for spec in _realistic(40, False):
        look = spec.realism.look
        out = apply_webcam(frame, look, np.random.default_rng(0)).astype(float)
        wall = out[:15].mean(axis=2)
        clipped.append(float((wall >= 250).mean()))
        assert 95 <= look.auto_exposure <= 150 and look.exposure_ev == 0.0
    assert max(clipped) < 0.05


def test_compare_counts_frames_by_the_documented_rules():
    truth = dict(hand_px=np.array([[0.0, 0.0]] * 5), hand_area_px=np.array([100, 100, 100, 100, 0]),
                 face_px=np.array([[0.0, 50.0]] * 5), face_area_px=np.full(5, int(round(1.152 * 20 ** 2))))
    found = np.array([True, True, True, False, True])
    centroid = np.array([[6.0, 8.0], [0.0, 11.0], [3.0, 45.0], [0.0, 0.0], [0.0, 0.0]])
    track = compare(found, centroid, [True, False, True, True, True], truth)
    # frame 0: 10 px off a 10 px hand (within); 1: 11 px off (not within, not on the face); 2: on the face
    # (5.8 px from its centre, a 20 px wide face); 3: not found; 4: hand not visible (not counted)
    assert track.within_one.tolist() == [True, False, False, False, False]
    assert track.on_face.tolist() == [False, False, True, False, False]
    f = figures([track, track])
    assert (f.takes, f.frames, f.found, f.within_one, f.on_face, f.face_known) == (2, 8, 0.75, 0.25, 2, 0.8)
    assert f.moving == 0 and np.isnan(f.moving_within_one)  # the hand stays put: rest frames
    # moving: more than half a hand size (5 px) within half a second (2 frames at 4 fps) either side
    truth["hand_px"] = np.array([[0.0, 0.0], [0.0, 0.0], [0.0, 0.0], [0.0, 6.0], [0.0, 12.0]])
    moving = compare(np.ones(5, bool), truth["hand_px"], np.ones(5, bool), truth, fps=4.0)
    assert moving.moving.tolist() == [False, True, True, True, False]  # frame 4: the hand is not visible
    assert figures([moving]).moving_within_one == 1.0


def _door_and_hand(frames: int = 50, rest: int = 15, size=(160, 120)):
    """A person's face (known: the box given to the tracker), a still skin-coloured door bigger than the
    largest template, and a small hand circling beside the face: frames (T x H x W x 3) and the hand's
    centres (T x 2, pixel column/row). While the hand rests the search settles on the door."""
    width, height = size
    rng = np.random.default_rng(5)
    skin = np.array([205, 145, 115], float)
    t = np.maximum(np.arange(frames) - rest, 0)  # the hand rests for ``rest`` frames, then circles
    centres = np.stack([40 + 12 * np.cos(0.5 * t), 45 + 12 * np.sin(0.5 * t)], axis=1)
    rows, cols = np.mgrid[0:height, 0:width]
    out = np.empty((frames, height, width, 3), np.uint8)
    for k in range(frames):
        frame = np.full((height, width, 3), (90, 95, 100), float)
        frame[15:115, 112:152] = skin * 0.97  # the door: 40 x 100 px, still
        frame[((cols - 80) / 9) ** 2 + ((rows - 30) / 12) ** 2 <= 1] = skin  # the face
        frame[(cols - centres[k, 0]) ** 2 + (rows - centres[k, 1]) ** 2 <= 36] = skin  # the hand, ~110 px
        out[k] = np.clip(frame + rng.normal(0, 2, frame.shape), 0, 255)
    return out, centres


@pytest.mark.parametrize("rescue", [True, False])
def test_a_still_skin_coloured_door_does_not_hide_a_moving_hand(rescue):
    # The fittest template fills the door (still pixels count still_weight each) and fails the motion test,
    # so without still_rescue (off by default, see HandConfig) the hand beside it is never found (realistic
    # take g1_015 of W5: 0 of 240 frames; 84% within one hand size with it).
    from dataclasses import replace

    from gest_drake.core.face import FaceBox
    from gest_drake.core.hand import HandConfig, HandTracker

    frames, centres = _door_and_hand()
    start = 20  # 5 frames after the hand starts to move
    tracker = HandTracker(replace(HandConfig(), still_rescue=rescue), seed=0)
    state = tracker.initial_state(FaceBox(71.0, 18.0, 18.0, 24.0, 10.0), True)
    hits = 0
    for k, frame in enumerate(frames):
        obs, state = tracker.step(frame, state)
        if k >= start and obs.found:
            u, v = obs.centroid[0] + (frame.shape[1] - 1) / 2, (frame.shape[0] - 1) / 2 - obs.centroid[1]
            hits += np.hypot(u - centres[k, 0], v - centres[k, 1]) <= 4.0
    if rescue:
        assert hits >= 0.9 * (len(frames) - start)
    else:
        assert hits <= 0.1 * (len(frames) - start)  # the trap is there without it


def test_the_person_faces_the_camera_wherever_the_framing_puts_them():
    # Before, the camera moved aside with its look-at point and a person at the frame's edge was seen from up
    # to ~30 degrees aside (a face the frontal cascade misses: on 12 takes the face was known on 38% of the
    # frames, 92% facing the camera). The camera's position (scene.camera_pose: look_at + distance x back):
    angles = []
    for spec in _realistic(60, True):
        yaw, pitch = spec.camera_yaw, spec.camera_pitch
        back = np.array([np.sin(yaw) * np.cos(pitch), -np.cos(yaw) * np.cos(pitch), np.sin(pitch)])
        camera = np.asarray(spec.look_at) + spec.camera_distance * back
        angles.append(np.degrees(np.arctan2(abs(camera[0]), -camera[1])))  # the person stands at x = 0 facing -y
    # the camera stands d sin(facing) aside, facing within +-12 degrees of the look-at distance d; the
    # person's own distance is shorter when the camera turns (cos yaw), so the angle reaches ~14 degrees
    assert max(angles) <= 15.0
    assert max(angles) > 6.0  # not always square on
