"""Body units of the per-take path descriptors (gest_drake.core.features, issue 14 item 5): lengths in
HAND_PER_FACE face widths when the perception chain knows the face, else in the tracked hand's own size
(bit for bit the earlier features: the papers' dataset has no face a cascade finds)."""

from __future__ import annotations

import numpy as np
import pytest

from gest_drake.core.features import HAND_PER_FACE, TakeSums, take_features
from gest_drake.errors import InvalidArgument

FPS, HEIGHT = 30.0, 240


def _circle(radius_px, hand_px, seconds=3.0, hz=1.0, centre=(20.0, -10.0)):
    """A hand circling counterclockwise at ``hz``: (T, 4) hand_state and the other per-frame inputs."""
    t = np.arange(int(seconds * FPS)) / FPS
    hand = np.column_stack([np.ones_like(t), centre[0] + radius_px * np.cos(2 * np.pi * hz * t),
                            centre[1] + radius_px * np.sin(2 * np.pi * hz * t), np.full_like(t, hand_px ** 2)])
    rng = np.random.default_rng(3)
    return hand, rng.random((len(t), 12)), rng.random((len(t), 36)), rng.random((len(t), 25))


def _descriptors(features):
    # default preset: pulses 25, directions 12, angles 12, then the five path descriptors
    return features[49:54]


def _face_rows(n, width):
    return np.column_stack([np.ones(n), np.full(n, -5.0), np.full(n, 60.0), np.full(n, width), np.full(n, width)])


def test_without_a_face_the_features_are_the_hand_units_bit_for_bit():
    hand, direction, histogram, pulses = _circle(30.0, 14.0)
    plain = take_features("default", hand, direction, histogram, pulses, HEIGHT, FPS)
    no_face = take_features("default", hand, direction, histogram, pulses, HEIGHT, FPS, body=np.zeros((len(hand), 5)))
    np.testing.assert_array_equal(plain, no_face)
    # Hand-derived: a circle of radius R has sqrt(var x + var y) = R; in hand sizes R / s.
    np.testing.assert_allclose(_descriptors(plain)[3], 30.0 / 14.0, rtol=1e-3)
    sums = TakeSums.empty().add(hand, direction, histogram[:, :12], pulses, HEIGHT, FPS)
    unit, source = sums.body_unit()
    assert source == "hand" and unit * HEIGHT == pytest.approx(14.0 / HAND_PER_FACE)


def test_with_a_face_lengths_are_in_hand_per_face_face_widths():
    hand, direction, histogram, pulses = _circle(30.0, 14.0)
    face = take_features("default", hand, direction, histogram, pulses, HEIGHT, FPS, body=_face_rows(len(hand), 25.0))
    d = _descriptors(face)
    np.testing.assert_allclose(d[3], 30.0 / (HAND_PER_FACE * 25.0), rtol=1e-3)  # extent R / (HAND_PER_FACE F)
    assert abs(d[0]) < 1e-3  # a circle: no anisotropy
    # The hand's own size no longer scales the lengths, only the size variation (relative to itself).
    bigger_hand = hand.copy()
    bigger_hand[:, 3] *= 4.0
    other = _descriptors(take_features("default", bigger_hand, direction, histogram, pulses, HEIGHT, FPS,
                                       body=_face_rows(len(hand), 25.0)))
    np.testing.assert_allclose(other[[0, 1, 3, 4]], d[[0, 1, 3, 4]], rtol=1e-12, atol=1e-12)


def test_the_same_motion_filmed_from_twice_as_far_gives_the_same_descriptors():
    # Twice as far: every image length halves, the hand's and the face's included.
    near = _circle(40.0, 16.0)
    far = _circle(20.0, 8.0, centre=(10.0, -5.0))
    a = take_features("default", *near, HEIGHT, FPS, body=_face_rows(len(near[0]), 22.0))
    b = take_features("default", *far, HEIGHT, FPS, body=_face_rows(len(far[0]), 11.0))
    np.testing.assert_allclose(_descriptors(a), _descriptors(b), rtol=1e-9, atol=1e-12)


def test_the_face_counts_where_it_is_known_and_the_running_sums_agree():
    from gest_drake.core.features import angle_distribution, running_take_features

    hand, direction, histogram, pulses = _circle(30.0, 14.0)
    body = _face_rows(len(hand), 20.0)
    body[:30] = 0.0  # the face found from frame 30 on
    body[60:, 3] = 30.0
    sums = TakeSums.empty().add(hand, direction, angle_distribution(histogram), pulses, HEIGHT, FPS, body)
    unit, source = sums.body_unit()
    assert source == "face" and unit * HEIGHT == pytest.approx(25.0)  # mean of 30 frames at 20, 30 at 30
    rows = running_take_features("default", hand, direction, histogram, pulses, HEIGHT, FPS, body)
    np.testing.assert_allclose(rows[-1], take_features("default", hand, direction, histogram, pulses, HEIGHT, FPS,
                                                       body), rtol=1e-9, atol=1e-12)
    # Before frame 30 the running features are the hand-unit ones.
    plain = running_take_features("default", hand[:29], direction[:29], histogram[:29], pulses[:29], HEIGHT, FPS)
    np.testing.assert_array_equal(rows[28], plain[-1])


def test_bad_body_rows_are_refused():
    hand, direction, histogram, pulses = _circle(30.0, 14.0)
    with pytest.raises(InvalidArgument, match="body"):
        take_features("default", hand, direction, histogram, pulses, HEIGHT, FPS, body=_face_rows(5, 20.0))
    bad = _face_rows(len(hand), 20.0)
    bad[3, 3] = 0.0
    with pytest.raises(InvalidArgument, match="body"):
        take_features("default", hand, direction, histogram, pulses, HEIGHT, FPS, body=bad)


def test_the_classifier_system_reads_the_body_port_like_the_offline_features(small_model):
    from conftest import circling_hand, feed_classifier

    from gest_drake.core.features import direction_distribution
    from gest_drake.systems.recognition import GestureClassifier

    shape = (3, 12, 7)
    fps, frames = 30.0, 12
    recogniser = small_model.recogniser
    system = GestureClassifier(recogniser, (160, 120), shape, fps)
    context = system.CreateDefaultContext()
    rng = np.random.default_rng(8)
    hand = circling_hand(frames, fps, 30.0, 20.0, 120.0)
    body = _face_rows(frames, 15.0)
    v1_mt, histogram = rng.random((frames,) + shape), rng.random((frames, 36))
    feed_classifier(system, context, fps, hand, v1_mt, histogram, body)
    pulses = recogniser.snn.run(hand[:, 1:3], hand[:, 0] > 0.5, (160, 120), fps=fps)
    expected = take_features("default", hand, direction_distribution(v1_mt), histogram, pulses, 120, fps, body)
    unexpected = take_features("default", hand, direction_distribution(v1_mt), histogram, pulses, 120, fps)
    got = system.GetOutputPort("take_features").Eval(context)
    np.testing.assert_allclose(got, expected, rtol=1e-9, atol=1e-12)
    assert not np.allclose(got, unexpected)


@pytest.mark.parametrize("clip", ["2m_Clear/clip_3.avi", "3m_Clear/clip_1.avi"])
def test_the_unit_of_a_real_clip_is_its_face_width(clip):
    import cv2

    from conftest import real_data_missing, real_data_root
    from gest_drake.core.face import FaceDetector
    from gest_drake.core.features import angle_distribution
    from gest_drake.model import observation_hand_state
    from gest_drake.observe import observe_video
    from gest_drake.realclips import load_face_boxes

    path = real_data_root() / "dynamic-gestures" / clip
    if not path.is_file():
        pytest.skip(real_data_missing("dynamic-gestures"))
    observation = observe_video(path)
    height = int(observation["image_size"][1])
    body = np.asarray(observation["body"])
    sums = TakeSums.empty().add(observation_hand_state(observation), observation["direction"],
                                angle_distribution(observation["histogram"]), np.zeros((len(body), 25)), height,
                                float(observation["fps"]), body)
    unit, source = sums.body_unit()
    known = body[:, 0] > 0.5
    assert source == "face" and known.mean() > 0.9
    assert unit * height == pytest.approx(body[known, 3].mean())
    # The cascade's own box on the first frame (independent of the tracker's bookkeeping), and the face box
    # annotated by eye (it takes in the hair and the ears: the cascade's box is 0.6-0.9 of it on these clips).
    ok, frame = cv2.VideoCapture(str(path)).read()
    box = FaceDetector().detect(cv2.cvtColor(frame, cv2.COLOR_BGR2RGB))
    assert unit * height == pytest.approx(box.width, rel=0.1)
    x_min, x_max, _, _ = load_face_boxes()[clip]
    assert 0.6 <= unit * height / (x_max - x_min) <= 0.95


def _rendered_at(spec, distance):
    """Take ``spec`` filmed from ``distance`` (the camera aimed at the chest, level): (the true hand path as
    hand_state rows, the perception chain's body rows, the face's projected width in px (scene truth),
    image height, fps)."""
    from dataclasses import replace

    from gest_drake.demonstrator.scene import build_demonstrator_diagram, render_take
    from gest_drake.observe import observe_frames

    b = spec.body_scale
    spec = replace(spec, camera_distance=distance, look_at=(-0.3 * b, 0.0, 1.35 * b), camera_pitch=0.0, camera_yaw=0.0)
    rendered = render_take(spec)
    observation = observe_frames(rendered.frames, spec.fps)
    truth = rendered.truth
    hand = np.column_stack([truth["hand_area_px"] > 0, truth["hand_px"], truth["hand_area_px"]]).astype(float)
    built = build_demonstrator_diagram(spec)
    face = built.X_WC.inverse().multiply(
        built.plant.GetFrameByName("face_center").CalcPoseInWorld(built.plant.CreateDefaultContext()).translation())
    return hand, np.asarray(observation["body"]), 0.15 * b * built.K[0, 0] / face[2], spec.height, spec.fps


@pytest.mark.parametrize("k", [1])  # a fanning realistic take (the rotating one, k=2, passes too: 10 s more)
def test_a_realistic_take_filmed_from_two_distances_gives_the_same_body_unit_descriptors(k):
    # The true hand path of the same take at 1.6 and 2.3 m (image lengths x 0.70) with the face the perception
    # chain finds. Tolerance, derived: the cascade's box comes in scale steps of 1.1, so each video's face
    # width is within +-5% of the face's (their ratio +-10%); the hand works up to 0.3 m in front of the
    # face, so the hand's image scale relative to the face's is d / (d - 0.3): 1.23 at 1.6 m, 1.15 at 2.3 m
    # (-7%). Together: the far/near ratio of a length in face units lies in 0.84 ... 1.10; in image heights
    # it would be ~0.70.
    from gest_drake.demonstrator.take import sample_take, take_seed

    gesture = 1 + k % 4
    spec = sample_take("d", gesture, "train", take_seed(51, gesture, k), width=320, height=240, realism=True)
    # the performance alone (realgest): without the lead-in from the hanging arm, which leaves the near shot
    from dataclasses import replace

    spec = replace(spec, motion=replace(spec.motion, style={"variant": spec.motion.style["variant"]}))
    results = {}
    for distance in (1.6, 2.3):
        hand, body, face_px, height, fps = _rendered_at(spec, distance)
        assert (body[:, 0] > 0.5).mean() > 0.9, "the face is found"
        zeros = np.zeros((len(hand), 12))
        sums = TakeSums.empty().add(hand, zeros, zeros, np.zeros((len(hand), 25)), height, fps, body)
        pixels = TakeSums.empty().add(hand, zeros, zeros, np.zeros((len(hand), 25)), height, fps,
                                      np.column_stack([np.ones(len(hand)), np.zeros((len(hand), 2)),
                                                       np.full((len(hand), 2), 30.0)]))  # a fixed 30 px "face"
        unit, source = sums.body_unit()
        assert source == "face"
        results[distance] = (sums._path_descriptors(), pixels._path_descriptors(), unit * height, face_px)  # noqa: SLF001
    (near, near_px, near_unit, near_face), (far, far_px, far_unit, far_face) = results[1.6], results[2.3]
    # The unit follows the face's projected size (scene truth) within the cascade's scale step (1.1: +-10%
    # on the ratio), and a little more: with the realistic head 1.25x the model's (demonstrator.webcam
    # HEAD_SCALE) take k = 1's box ratio is 11.4% off (the box's share of the face changes with its scale).
    assert far_unit / near_unit == pytest.approx(far_face / near_face, rel=0.12)
    for index in (3, 4):  # extent, speed per cycle: lengths
        assert 0.84 <= far[index] / near[index] <= 1.10, (index, far[index], near[index])
        assert far_px[index] / near_px[index] < 0.8  # in image units they shrink with the distance
    assert abs(far[0] - near[0]) <= 0.16 * near[3]  # anisotropy (a difference of lengths), same tolerance
    assert far[1] == pytest.approx(near[1], rel=0.25, abs=0.02)  # rotation: scale-free
