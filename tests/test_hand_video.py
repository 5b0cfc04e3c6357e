"""Hand segmentation on decoded video (MJPEG, as the dataset stores takes and users feed them), on a real
clip, and the found / not-found decision on skin-free and still scenes."""

from __future__ import annotations

import functools
import math
from pathlib import Path

import numpy as np
import pytest

from gest_drake.core.camera import image_to_pixel, mask_centroid, signed_area
from gest_drake.core.hand import HandConfig, segment_video
from gest_drake.video import read_video, write_video

from conftest import real_data_missing, real_data_root

REAL = real_data_root() / "dynamic-gestures"  # $GEST_DRAKE_REAL_DATA, else ../shared/data/real


@pytest.fixture(scope="module")
def decoded_takes(tmp_path_factory):
    """One take per gesture (dataset seed 1: none of them was used to choose the tracker's settings),
    rendered, written as MJPEG AVI and read back."""
    from gest_drake.demonstrator.scene import render_take
    from gest_drake.demonstrator.take import sample_take, take_seed

    folder = tmp_path_factory.mktemp("hand_video")
    takes = {}
    for gesture in (1, 2, 3, 4):
        take = render_take(sample_take(f"video_{gesture}", gesture, "validation", take_seed(1, gesture, 0)))
        path = folder / f"g{gesture}.avi"
        write_video(path, take.frames, take.spec.fps)
        takes[gesture] = (read_video(path), take.truth)
    return takes


def _scores(observations, truth):
    """Median IoU and median centroid error over all frames (a missed frame scores IoU 0, error inf)."""
    ious, errors = [], []
    for o, m in zip(observations, truth["hand_mask"]):
        union = (o.mask | m).sum()
        ious.append((o.mask & m).sum() / union if union else 1.0)
        errors.append(np.linalg.norm(o.centroid - mask_centroid(m)) if o.found and m.any() else np.inf)
    return float(np.median(ious)), float(np.median(errors))


@pytest.mark.parametrize("gesture", [1, 2, 3, 4])
def test_decoded_video_meets_the_must_show(decoded_takes, gesture):
    frames, truth = decoded_takes[gesture]
    assert frames.shape[1:] == truth["hand_mask"].shape[1:] + (3,)
    iou, error = _scores(segment_video(frames, seed=0), truth)
    assert error <= 2.0, error
    assert iou >= 0.85, iou


@pytest.mark.parametrize("gesture", [1, 2, 3, 4])
def test_decoded_video_floor(decoded_takes, gesture):
    """A regression guard below the must-show, with the centroid held tighter than it (the tracker before
    the guided-filter mask scored median IoU 0.61-0.80 per gesture on decoded validation takes)."""
    frames, truth = decoded_takes[gesture]
    iou, error = _scores(segment_video(frames, seed=0), truth)
    assert iou >= 0.72 and error <= 1.0, (iou, error)


@pytest.mark.parametrize("gesture", [1, 2, 3, 4])
def test_decoded_video_never_takes_the_face(decoded_takes, gesture):
    frames, truth = decoded_takes[gesture]
    observations = segment_video(frames, seed=0)
    for o, hand, face in zip(observations, truth["hand_px"], truth["face_px"]):
        if o.found:
            assert np.linalg.norm(o.centroid - hand) < np.linalg.norm(o.centroid - face)


def test_no_skin_is_not_found():
    wall = np.empty((6, 120, 160, 3), np.uint8)
    wall[:] = (40, 90, 160)  # blue wall
    wall[::2, 40:80, 60:100] = (90, 160, 60)  # a green patch flashing on and off: motion, but no skin
    for o in segment_video(wall):
        assert not o.found and o.area == 0 and not o.mask.any()


def test_still_scene_loses_the_track(decoded_takes):
    frames, truth = decoded_takes[3]
    config = HandConfig()
    still = 40
    # The video stops (the last moving frame repeated): no motion, so the track must be dropped within
    # the frames the motion energy needs to decay below keep_motion, plus one for the decay's start.
    frames = np.concatenate([frames[:still], np.repeat(frames[still - 1:still], 30, axis=0)])
    observations = segment_video(frames, config)
    assert sum(o.found for o in observations[still - 10:still]) >= 8  # tracked while it moved
    decay_frames = math.ceil(math.log(config.keep_motion) / math.log(config.motion_decay)) + 1
    assert not any(o.found for o in observations[still + decay_frames:])


@pytest.mark.skipif(not (REAL / "2m_Clear" / "clip_3.avi").is_file(),
                    reason=real_data_missing("dynamic-gestures"))
def test_real_counterclockwise_circle():
    frames = read_video(REAL / "2m_Clear" / "clip_3.avi")
    observations = segment_video(frames)
    # The arm starts moving at about frame 15 (by eye); from there on the hand must be found on most frames.
    moving = observations[15:]
    assert np.mean([o.found for o in moving]) >= 0.8
    path = np.array([o.centroid for o in moving if o.found])
    # A counterclockwise circle on screen has a positive signed area in the image frame (y up); the path
    # spans several radii of the hand, not a jitter around one point.
    assert signed_area(path) > 0
    assert np.ptp(path, axis=0).min() > 10.0


def _pixel_path(observations, width, height):
    """Found frames' centroids as pixel column/row (the boxes below were read off pixel-grid images)."""
    return {k: image_to_pixel(o.centroid, width, height) for k, o in enumerate(observations) if o.found}


def _inside(point, box):
    (c0, c1), (r0, r1) = box
    return c0 <= point[0] <= c1 and r0 <= point[1] <= r1


@pytest.mark.skipif(not (REAL / "2m_Clear" / "clip_4.avi").is_file(),
                    reason=real_data_missing("dynamic-gestures"))
def test_real_shrug_never_takes_the_face():
    """2m_Clear/clip_4 (a shrug, "no gesture"): the person stands still at first, then lifts both forearms
    (frames ~15-75) and lowers them. The face box (pixel columns 128-160, rows 36-78 of the 320 x 180
    frame, hair to chin) was read by eye off a 4x enlarged frame 30 with a 20 px grid; it does not
    move by more than a few pixels over the clip. The tracker before graded motion sat on the face on
    frames 10-30 and 50-70."""
    frames = read_video(REAL / "2m_Clear" / "clip_4.avi")
    observations = segment_video(frames)
    path = _pixel_path(observations, frames.shape[2], frames.shape[1])
    face = ((128, 160), (36, 78))
    assert not [k for k, p in path.items() if _inside(p, face)]
    # while the forearms move, the tracker follows something (the moving arm)
    assert np.mean([o.found for o in observations[20:75]]) >= 0.8


@pytest.mark.skipif(not (REAL / "2m_Clear" / "clip_2.avi").is_file(),
                    reason=real_data_missing("dynamic-gestures"))
def test_real_circle_leaves_the_hanging_arm():
    """2m_Clear/clip_2 (clockwise circle with the left arm on screen's right): the other hand hangs still
    beside the hip, in the box of pixel columns 85-115, rows 140-180 (read by eye off the frames). Once
    the circling arm moves (frame ~15), the track must be on it, not on the still hand."""
    frames = read_video(REAL / "2m_Clear" / "clip_2.avi")
    observations = segment_video(frames)
    path = _pixel_path(observations, frames.shape[2], frames.shape[1])
    still_hand = ((85, 115), (140, 180))
    late = [p for k, p in path.items() if k >= 25]
    assert len(late) >= 0.8 * (len(frames) - 25)
    assert np.mean([_inside(p, still_hand) for p in late]) <= 0.1


# Face boxes of the 20 real clips (pixel columns, rows of the 320 x 180 frame, hair to chin), read by eye off
# frames 0, 45 and 90 of each clip enlarged 5x with a 10 px grid; each box is the union of the three faces
# (the person sways and turns the head by up to ~15 px). 2m_Clear/clip_4's is the box of the shrug test.
FACE_BOXES = {
    "2m_Clear/clip_0": ((126, 152), (42, 78)),
    "2m_Clear/clip_1": ((130, 158), (42, 78)),
    "2m_Clear/clip_2": ((124, 154), (36, 74)),
    "2m_Clear/clip_3": ((122, 150), (38, 74)),
    "2m_Clear/clip_4": ((128, 160), (36, 78)),
    "2m_Cluttered/clip_0": ((120, 154), (38, 76)),
    "2m_Cluttered/clip_1": ((124, 154), (38, 76)),
    "2m_Cluttered/clip_2": ((126, 155), (38, 76)),
    "2m_Cluttered/clip_3": ((117, 155), (38, 76)),
    "2m_Cluttered/clip_4": ((121, 153), (38, 76)),
    "3m_Clear/clip_0": ((141, 161), (58, 82)),
    "3m_Clear/clip_1": ((138, 158), (58, 82)),
    "3m_Clear/clip_2": ((142, 160), (58, 82)),
    "3m_Clear/clip_3": ((143, 166), (58, 82)),
    "3m_Clear/clip_4": ((144, 167), (58, 82)),
    "3m_Cluttered/clip_0": ((138, 160), (58, 82)),
    "3m_Cluttered/clip_1": ((142, 160), (58, 82)),
    "3m_Cluttered/clip_2": ((144, 163), (58, 82)),
    "3m_Cluttered/clip_3": ((143, 162), (58, 82)),
    "3m_Cluttered/clip_4": ((130, 164), (58, 82)),
}


@functools.lru_cache(maxsize=None)
def _real_observations(clip: str):
    """The default tracker's observations of a real clip as the perception chain makes them (on the clip's
    working view: inside its pillarbox; computed once for the tests below), or None when the clip is absent."""
    from gest_drake.core.view import choose_view

    path = REAL / f"{clip}.avi"
    if not path.is_file():
        return None
    frames = read_video(path)
    return frames.shape, tuple(segment_video(frames, view=choose_view(frames[0], frames.shape[2], frames.shape[1])))


def _real(clip: str):
    result = _real_observations(clip)
    if result is None:
        pytest.skip(real_data_missing("dynamic-gestures"))
    return result


@pytest.mark.parametrize("clip", list(FACE_BOXES))
def test_real_clip_never_takes_the_face(clip):
    shape, observations = _real(clip)
    path_px = _pixel_path(observations, shape[2], shape[1])
    assert not [k for k, p in path_px.items() if _inside(p, FACE_BOXES[clip])]


# The hand annotated by eye on every 5th frame of the same clips (tests/data/real_hand_points.csv, how it was
# made: tests/data/README.md); "moving": the frames where the hand does not hang at rest beside the body.
ANNOTATIONS = Path(__file__).resolve().parent / "data" / "real_hand_points.csv"


def _annotated(clip: str):
    from gest_drake.realclips import load_hand_points

    return [p for p in load_hand_points(ANNOTATIONS) if p.clip == f"{clip}.avi" and p.visible]


@pytest.mark.parametrize("clip", list(FACE_BOXES))
def test_real_clip_finds_the_hand(clip):
    """The found-rate floor beside "never takes the face" (which a tracker that finds nothing passes): a hand
    is found on at least 90% of the annotated frames where the hand moves (measured: 100% in every clip),
    and in the gesture clips the found centroid is within two hand widths of the annotated hand on at least
    80% of them (measured: 83-100%). Not in the no-gesture clips (clip_4): both hands move there and the
    tracker may follow the one that is not annotated (3m_Cluttered/clip_4: 18%)."""
    _, observations = _real(clip)
    moving = [p for p in _annotated(clip) if not p.at_rest]
    found = [observations[p.frame].found for p in moving]
    assert np.mean(found) >= 0.9, np.mean(found)
    near = [observations[p.frame].found and np.hypot(*(observations[p.frame].centroid - p.xy)) <= 2 * p.hand_width
            for p in moving]
    if not clip.endswith("clip_4"):
        assert np.mean(near) >= 0.8, np.mean(near)


@pytest.mark.parametrize("condition", ["2m_Clear", "2m_Cluttered", "3m_Clear", "3m_Cluttered"])
def test_real_tracker_meets_the_annotations(condition):
    """Issue 14's target per condition, on the gesture clips (clip_0-3: a sweep, up and down, two circles)
    where the hand moves: median error at most half a hand width, at least 90% of the frames within one
    hand width, never on the face. Measured: median 0.33-0.43, within one hand width 92.6-98.6%."""
    from gest_drake.realclips import load_face_boxes, measure

    clips = [f"{condition}/clip_{k}" for k in range(4)]
    tracks = {}
    for clip in clips:
        _, observations = _real(clip)
        tracks[f"{clip}.avi"] = (np.array([o.found for o in observations]),
                                 np.array([o.centroid for o in observations], float))
    points = [p for clip in clips for p in _annotated(clip)]
    figures = measure(tracks, points, load_face_boxes(ANNOTATIONS.parent / "real_face_boxes.csv"))[condition]
    moving = figures["moving"]
    assert moving.found == 1.0
    assert moving.median_error <= 0.5, moving
    assert moving.within_one >= 0.9, moving
    assert figures["all frames"].on_face == 0
