"""Drake IK along a path of targets (gest_drake.robot.ik)."""

import numpy as np
import pytest

from gest_drake.core.kinematics import forward_kinematics
from gest_drake.core.retarget import retarget_hand_path
from gest_drake.errors import InvalidArgument
from gest_drake.imitation import demonstrator_camera
from gest_drake.robot.ik import solve_path_ik
from gest_drake.robot.kinematics import default_robot_base, load_arm_chain


@pytest.fixture(scope="module")
def chain():
    return load_arm_chain()


@pytest.fixture(scope="module")
def reachable(chain):
    """Targets that are reachable by construction: FK of random in-limit configurations."""
    q = chain.random_configurations(30, np.random.default_rng(21))
    return forward_kinematics(chain, q)


def test_reachable_targets_are_reached_within_a_centimetre(chain, reachable):
    result = solve_path_ik(reachable)
    assert result.reached.all()
    assert np.all(result.error_m < 0.01)
    # The reported error is the real one: FK of the returned angles.
    np.testing.assert_allclose(np.linalg.norm(forward_kinematics(chain, result.q) - reachable, axis=1),
                               result.error_m, atol=1e-9)
    assert np.all((result.q >= chain.position_lower) & (result.q <= chain.position_upper))
    assert result.solver in ("SNOPT", "IPOPT")


def test_an_unreachable_target_is_reported_not_raised(chain):
    base = default_robot_base()[:3, 3]
    targets = np.array([base + [0.0, -2.0, 0.0], base + [0.05, -0.35, -0.2]])
    result = solve_path_ik(targets)
    assert not result.reached[0]
    assert result.error_m[0] > 1.0
    # The closest point: the arm reaches straight towards it, so the residual is 2 m minus the reach.
    assert result.error_m[0] == pytest.approx(2.0 - (0.27 + 0.25 + 0.12), abs=0.01)
    assert result.reached[1] and result.error_m[1] < 0.01  # the path recovers on the next target


def test_same_input_same_output_bit_for_bit(reachable):
    first = solve_path_ik(reachable[:10], q_seed=np.zeros(6))
    second = solve_path_ik(reachable[:10], q_seed=np.zeros(6))
    np.testing.assert_array_equal(first.q, second.q)
    np.testing.assert_array_equal(first.error_m, second.error_m)


def test_a_retargeted_hand_circle_is_reached_smoothly(chain):
    """A 30 px radius hand circle of a 160 x 120 video, retargeted with the defaults on the nominal camera's
    rays, at the default base."""
    phase = np.linspace(0, 2 * np.pi, 60, endpoint=False)
    centroid = np.column_stack([30 * np.cos(phase), 30 * np.sin(phase)])
    X_WC, K = demonstrator_camera(160, 120)
    path = retarget_hand_path(centroid, np.full(60, 250.0), np.ones(60, bool), (160, 120), K, X_WC.GetAsMatrix4(),
                              X_WB=default_robot_base())
    result = solve_path_ik(path.targets_world)
    assert result.reached.all()
    # Consecutive targets are about 3 cm apart (a 0.28 m circle at the depth D_0, 0.30-0.46 m from the
    # shoulder); a joint that turns the end effector with a lever of at least 0.15 m moves it by < 0.2 rad
    # per step. Independent solves would jump.
    assert np.max(np.abs(np.diff(result.q, axis=0))) < 0.2


def test_the_base_pose_is_honoured(chain):
    X = np.eye(4)
    X[:3, 3] = [1.0, 2.0, 0.5]
    moved = chain.with_base_pose(X)
    q = chain.random_configurations(5, np.random.default_rng(8))
    result = solve_path_ik(forward_kinematics(moved, q), X_WB=X)
    assert result.reached.all()


def test_bad_input_is_refused(reachable):
    for kwargs, argument in [(dict(targets=np.zeros((3, 2))), "targets"),
                             (dict(targets=np.full((2, 3), np.nan)), "targets"),
                             (dict(targets=reachable[:2], q_seed=np.zeros(5)), "q_seed"),
                             (dict(targets=reachable[:2], tolerance=0.0), "tolerance"),
                             (dict(targets=reachable[:2], restarts=-1), "restarts")]:
        with pytest.raises(InvalidArgument) as caught:
            solve_path_ik(**kwargs)
        assert caught.value.argument == argument
