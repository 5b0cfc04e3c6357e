"""SOM and SOM gesture classifier: against MiniSom (the peer library), hand-derived maps, synthetic clusters."""

from __future__ import annotations

import numpy as np
import pytest

from gest_drake.core.som import SOM, UNIDENTIFIED, SOMClassifier
from gest_drake.errors import InvalidArgument


def minisom_module():
    return pytest.importorskip("minisom", reason="MiniSom (pip install minisom) is the peer library for these checks")


def test_errors_and_winners_equal_minisom_on_the_same_weights():
    minisom = minisom_module()
    rng = np.random.default_rng(5)
    weights = rng.normal(size=(5, 4, 7))
    data = rng.normal(size=(400, 7))
    ours = SOM(5, 4, 7).fit(data, 1, initial_weights=weights)
    ours.weights_ = weights.copy()  # undo the one training step: both maps now hold the same reference vectors
    peer = minisom.MiniSom(5, 4, 7)
    peer._weights = weights.copy()
    assert ours.quantization_error(data) == pytest.approx(peer.quantization_error(data), rel=1e-12)
    assert ours.topographic_error(data) == peer.topographic_error(data)
    assert 0 < ours.topographic_error(data) < 1  # random weights: some, not all, samples err
    np.testing.assert_array_equal(ours.winners(data), [peer.winner(x) for x in data])
    assert ours.winner(data[3]) == tuple(int(v) for v in peer.winner(data[3]))


@pytest.mark.parametrize("sigma, learning_rate", [(1.0, 0.5), (2.0, 0.9)])
def test_training_equals_minisom_train_from_the_same_start(sigma, learning_rate):
    minisom = minisom_module()
    rng = np.random.default_rng(8)
    start = rng.normal(size=(6, 5, 4))
    data = rng.normal(size=(50, 4)) * [1.0, 3.0, 0.2, 1.0]
    ours = SOM(6, 5, 4, sigma=sigma, learning_rate=learning_rate).fit(
        data, 700, random_order=False, initial_weights=start)
    peer = minisom.MiniSom(6, 5, 4, sigma=sigma, learning_rate=learning_rate)
    peer._weights = start.copy()
    peer.train(data, 700, random_order=False)
    np.testing.assert_allclose(ours.weights, peer.get_weights(), rtol=0, atol=1e-12)


def test_winner_and_topographic_error_on_hand_made_maps():
    # 2 x 2 map in the plane: (0,0) at the origin, (0,1) at (1,0), (1,0) at (0,1), (1,1) far away.
    square = SOM(2, 2, 2).fit(np.zeros((1, 2)), 1, initial_weights=np.zeros((2, 2, 2)))
    square.weights_ = np.array([[[0.0, 0.0], [1.0, 0.0]], [[0.0, 1.0], [10.0, 10.0]]])
    assert square.winner([0.9, 0.2]) == (0, 1)
    assert square.winner([0.1, 0.8]) == (1, 0)
    assert square.winner([8.0, 9.0]) == (1, 1)
    assert square.winner([0.5, 0.0]) == (0, 0)  # a tie between (0,0) and (0,1): the first node wins
    np.testing.assert_array_equal(square.winners([[0.9, 0.2], [8.0, 9.0]]), [[0, 1], [1, 1]])
    # Best (0,1), second (1,0): diagonal neighbours on the grid (distance sqrt 2), so not an error.
    assert square.topographic_error([[0.6, 0.55]]) == 0.0
    # 1 x 3 map on a line with reference values 0, 10, 1 (nodes 0, 1, 2).
    line = SOM(1, 3, 1).fit(np.zeros((1, 1)), 1, initial_weights=np.zeros((1, 3, 1)))
    line.weights_ = np.array([[[0.0], [10.0], [1.0]]])
    # 0.4: best node 0, second node 2 (two columns apart): error. 9: best node 1, second node 2: adjacent.
    assert line.topographic_error([[0.4]]) == 1.0
    assert line.topographic_error([[9.0]]) == 0.0
    assert line.topographic_error([[0.4], [9.0]]) == 0.5
    # Quantization error: mean of |0.4 - 0| and |9 - 10|.
    assert line.quantization_error([[0.4], [9.0]]) == pytest.approx(0.7, abs=1e-15)


def test_training_reduces_quantization_error_and_is_seeded():
    rng = np.random.default_rng(2)
    data = rng.normal(size=(120, 6))
    first = SOM(4, 4, 6, seed=3).fit(data, 1500)
    again = SOM(4, 4, 6, seed=3).fit(data, 1500)
    other = SOM(4, 4, 6, seed=4).fit(data, 1500)
    np.testing.assert_array_equal(first.weights, again.weights)
    assert not np.array_equal(first.weights, other.weights)
    assert first.weights.shape == (4, 4, 6)
    untrained = SOM(4, 4, 6, seed=3).fit(data, 1, initial_weights=rng.normal(size=(4, 4, 6)))
    assert first.quantization_error(data) < 0.8 * untrained.quantization_error(data)


def four_clusters(rng: np.random.Generator, per_label: int, centres: np.ndarray):
    labels = np.repeat(np.arange(1, 5), per_label)
    return centres[labels - 1] + rng.normal(size=(len(labels), centres.shape[1])), labels


@pytest.fixture(scope="module")
def clusters():
    rng = np.random.default_rng(9)
    centres = rng.normal(size=(4, 12)) * 8.0  # centres ~ 30 apart, spread 1 per dimension
    train = four_clusters(rng, 30, centres)
    test = four_clusters(rng, 25, centres)
    model = SOMClassifier(num_iteration=2000, seed=1).fit(*train)
    return model, train, test, centres


def test_classifier_recognises_well_separated_clusters(clusters):
    model, (train_x, train_y), (test_x, test_y), _ = clusters
    np.testing.assert_array_equal(model.predict(test_x), test_y)
    np.testing.assert_array_equal(model.predict(train_x), train_y)
    np.testing.assert_array_equal(model.classes_, [1, 2, 3, 4])
    assert np.all(model.distances(test_x) <= model.threshold_)


def test_far_outlier_is_unidentified(clusters):
    model, _, _, centres = clusters
    outlier = centres.mean(axis=0) + 60.0  # far from every cluster, in every feature
    assert model.predict(outlier[None])[0] == UNIDENTIFIED
    assert model.distances(outlier[None])[0] > model.threshold_


def test_node_labels_follow_votes_and_nearest_labelled_node(clusters):
    model, (train_x, train_y), _, _ = clusters
    nodes = model.predict_nodes(train_x)
    grid = model.som_.winners((train_x - model.mean_) / model.scale_)
    np.testing.assert_array_equal(nodes, grid[:, 0] * model.cols + grid[:, 1])
    codebook = model.som_.weights.reshape(model.rows * model.cols, -1)
    for node in range(model.rows * model.cols):
        won = train_y[nodes == node]
        assert model.node_labelled_[node] == (len(won) > 0)
        if len(won):
            assert model.node_labels_[node] == np.bincount(won).argmax()
        else:
            labelled = np.flatnonzero(model.node_labelled_)
            nearest = labelled[np.argmin(np.linalg.norm(codebook[labelled] - codebook[node], axis=1))]
            assert model.node_labels_[node] == model.node_labels_[nearest]
    # The threshold is reject_factor times the 95th percentile of the training samples' BMU distances.
    assert model.threshold_ == pytest.approx(2.0 * np.quantile(model.distances(train_x), 0.95), rel=1e-12)


def test_classifier_is_deterministic_with_its_seed(clusters):
    model, (train_x, train_y), (test_x, _), _ = clusters
    again = SOMClassifier(num_iteration=2000, seed=1).fit(train_x, train_y)
    np.testing.assert_array_equal(again.som_.weights, model.som_.weights)
    np.testing.assert_array_equal(again.predict_nodes(test_x), model.predict_nodes(test_x))
    other = SOMClassifier(num_iteration=2000, seed=2).fit(train_x, train_y)
    assert not np.array_equal(other.som_.weights, model.som_.weights)


@pytest.mark.parametrize("make", [
    lambda X, y: SOM(1, 1, X.shape[1]).fit(X, 10),
    lambda X, y: SOM(3, 3, X.shape[1], sigma=0.0).fit(X, 10),
    lambda X, y: SOM(3, 3, X.shape[1], seed=-1).fit(X, 10),
    lambda X, y: SOM(3, 3, X.shape[1]).fit(X, 0),
    lambda X, y: SOM(3, 3, X.shape[1] + 1).fit(X, 10),
    lambda X, y: SOM(3, 3, X.shape[1]).fit(np.where(X > 2, np.nan, X), 10),
    lambda X, y: SOM(3, 3, X.shape[1]).fit(X, 10, initial_weights=np.zeros((3, 3, 1))),
    lambda X, y: SOM(3, 3, X.shape[1]).winners(X),
    lambda X, y: SOMClassifier(num_iteration=10).fit(X, y - 2),  # -1: no label (0 is a negative)
    lambda X, y: SOMClassifier(num_iteration=10).fit(X, 0 * y),  # negatives only
    lambda X, y: SOMClassifier(num_iteration=10).fit(X, y[:-1]),
    lambda X, y: SOMClassifier(num_iteration=10).fit(X, y + 0.5),
    lambda X, y: SOMClassifier(reject_quantile=1.5).fit(X, y),
    lambda X, y: SOMClassifier().predict(X),
    lambda X, y: SOMClassifier(num_iteration=10).fit(X, y).predict(X[:, :3]),
])
def test_bad_input_raises_invalid_argument(make):
    rng = np.random.default_rng(0)
    X, y = rng.normal(size=(20, 5)), np.repeat([1, 2], 10)
    with pytest.raises(InvalidArgument):
        make(X, y)


def test_committee_members_are_the_single_soms_of_their_seeds_and_vote(clusters):
    """SOMCommittee: member m is exactly SOMClassifier(seed = seed * members + m) on the same samples, and
    the verdict is the label most members name (counted here by hand), the smallest on ties."""
    from collections import Counter

    from gest_drake.core.som import SOMCommittee

    _, (train_x, train_y), (test_x, _), centres = clusters
    rng = np.random.default_rng(3)
    # overlapping clusters, so that the members disagree on some samples
    x = train_x * 0.25 + rng.normal(size=train_x.shape) * 2.0
    committee = SOMCommittee(members=5, seed=2, rows=3, cols=3, num_iteration=600).fit(x, train_y)
    assert committee.member_seeds() == [10, 11, 12, 13, 14]
    for member, seed in zip(committee.members_, committee.member_seeds()):
        single = SOMClassifier(rows=3, cols=3, num_iteration=600, seed=seed).fit(x, train_y)
        np.testing.assert_array_equal(member.som_.weights, single.som_.weights)
    probe = np.vstack([x, test_x * 0.25, centres.mean(axis=0)[None] + 60.0])
    votes = np.stack([member.predict(probe) for member in committee.members_])
    np.testing.assert_array_equal(committee.votes(probe), votes)
    for member in committee.members_:
        np.testing.assert_array_equal(member.mean_, committee.members_[0].mean_)
        np.testing.assert_array_equal(member.scale_, committee.members_[0].scale_)
    expected = []
    for column in votes.T:
        counts = Counter(column.tolist())
        best = max(counts.values())
        expected.append(min(label for label, n in counts.items() if n == best))
    predicted = committee.predict(probe)
    np.testing.assert_array_equal(predicted, expected)
    assert predicted[-1] == UNIDENTIFIED  # far from everything: every member rejects it
    assert (votes != votes[0]).any(), "the members never disagree: the vote is not tested"
    # node, distance and the map's attributes are member 0's
    np.testing.assert_array_equal(committee.predict_nodes(probe), committee.members_[0].predict_nodes(probe))
    np.testing.assert_array_equal(committee.distances(probe), committee.members_[0].distances(probe))
    assert committee.threshold_ == committee.members_[0].threshold_ and committee.rows == 3


def test_committee_ties_between_a_gesture_and_unidentified_stay_unidentified():
    from gest_drake.core.som import SOMCommittee

    rng = np.random.default_rng(1)
    x, y = rng.normal(size=(40, 4)), np.repeat([1, 2], 20)
    committee = SOMCommittee(members=2, seed=0, rows=2, cols=2, num_iteration=100).fit(x, y)
    first, second = committee.members_
    second.threshold_ = -1.0  # member 1 rejects everything; member 0 names a gesture: a 1-1 tie
    assert (committee.predict(x) == UNIDENTIFIED).all()
    assert (first.predict(x) > 0).all()
    with pytest.raises(InvalidArgument):
        SOMCommittee(members=0).fit(x, y)
    with pytest.raises(InvalidArgument):
        SOMCommittee(members=3).predict(x)
