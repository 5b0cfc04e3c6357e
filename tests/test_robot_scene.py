"""The robot's imitation filmed by the demonstrator's camera (the automated observer's input)."""

import dataclasses

import numpy as np
import pytest

from gest_drake.core.camera import mask_centroid, project
from gest_drake.core.hand import ColourModel
from gest_drake.core.kinematics import forward_kinematics
from gest_drake.demonstrator.gestures import joint_trajectory
from gest_drake.demonstrator.robot_scene import build_robot_camera_diagram, render_imitation
from gest_drake.demonstrator.scene import BODY_LABEL, HAND_LABEL, camera_pose
from gest_drake.demonstrator.take import sample_take, take_seed
from gest_drake.errors import InvalidArgument
from gest_drake.observe import observe_frames
from gest_drake.robot.kinematics import load_arm_chain

# A pose with the forearm raised beside the head: the mitt is in the open, clear of the arm.
RAISED = np.array([0.3, 1.2, 0.0, 1.0, 0.0, 0.0])


def spec_of(gesture, index=0, seed=0, **changes):
    spec = sample_take(f"t{gesture}_{index}", gesture, "train", take_seed(seed, gesture, index))
    return dataclasses.replace(spec, **changes) if changes else spec


def gesture_trajectory(spec, frames=None):
    """The take's own gesture as the robot's trajectory (the robot's joints mirror the person's)."""
    times = spec.times if frames is None else spec.times[:frames]
    return joint_trajectory(spec.gesture, spec.motion, times)


@pytest.fixture(scope="module")
def rotating():
    """Gesture 3 (the hand circles) played by the robot in a cluttered take."""
    spec = spec_of(3)
    assert spec.clutter, "the test take should have clutter"
    return render_imitation(spec, gesture_trajectory(spec, 45))


def _errors_on_fully_visible(take):
    truth = take.truth
    visible = truth["hand_fully_visible"]
    centroids = np.array([mask_centroid(mask) for mask in truth["hand_mask"][visible]])
    return visible, np.linalg.norm(centroids - truth["hand_px"][visible], axis=1)


def test_mitt_mask_centroid_is_its_projected_centre_on_a_still_pose():
    spec = spec_of(1)
    take = render_imitation(spec, np.repeat(RAISED[None], 3, axis=0))
    T, H, W = 3, spec.height, spec.width
    assert take.frames.shape == (T, H, W, 3) and take.frames.dtype == np.uint8
    assert take.truth["hand_mask"].shape == (T, H, W) and take.truth["hand_mask"].dtype == bool
    visible, errors = _errors_on_fully_visible(take)
    assert visible.all()
    # About the demonstrator's hand: an ellipsoid 0.04 x 0.09 x 0.17 m at ~1.6 m covers ~10^2 pixels.
    assert 40 < take.truth["hand_area_px"][0] < 300
    assert errors.max() <= 1.0
    np.testing.assert_array_equal(take.truth["hand_px"], np.repeat(take.truth["hand_px"][:1], 3, axis=0))


def test_mitt_mask_centroid_is_its_projected_centre_on_a_moving_trajectory(rotating):
    visible, errors = _errors_on_fully_visible(rotating)
    assert visible.mean() > 0.5
    assert errors.max() <= 1.0
    path = rotating.truth["hand_px"]
    assert min(np.ptp(path[:, 0]), np.ptp(path[:, 1])) > 5.0  # it does move: a loop of several pixels


SHIFTED_BASE = np.eye(4)
SHIFTED_BASE[:3, 3] = (-0.05, -0.1, 1.35)  # a little nearer the camera and to its left


@pytest.mark.parametrize("X_WB", [None, SHIFTED_BASE], ids=["default_base", "shifted_base"])
def test_end_effector_image_path_follows_the_numpy_forward_kinematics(X_WB):
    """Sweeping shoulder abduction with the arm raised forward swings the mitt sideways: to the left on
    screen (away from the body: the robot's right is the camera's left), level within a few pixels."""
    spec = spec_of(2)
    q = np.zeros((12, 6))
    q[:, 0] = 1.3  # shoulder flexion: the arm forward, towards the camera
    q[:, 1] = np.linspace(0.0, 0.9, len(q))  # abduction about the (now vertical) axis
    q[:, 3] = 0.3
    take = render_imitation(spec, q, X_WB)
    truth = take.truth
    end_effector_w = forward_kinematics(load_arm_chain(X_WB), q)
    X_CW = np.linalg.inv(camera_pose(spec).GetAsMatrix4())
    expected = project(end_effector_w @ X_CW[:3, :3].T + X_CW[:3, 3], truth["camera_K"], spec.width, spec.height)
    np.testing.assert_allclose(truth["end_effector_px"], expected, atol=1e-6)
    # The mitt is centred on the end effector; its rendered pixels follow the FK path.
    np.testing.assert_allclose(truth["hand_px"], truth["end_effector_px"], atol=1e-9)
    visible = truth["hand_fully_visible"]
    assert visible.mean() > 0.5
    rendered = np.array([mask_centroid(mask) for mask in truth["hand_mask"][visible]])
    assert np.linalg.norm(rendered - expected[visible], axis=1).max() <= 1.0
    x, y = expected[:, 0], expected[:, 1]
    assert np.all(np.diff(x) < 0)
    assert np.ptp(x) > 10.0 and np.ptp(x) > 4.0 * np.ptp(y)


def test_perception_finds_the_mitt_as_the_hand(rotating):
    spec, truth = rotating.spec, rotating.truth
    observation = observe_frames(rotating.frames, spec.fps)
    found = np.asarray(observation["found"], bool)
    assert found.mean() > 0.8
    truth_centroids = np.array([mask_centroid(mask) for mask in truth["hand_mask"]])
    errors = np.linalg.norm(observation["centroid"][found] - truth_centroids[found], axis=1)
    assert np.median(errors) <= 2.0
    # The mask is the mitt, not the mitt plus parts of the arm: the grey/orange/dark links are not skin.
    area_ratio = np.asarray(observation["area"])[found] / truth["hand_area_px"][found]
    assert 0.7 < np.median(area_ratio) < 1.4


def test_the_mitt_has_the_hand_colour_and_the_arm_does_not():
    """A flat green hand colour, no noise: the pure green pixels are mitt pixels; the arm's pixels are
    not skin for the default skin model, while a skin-coloured mitt is."""
    q = np.repeat(RAISED[None], 2, axis=0)
    green = render_imitation(spec_of(1, hand_color=(0.0, 1.0, 0.0), clutter=(), background_rgb=(0.6, 0.6, 0.6),
                                     noise_sigma=0.0, gain_jitter=0.0), q)
    red, grn, blue = np.moveaxis(green.frames.astype(int), -1, 0)
    pure_green = (grn > 0) & (red == 0) & (blue == 0)
    assert pure_green.sum() > 0.5 * green.truth["hand_mask"].sum()
    assert np.all(green.truth["hand_mask"][pure_green])

    spec = spec_of(1)
    built = build_robot_camera_diagram(spec, q)
    context = built.diagram.CreateDefaultContext()
    rgb = built.diagram.GetOutputPort("color_image").Eval(context).data[:, :, :3].copy()
    labels = built.diagram.GetOutputPort("label_image").Eval(context).data[:, :, 0]
    skin = ColourModel.skin().probability(rgb)
    assert (labels == BODY_LABEL).sum() > 200  # the arm and its column are in view
    assert skin[labels == BODY_LABEL].mean() < 0.15
    assert skin[labels == HAND_LABEL].mean() > 0.7


def test_diagram_ports_and_zero_order_hold():
    spec = spec_of(4)
    q = np.array([RAISED, RAISED + 0.1, RAISED + 0.2])
    built = build_robot_camera_diagram(spec, q)
    diagram = built.diagram
    assert diagram.num_input_ports() == 0
    context = diagram.CreateDefaultContext()
    image = diagram.GetOutputPort("color_image").Eval(context)
    assert (image.width(), image.height()) == (spec.width, spec.height)
    joints = diagram.GetOutputPort("joint_angles")
    assert joints.size() == 6
    for k, t in enumerate(built.times):
        for offset in (0.0, 0.5 / spec.fps):  # configuration k from t_k until t_{k+1}
            context.SetTime(float(t + offset))
            np.testing.assert_array_equal(joints.Eval(context), q[k])
    context.SetTime(10.0)  # after the end: the last configuration holds
    np.testing.assert_array_equal(joints.Eval(context), q[-1])


def test_same_spec_and_trajectory_same_frames():
    spec = spec_of(2, 1)
    q = gesture_trajectory(spec, 4)
    first, again = render_imitation(spec, q), render_imitation(spec, q)
    np.testing.assert_array_equal(first.frames, again.frames)
    assert first.truth.keys() == again.truth.keys()
    for key in first.truth:
        np.testing.assert_array_equal(first.truth[key], again.truth[key])
    other_noise = render_imitation(dataclasses.replace(spec, seed=spec.seed + 1), q)
    assert np.any(other_noise.frames != first.frames)
    np.testing.assert_array_equal(other_noise.truth["hand_mask"], first.truth["hand_mask"])


@pytest.mark.parametrize("trajectory", [
    np.zeros((5, 5)), np.zeros((0, 6)), np.zeros(6), np.zeros((2, 6, 1)), [[0.0] * 6, [np.nan] * 6], "abc",
])
def test_bad_trajectory_raises_invalid_argument(trajectory):
    spec = spec_of(1)
    with pytest.raises(InvalidArgument, match="trajectory"):
        build_robot_camera_diagram(spec, trajectory)
    with pytest.raises(InvalidArgument, match="trajectory"):
        render_imitation(spec, trajectory)


def test_bad_spec_and_base_pose_raise_invalid_argument():
    with pytest.raises(InvalidArgument, match="spec"):
        render_imitation({"take_id": "x"}, np.zeros((2, 6)))
    with pytest.raises(InvalidArgument, match="X_WB"):
        render_imitation(spec_of(1), np.zeros((2, 6)), X_WB=np.ones((4, 4)))


def test_colour_only_rendering_gives_the_same_frames(rotating):
    """The automated observer renders the colour frames alone (truth=False): bit for bit the frames of
    the full rendering, sensor noise included."""
    alone = render_imitation(rotating.spec, gesture_trajectory(rotating.spec, 45), truth=False)
    np.testing.assert_array_equal(alone.frames, rotating.frames)
    assert alone.truth == {}
