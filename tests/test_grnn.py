"""GRNN visuo-motor map: against the Nadaraya-Watson formula written out here, its limits, and grouped CV."""

from __future__ import annotations

import numpy as np
import pytest

from gest_drake.core.grnn import GRNN, group_kfold_indices, select_sigma
from gest_drake.errors import InvalidArgument


def zscore(train: np.ndarray, *others: np.ndarray) -> list[np.ndarray]:
    """Z-score with the training mean and population standard deviation (as the GRNN documents)."""
    mean, std = train.mean(axis=0), train.std(axis=0)
    return [(a - mean) / std for a in (train, *others)]


def nadaraya_watson(train: np.ndarray, targets: np.ndarray, queries: np.ndarray, sigma: float,
                    shift: bool) -> np.ndarray:
    """sum_i w_i y_i / sum_i w_i with w_i = exp(-||x - x_i||^2 / (2 sigma^2)), by broadcasting.

    ``shift`` multiplies every weight of a query by exp(+min_i ||x - x_i||^2 / (2 sigma^2)); the factor cancels
    in the ratio, so the value is the same, but the nearest weight becomes 1 and nothing underflows to 0 / 0.
    """
    sq_dist = ((queries[:, None, :] - train[None, :, :]) ** 2).sum(axis=2)
    if shift:
        sq_dist = sq_dist - sq_dist.min(axis=1, keepdims=True)
    weights = np.exp(-sq_dist / (2 * sigma**2))
    return (weights @ targets) / weights.sum(axis=1, keepdims=True)


@pytest.fixture
def smooth_data():
    rng = np.random.default_rng(7)
    train = rng.normal(size=(300, 5)) * [1.0, 2.0, 0.5, 10.0, 3.0] + [0.0, 5.0, -1.0, 100.0, 2.0]
    targets = np.column_stack([np.sin(train[:, 0]) + 0.1 * train[:, 3], np.cos(train[:, 1]), train[:, 2] ** 2])
    queries = rng.normal(size=(80, 5)) * [1.0, 2.0, 0.5, 10.0, 3.0] + [0.0, 5.0, -1.0, 100.0, 2.0]
    return train, targets, queries


@pytest.mark.parametrize("method", ["dense", "auto", "tree"])
def test_equals_direct_nadaraya_watson(smooth_data, method):
    train, targets, queries = smooth_data
    sigma = 1.3  # in standard deviations; no weight underflows, so the plain formula is exact here
    model = GRNN(sigma=sigma, method=method).fit(train, targets)
    z_train, z_queries = zscore(train, queries)
    expected = nadaraya_watson(z_train, targets, z_queries, sigma, shift=False)
    np.testing.assert_allclose(model.predict(queries), expected, rtol=0, atol=1e-12)


def test_truncated_path_equals_direct_formula():
    # Low dimension, many samples, small sigma: the case where "auto" takes the cKDTree path.
    rng = np.random.default_rng(3)
    train = rng.uniform(-1, 1, size=(2500, 3))
    targets = np.column_stack([np.sin(3 * train[:, 0]) * train[:, 1], train[:, 2]])
    queries = np.vstack([rng.uniform(-1, 1, size=(200, 3)), [[5.0, -4.0, 3.0]]])  # the last one far away
    sigma = 0.04
    model = GRNN(sigma=sigma).fit(train, targets)
    assert model.chosen_method(queries) == "tree"
    z_train, z_queries = zscore(train, queries)
    expected = nadaraya_watson(z_train, targets, z_queries, sigma, shift=True)
    np.testing.assert_allclose(model.predict(queries), expected, rtol=0, atol=1e-12)
    dense = GRNN(sigma=sigma, method="dense").fit(train, targets).predict(queries)
    np.testing.assert_allclose(dense, expected, rtol=0, atol=1e-12)


@pytest.mark.parametrize("method", ["dense", "tree"])
def test_far_query_gives_mean_of_nearest_samples(method):
    # Two samples are equally near the query (0, 1e6), the third is 2e6 further in squared distance: the plain
    # formula gives exp(-5e11) / exp(-5e11) = 0 / 0; the limit is the mean of the two nearest targets.
    train = np.array([[1.0, 0.0], [-1.0, 0.0], [0.0, -1.0]])
    targets = np.array([[1.0, 10.0], [3.0, 20.0], [100.0, 30.0]])
    model = GRNN(sigma=1.0, standardize=False, method=method).fit(train, targets)
    prediction = model.predict([[0.0, 1e6], [1e6, 0.0]])
    np.testing.assert_array_equal(prediction, [[2.0, 15.0], [1.0, 10.0]])


@pytest.mark.parametrize("sigma", [1e-7, 1e-200])
def test_tiny_sigma_gives_nearest_neighbour(smooth_data, sigma):
    train, targets, queries = smooth_data
    z_train, z_queries = zscore(train, queries)
    nearest = np.argmin(((z_queries[:, None] - z_train[None]) ** 2).sum(axis=2), axis=1)
    for method in ("dense", "tree"):
        prediction = GRNN(sigma=sigma, method=method).fit(train, targets).predict(queries)
        np.testing.assert_array_equal(prediction, targets[nearest])


def test_huge_sigma_gives_mean_of_targets(smooth_data):
    train, targets, queries = smooth_data
    prediction = GRNN(sigma=1e150).fit(train, targets).predict(queries)
    np.testing.assert_allclose(prediction, np.broadcast_to(targets.mean(axis=0), prediction.shape), rtol=1e-12)


def test_standardize_makes_feature_units_irrelevant(smooth_data):
    train, targets, queries = smooth_data
    rescale, offset = np.array([1000.0, 1.0, 0.001, 1.0, 7.0]), np.array([5.0, 0.0, -3.0, 0.0, 0.0])
    original = GRNN().fit(train, targets).predict(queries)
    rescaled = GRNN().fit(train * rescale + offset, targets).predict(queries * rescale + offset)
    np.testing.assert_allclose(rescaled, original, rtol=1e-10, atol=1e-12)
    # Without standardisation the units do matter (so the assertion above is not vacuous).
    raw = GRNN(standardize=False).fit(train, targets).predict(queries)
    raw_rescaled = GRNN(standardize=False).fit(train * rescale + offset, targets).predict(queries * rescale + offset)
    assert np.abs(raw - raw_rescaled).max() > 1e-3


def test_constant_feature_gets_scale_one():
    train = np.column_stack([np.linspace(0, 1, 10), np.full(10, 4.0)])
    model = GRNN().fit(train, np.arange(10.0))
    np.testing.assert_array_equal(model.scale_[1], 1.0)
    np.testing.assert_array_equal(model.X_[:, 1], 0.0)
    assert model.n_features_in_ == 2
    assert model.predict([[0.5, 4.0]]).shape == (1,)  # 1-D targets give 1-D predictions


def takes_on_a_smooth_function(n_takes: int = 20, frames: int = 30):
    """Each take is a short noisy path through the input plane; target sin(2 x) cos(y) plus noise."""
    rng = np.random.default_rng(11)
    start = rng.uniform(-2, 2, size=(n_takes, 1, 2))
    direction = rng.normal(size=(n_takes, 1, 2))
    steps = np.linspace(0, 1, frames)[None, :, None]
    inputs = (start + direction * steps).reshape(-1, 2)
    targets = np.sin(2 * inputs[:, 0]) * np.cos(inputs[:, 1]) + 0.05 * rng.normal(size=len(inputs))
    groups = np.repeat(np.array([f"take_{k:02d}" for k in range(n_takes)]), frames)
    return inputs, targets, groups


def test_group_kfold_never_splits_a_take():
    _, _, groups = takes_on_a_smooth_function()
    folds = group_kfold_indices(groups, n_splits=5)
    assert len(folds) == 5
    tested = np.concatenate([test for _, test in folds])
    np.testing.assert_array_equal(np.sort(tested), np.arange(len(groups)))  # each sample tested exactly once
    for train, test in folds:
        assert not set(groups[train]) & set(groups[test])
        assert len(train) + len(test) == len(groups)
    assert [len(test) for _, test in folds] == [120] * 5  # 20 equal takes dealt 4 per fold


def test_select_sigma_picks_an_interior_sigma_and_scores_by_grouped_cv():
    inputs, targets, groups = takes_on_a_smooth_function()
    grid = [0.003, 0.01, 0.03, 0.1, 0.3, 1.0, 3.0, 10.0]
    best, scores = select_sigma(inputs, targets, grid, groups, n_splits=5)
    assert set(scores) == set(grid)
    assert best not in (grid[0], grid[-1])
    assert scores[best] == min(scores.values())
    # The score is the pooled held-out MSE of GRNNs fitted on the grouped folds.
    for sigma in (grid[0], best):
        error = 0.0
        for train, test in group_kfold_indices(groups, 5):
            prediction = GRNN(sigma=sigma, method="dense").fit(inputs[train], targets[train]).predict(inputs[test])
            error += np.sum((prediction - targets[test]) ** 2)
        assert scores[sigma] == pytest.approx(error / len(targets), rel=1e-12)
    assert select_sigma(inputs, targets, grid, groups, n_splits=5) == (best, scores)  # deterministic


def test_predictions_are_deterministic(smooth_data):
    train, targets, queries = smooth_data
    first = GRNN().fit(train, targets).predict(queries)
    second = GRNN().fit(train.copy(), targets.copy()).predict(queries.copy())
    np.testing.assert_array_equal(first, second)


@pytest.mark.parametrize("make", [
    lambda X, Y: GRNN(sigma=0.0).fit(X, Y),
    lambda X, Y: GRNN(sigma=-1.0).fit(X, Y),
    lambda X, Y: GRNN(sigma=float("nan")).fit(X, Y),
    lambda X, Y: GRNN(cutoff=0.0).fit(X, Y),
    lambda X, Y: GRNN(method="ball").fit(X, Y),
    lambda X, Y: GRNN().fit(X[:, 0], Y),
    lambda X, Y: GRNN().fit(X, Y[:-1]),
    lambda X, Y: GRNN().fit(np.where(X > 1.5, np.nan, X), Y),
    lambda X, Y: GRNN().fit(X, np.where(Y > 1.5, np.inf, Y)),
    lambda X, Y: GRNN().predict(X),
    lambda X, Y: GRNN().fit(X, Y).predict(X[:, :2]),
    lambda X, Y: GRNN().fit(X, Y).predict(np.full_like(X, np.nan)),
    lambda X, Y: select_sigma(X, Y, [1.0, 0.0], np.arange(len(X)) % 5),
    lambda X, Y: select_sigma(X, Y, [1.0], np.arange(len(X)) % 3, n_splits=5),
])
def test_bad_input_raises_invalid_argument(smooth_data, make):
    train, targets, _ = smooth_data
    with pytest.raises(InvalidArgument):
        make(train, targets)


def test_restore_predicts_bit_for_bit_and_refuses_mismatched_state():
    rng = np.random.default_rng(7)
    X, Y = rng.normal(size=(60, 4)), rng.normal(size=(60, 2))
    fitted = GRNN(sigma=0.8).fit(X, Y)
    restored = GRNN(sigma=0.8).restore(fitted.X_, fitted.Y_, fitted.mean_, fitted.scale_)
    queries = rng.normal(size=(9, 4))
    np.testing.assert_array_equal(restored.predict(queries), fitted.predict(queries))
    with pytest.raises(InvalidArgument, match="scale_"):
        GRNN().restore(fitted.X_, fitted.Y_, fitted.mean_, fitted.scale_[:3])
    with pytest.raises(InvalidArgument, match="Y_"):
        GRNN().restore(fitted.X_, fitted.Y_[:5], fitted.mean_, fitted.scale_)
