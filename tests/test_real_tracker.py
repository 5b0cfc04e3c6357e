"""The tracker-vs-annotation measurement (gest_drake.realclips) and the tracker's floors on the shared real
clips against the hand annotations by eye (tests/data/real_hand_points.csv, see tests/data/README.md)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from gest_drake import realclips
from gest_drake.errors import GestDrakeError

DATA = Path(__file__).resolve().parent / "data"


def test_annotations_cover_every_fifth_frame_of_the_twenty_clips():
    points = realclips.load_hand_points(DATA / "real_hand_points.csv")
    clips = sorted({p.clip for p in points})
    assert len(clips) == 20 and {c.split("/")[0] for c in clips} == set(realclips.CONDITIONS)
    for clip in clips:
        assert sorted(p.frame for p in points if p.clip == clip) == list(range(0, 100, 5))
    faces = realclips.load_face_boxes(DATA / "real_face_boxes.csv")
    assert set(faces) == set(clips)
    for p in points:
        assert -160 < p.xy[0] < 160 and -90 < p.xy[1] < 90  # inside the 320 x 180 image frame
        x0, x1, y0, y1 = faces[p.clip]
        # the hand is never annotated on the face (the person never touches it in these clips)
        assert not (x0 <= p.xy[0] <= x1 and y0 <= p.xy[1] <= y1), p


def _points(rows):
    return [realclips.HandPoint(clip, frame, True, xy, width, rest) for clip, frame, xy, width, rest in rows]


def test_measure_by_hand():
    """Two clips, values worked out by hand: errors 0, 0.5, 3 hand widths and one miss."""
    points = _points([("2m_Clear/a.avi", 0, (0.0, 0.0), 10.0, False), ("2m_Clear/a.avi", 1, (10.0, 0.0), 10.0, True),
                      ("3m_Clear/b.avi", 0, (0.0, 0.0), 8.0, False), ("3m_Clear/b.avi", 1, (0.0, 0.0), 8.0, False)])
    tracks = {"2m_Clear/a.avi": (np.array([True, True, True]), np.array([[0.0, 0.0], [15.0, 0.0], [50.0, 50.0]])),
              "3m_Clear/b.avi": (np.array([True, False]), np.array([[0.0, 24.0], [0.0, 0.0]]))}
    faces = {"2m_Clear/a.avi": (40.0, 60.0, 40.0, 60.0), "3m_Clear/b.avi": (-5.0, 5.0, -5.0, 5.0)}
    figures = realclips.measure(tracks, points, faces)
    assert list(figures) == ["2m_Clear", "3m_Clear", "all"]
    a, b, total = (figures[g]["all frames"] for g in ("2m_Clear", "3m_Clear", "all"))
    assert (a.visible, a.found, a.median_error, a.within_one, a.on_face) == (2, 1.0, 0.25, 1.0, 1)
    # b: frame 0 is 3 hand widths off (24 px / 8), frame 1 is not found (and so not within one hand width);
    # its not-found frame at the face's centre does not count as on the face
    assert (b.visible, b.found, b.median_error, b.within_one, b.on_face) == (2, 0.5, 3.0, 0.0, 0)
    assert (total.visible, total.found, total.median_error, total.within_one, total.on_face) == (4, 0.75, 0.5, 0.5, 1)
    assert figures["2m_Clear"]["moving"].visible == 1  # the frame at rest is left out


def test_malformed_annotations_are_one_line_errors(tmp_path):
    bad = tmp_path / "points.csv"
    bad.write_text("clip,frame,visible,x,y,hand_width_px,at_rest\n2m_Clear/clip_0.avi,0,1,abc,1,12,0\n")
    with pytest.raises(GestDrakeError, match="line 2"):
        realclips.load_hand_points(bad)
    bad.write_text("clip,frame,x\n")
    with pytest.raises(GestDrakeError, match="no column 'visible'"):
        realclips.load_hand_points(bad)
    with pytest.raises(GestDrakeError, match="does not exist"):
        realclips.load_hand_points(tmp_path / "missing.csv")


def test_real_data_dir_follows_the_environment(monkeypatch, tmp_path):
    monkeypatch.setenv("GEST_DRAKE_REAL_DATA", str(tmp_path))
    assert realclips.real_data_dir() == tmp_path
    monkeypatch.delenv("GEST_DRAKE_REAL_DATA")
    # Without it: ../shared/data/real beside the package's checkout, else beside the current folder (a
    # `pip install .` puts the package in site-packages, away from the checkout the tests run in).
    checkout = tmp_path / "checkout"
    checkout.mkdir()
    (tmp_path / "shared" / "data" / "real").mkdir(parents=True)
    monkeypatch.chdir(checkout)
    beside_package = realclips.CHECKOUT.parent / "shared" / "data" / "real"
    expected = beside_package if beside_package.is_dir() else tmp_path / "shared" / "data" / "real"
    assert realclips.real_data_dir() == expected
    (tmp_path / "shared" / "data" / "real").rmdir()
    assert realclips.real_data_dir() == beside_package  # neither: the first place, for the skip message


def test_no_gesture_clips_come_from_the_labels(tmp_path):
    (tmp_path / "dynamic-gestures").mkdir()
    (tmp_path / "dynamic-gestures" / "labels.csv").write_text(
        "path,motion,gesture\n2m_Clear/clip_1.avi,vertical,2\n2m_Clear/clip_4.avi,none,\n3m_Clear/clip_4.avi, none ,\n")
    assert realclips.no_gesture_clips(tmp_path) == {"2m_Clear/clip_4.avi", "3m_Clear/clip_4.avi"}


# ----- the offline track (gest_drake.core.backtrack): backward pass and hold -----

@pytest.fixture(scope="module")
def still_framed_takes():
    """A greeting and a rotating take (dataset seed 1, validation; two of the four gestures keep the suite
    within its time) with its first frame held for 20 frames
    before it and its last for 20 after: the hand at rest before and after the gesture, where the causal
    tracker (it needs motion) finds nothing; the true hand position is the take's (truth hand_px)."""
    from gest_drake.demonstrator.scene import render_take
    from gest_drake.demonstrator.take import sample_take, take_seed

    takes = {}
    for gesture in (1, 3):
        take = render_take(sample_take(f"video_{gesture}", gesture, "validation", take_seed(1, gesture, 0)))
        hold = lambda a: np.concatenate([np.repeat(a[:1], 20, 0), a, np.repeat(a[-1:], 20, 0)])  # noqa: E731
        takes[gesture] = (hold(take.frames), hold(take.truth["hand_px"]), hold(np.sqrt(take.truth["hand_area_px"])))
    return takes


@pytest.mark.parametrize("gesture", [1, 3])
def test_offline_track_finds_the_resting_hand_of_a_rendered_take(still_framed_takes, gesture):
    """Against the rendered truth: the causal tracker finds the hand on none of the 20 still frames before the
    gesture; the offline track finds it on every frame, on the still frames within a quarter of the hand's size
    (sqrt of its true area) of the truth (median; measured 0.02-0.2 hand sizes, 0.2-3.2 px at 160 x 120), and
    where it takes the causal track it is that track."""
    from gest_drake.core.backtrack import FORWARD, HELD, offline_track
    from gest_drake.core.hand import segment_video

    frames, truth, size = still_framed_takes[gesture]
    causal = segment_video(frames, seed=0)
    causal_found = np.array([o.found for o in causal])
    assert not causal_found[:20].any()
    track = offline_track(frames, seed=0)
    assert track.found.all()
    assert np.array_equal(track.forward_found, causal_found)
    error = np.hypot(*(track.centroid - truth).T) / size
    assert np.median(error[:20]) <= 0.25 and np.median(error[-20:]) <= 0.25, (error[:20], error[-20:])
    assert (track.source[:20] != FORWARD).all() and (track.source == HELD).any()
    first, stop = track.segment
    assert stop - first >= 40
    forward = track.source == FORWARD
    assert np.array_equal(track.centroid[forward], np.array([o.centroid for o in causal])[forward])


def test_offline_track_of_a_still_scene_finds_nothing():
    """No motion, no segment: nothing to run backwards from or to hold (the skin-coloured blob never moves)."""
    from gest_drake.core.backtrack import offline_track

    frames = np.zeros((8, 120, 160, 3), np.uint8)
    frames[:] = (40, 90, 160)
    frames[:, 50:70, 70:90] = (200, 150, 120)
    track = offline_track(frames, seed=0)
    assert not track.found.any() and track.segment == (0, 0) and not track.source.any()


def test_offline_track_refuses_bad_frames():
    from gest_drake.core.backtrack import BacktrackConfig, offline_track
    from gest_drake.errors import InvalidArgument

    with pytest.raises(InvalidArgument, match="frames"):
        offline_track(np.zeros((0, 120, 160, 3), np.uint8))
    with pytest.raises(InvalidArgument, match="hold_score"):
        BacktrackConfig(hold_score=0.0)
    with pytest.raises(InvalidArgument, match="hand"):
        BacktrackConfig(hand="both")


@pytest.fixture(scope="module")
def offline_figures():
    from conftest import real_data_missing

    if not (realclips.real_data_dir() / "dynamic-gestures").is_dir():
        pytest.skip(real_data_missing("dynamic-gestures"))
    return realclips.measure_tracker(realclips.offline_segmenter)


@pytest.mark.parametrize("condition", realclips.CONDITIONS)
def test_offline_track_meets_the_target_over_all_frames_of_the_gesture_clips(offline_figures, condition):
    """Issue 14's target per condition over ALL visible annotated frames of the gesture clips (clip_0-3), the
    hand resting before and after the gesture included: median at most half a hand width, at least 90% within
    one hand width, never on the face. The causal tracker fails it (within one hand width 82.5 / 86.2 / 91.2 /
    81.2% in 2m_Clear, 2m_Cluttered, 3m_Clear, 3m_Cluttered; found 93.8-95%); the offline track measured 95.0 /
    91.2 / 97.5 / 91.2%, median 0.33-0.41, found 100%."""
    figures = offline_figures["gesture clips"][condition]["all frames"]
    assert figures.found == 1.0, figures
    assert figures.median_error <= 0.5 and figures.within_one >= 0.9, figures
    assert figures.on_face == 0


@pytest.mark.parametrize("condition", realclips.CONDITIONS)
def test_offline_track_finds_the_hand_on_every_annotated_frame(offline_figures, condition):
    """All 20 clips (the no-gesture ones too): a hand found on every annotated frame (the causal tracker:
    93-94% per condition, it misses the still hand of frame 0 and of the frames before the gesture), never on
    the face, and on the gesture clips' moving frames the causal tracker's accuracy kept (median <= 0.5, >= 90%
    within one hand width; measured 0.34-0.38 and 93.9-100%)."""
    figures = offline_figures["all clips"][condition]
    assert figures["all frames"].found == 1.0, figures["all frames"]
    assert figures["all frames"].on_face == 0
    moving = offline_figures["gesture clips"][condition]["moving"]
    assert moving.median_error <= 0.5 and moving.within_one >= 0.9, moving


def test_offline_track_over_all_frames_beats_the_causal_one(offline_figures):
    """All 20 clips, all 400 annotated frames: within one hand width on at least 83% (causal: 77.2%; offline
    measured 85.2%) and a 90th-percentile error of at most 3.5 hand widths (causal 5.61; offline 2.84). Not
    the target (>= 90%): in the no-gesture clips (clip_4, a shrug) both hands move and the track may follow
    the one that is not annotated (3m_Cluttered/clip_4: 2 of 20 frames)."""
    total = offline_figures["all clips"]["all"]["all frames"]
    assert total.within_one >= 0.83, total
    assert total.p90_error <= 3.5, total


def _offline_with(hand: str):
    return lambda frames: realclips.offline_segmenter(frames, hand)


@pytest.fixture(scope="module")
def left_named_figures(offline_figures):
    return realclips.measure_tracker(_offline_with("left"))


@pytest.mark.parametrize("condition", realclips.CONDITIONS)
def test_offline_track_with_the_performing_hand_named(offline_figures, left_named_figures, condition):
    """The person gestures with the left hand in every clip (tests/data/README.md), and in the no-gesture
    clips (a shrug: both hands move) that hand is annotated. Named (``hand="left"``), the offline track meets
    issue 14's target per condition over ALL visible annotated frames of all 5 clips: median <= 0.5, >= 90%
    within one hand width (measured 96 / 91 / 96 / 90% in 2m_Clear, 2m_Cluttered, 3m_Clear, 3m_Cluttered; the
    tracker's own choice of hand 89 / 86 / 96 / 75%, the causal tracker 76 / 80 / 86 / 67%), found on all,
    never on the face."""
    figures = left_named_figures["all clips"][condition]["all frames"]
    assert figures.found == 1.0 and figures.on_face == 0, figures
    assert figures.median_error <= 0.5 and figures.within_one >= 0.9, figures
    total = left_named_figures["all clips"]["all"]["all frames"]
    assert total.within_one > offline_figures["all clips"]["all"]["all frames"].within_one


def test_offline_track_follows_the_hand_named():
    """Named the person's right hand (the picture's left), the track of a shrug (3m_Cluttered/clip_4, both
    hands move) lies on the picture's left of the face on every frame, and named the left hand on its right:
    the option decides which hand, not the tracker's choice."""
    from conftest import real_data_missing
    from gest_drake.video import read_video

    clip = "3m_Cluttered/clip_4.avi"
    path = realclips.real_data_dir() / "dynamic-gestures" / clip
    if not path.is_file():
        pytest.skip(real_data_missing("dynamic-gestures"))
    frames = read_video(path)
    x0, x1, _, _ = realclips.load_face_boxes(DATA / "real_face_boxes.csv")[clip]
    for hand, side in (("right", -1), ("left", 1)):
        observations = _offline_with(hand)(frames)
        xs = np.array([o.centroid[0] for o in observations if o.found])
        assert len(xs) >= 90
        assert np.all(side * (xs - 0.5 * (x0 + x1)) > 0), (hand, xs)


def test_observe_records_the_offline_track_beside_the_causal_one(still_framed_takes):
    """``observe(..., offline=True)`` adds the offline track (the same as offline_track's on the same frames)
    and says the rest is causal; the causal arrays are those of a plain observe."""
    from gest_drake.core.backtrack import offline_track
    from gest_drake.observe import observe, with_offline_hand
    from gest_drake.sources import FrameArray

    frames = still_framed_takes[3][0]
    plain = observe(FrameArray(frames, 30.0))
    both = observe(FrameArray(frames, 30.0), offline=True)
    assert "hand_track" not in plain and both["hand_track"] == "causal"
    for key in ("found", "centroid", "area", "theta", "histogram"):
        assert np.array_equal(plain[key], both[key]), key
    track = offline_track(frames, seed=0)
    assert np.array_equal(both["offline_hand"], track.hand_state())
    assert np.array_equal(both["offline_source"], track.source)
    swapped = with_offline_hand(both)
    assert swapped["hand_track"] == "offline" and swapped["found"].all() and not plain["found"][:20].any()
    assert np.array_equal(swapped["theta"], plain["theta"])
    with pytest.raises(GestDrakeError, match="no offline hand track"):
        with_offline_hand(plain)


def test_cli_hand_needs_offline(tmp_path, capsys):
    from gest_drake.cli import main
    from gest_drake.video import write_video

    video = tmp_path / "v.avi"
    frames = np.zeros((4, 48, 64, 3), np.uint8)
    write_video(video, frames, 30.0)
    assert main(["observe", str(video), "--hand", "left"]) == 2
    assert "--hand needs --offline" in capsys.readouterr().err


def test_segments_by_hand():
    from gest_drake.core.backtrack import _segments

    found = np.array([False, True, True, True, False, True, True, True])
    pixels = np.array([[0, 0], [0, 0], [3, 4], [3, 4], [0, 0], [0, 0], [20, 0], [21, 0]], float)
    # steps 5 and 0 continue the run at gate 5; the jump of 20 px starts a new one
    assert _segments(found, pixels, 5.0) == [(1, 4), (5, 6), (6, 8)]
    assert _segments(found, pixels, 4.9) == [(1, 2), (2, 4), (5, 6), (6, 8)]
    assert _segments(np.zeros(3, bool), np.zeros((3, 2)), 1.0) == []
