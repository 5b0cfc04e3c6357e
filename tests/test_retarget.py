"""Retargeting of the observed hand path onto the robot's workspace (gest_drake.core.retarget)."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from gest_drake.core.retarget import RetargetConfig, retarget_hand_path
from gest_drake.demonstrator.take import FOV_Y_DEG
from gest_drake.errors import InvalidArgument

SIZE = (160, 120)
# Derived by hand for the defaults: focal = 60 / tan(22.5 deg) px; a pixel is 1.6 / focal m at 1.6 m;
# robot metres per human metre = (0.27 + 0.25 + 0.12) / 0.73.
FOCAL_PX = 60.0 / np.tan(np.deg2rad(22.5))
SCALE = 0.64 / 0.73
ROBOT_M_PER_PX = 1.6 / FOCAL_PX * SCALE
CENTRE = np.array([0.0, -0.25, -0.2])


def test_the_config_uses_the_simulated_cameras_field_of_view():
    assert RetargetConfig().fov_y_deg == FOV_Y_DEG


def test_pure_image_translation_is_a_pure_x_z_translation_at_the_derived_scale():
    # Hand at (-10, 5) px for 6 frames, then at (+10, -5) px for 5: median (-10, 5).
    centroid = np.array([[-10.0, 5.0]] * 6 + [[10.0, -5.0]] * 5)
    area = np.full(11, 300.0)
    path = retarget_hand_path(centroid, area, np.ones(11, bool), SIZE)
    np.testing.assert_allclose(path.targets_base[:6], np.tile(CENTRE, (6, 1)), atol=1e-12)
    shifted = CENTRE + np.array([20.0, 0.0, -10.0]) * ROBOT_M_PER_PX
    np.testing.assert_allclose(path.targets_base[6:], np.tile(shifted, (5, 1)), atol=1e-12)
    assert path.valid.all()


def test_four_times_the_area_halves_the_distance_and_moves_the_target_towards_the_camera():
    area = np.array([400.0] * 5 + [1600.0] * 2)
    # The same scale with three times the reach, so that the 0.7 m step is not pulled inside the reach;
    # depth_gain 1: every change of size read as distance.
    roomy = RetargetConfig(robot_reach_m=3 * 0.64, human_reach_m=3 * 0.73, depth_gain=1.0)
    path = retarget_hand_path(np.zeros((7, 2)), area, np.ones(7, bool), SIZE, config=roomy)
    # Median area 400 is the nominal 1.6 m; 4x the area is 1.6 * sqrt(1/4) = 0.8 m: 0.8 m closer (-y).
    np.testing.assert_allclose(path.targets_base[5:] - CENTRE, [[0.0, -0.8 * SCALE, 0.0]] * 2, atol=1e-12)
    np.testing.assert_allclose(path.targets_base[:5], np.tile(CENTRE, (5, 1)), atol=1e-12)


def test_the_depth_gain_reads_part_of_the_size_change_as_distance():
    area = np.array([400.0] * 5 + [1600.0] * 2)
    # Default gain 0.25: 4x the area is 1.6 * 4^(-0.125) = 1.3454 m, 0.2546 m closer (by hand).
    path = retarget_hand_path(np.zeros((7, 2)), area, np.ones(7, bool), SIZE)
    assert RetargetConfig().depth_gain == 0.25
    np.testing.assert_allclose(path.targets_base[5:] - CENTRE, [[0.0, (1.6 * 4 ** -0.125 - 1.6) * SCALE, 0.0]] * 2,
                               atol=1e-12)
    assert (1.6 * 4 ** -0.125 - 1.6) == pytest.approx(-0.2546, abs=1e-4)
    # Gain 0: the size does not move the hand at all.
    still = retarget_hand_path(np.zeros((7, 2)), area, np.ones(7, bool), SIZE, config=RetargetConfig(depth_gain=0.0))
    np.testing.assert_allclose(still.targets_base, np.tile(CENTRE, (7, 1)), atol=1e-12)


def test_the_whole_size_change_is_kept_as_log_size_and_interpolated():
    area = np.array([np.nan, 100.0, 400.0, np.nan, 1600.0, 400.0, np.nan])
    found = np.isfinite(area)
    path = retarget_hand_path(np.zeros((7, 2)), np.where(found, area, 1.0), found, SIZE)
    # Median of the found areas 400: log sqrt(A / 400) = -log 2, 0, (gap), log 2, 0, held at the ends.
    half = np.log(2.0)
    np.testing.assert_allclose(path.log_size, [-half, -half, 0.0, half / 2, half, 0.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(path.targets_with_size, np.column_stack([path.targets_world, path.log_size]))
    never = retarget_hand_path(np.zeros((3, 2)), np.ones(3), np.zeros(3, bool), SIZE)
    np.testing.assert_array_equal(never.log_size, np.zeros(3))


def test_missing_frames_are_interpolated_and_the_edges_held():
    x = np.array([np.nan, 0.0, 2.0, np.nan, np.nan, 8.0, 4.0, np.nan])
    found = np.isfinite(x)
    centroid = np.column_stack([x, np.zeros_like(x)])
    path = retarget_hand_path(centroid, np.full(8, 200.0), found, SIZE)
    median = np.median(x[found])  # 3.0
    expected_x = np.array([0.0, 0.0, 2.0, 4.0, 6.0, 8.0, 4.0, 4.0]) - median
    np.testing.assert_allclose(path.targets_base[:, 0], CENTRE[0] + expected_x * ROBOT_M_PER_PX, atol=1e-12)
    np.testing.assert_array_equal(path.valid, found)


def test_a_hand_never_found_stays_at_the_centre_without_nan():
    path = retarget_hand_path(np.full((5, 2), np.nan), np.full(5, np.nan), np.zeros(5, bool), SIZE)
    np.testing.assert_array_equal(path.targets_base, np.tile(CENTRE, (5, 1)))
    assert not path.valid.any()
    assert np.all(np.isfinite(path.targets_world))


def test_far_targets_are_pulled_radially_inside_the_reach():
    rng = np.random.default_rng(4)
    centroid = rng.uniform(-400, 400, size=(50, 2))  # far beyond the image: metres away once scaled
    area = rng.uniform(20, 3000, size=50)
    path = retarget_hand_path(centroid, area, np.ones(50, bool), SIZE, config=RetargetConfig(depth_gain=1.0))
    radius = np.linalg.norm(path.targets_base, axis=1)
    assert np.all(radius <= 0.95 * 0.64 + 1e-12)
    assert np.sum(np.isclose(radius, 0.95 * 0.64)) > 10  # most were out of reach and now sit on the limit
    # Radially: the direction from the shoulder is that of the unclipped target, derived here by hand.
    raw = CENTRE + np.column_stack([(centroid[:, 0] - np.median(centroid[:, 0])) * ROBOT_M_PER_PX,
                                    1.6 * (np.sqrt(np.median(area) / area) - 1.0) * SCALE,
                                    (centroid[:, 1] - np.median(centroid[:, 1])) * ROBOT_M_PER_PX])
    directions = raw / np.linalg.norm(raw, axis=1, keepdims=True)
    np.testing.assert_allclose(path.targets_base / radius[:, None], directions, atol=1e-12)


def test_world_targets_apply_the_base_pose():
    X = np.eye(4)
    X[:3, :3] = Rotation.from_euler("z", 0.7).as_matrix()
    X[:3, 3] = [-0.19, 0.0, 1.4]
    centroid = np.array([[0.0, 0.0], [12.0, 3.0], [-4.0, 9.0]])
    path = retarget_hand_path(centroid, np.array([100.0, 150.0, 90.0]), np.ones(3, bool), SIZE, X_WB=X)
    np.testing.assert_allclose(path.targets_world, path.targets_base @ X[:3, :3].T + X[:3, 3], atol=1e-12)


def test_bad_input_is_refused():
    ok = dict(centroid_px=np.zeros((3, 2)), area_px=np.ones(3), found=np.ones(3, bool), image_size=SIZE)
    bad_centroid = np.zeros((3, 2))
    bad_centroid[1, 0] = np.nan
    cases = [("centroid_px", dict(centroid_px=bad_centroid)), ("area_px", dict(area_px=np.array([1.0, 0.0, 1.0]))),
             ("found", dict(found=np.ones(3))), ("centroid_px", dict(centroid_px=np.zeros((4, 2)))),
             ("image_size", dict(image_size=(160,)))]
    for argument, change in cases:
        with pytest.raises(InvalidArgument) as caught:
            retarget_hand_path(**{**ok, **change})
        assert caught.value.argument == argument
    with pytest.raises(InvalidArgument, match="workspace_centre"):
        retarget_hand_path(**ok, config=RetargetConfig(workspace_centre=(0.0, -0.9, 0.0)))
    for gain in (-0.1, 1.5, np.nan):
        with pytest.raises(InvalidArgument) as caught:
            retarget_hand_path(**ok, config=RetargetConfig(depth_gain=gain))
        assert caught.value.argument == "depth_gain"


def test_shoulder_anchored_targets_are_measured_from_the_shoulder():
    """With shoulder_image set, a hand seen 20 px right of and 10 px below the shoulder lands at
    x = 20 m_px s, z = -10 m_px s from the robot's shoulder, whatever the rest of the path does."""
    from gest_drake.core.retarget import RetargetConfig, retarget_hand_path

    config = RetargetConfig(shoulder_image=(0.1, 0.2))
    height = 120
    shoulder = np.array([0.1, 0.2]) * height
    T = 30
    centroid = np.tile(shoulder + [20.0, -10.0], (T, 1))
    centroid[T // 2:] += [15.0, 0.0]   # the second half moves further right
    path = retarget_hand_path(centroid, np.full(T, 150.0), np.ones(T, bool), (160, height), None, config)
    metres = config.scale * config.metres_per_pixel(height)
    np.testing.assert_allclose(path.targets_base[0], [20 * metres, config.workspace_centre[1], -10 * metres])
    np.testing.assert_allclose(path.targets_base[-1, 0], 35 * metres)
    relative = retarget_hand_path(centroid, np.full(T, 150.0), np.ones(T, bool), (160, height), None, RetargetConfig())
    assert not np.allclose(relative.targets_base[0], path.targets_base[0])
