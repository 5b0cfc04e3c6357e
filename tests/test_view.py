"""The working view (gest_drake.core.view): black bars, the scale chosen from the person's face, and every
output of the perception chain mapped back to the input frame."""

import cv2
import numpy as np
import pytest

from gest_drake.core.camera import pixel_to_image
from gest_drake.core.face import FaceBox
from gest_drake.core.flow import affine_flow_field
from gest_drake.core.perception import PerceptionConfig
from gest_drake.core.view import ViewConfig, WorkingView, choose_view, content_box, video_body
from gest_drake.demonstrator.scene import render_take
from gest_drake.demonstrator.take import sample_take, take_seed
from gest_drake.diagrams import build_perception_diagram, run_perception, working_view
from gest_drake.realclips import real_data_dir
from gest_drake.sources import FrameArray


class NoFace:
    def detect(self, frame):
        return None


class FaceOf:
    def __init__(self, height):
        self.height = height

    def detect(self, frame):
        return FaceBox(10.0, 10.0, self.height, self.height, 5.0)


def picture(height=120, width=160, seed=0):
    return np.random.default_rng(seed).integers(40, 255, (height, width, 3), dtype=np.uint8)


def test_content_box_finds_pillarbox_letterbox_both_and_none():
    inner = picture(90, 120)
    pillar = np.zeros((90, 160, 3), np.uint8)
    pillar[:, 20:140] = inner
    assert content_box(pillar) == (0, 90, 20, 140)
    letter = np.zeros((130, 120, 3), np.uint8)
    letter[15:105] = inner
    assert content_box(letter) == (15, 105, 0, 120)
    both = np.zeros((130, 160, 3), np.uint8)
    both[15:105, 20:140] = inner
    assert content_box(both) == (15, 105, 20, 140)
    assert content_box(inner) == (0, 90, 0, 120)
    # compression noise in the bars (the shared clips: 5-10 grey levels) is still bar
    noisy = pillar.copy()
    noisy[:, 15:20] = 9
    assert content_box(noisy) == (0, 90, 20, 140)
    # a dark picture edge of one column is not a bar; a black frame has no picture to crop to
    thin = inner.copy()
    thin[:, 0] = 0
    assert content_box(thin) == (0, 90, 0, 120)
    assert content_box(np.zeros((90, 120, 3), np.uint8)) == (0, 90, 0, 120)


def test_the_synthetic_default_is_looked_at_as_it_is():
    take = render_take(sample_take("v", 3, "validation", take_seed(0, 3, 20)))
    view = working_view(FrameArray(take.frames, take.spec.fps), PerceptionConfig())
    assert view.identity and view.size == (160, 120)


def test_scale_follows_the_face_and_is_capped():
    frame = picture(480, 640)
    # no face: the cap alone (240 rows)
    view = choose_view(frame, 640, 480, detector=NoFace())
    assert view.size == (320, 240) and view.box == (0, 480, 0, 640)
    # a 60 px face is looked at as 20 px (ViewConfig.face_target): 1/3
    view = choose_view(frame, 640, 480, detector=FaceOf(60.0))
    assert view.size == (213, 160) and view.face_height == 60.0
    assert choose_view(frame, 640, 480, ViewConfig(face_target=24.0), detector=FaceOf(60.0)).size == (256, 192)
    # a small face is not scaled up; a huge one not below min_height
    assert choose_view(frame, 640, 480, detector=FaceOf(20.0)).size == (320, 240)
    assert choose_view(frame, 640, 480, detector=FaceOf(400.0)).size == (160, 120)
    assert choose_view(picture(), 160, 120, detector=FaceOf(60.0)).identity  # never below the papers' 120 rows
    # letterboxed 1280 x 720 (a 16:9 picture in a 4:3 frame would be letterboxed the other way)
    letter = np.zeros((720, 1280, 3), np.uint8)
    letter[90:630] = picture(540, 1280)
    view = choose_view(letter, 1280, 720, detector=NoFace())
    assert view.box == (90, 630, 0, 1280) and view.size == (569, 240)
    with pytest.raises(ValueError, match="min_height"):
        ViewConfig(min_height=300, max_height=240)
    assert "no face found on the first frame" in choose_view(frame, 640, 480, detector=NoFace()).describe()
    assert "60 px high" in choose_view(frame, 640, 480, detector=FaceOf(60.0)).describe()
    assert "inside black bars of the 1280x720" in view.describe()


def test_points_areas_masks_map_back_to_the_input_frame():
    view = WorkingView((640, 480), (40, 440, 80, 560), (240, 200))  # sx = 0.5, sy = 0.5
    # the working image's centre is the box's centre: input pixel (319.5, 239.5) = input image frame (0, 0)
    np.testing.assert_allclose(view.point_to_input([0.0, 0.0]), [0.0, 0.0], atol=1e-12)
    # working pixel (0, 0) covers input pixels 80..81 x 40..41: its centre is (80.5, 40.5)
    corner = pixel_to_image(0.0, 0.0, 240, 200)
    np.testing.assert_allclose(view.point_to_input(corner), pixel_to_image(80.5, 40.5, 640, 480))
    assert view.area_to_input(10) == 40.0
    mask = np.zeros((200, 240), bool)
    mask[10:20, 30:40] = True
    full = view.mask_to_input(mask)
    assert full.shape == (480, 640) and full.sum() == 400
    rows, cols = np.nonzero(full)
    assert (rows.min(), rows.max(), cols.min(), cols.max()) == (60, 79, 140, 159)


def test_theta_maps_to_the_same_motion_in_the_input_frame():
    view = WorkingView((640, 480), (0, 480, 80, 560), (192, 150))  # sx = 0.4, sy = 0.3125: anisotropic
    theta_w = np.array([0.7, 0.02, -0.03, -1.1, 0.05, 0.01])
    theta = view.theta_to_input(theta_w)
    # a point moving with the working flow moves, in input px, by the working displacement / scale
    rng = np.random.default_rng(3)
    points_w = rng.uniform(-60, 60, (20, 2))
    u_w = theta_w[3] + theta_w[4] * points_w[:, 0] + theta_w[5] * points_w[:, 1]
    v_w = theta_w[0] + theta_w[1] * points_w[:, 0] + theta_w[2] * points_w[:, 1]
    start = view.point_to_input(points_w)
    end = view.point_to_input(points_w + np.column_stack([u_w, v_w]))
    u = theta[3] + theta[4] * start[:, 0] + theta[5] * start[:, 1]
    v = theta[0] + theta[1] * start[:, 0] + theta[2] * start[:, 1]
    np.testing.assert_allclose(np.column_stack([u, v]), end - start, atol=1e-9)
    assert np.array_equal(WorkingView.of_input(160, 120).theta_to_input(theta_w), theta_w)


@pytest.mark.parametrize("view", [WorkingView((640, 480), (0, 480, 0, 640), (247, 185)),
                                  WorkingView((320, 180), (0, 180, 40, 280), (240, 180)),
                                  WorkingView((1280, 720), (0, 720, 160, 1120), (247, 185)),
                                  WorkingView.of_input(160, 120)])
def test_the_scalar_maps_give_the_array_maps_numbers_bit_for_bit(view):
    # the segmenter maps its centroid and face centre with the scalar forms: the perception outputs must not
    # move by a bit (the tracker-real and Table 1 figures were measured with the array forms)
    rng = np.random.default_rng(11)
    for x, y in rng.uniform(-300, 300, (500, 2)):
        expected = view.point_to_input(np.array([x, y]))
        assert view.point_xy_to_input(np.float64(x), np.float64(y)) == (expected[0], expected[1])
    for column, row in rng.uniform(-5, 300, (500, 2)):
        expected = view.point_to_input(pixel_to_image(column, row, *view.size))
        assert view.pixel_xy_to_input(column, row) == (expected[0], expected[1])
    # theta_to_input with its constants cached: the formula of its docstring with the array maps, to the bit
    for theta_w in rng.normal(0, 1, (50, 6)):
        v0, vx, vy, u0, ux, uy = theta_w
        sx, sy = view.scale
        ox, oy = view.point_to_input(np.zeros(2))
        expected = np.array([(v0 - vx * sx * ox - vy * sy * oy) / sy, vx * sx / sy, vy,
                             (u0 - ux * sx * ox - uy * sy * oy) / sx, ux, uy * sy / sx])
        assert np.array_equal(view.theta_to_input(theta_w), theta_w if view.identity else expected)


def upscaled(frames, factor, bars=0):
    height, width = frames.shape[1:3]
    out = np.zeros((len(frames), height * factor + 2 * bars, width * factor, 3), np.uint8)
    for k, frame in enumerate(frames):
        out[k, bars:bars + height * factor] = cv2.resize(frame, (width * factor, height * factor),
                                                         interpolation=cv2.INTER_NEAREST)
    return out


def test_a_letterboxed_upscaled_take_gives_the_same_hand_in_input_pixels():
    # The take at 160 x 120, and the same frames upscaled 3x (pixel replication) inside letterbox bars at
    # 480 x 420: with the working height capped at 120 rows, the chain sees the original frames again, so
    # every output is the original's mapped to the big frame: centroid x 3, area x 9, translation x 3.
    take = render_take(sample_take("v", 2, "validation", take_seed(0, 2, 21)))
    frames = take.frames[:40]
    small = run_perception(build_perception_diagram(FrameArray(frames, take.spec.fps)))
    config = PerceptionConfig(view=ViewConfig(max_height=120, use_face=False))
    big_frames = upscaled(frames, 3, bars=30)
    source = FrameArray(big_frames, take.spec.fps)
    view = working_view(source, config)
    assert view.box == (30, 390, 0, 480) and view.size == (160, 120)
    big = run_perception(build_perception_diagram(source, config))
    assert small["found"].mean() > 0.8
    np.testing.assert_array_equal(big["found"], small["found"])
    found = small["found"]
    np.testing.assert_allclose(big["centroid"][found], 3 * small["centroid"][found], atol=1e-6)
    np.testing.assert_allclose(big["area"][found], 9 * small["area"][found], atol=1e-6)
    np.testing.assert_allclose(big["theta"][:, [0, 3]], 3 * small["theta"][:, [0, 3]], atol=1e-6)
    np.testing.assert_allclose(big["theta"][:, [1, 2, 4, 5]], small["theta"][:, [1, 2, 4, 5]], atol=1e-9)
    np.testing.assert_array_equal(big["histogram"], small["histogram"])
    # the hand mask is input-sized and where the centroid says
    built = build_perception_diagram(source, config)
    from gest_drake.diagrams import observe_frame

    frame = int(np.flatnonzero(found)[10])
    seen = observe_frame(built, frame)
    assert seen["hand_mask"].shape == (420, 480)
    rows, cols = np.nonzero(seen["hand_mask"])
    np.testing.assert_allclose(pixel_to_image(cols.mean(), rows.mean(), 480, 420), big["centroid"][frame], atol=1.0)


def test_video_body_is_the_median_of_the_found_frames():
    body = np.array([[0, 0, 0, 0, 0], [1, 10, 20, 30, 30], [1, 12, 22, 32, 34], [1, 11, 60, 31, 32.0]])
    np.testing.assert_allclose(video_body(body), [1, 11, 22, 31, 32])
    np.testing.assert_array_equal(video_body(np.zeros((4, 5))), np.zeros(5))


REAL = real_data_dir() / "dynamic-gestures"


@pytest.mark.skipif(not REAL.is_dir(), reason="the shared real clips are not here (GEST_DRAKE_REAL_DATA)")
def test_real_clip_pillarbox_and_body_in_the_input_frame():
    from gest_drake.realclips import load_face_boxes
    from gest_drake.sources import VideoFile

    clip = "2m_Clear/clip_3.avi"
    source = VideoFile(REAL / clip)
    view = working_view(source)
    assert view.box == (0, 180, 40, 280)  # the shared clips: a 4:3 picture pillarboxed in 320 x 180
    # its face (23 px) is looked at as 20 px (ViewConfig.face_target): 240 x 180 scaled by 20 / 23.3
    assert view.size == (206, 154) and 20 <= view.face_height <= 26
    result = run_perception(build_perception_diagram(source))
    body = result["body"]
    assert body[:, 0].mean() > 0.9
    x_min, x_max, y_min, y_max = load_face_boxes()[clip]  # the annotated face, input image frame
    found, x, y, width, height = video_body(body)
    assert found == 1 and x_min <= x <= x_max and y_min <= y <= y_max
    assert 0.6 * (x_max - x_min) <= width <= 1.5 * (x_max - x_min)


@pytest.mark.skipif(not REAL.is_dir(), reason="the shared real clips are not here (GEST_DRAKE_REAL_DATA)")
def test_real_clip_upscaled_is_tracked_like_the_original_in_input_pixels():
    # 2m_Clear/clip_3 (a counterclockwise circle) at its own 320x180 and upscaled 2.5x to 800x450: the working
    # views (206x154 and about that: the face is scaled to 20 px in both) look at the same person at about
    # the same size, so the hand is found on the same frames, within half a hand width (12 px at 320x180) of
    # the original's track scaled 2.5x (a quarter at the median), and the face's centre 2.5x the original's
    from gest_drake.video import read_video

    frames = read_video(REAL / "2m_Clear" / "clip_3.avi")[:60]
    big = np.stack([cv2.resize(frame, (800, 450), interpolation=cv2.INTER_LINEAR) for frame in frames])
    small_view = working_view(FrameArray(frames, 20.0))
    big_view = working_view(FrameArray(big, 20.0))
    assert small_view.size == (206, 154) and big_view.box[:2] == (0, 450)
    assert abs(big_view.box[2] - 100) <= 2 and abs(big_view.box[3] - 700) <= 2  # bilinear blurs the bar's edge
    assert abs(big_view.size[1] - small_view.size[1]) <= 12
    small = run_perception(build_perception_diagram(FrameArray(frames, 20.0)))
    large = run_perception(build_perception_diagram(FrameArray(big, 20.0)))
    both = small["found"] & large["found"]
    # measured: found on 48 and 51 frames, 48 in common; median 0.6 px, 90th percentile 1.1 px (face_target 24:
    # 57 and 52, 52; 0.6 and 4.2 px)
    assert both.sum() >= 0.85 * max(small["found"].sum(), large["found"].sum()) and both.sum() >= 40
    error = np.linalg.norm(large["centroid"][both] / 2.5 - small["centroid"][both], axis=1)
    assert np.median(error) <= 3.0, np.median(error)
    assert np.percentile(error, 90) <= 8.0, np.percentile(error, 90)
    np.testing.assert_allclose(video_body(large["body"])[1:3] / 2.5, video_body(small["body"])[1:3], atol=2.0)


def test_working_frames_of_rgba_and_rgb_inputs_are_the_same_area_halvings_then_bilinear():
    # the downscale: halvings by area averaging while the factor left is at most 1/2, then bilinear on the
    # colour channels (an RGBA frame gives the same working frame: each channel is resized alone)
    rng = np.random.default_rng(5)
    for (width, height), box, size in [((640, 480), (0, 480, 0, 640), (247, 185)),
                                        ((1280, 720), (0, 720, 160, 1120), (250, 188)),
                                        ((641, 479), (3, 470, 10, 630), (247, 185))]:
        rgb = cv2.GaussianBlur(rng.integers(0, 256, (height, width, 3), np.uint8), (0, 0), 1.5)
        rgba = np.concatenate([rgb, rng.integers(0, 256, (height, width, 1), np.uint8)], axis=2)
        top, bottom, left, right = box
        expected = rgb[top:bottom, left:right]
        while expected.shape[1] >= 2 * size[0] and expected.shape[0] >= 2 * size[1]:
            h, w = expected.shape[0] // 2, expected.shape[1] // 2
            expected = cv2.resize(expected[:2 * h, :2 * w], (w, h), interpolation=cv2.INTER_AREA)
        expected = cv2.resize(expected, size, interpolation=cv2.INTER_LINEAR)
        view = WorkingView((width, height), box, size)
        for frame in (rgb, rgba):
            working = view.working_rgb(frame)
            assert working.flags.c_contiguous and working.shape == (size[1], size[0], 3)
            np.testing.assert_array_equal(working, expected)
