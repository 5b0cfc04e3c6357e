"""Retargeting of the observed hand path onto the robot's workspace along the camera's rays
(gest_drake.core.retarget, gest_drake.core.camera.unproject)."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from gest_drake.core.camera import intrinsics, project, unproject
from gest_drake.core.retarget import RetargetConfig, retarget_hand_path
from gest_drake.errors import InvalidArgument

SIZE = (160, 120)
K = intrinsics(*SIZE, np.deg2rad(45.0))
# A camera turned a little and lifted, and a robot base 1.3 m in front of it, turned too: nothing lines up
# with the world axes, so a frame mix-up shows.
X_WC = np.eye(4)
X_WC[:3, :3] = Rotation.from_euler("xyz", [-1.5, 0.1, 0.2]).as_matrix()
X_WC[:3, 3] = [0.3, -1.6, 1.2]
X_WB = np.eye(4)
X_WB[:3, :3] = Rotation.from_euler("z", 0.3).as_matrix()
X_WB[:3, 3] = X_WC[:3, 3] + X_WC[:3, :3] @ [0.15, 0.1, 1.3]
LIMIT = 0.95 * 0.64


def _retarget(centroid, area, found=None, config=None):
    found = np.ones(len(area), bool) if found is None else found
    return retarget_hand_path(centroid, area, found, SIZE, K, X_WC, X_WB, config)


def _in_camera(points_world):
    return (points_world - X_WC[:3, 3]) @ X_WC[:3, :3]


def _workspace_centre_world(config=RetargetConfig()):
    return X_WB[:3, :3] @ np.asarray(config.workspace_centre) + X_WB[:3, 3]


def test_unproject_inverts_the_projection_at_every_depth():
    rng = np.random.default_rng(3)
    xy = rng.uniform(-70, 70, size=(40, 2))
    rays = unproject(xy, K, *SIZE)
    np.testing.assert_array_equal(rays[:, 2], 1.0)
    for depth in (0.2, 1.0, 7.5):
        np.testing.assert_allclose(project(depth * rays, K, *SIZE), xy, atol=1e-9)


def test_every_target_is_seen_where_the_hand_was():
    rng = np.random.default_rng(5)
    centroid = np.column_stack([rng.uniform(-12, 8, 30), rng.uniform(5, 20, 30)])
    area = rng.uniform(150, 300, 30)
    path = _retarget(centroid, area)
    assert np.all(np.linalg.norm(path.targets_world - X_WB[:3, 3], axis=1) < LIMIT)  # none needed pulling
    np.testing.assert_allclose(project(_in_camera(path.targets_world), K, *SIZE), centroid, atol=1e-9)
    np.testing.assert_allclose(path.targets_base, (path.targets_world - X_WB[:3, 3]) @ X_WB[:3, :3], atol=1e-12)
    assert path.valid.all()


def test_the_median_size_lies_where_the_median_ray_passes_closest_to_the_workspace_centre():
    # Every frame at the median size and on one ray: the point of that ray nearest the centre, i.e. the
    # offset from the centre is perpendicular to the ray.
    centroid = np.tile([-6.0, 11.0], (5, 1))
    path = _retarget(centroid, np.full(5, 200.0))
    ray = X_WC[:3, :3] @ unproject(centroid[0], K, *SIZE)
    offset = path.targets_world[0] - _workspace_centre_world()
    assert abs(offset @ ray) < 1e-12 * np.linalg.norm(ray)
    np.testing.assert_allclose(path.targets_world, np.tile(path.targets_world[0], (5, 1)), atol=1e-12)


def test_four_times_the_area_halves_the_depth_with_gain_one_and_less_with_the_default_gain():
    centroid = np.tile([-6.0, 11.0], (7, 1))
    area = np.array([400.0] * 5 + [1600.0] * 2)
    # Three times the reach, so that the halved depth is not pulled back inside the reach.
    whole = _retarget(centroid, area, config=RetargetConfig(robot_reach_m=3 * 0.64, depth_gain=1.0))
    depth = _in_camera(whole.targets_world)[:, 2]
    np.testing.assert_allclose(depth[5:], depth[0] / 2, rtol=1e-12)
    assert RetargetConfig().depth_gain == 0.25
    damped = _in_camera(_retarget(centroid, area).targets_world)[:, 2]
    np.testing.assert_allclose(damped[5:], damped[0] * 4 ** -0.125, rtol=1e-12)  # 0.841 of the depth
    still = _in_camera(_retarget(centroid, area, config=RetargetConfig(depth_gain=0.0)).targets_world)[:, 2]
    np.testing.assert_allclose(still, still[0], rtol=1e-12)


def test_the_whole_size_change_is_kept_as_log_size_and_interpolated():
    area = np.array([np.nan, 100.0, 400.0, np.nan, 1600.0, 400.0, np.nan])
    found = np.isfinite(area)
    path = _retarget(np.zeros((7, 2)), np.where(found, area, 1.0), found)
    # Median of the found areas 400: log sqrt(A / 400) = -log 2, 0, (gap), log 2, 0, held at the ends.
    half = np.log(2.0)
    np.testing.assert_allclose(path.log_size, [-half, -half, 0.0, half / 2, half, 0.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(path.targets_with_size, np.column_stack([path.targets_world, path.log_size]))


def test_missing_frames_are_interpolated_and_the_edges_held():
    x = np.array([np.nan, 0.0, 2.0, np.nan, np.nan, 8.0, 4.0, np.nan])
    found = np.isfinite(x)
    path = _retarget(np.column_stack([x, np.full(8, 10.0)]), np.full(8, 200.0), found)
    seen = path.targets_world[found]
    expected = np.array([seen[0], seen[0], seen[1], seen[1] + (seen[2] - seen[1]) / 3,
                         seen[1] + 2 * (seen[2] - seen[1]) / 3, seen[2], seen[3], seen[3]])
    np.testing.assert_allclose(path.targets_world, expected, atol=1e-12)
    np.testing.assert_array_equal(path.valid, found)


def test_a_hand_never_found_stays_at_the_workspace_centre_without_nan():
    path = _retarget(np.full((5, 2), np.nan), np.full(5, np.nan), np.zeros(5, bool))
    np.testing.assert_allclose(path.targets_world, np.tile(_workspace_centre_world(), (5, 1)), atol=1e-12)
    np.testing.assert_allclose(path.targets_base, np.tile(RetargetConfig().workspace_centre, (5, 1)), atol=1e-12)
    np.testing.assert_array_equal(path.log_size, np.zeros(5))
    assert not path.valid.any()


def test_far_targets_slide_along_their_ray_onto_the_reach_and_stay_where_the_camera_saw_them():
    # A hand 4x smaller than its median reads as twice as far (gain 1): beyond the robot's reach, but
    # the ray still crosses the reach sphere, so the target moves to the crossing nearest its depth.
    centroid = np.tile([5.0, 8.0], (6, 1))
    area = np.array([400.0] * 5 + [100.0])
    path = _retarget(centroid, area, config=RetargetConfig(depth_gain=1.0))
    far = path.targets_world[5]
    assert np.linalg.norm(far - X_WB[:3, 3]) == pytest.approx(LIMIT, abs=1e-12)
    np.testing.assert_allclose(project(_in_camera(far[None]), K, *SIZE)[0], centroid[5], atol=1e-9)
    unclipped = 2 * _in_camera(path.targets_world[:1])[0, 2]
    assert _in_camera(far[None])[0, 2] < unclipped


def test_a_ray_that_misses_the_reach_is_pulled_radially_from_its_point_nearest_the_shoulder():
    centroid = np.array([[-70.0, -55.0]] + [[0.0, 10.0]] * 4)  # the image's corner: far off the shoulder
    path = _retarget(centroid, np.full(5, 200.0))
    ray = X_WC[:3, :3] @ unproject(centroid[0], K, *SIZE)
    shoulder = X_WB[:3, 3]
    nearest = X_WC[:3, 3] + ray * (ray @ (shoulder - X_WC[:3, 3])) / (ray @ ray)  # by hand
    assert np.linalg.norm(nearest - shoulder) > LIMIT  # the ray misses the sphere
    expected = shoulder + (nearest - shoulder) * LIMIT / np.linalg.norm(nearest - shoulder)
    np.testing.assert_allclose(path.targets_world[0], expected, atol=1e-12)


def test_bad_input_is_refused():
    ok = dict(centroid_px=np.zeros((3, 2)), area_px=np.ones(3), found=np.ones(3, bool), image_size=SIZE, K=K,
              X_WC=X_WC)
    bad_centroid = np.zeros((3, 2))
    bad_centroid[1, 0] = np.nan
    cases = [("centroid_px", dict(centroid_px=bad_centroid)), ("area_px", dict(area_px=np.array([1.0, 0.0, 1.0]))),
             ("found", dict(found=np.ones(3))), ("centroid_px", dict(centroid_px=np.zeros((4, 2)))),
             ("image_size", dict(image_size=(160,))), ("K", dict(K=np.eye(2))), ("K", dict(K=np.zeros((3, 3)))),
             ("X_WC", dict(X_WC=2 * np.eye(4)))]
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
