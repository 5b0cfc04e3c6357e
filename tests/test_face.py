"""The face detector (gest_drake.core.face) against the face boxes annotated by eye on the real clips, and the
skin model calibrated on a face (ColourModel.from_face) against a face painted with known colours."""

from __future__ import annotations

import pickle
from pathlib import Path

import cv2
import numpy as np
import pytest

from gest_drake.core.camera import image_to_pixel
from gest_drake.core.face import FaceBox, FaceDetector
from gest_drake.core.hand import ColourModel
from gest_drake.errors import InvalidArgument
from gest_drake.video import read_video

from conftest import real_data_missing, real_data_root

REAL = real_data_root() / "dynamic-gestures"
DATA = Path(__file__).resolve().parent / "data"


def test_face_box_geometry_by_hand():
    box = FaceBox(10.0, 20.0, 20.0, 40.0)
    assert box.centre == (20.0, 40.0)
    assert box.slices(100, 100) == (slice(20, 60), slice(10, 30))
    assert box.slices(100, 100, margin=0.5) == (slice(0, 80), slice(0, 40))  # grown 10 / 20 px, clipped at 0
    assert box.slices(50, 35, margin=0.5) == (slice(0, 50), slice(0, 35))  # clipped at the frame's end
    # the cheeks and nose: rows 35-80% (34 to 52), the middle half of the columns (15 to 25)
    assert box.central(100, 100) == (slice(34, 52), slice(15, 25))


def test_no_face_in_a_plain_or_noisy_frame():
    detector = FaceDetector()
    assert detector.detect(np.full((120, 160, 3), 128, np.uint8)) is None
    noise = np.random.default_rng(0).integers(0, 256, (180, 320, 3), dtype=np.uint8)
    assert detector.detect(noise) is None


def test_detector_refuses_bad_frames_and_pickles_without_its_cascades():
    detector = FaceDetector()
    with pytest.raises(InvalidArgument, match="frame_rgb"):
        detector.detect(np.zeros((120, 160), np.uint8))
    with pytest.raises(InvalidArgument, match="working_height"):
        FaceDetector(working_height=10)
    copy = pickle.loads(pickle.dumps(detector))
    assert copy.detect(np.full((120, 160, 3), 128, np.uint8)) is None


def _annotated_face_boxes() -> dict[str, tuple[float, float, float, float]]:
    from gest_drake.realclips import load_face_boxes

    return load_face_boxes(DATA / "real_face_boxes.csv")


@pytest.mark.skipif(not (REAL / "3m_Cluttered" / "clip_1.avi").is_file(), reason=real_data_missing("dynamic-gestures"))
def test_detector_finds_the_annotated_face_on_every_real_clip():
    """Frames 0 and 50 of the 20 clips (2 m and 3 m, clear and cluttered; at 3 m the face is ~15 px wide,
    below the cascades' 24 px, so the detector works on an enlarged frame): on at least 38 of the 40 a face
    is found, and every face found has its centre in the box annotated by eye and a width between 0.4 and
    1.1 times the box's (the box spans hair to chin and the head's sway over the clip)."""
    detector = FaceDetector()
    found = 0
    for clip, (x0, x1, y0, y1) in _annotated_face_boxes().items():
        frames = read_video(REAL / clip)
        height, width = frames.shape[1:3]
        (u0, u1), (v1, v0) = image_to_pixel(np.array([[x0, y0], [x1, y1]]), width, height)
        for k in (0, 50):
            box = detector.detect(frames[k])
            if box is None:
                continue
            found += 1
            u, v = box.centre
            assert u0 <= u <= u1 and v0 <= v <= v1, (clip, k, box)
            assert 0.4 <= box.width / (u1 - u0) <= 1.1, (clip, k, box)
    assert found >= 38, found


@pytest.mark.skipif(not (REAL / "2m_Clear" / "clip_2.avi").is_file(), reason=real_data_missing("dynamic-gestures"))
def test_detector_ignores_furniture_at_the_black_bar():
    """On 3m_Clear/clip_2 the frontal cascade also fires on the wooden cabinet at the pillarbox's edge
    (pixel columns ~37-69, rows ~117-149); the face, not the cabinet, is returned, and a search near the
    face follows it."""
    frames = read_video(REAL / "3m_Clear" / "clip_2.avi")
    detector = FaceDetector()
    box = detector.detect(frames[0])
    assert box is not None and box.left > 100
    near = detector.detect(frames[10], near=box)
    assert near is not None and abs(near.centre[0] - box.centre[0]) < box.width


@pytest.mark.skipif(not (REAL / "3m_Cluttered" / "clip_1.avi").is_file(), reason=real_data_missing("dynamic-gestures"))
def test_search_near_the_last_face_agrees_with_a_search_of_the_whole_frame():
    """The re-detection (a window of the box grown by ``near_margin`` per side, faces of ``near_size``
    times its width; the defaults and a cheaper narrow setting) against the whole frame's search on the same frame (the reference): on frames 10, 20,
    ... 90 of four clips (2 m and 3 m, clear and cluttered), started from frame 0's face, it finds a face
    wherever the whole-frame search does (but at most one miss per clip), within a tenth of a face width of
    it (centre) and of its width within 20%."""
    for detector in (FaceDetector(), FaceDetector(near_margin=0.4, near_size=(0.85, 1.2))):
        _near_agrees_with_whole(detector)
    with pytest.raises(InvalidArgument, match="near_margin"):
        FaceDetector(near_size=(1.2, 1.5))


def _near_agrees_with_whole(detector):
    for clip in ("2m_Clear/clip_3.avi", "2m_Cluttered/clip_0.avi", "3m_Clear/clip_2.avi", "3m_Cluttered/clip_1.avi"):
        frames = read_video(REAL / clip)
        last = detector.detect(frames[0])
        assert last is not None, clip
        misses = 0
        for k in range(10, 100, 10):
            reference = detector.detect(frames[k])
            near = detector.detect(frames[k], near=last)
            if reference is None:
                continue
            if near is None:
                misses += 1
                continue
            assert np.hypot(*np.subtract(near.centre, reference.centre)) <= 0.1 * reference.width + 1.0, (clip, k)
            assert 0.8 <= near.width / reference.width <= 1.2, (clip, k)
            last = near
        assert misses <= 1, clip


def _painted_face(hue: int, saturation: int, value: int, highlight_share: float = 0.0):
    """A grey 160 x 120 frame with a 40 x 40 'face' at (60, 30) painted in one HSV colour (+-2 levels of
    noise, seed 0), part of its pixels over-exposed to near white when ``highlight_share`` > 0."""
    rng = np.random.default_rng(0)
    hsv = np.zeros((120, 160, 3), np.uint8)
    hsv[..., 2] = 120  # grey wall (saturation 0)
    face = np.stack([np.full((40, 40), hue), np.full((40, 40), saturation), np.full((40, 40), value)], axis=-1)
    face = np.clip(face + rng.integers(-2, 3, face.shape), 0, 255)
    if highlight_share:
        white = rng.random((40, 40)) < highlight_share
        face[white] = (hue, 10, 250)
    hsv[30:70, 60:100] = face
    return cv2.cvtColor(hsv, cv2.COLOR_HSV2RGB), FaceBox(60.0, 30.0, 40.0, 40.0)


def _p(model: ColourModel, h: int, s: int, v: int) -> float:
    return float(model.probability_hsv(np.array([[[h, s, v]]], np.uint8))[0, 0])


def test_skin_calibration_fits_the_painted_face_and_blends_the_prior():
    frame, box = _painted_face(hue=16, saturation=120, value=180)
    prior = ColourModel.skin()
    model = ColourModel.from_face(frame, box, prior, weight=0.7)
    # the face's own colour: 0.7 x the fitted Gaussian (at least 0.85: the table holds bin centres, 4 hue
    # units apart) + 0.3 x the prior
    assert _p(model, 16, 120, 180) >= 0.7 * 0.85 + 0.3 * _p(prior, 16, 120, 180)
    # a hue the prior calls skin (hue 5) but far from the painted face's: little more than the prior's share
    assert _p(model, 4, 120, 180) <= 0.3 * _p(prior, 4, 120, 180) + 0.1
    # outside the face's saturation range (widened by half its spread), only the prior's share is left
    assert _p(model, 16, 250, 180) <= 0.3 * _p(prior, 16, 250, 180) + 1e-6
    # the grey wall (saturation 0) is not skin
    assert _p(model, 16, 0, 120) <= 0.05
    # no over-exposed face pixels: near-white is not skin
    assert _p(model, 60, 10, 250) <= 0.05


def test_skin_calibration_learns_over_exposure_from_the_face():
    frame, box = _painted_face(hue=16, saturation=120, value=180, highlight_share=0.3)
    model = ColourModel.from_face(frame, box, ColourModel.skin(), weight=0.7)
    # 30% of the face's central pixels near white: so is a lit hand, whatever its (noisy) hue
    for hue in (0, 60, 120):
        assert _p(model, hue, 10, 250) >= 0.7 * 0.9 - 1e-6
    with pytest.raises(InvalidArgument, match="face"):
        grey, box = _painted_face(hue=0, saturation=0, value=120)
        ColourModel.from_face(grey, box)


@pytest.mark.skipif(not (REAL / "2m_Clear" / "clip_0.avi").is_file(), reason=real_data_missing("dynamic-gestures"))
def test_perception_diagram_tracks_as_the_tracker_does():
    """The perception diagram hands SSGA-1 the skin model explicitly (PerceptionConfig's colour "skin"); the
    face still calibrates it, so the diagram's hand is the tracker's own, frame for frame (on the clip's
    working view: the picture inside the pillarbox)."""
    from gest_drake.core.hand import segment_video
    from gest_drake.core.view import choose_view
    from gest_drake.observe import observe_frames

    frames = read_video(REAL / "2m_Clear" / "clip_0.avi")[:40]
    observed = observe_frames(frames, 20.0)
    view = choose_view(frames[0], 320, 180)
    assert view.box == (0, 180, 40, 280)
    direct = segment_video(frames, view=view)
    found = np.asarray(observed["found"], bool)
    assert found.tolist() == [o.found for o in direct]
    np.testing.assert_allclose(np.asarray(observed["centroid"])[found], np.array([o.centroid for o in direct])[found])


class _CountingDetector:
    """Stands in for the Haar detector: records each call's (frame index, near, thorough), finds nothing."""

    def __init__(self):
        self.calls = []

    def detect(self, frame, near=None, thorough=True):
        self.calls.append((near, thorough))
        return None


def test_handed_over_face_search_is_not_repeated_and_retries_are_spaced():
    from gest_drake.core.hand import HandConfig, HandTracker

    frame = np.full((120, 160, 3), (40, 90, 160), np.uint8)
    searched_frames = {}
    for handed_over in (False, True):
        tracker = HandTracker(HandConfig())
        detector = _CountingDetector()
        tracker._face_detector = detector
        state = tracker.initial_state(None, True) if handed_over else tracker.initial_state()
        frames = []
        for k in range(100):
            before = len(detector.calls)
            _, state = tracker.step(frame, state)
            if len(detector.calls) > before:
                frames.append(k)
        searched_frames[handed_over] = (frames, [thorough for _, thorough in detector.calls])
    # no face: searches at 0, 30, 90 (the wait grows), the first with both cascades, retries with one;
    # handed over (the working view searched frame 0 already), frame 0 is not searched again
    assert searched_frames[False] == ([0, 30, 90], [True, False, False])
    assert searched_frames[True] == ([30, 90], [False, False])


@pytest.mark.skipif(not (REAL / "2m_Clear" / "clip_0.avi").is_file(), reason=real_data_missing("dynamic-gestures"))
def test_a_handed_over_face_is_searched_near_and_calibrates():
    from gest_drake.core.hand import HandTracker

    frames = read_video(REAL / "2m_Clear" / "clip_0.avi")[:2]
    face = FaceDetector().detect(frames[0])
    tracker = HandTracker()
    _, state = tracker.step(frames[0], tracker.initial_state(face, True))
    assert state.calibrations == 1 and state.face is not None and state.face_searched == 0
    assert abs(state.face.centre[0] - face.centre[0]) < 3 and abs(state.face.centre[1] - face.centre[1]) < 3
