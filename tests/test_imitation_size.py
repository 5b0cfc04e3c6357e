"""The robot hand's apparent size in trajectory planning (gest_drake.imitation): the tool's orientation
against Drake, the mitt's modelled silhouette against a hand computation and against the renderer, and
SSGA-2 following the observed size change with the redundant joints."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from gest_drake.core.kinematics import directions_in_tool, forward_kinematics
from gest_drake.core.ssga import SSGA2Config
from gest_drake.demonstrator.robot_scene import mitt_semi_axes, render_imitation
from gest_drake.demonstrator.take import sample_take, take_seed
from gest_drake.errors import InvalidArgument
from gest_drake.imitation import demonstrator_camera, mitt_view, plan_trajectory
from gest_drake.robot.kinematics import default_robot_base, load_arm_chain, shared_arm_plant


@pytest.fixture(scope="module")
def chain():
    return load_arm_chain(default_robot_base())


def test_directions_in_tool_apply_the_transposed_rotation_of_drakes_tool_body(chain):
    plant, instance = shared_arm_plant(default_robot_base())
    context = plant.CreateDefaultContext()
    rng = np.random.default_rng(5)
    q = chain.random_configurations(12, rng)
    directions = rng.normal(size=(12, 3))
    ours = directions_in_tool(chain, q, directions)
    tool = plant.GetBodyByName("tool", instance)
    for k in range(len(q)):
        plant.SetPositions(context, instance, q[k])
        R_WT = tool.EvalPoseInWorld(context).rotation().matrix()
        np.testing.assert_allclose(ours[k], R_WT.T @ directions[k], atol=1e-12)


def test_the_mitt_is_the_demonstrators_hand_ellipsoid():
    # models/demonstrator.sdf, visual "hand": a unit sphere scaled 0.02 x 0.045 x 0.085 m.
    np.testing.assert_array_equal(mitt_semi_axes(), [0.02, 0.045, 0.085])


def test_a_spherical_mitt_looks_the_same_size_whatever_its_orientation(chain):
    X_WC, K = demonstrator_camera(160, 120)
    view = mitt_view(chain, X_WC, K, semi_axes=(0.05, 0.05, 0.05))
    q = chain.random_configurations(20, np.random.default_rng(0))
    out = view(q)
    np.testing.assert_allclose(out[:, :3], forward_kinematics(chain, q), atol=1e-15)
    X_CW = X_WC.inverse()
    depth = (out[:, :3] @ X_CW.rotation().matrix().T + X_CW.translation())[:, 2]
    # pi r^2 of a sphere, in pixels at that depth: f_x f_y / z^2.
    expected = 0.5 * np.log(np.pi * 0.05 ** 2 * K[0, 0] * K[1, 1] / depth ** 2)
    np.testing.assert_allclose(out[:, 3], expected, atol=1e-12)


def test_the_flat_mitt_seen_along_its_axes(chain):
    """With the arm hanging (q = 0) the tool's axes are the world's; a quarter turn of the wrist pronation
    (about tool z) maps the viewing direction's world (n_x, n_y, n_z) to (n_y, -n_x, n_z) in the tool's
    axes. Seen along n, the ellipsoid's silhouette is pi sqrt((b c n_x)^2 + (a c n_y)^2 + (a b n_z)^2):
    nearly pi a c when hanging (the camera looks along +y), nearly pi b c when turned."""
    X_WC, K = demonstrator_camera(160, 120)
    view = mitt_view(chain, X_WC, K)
    a, b, c = 0.02, 0.045, 0.085
    hanging = np.zeros((1, 6))
    turned = np.array([[0.0, 0.0, 0.0, 0.0, np.pi / 2, 0.0]])
    centre = view(hanging)[0, :3]
    ray = centre - X_WC.translation()
    depth = ray @ X_WC.rotation().matrix()[:, 2]
    n = ray / np.linalg.norm(ray)
    pixels = K[0, 0] * K[1, 1] / depth ** 2

    def silhouette(n):
        return np.pi * np.sqrt((b * c * n[0]) ** 2 + (a * c * n[1]) ** 2 + (a * b * n[2]) ** 2) * pixels

    assert np.exp(2 * view(hanging)[0, 3]) == pytest.approx(silhouette(n), rel=1e-12)
    assert np.exp(2 * view(turned)[0, 3]) == pytest.approx(silhouette([n[1], -n[0], n[2]]), rel=1e-12)
    assert silhouette([n[1], -n[0], n[2]]) / silhouette(n) == pytest.approx(b / a, rel=0.15)


def test_the_modelled_mitt_area_agrees_with_the_rendered_mitt(chain):
    spec = sample_take("t1_0", 1, "train", take_seed(0, 1, 0))
    spec = dataclasses.replace(spec, clutter=[])
    # Poses with the mitt in the open: the forearm raised beside the head, turned three ways.
    poses = np.array([[0.3, 1.2, 0.0, 1.0, 0.0, 0.0], [0.3, 1.2, 0.0, 1.0, 1.2, 0.0],
                      [0.6, 0.6, 0.0, 1.4, 0.0, 0.9], [0.9, 0.4, 0.3, 1.2, -0.8, 0.5]])
    take = render_imitation(spec, poses)
    assert take.truth["hand_fully_visible"].all()
    rendered = take.truth["hand_area_px"]
    modelled = np.exp(2 * mitt_view(chain, *demonstrator_camera(spec.width, spec.height, spec))(poses)[:, 3])
    assert np.ptp(np.log(rendered)) > 0.4  # the poses do change the area (by half or more)
    np.testing.assert_allclose(modelled, rendered, rtol=0.12)  # pixelisation of a ~100 px silhouette


def test_planning_with_the_size_column_follows_the_observed_size_change(chain):
    # A path the robot can follow exactly: its own motion, the wrist turning while the hand moves.
    t = np.linspace(0.0, 2 * np.pi, 24)
    truth = np.column_stack([0.9 + 0.2 * np.sin(t), 0.4 + 0.1 * np.cos(t), np.zeros_like(t), 1.2 + 0.2 * np.sin(t),
                             0.9 * np.sin(t), 0.3 * np.cos(t)])
    view = mitt_view(chain, *demonstrator_camera(160, 120))
    reached = view(truth)
    change = reached[:, 3] - np.median(reached[:, 3])
    config = SSGA2Config()
    still_wrist = truth.copy()
    still_wrist[:, 4:] = 0.0  # a seed on the path's neighbourhood that does not turn the hand
    positions = reached[:, :3]
    plain, _, ik = plan_trajectory(positions, still_wrist, chain, node=0, gesture=0, config=config, ik=still_wrist)
    sized, _, _ = plan_trajectory(np.column_stack([positions, change]), still_wrist, chain, node=0, gesture=0,
                                  config=config, ik=still_wrist)

    def size_error(q):  # after the best constant offset (a level the observer cannot tell)
        residual = view(q)[:, 3] - change
        return np.abs(residual - np.median(residual)).mean()

    assert plain.f_s == 0.0 and sized.f_s > 0.0
    assert size_error(sized.best) < 0.5 * size_error(plain.best)
    assert sized.f_p < 0.02


def test_plan_trajectory_refuses_badly_shaped_targets(chain):
    with pytest.raises(InvalidArgument) as caught:
        plan_trajectory(np.zeros((5, 2)), np.zeros((5, 6)), chain, node=0, gesture=0)
    assert caught.value.argument == "targets"
