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
