"""The simulated demonstrator: gestures, rendering and ground truth."""

import dataclasses
import functools

import cv2
import numpy as np
import pytest
from pydrake.common.value import AbstractValue
from pydrake.systems.sensors import ImageRgba8U

from gest_drake.core.camera import mask_centroid, project, signed_area
from gest_drake.demonstrator.gestures import LOWER, UPPER, RANDOM, joint_trajectory
from gest_drake.demonstrator.scene import build_demonstrator_diagram, kinematic_truth, render_take
from gest_drake.demonstrator.take import Clutter, TakeSpec, sample_take, take_seed
from gest_drake.systems.gesture_source import GestureJointSource
from gest_drake.systems.image_noise import ImageNoise

GESTURES = (1, 2, 3, 4)


def spec_of(gesture, index=0, seed=0, **changes):
    spec = sample_take(f"t{gesture}_{index}", gesture, "train", take_seed(seed, gesture, index))
    return dataclasses.replace(spec, **changes) if changes else spec


@pytest.fixture(scope="module")
def rendered():
    return {g: render_take(spec_of(g)) for g in GESTURES}


@pytest.mark.parametrize("size", [(160, 120), (161, 121)])
def test_projection_lands_where_the_renderer_draws(size):
    """A sphere on the optical axis: its pixel centroid is the projection of its centre."""
    width, height = size
    spec = TakeSpec("axis", 1, "train", 0, width=width, height=height, noise_sigma=0.0, gain_jitter=0.0,
                    clutter=(Clutter("sphere", (0.1, 0.1, 0.1), (0.0, -0.5, 1.3), 0.0, (0.0, 1.0, 0.0)),),
                    look_at=(0.0, -0.5, 1.3), camera_distance=1.5)
    built = build_demonstrator_diagram(spec)
    context = built.diagram.CreateDefaultContext()
    labels = built.diagram.GetOutputPort("label_image").Eval(context).data[:, :, 0]
    # The sphere hides the person's chest: its pixels are the room-labelled pixels at the centre.
    _, components = cv2.connectedComponents((labels == 5).astype(np.uint8))
    centre_label = components[height // 2, width // 2]
    mask = components == centre_label
    X_CW = np.linalg.inv(built.X_WC.GetAsMatrix4())
    centre_cam = X_CW[:3, :3] @ np.array([0.0, -0.5, 1.3]) + X_CW[:3, 3]
    np.testing.assert_allclose(mask_centroid(mask), project(centre_cam, built.K, width, height), atol=0.05)


@pytest.mark.parametrize("index", range(6))
def test_gesture_paths_have_their_shapes(index):
    """Seed 000, section 2.3.2: greeting wider than tall, fanning taller than wide, rotating a closed
    counterclockwise loop on screen, closer/away nearly still on screen."""
    paths = {g: kinematic_truth(spec_of(g, index))["hand_px"] for g in GESTURES}
    width = {g: np.ptp(p[:, 0]) for g, p in paths.items()}
    height = {g: np.ptp(p[:, 1]) for g, p in paths.items()}
    assert width[1] > 1.3 * height[1]
    assert height[2] > 1.3 * width[2]
    rotating = paths[3]
    step = np.median(np.linalg.norm(np.diff(rotating, axis=0), axis=1))
    assert np.linalg.norm(rotating[0] - rotating[-1]) < 2.5 * step  # whole cycles: the loop closes
    assert signed_area(rotating) > 0.3 * width[3] * height[3]  # counterclockwise, and round
    assert max(width[4], height[4]) < 0.3 * np.mean([max(width[g], height[g]) for g in (1, 2, 3)])


@pytest.mark.parametrize("gesture", list(GESTURES) + [RANDOM])
def test_joint_angles_stay_within_the_limits(gesture):
    spec = spec_of(gesture, 3)
    q = joint_trajectory(gesture, spec.motion, spec.times)
    assert q.shape == (spec.num_frames, 6)
    assert np.all(q >= LOWER) and np.all(q <= UPPER)
    assert np.all(np.isfinite(q))


def test_closer_away_moves_every_joint():
    spec = spec_of(4)
    q = joint_trajectory(4, spec.motion, spec.times)
    assert np.all(np.ptp(q, axis=0) > 0.05)  # seed 000, section 2: gesture 4 involves all the DOFs


@pytest.mark.parametrize("gesture", GESTURES)
def test_hand_truth_matches_the_rendered_pixels(rendered, gesture):
    take = rendered[gesture]
    truth, spec = take.truth, take.spec
    T, H, W = spec.num_frames, spec.height, spec.width
    assert take.frames.shape == (T, H, W, 3) and take.frames.dtype == np.uint8
    assert truth["hand_mask"].shape == (T, H, W) and truth["hand_mask"].dtype == bool
    np.testing.assert_allclose(truth["hand_px"], project(truth["hand_cam"], truth["camera_K"], W, H), atol=1e-9)
    np.testing.assert_array_equal(truth["hand_area_px"], truth["hand_mask"].sum(axis=(1, 2)))
    visible = truth["hand_fully_visible"]
    assert visible.mean() > 0.5
    centroids = np.array([mask_centroid(mask) for mask in truth["hand_mask"][visible]])
    errors = np.linalg.norm(centroids - truth["hand_px"][visible], axis=1)
    assert errors.max() <= 1.0


@pytest.mark.parametrize("gesture", GESTURES)
def test_hand_mask_is_the_hand_coloured_pixels(gesture):
    """Rendered with a flat green hand and a scene without green: the green pixels are the mask."""
    spec = spec_of(gesture, hand_color=(0.0, 1.0, 0.0), clutter=(), shirt_rgb=(0.5, 0.2, 0.6),
                   background_rgb=(0.6, 0.6, 0.6), noise_sigma=0.0, gain_jitter=0.0)
    take = render_take(spec)
    mask = take.truth["hand_mask"]
    red, green, blue = np.moveaxis(take.frames.astype(int), -1, 0)
    # Shading darkens the hand's far side but keeps it pure green; the colour image's anti-aliased
    # silhouette blends green with what lies behind, while the label image is not anti-aliased.
    pure_green = (green > 0) & (red == 0) & (blue == 0)
    greenish = green > np.maximum(red, blue)
    assert np.all(mask[pure_green]), "a pure hand-coloured pixel is missing from the mask"
    kernel = np.ones((3, 3), np.uint8)
    for frame_mask, frame_pure, frame_greenish in zip(mask, pure_green, greenish):
        edge = cv2.dilate(frame_mask.astype(np.uint8), kernel) != cv2.erode(frame_mask.astype(np.uint8), kernel)
        assert not np.any(frame_mask & ~frame_pure & ~edge), "a mask pixel off the silhouette is not pure hand colour"
        # On the silhouette the two images may disagree by a pixel; rarely, and only there.
        assert np.sum(frame_mask & ~frame_greenish) <= 0.1 * frame_mask.sum() + 1


def test_closer_away_swings_the_hand_size(rendered):
    truth = rendered[4].truth
    area = truth["hand_area_px"][truth["hand_fully_visible"]]
    assert area.max() > 1.8 * area.min()
    path = truth["hand_px"]
    assert max(np.ptp(path[:, 0]), np.ptp(path[:, 1])) < 0.5 * np.sqrt(area.max())


def test_same_seed_same_take_other_seed_other_take():
    first, again = render_take(spec_of(3, seed=7)), render_take(spec_of(3, seed=7))
    np.testing.assert_array_equal(first.frames, again.frames)
    for key in first.truth:
        np.testing.assert_array_equal(first.truth[key], again.truth[key])
    other = render_take(spec_of(3, seed=8))
    assert first.spec != other.spec
    assert first.frames.shape != other.frames.shape or np.any(first.frames != other.frames)


def test_takes_vary_in_body_camera_and_scene():
    specs = [spec_of(1, i) for i in range(8)]
    for field in ("arm_scale", "body_scale", "camera_distance", "camera_yaw", "key_light_intensity", "noise_sigma"):
        assert len({getattr(s, field) for s in specs}) == len(specs), field
    assert len({s.skin_rgb for s in specs}) == len(specs)
    assert len({len(s.clutter) for s in specs}) > 1
    assert len({s.motion.frequency_hz for s in specs}) == len(specs)


def test_take_spec_round_trips_through_json():
    spec = spec_of(RANDOM, 2)
    assert TakeSpec.from_json(spec.to_json()) == spec


def test_gesture_source_outputs_the_trajectory_at_the_context_time():
    spec = spec_of(2)
    source = GestureJointSource(functools.partial(joint_trajectory, spec.gesture, spec.motion))
    context = source.CreateDefaultContext()
    assert source.num_input_ports() == 0 and source.get_output_port().size() == 6
    context.SetTime(0.4)
    expected = joint_trajectory(2, spec.motion, np.array([0.4]))[0]
    np.testing.assert_array_equal(source.get_output_port().Eval(context), expected)


def test_image_noise_has_the_requested_statistics_and_repeats_per_frame():
    noise = ImageNoise(seed=3, fps=30.0, sigma=4.0, gain_jitter=0.0)
    context = noise.CreateDefaultContext()
    grey = ImageRgba8U(200, 150)
    grey.mutable_data[:] = 128
    noise.get_input_port().FixValue(context, AbstractValue.Make(grey))
    assert noise.HasDirectFeedthrough(0, 0)
    context.SetTime(1.0)
    first = noise.get_output_port().Eval(context).data.copy()
    assert abs(first[..., :3].astype(float).std() - 4.0) < 0.1
    assert abs(first[..., :3].astype(float).mean() - 128.0) < 0.1
    np.testing.assert_array_equal(first[..., 3], 128)  # alpha passes through
    context.SetTime(1.0 + 1 / 30)
    second = noise.get_output_port().Eval(context).data.copy()
    assert np.any(first != second)
    context.SetTime(1.0)
    np.testing.assert_array_equal(noise.get_output_port().Eval(context).data, first)


def test_demonstrator_diagram_ports():
    spec = spec_of(1)
    built = build_demonstrator_diagram(spec)
    diagram = built.diagram
    context = diagram.CreateDefaultContext()
    image = diagram.GetOutputPort("color_image").Eval(context)
    assert (image.width(), image.height()) == (spec.width, spec.height)
    assert diagram.GetOutputPort("joint_angles").size() == 6
    assert diagram.num_input_ports() == 0
