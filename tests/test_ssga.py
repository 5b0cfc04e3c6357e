"""SSGA-2 (gest_drake.core.ssga): the cost against a hand computation, the paper's settings, the steady
state's guarantees (best never worse, limits, evaluation count), tracking a reachable path, the knowledge
database's speed-up of a second trial (seed 001 Fig. 8), determinism and bad input."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from gest_drake.core.ssga import SSGA2Config, cost, cost_terms, ssga2
from gest_drake.errors import InvalidArgument

# A stand-in for the imitator's forward kinematics, independent of gest_drake.core.kinematics: a chain of
# Rodrigues rotations with the geometry of models/imitator_arm.sdf (shoulder at the origin, the arm
# hanging along -z at q = 0; upper arm 0.27 m, forearm 0.25 m, wrist to end effector 0.12 m).
AXES = np.array([[-1, 0, 0], [0, 1, 0], [0, 0, 1], [-1, 0, 0], [0, 0, 1], [0, -1, 0]], float)
JOINT_OFFSETS = np.array([[0, 0, 0], [0, 0, 0], [0, 0, 0], [0, 0, -0.27], [0, 0, -0.25], [0, 0, 0]], float)
TOOL = np.array([0.0, 0.0, -0.12])
LOWER = np.array([-1.0, -0.4, -2.0, 0.0, -2.0, -1.4])
UPPER = np.array([3.0, 2.8, 2.0, 2.6, 2.0, 1.4])


def _skew(a: np.ndarray) -> np.ndarray:
    return np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])


_K = np.array([_skew(a) for a in AXES])
_K2 = _K @ _K


def arm_fk(q: np.ndarray) -> np.ndarray:
    """End-effector positions (N, 3) of joint angles (N, 6): R_j = I + sin q_j K_j + (1 - cos q_j) K_j^2."""
    q = np.asarray(q, float)
    rotations = np.eye(3) + np.sin(q)[:, :, None, None] * _K + (1 - np.cos(q))[:, :, None, None] * _K2
    frame = np.broadcast_to(np.eye(3), (len(q), 3, 3))
    position = np.zeros((len(q), 3))
    for j in range(6):
        position = position + frame @ JOINT_OFFSETS[j]
        frame = frame @ rotations[:, j]
    return position + frame @ TOOL


def smooth_trajectory(steps: int) -> np.ndarray:
    """A smooth in-limit joint trajectory whose hand path spans about 34 x 17 x 45 cm."""
    t = np.linspace(0, 2 * np.pi, steps)
    q = np.zeros((steps, 6))
    q[:, 0] = 0.9 + 0.35 * np.sin(t)
    q[:, 1] = 0.4 + 0.3 * np.cos(t)
    q[:, 2] = 0.2
    q[:, 3] = 0.8 + 0.3 * np.sin(2 * t)
    q[:, 5] = 0.2 * np.sin(t)
    return q


@pytest.fixture(scope="module")
def path16():
    truth = smooth_trajectory(16)
    return truth, arm_fk(truth)


def test_paper_defaults():
    c = SSGA2Config()
    assert (c.population, c.evaluations_per_configuration, c.crossover_rate, c.mutation_rate, c.joints) == (
        200, 1000, 0.2, 0.2, 6)  # seed 001 Table 1, SSGA-2 column (6 joints for our arm)
    c.validate()


def test_cost_equals_hand_computation():
    # Member 0: hanging (end effector at (0, 0, -0.64)), then the elbow at 90 degrees: the forearm and hand
    # point to -y, so the end effector is at (0, -0.37, -0.27). Member 1: hanging throughout.
    elbow = np.array([0, 0, 0, np.pi / 2, 0, 0])
    q = np.array([[np.zeros(6), elbow], [np.zeros(6), np.zeros(6)]])
    targets = np.array([[0.0, 0.0, -0.54], [0.03, -0.33, -0.27]])
    f_p, f_d = cost_terms(q, targets, arm_fk)
    far = np.sqrt(0.03 ** 2 + 0.33 ** 2 + 0.37 ** 2)  # hanging hand to the second target
    np.testing.assert_allclose(f_p, [(0.10 + 0.05) / 2, (0.10 + far) / 2], atol=1e-12)
    np.testing.assert_allclose(f_d, [(np.pi / 2) ** 2, 0.0], atol=1e-12)
    np.testing.assert_allclose(cost(q, targets, arm_fk, mu=0.5), [0.075 + 0.5 * np.pi ** 2 / 4, (0.10 + far) / 2])


def test_best_never_worse_and_exact_budget(path16):
    _, targets = path16
    steps = len(targets)
    for seed in range(3):
        calls = []
        result = ssga2(targets, arm_fk, LOWER, UPPER, seed=seed, progress=lambda *a: calls.append(a))
        curve = result.best_cost_curve
        assert np.all(np.diff(curve) <= 0.0)
        assert curve[0] > curve[-1]  # it did improve
        assert result.n_evaluations == result.evaluations[-1] == 1000 * steps
        assert result.evaluations[0] == 200 and np.all(np.diff(result.evaluations) > 0)
        assert len(curve) == len(result.evaluations) == len(calls) + 1
        assert calls[-1][:2] == (1000 * steps, 1000 * steps)
        # the incrementally cached cost is the cost of the returned trajectory
        f_p, f_d = cost_terms(result.best, targets, arm_fk)
        np.testing.assert_allclose([result.f_p, result.f_d], [f_p[0], f_d[0]], rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(result.best_cost, cost(result.best, targets, arm_fk)[0], rtol=1e-9)
        assert result.best_cost == curve[-1]


def test_tracks_a_reachable_path_from_random_start():
    truth = smooth_trajectory(20)
    targets = arm_fk(truth)
    result = ssga2(targets, arm_fk, LOWER, UPPER, seed=3)
    errors = np.linalg.norm(arm_fk(result.best) - targets, axis=1)
    assert result.f_p < 0.02, result.f_p
    assert errors.max() < 0.06, errors.max()
    # the smoothness term keeps the redundant arm from wandering: within a few times the truth's f_d
    assert result.f_d < 5 * cost_terms(truth, targets, arm_fk)[1][0]


def test_second_trial_from_the_database_is_three_times_faster(path16):
    """Seed 001 Fig. 8: seeded from the previous best (as the knowledge database does), a trial reaches the
    previous final cost in at most a third of the evaluations, and ends better; a fresh trial does not."""
    _, targets = path16

    def evaluations_to_reach(result, level):
        hit = result.best_cost_curve <= level
        return result.evaluations[np.argmax(hit)] if hit.any() else np.inf

    first = ssga2(targets, arm_fk, LOWER, UPPER, seed=0)
    second = ssga2(targets, arm_fk, LOWER, UPPER, seeds=[first.best], seed=1)
    fresh = ssga2(targets, arm_fk, LOWER, UPPER, seed=1)
    assert evaluations_to_reach(second, first.best_cost) <= second.n_evaluations / 3
    assert evaluations_to_reach(fresh, first.best_cost) > fresh.n_evaluations / 3
    assert second.best_cost < 0.9 * first.best_cost


def test_initial_best_is_never_worse_than_the_best_seed(path16):
    truth, targets = path16
    poor = np.tile(truth[0], (len(truth), 1))
    good = np.clip(truth + 0.02, LOWER, UPPER)
    config = SSGA2Config(evaluations_per_configuration=20)
    result = ssga2(targets, arm_fk, LOWER, UPPER, seeds=[poor, good], config=config, seed=0)
    assert result.best_cost_curve[0] <= cost(good, targets, arm_fk)[0]
    assert cost(good, targets, arm_fk)[0] < cost(poor, targets, arm_fk)[0]


def test_joint_limits_respected(path16):
    truth, targets = path16
    # limits that exclude the truth, so the search presses against them; a seed outside them too
    lower = np.array([-0.2, -0.4, -0.5, 0.0, -0.5, -0.3])
    upper = np.array([0.6, 0.3, 0.5, 0.6, 0.5, 0.3])
    config = SSGA2Config(evaluations_per_configuration=200, init_beta=(0.5,) * 6, mutation_sigma=(0.5,) * 6)
    for seed, seeds in ((0, ()), (1, [truth])):
        result = ssga2(targets, arm_fk, lower, upper, seeds=seeds, config=config, seed=seed)
        assert np.all(result.best >= lower) and np.all(result.best <= upper)
        assert np.any(np.isclose(result.best, lower) | np.isclose(result.best, upper))  # it did press


def test_same_seed_same_result_bit_for_bit(path16):
    truth, targets = path16
    config = SSGA2Config(evaluations_per_configuration=100)
    seeds = [truth + 0.05]
    a = ssga2(targets, arm_fk, LOWER, UPPER, seeds=seeds, config=config, seed=7)
    b = ssga2(targets, arm_fk, LOWER, UPPER, seeds=seeds, config=config, seed=7)
    c = ssga2(targets, arm_fk, LOWER, UPPER, seeds=seeds, config=config, seed=8)
    assert np.array_equal(a.best, b.best) and np.array_equal(a.best_cost_curve, b.best_cost_curve)
    assert a.best_cost == b.best_cost
    assert not np.array_equal(a.best, c.best)


def test_single_configuration():
    # T = 1 is inverse kinematics by GA; 1000 T evaluations would be only 4 population sizes, so more here
    target = arm_fk(np.array([[0.5, 0.3, 0.0, 1.0, 0.0, 0.0]]))
    result = ssga2(target, arm_fk, LOWER, UPPER, config=SSGA2Config(evaluations_per_configuration=20000), seed=0)
    assert result.best.shape == (1, 6) and result.f_d == 0.0
    assert result.f_p < 0.005


@pytest.mark.parametrize("change, argument", [
    (dict(targets=np.zeros((0, 3))), "targets"),
    (dict(targets=np.full((16, 3), np.nan)), "targets"),
    (dict(targets=np.zeros((16, 2))), "targets"),
    (dict(seeds=[np.zeros((15, 6))]), "seeds"),
    (dict(seeds=[np.zeros((16, 5))]), "seeds"),
    (dict(seeds=[np.full((16, 6), np.nan)]), "seeds"),
    (dict(lower=UPPER, upper=LOWER), "upper"),
    (dict(lower=np.zeros(5)), "lower"),
    (dict(config=SSGA2Config(batch=200)), "config"),
    (dict(config=SSGA2Config(mutation_rate=1.5)), "config"),
    (dict(config=SSGA2Config(mu=float("nan"))), "config"),
    (dict(forward_kinematics=lambda q: q[:, :2]), "forward_kinematics"),
    (dict(forward_kinematics=lambda q: np.full((len(q), 3), np.nan)), "forward_kinematics"),
])
def test_bad_input(path16, change, argument):
    _, targets = path16
    kwargs = dict(targets=targets, forward_kinematics=arm_fk, lower=LOWER, upper=UPPER,
                  config=SSGA2Config(evaluations_per_configuration=20))
    kwargs.update(change)
    with pytest.raises(InvalidArgument) as info:
        ssga2(**kwargs)
    assert info.value.argument == argument


def test_cost_bad_input(path16):
    _, targets = path16
    with pytest.raises(InvalidArgument):
        cost(np.zeros((2, 15, 6)), targets, arm_fk)
    with pytest.raises(InvalidArgument):
        cost(np.full((2, 16, 6), np.nan), targets, arm_fk)


def test_config_is_frozen():
    with pytest.raises(dataclasses.FrozenInstanceError):
        SSGA2Config().population = 10


# ----- the apparent-size column (ours, beside Eq. 4) -----
def arm_fk_with_size(q: np.ndarray) -> np.ndarray:
    """arm_fk and, as a stand-in for the log apparent size, the wrist pronation angle (a joint that turns
    the hand without moving it much)."""
    q = np.asarray(q, float)
    return np.column_stack([arm_fk(q), q[:, 4]])


def test_cost_with_a_size_column_adds_the_weighted_log_size_error():
    # The hanging arm (end effector at (0, 0, -0.64)) with pronation 0.3 against targets 0.1 m off in z
    # and log sizes 0.1 and 0.5: e = 0.1 + w |0.3 - 0.1| and 0.1 + w |0.3 - 0.5|.
    q = np.zeros((1, 2, 6))
    q[0, :, 4] = 0.3
    targets = np.array([[0.0, 0.0, -0.54, 0.1], [0.0, 0.0, -0.74, 0.5]])
    f_p, f_d = cost_terms(q, targets, arm_fk_with_size, size_weight=0.5)
    np.testing.assert_allclose(f_p, [0.1 + 0.5 * 0.2], atol=1e-12)
    np.testing.assert_allclose(f_d, [0.0], atol=1e-15)
    np.testing.assert_allclose(cost(q, targets, arm_fk_with_size, mu=1.0, size_weight=0.0), [0.1], atol=1e-12)


def test_the_size_column_is_followed_with_the_redundant_joints(path16):
    truth, _ = path16
    truth = truth.copy()
    truth[:, 4] = 0.5 * np.sin(np.linspace(0, 2 * np.pi, len(truth)))  # the hand turns as it moves
    targets = arm_fk_with_size(truth)
    start = truth.copy()
    start[:, 4] = 0.0  # a seed that goes the right way but never turns the hand
    # A weight that makes the 0.3 "log size" error of the start cost 0.3 m: the size is to be followed.
    config = SSGA2Config(evaluations_per_configuration=300, size_weight=1.0)
    start_size_error = np.abs(start[:, 4] - targets[:, 3]).mean()
    with_size = ssga2(targets, arm_fk_with_size, LOWER, UPPER, seeds=[start], config=config, seed=1)
    without = ssga2(targets[:, :3], arm_fk, LOWER, UPPER, seeds=[start], config=config, seed=1)
    assert with_size.f_s < 0.3 * start_size_error  # 0.32 rad at the start
    assert without.f_s == 0.0  # no size column: nothing to report
    assert np.abs(without.best[:, 4] - targets[:, 3]).mean() > 0.5 * start_size_error
    assert with_size.f_p < 0.02  # and the path is still followed (it spans 34 x 17 x 45 cm)
    # The reported parts are the best trajectory's, recomputed here.
    reached = arm_fk_with_size(with_size.best)
    assert with_size.f_p == pytest.approx(np.linalg.norm(reached[:, :3] - targets[:, :3], axis=1).mean(), abs=1e-12)
    assert with_size.f_s == pytest.approx(np.abs(reached[:, 3] - targets[:, 3]).mean(), abs=1e-12)
    assert with_size.best_cost == pytest.approx(
        with_size.f_p + config.size_weight * with_size.f_s + config.mu * with_size.f_d, abs=1e-12)


def test_bad_size_column_input(path16):
    _, targets = path16
    targets4 = np.column_stack([targets, np.zeros(len(targets))])
    config = SSGA2Config(evaluations_per_configuration=20)
    for bad_targets, fk, argument in ((np.zeros((16, 5)), arm_fk, "targets"),
                                      (targets4, arm_fk, "forward_kinematics")):
        with pytest.raises(InvalidArgument) as info:
            ssga2(bad_targets, fk, LOWER, UPPER, config=config)
        assert info.value.argument == argument
    with pytest.raises(InvalidArgument, match="size_weight"):
        ssga2(targets4, arm_fk_with_size, LOWER, UPPER, config=SSGA2Config(size_weight=-1.0))
