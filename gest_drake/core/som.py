"""Self-organizing map and the SOM gesture classifier (numpy/scipy only).

Seed 001 (Kubota et al.), section 2.2: the SOM clusters the gesture; its input is the sum of the pulse outputs
of the spiking neural network, "the output node is selected by comparing the Euclidean distance with each
reference vector", the reference vectors are updated to classify the gestures, and "the selected output unit
means the nearest gesture among the previously learned gestures". The paper gives neither the map size nor the
training schedule, so :class:`SOM` is defined exactly as MiniSom (https://github.com/JustGlowing/minisom,
``MiniSom.train`` with its defaults: rectangular grid, Gaussian neighbourhood, Euclidean activation,
``asymptotic_decay``), which lets the tests check it against that library. At iteration t of T, with the
best-matching unit c = (c_i, c_j) of the sample x::

    eta(t)   = learning_rate / (1 + t / (T / 2))
    sigma(t) = sigma / (1 + t / (T / 2))
    h_ij     = exp(-(i - c_i)^2 / (2 sigma(t)^2)) * exp(-(j - c_j)^2 / (2 sigma(t)^2))
    w_ij    += eta(t) h_ij (x - w_ij)

Grid coordinates are (row i, column j); node (i, j) has the flat index ``i * cols + j``.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.distance import cdist

from gest_drake.core.grnn import check_positive as _check_positive
from gest_drake.errors import InvalidArgument

# Label meaning "unidentified": far from every node that won a training sample (ours; gestures are 1-4,
# seed 000 sec. 2.3.1, and the poll's "other" answer plays this role).
UNIDENTIFIED = 0


def _check_int(name: str, value, minimum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise InvalidArgument(name, f"must be a whole number, not {value!r}")
    if value < minimum:
        raise InvalidArgument(name, f"must be at least {minimum}, not {value}")
    return int(value)


def _as_samples(name: str, value, dim: int) -> np.ndarray:
    """``value`` as a finite float64 (n, dim) array with n >= 1, else InvalidArgument."""
    try:
        array = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise InvalidArgument(name, "must be an array of numbers") from None
    if array.ndim != 2 or array.shape[1] != dim or array.shape[0] == 0:
        expected = f"(n_samples, {dim})" if dim > 0 else "(n_samples, n_features)"
        raise InvalidArgument(name, f"must have shape {expected} with n_samples >= 1, not {array.shape}")
    if not np.all(np.isfinite(array)):
        raise InvalidArgument(name, "must be finite (it has NaN or infinite values)")
    return array


class SOM:
    """Rectangular self-organizing map trained like ``MiniSom.train`` (see the module docstring).

    Initialisation (ours, MiniSom's ``random_weights_init``): every node starts at a training sample drawn
    uniformly with replacement, so the map starts inside the data whatever its scale (MiniSom's constructor
    default, random unit vectors, would not). Both the draw and the sample order come from ``seed``.

    Args:
        rows: grid rows (MiniSom's ``x``).
        cols: grid columns (MiniSom's ``y``); rows * cols >= 2.
        dim: length of an input vector.
        sigma: initial spread of the Gaussian neighbourhood, in grid units (MiniSom default 1).
        learning_rate: initial learning rate (MiniSom default 0.5).
        seed: seed of the initialisation and of the random sample order.

    Attributes:
        weights_: (rows, cols, dim) reference vectors, set by :meth:`fit` (also as :attr:`weights`).
    """

    def __init__(self, rows: int, cols: int, dim: int, sigma: float = 1.0, learning_rate: float = 0.5,
                 seed: int = 0):
        self.rows = rows
        self.cols = cols
        self.dim = dim
        self.sigma = sigma
        self.learning_rate = learning_rate
        self.seed = seed

    def _check_params(self) -> None:
        rows = _check_int("rows", self.rows, 1)
        cols = _check_int("cols", self.cols, 1)
        if rows * cols < 2:
            raise InvalidArgument("cols", "must make a map of at least 2 nodes with rows (1 x 1 has no topology)")
        _check_int("dim", self.dim, 1)
        _check_positive("sigma", self.sigma)
        _check_positive("learning_rate", self.learning_rate)
        _check_int("seed", self.seed, 0)

    @property
    def weights(self) -> np.ndarray:
        """(rows, cols, dim) reference vectors (the learned ``weights_``)."""
        self._check_fitted()
        return self.weights_

    def _check_fitted(self) -> None:
        if not hasattr(self, "weights_"):
            raise InvalidArgument("X", "cannot be mapped before fit() was called")

    def fit(self, X, num_iteration: int, random_order: bool = True, initial_weights=None) -> "SOM":
        """Train for ``num_iteration`` single-sample updates (``MiniSom.train`` without epochs).

        Args:
            X: (n, dim) training vectors.
            num_iteration: number of updates T.
            random_order: as MiniSom: the sample of iteration t is ``(arange(T) % n)`` shuffled (seeded) if
                True, in order otherwise.
            initial_weights: (rows, cols, dim) starting reference vectors; None draws them (see the class).

        Returns:
            self.
        """
        self._check_params()
        data = _as_samples("X", X, self.dim)
        total = _check_int("num_iteration", num_iteration, 1)
        rng = np.random.default_rng(self.seed)
        if initial_weights is None:
            weights = data[rng.integers(len(data), size=self.rows * self.cols)].reshape(self.rows, self.cols, self.dim)
        else:
            weights = np.array(initial_weights, dtype=np.float64)
            if weights.shape != (self.rows, self.cols, self.dim) or not np.all(np.isfinite(weights)):
                raise InvalidArgument("initial_weights", f"must be finite with shape {(self.rows, self.cols, self.dim)}, "
                                                         f"not {weights.shape}")
        order = np.arange(total) % len(data)
        if random_order:
            rng.shuffle(order)
        # The decay schedule of every iteration at once (MiniSom's asymptotic_decay).
        decay = 1.0 + np.arange(total) / (total / 2)
        etas = self.learning_rate / decay
        spreads = self.sigma / decay
        grid_rows = np.arange(self.rows, dtype=np.float64)
        grid_cols = np.arange(self.cols, dtype=np.float64)
        for sample, eta, spread in zip(data[order], etas, spreads):  # sequential by nature: each update moves the map
            winner = np.argmin(np.linalg.norm(sample - weights, axis=-1))
            win_row, win_col = divmod(int(winner), self.cols)
            width = 2 * spread * spread
            # Same operations as MiniSom._gaussian, so that the two agree to the last bit on the same input.
            along_rows = np.exp(-np.power(grid_rows - win_row, 2) / width)
            along_cols = np.exp(-np.power(grid_cols - win_col, 2) / width)
            gain = np.multiply.outer(along_rows, along_cols) * eta
            weights += gain[:, :, np.newaxis] * (sample - weights)
        self.weights_ = weights
        return self

    def node_distances(self, X) -> np.ndarray:
        """(n, rows * cols) Euclidean distances from each sample to each node (flat index ``i * cols + j``)."""
        self._check_fitted()
        data = _as_samples("X", X, self.dim)
        return cdist(data, self.weights_.reshape(-1, self.dim))

    def winner(self, x) -> tuple[int, int]:
        """Grid position (i, j) of the best-matching unit of one vector (first node on ties, as MiniSom)."""
        sample = np.asarray(x, dtype=np.float64)
        if sample.shape != (self.dim,):
            raise InvalidArgument("x", f"must be one vector of shape ({self.dim},), not {sample.shape}")
        i, j = self.winners(sample[np.newaxis])[0]
        return int(i), int(j)

    def winners(self, X) -> np.ndarray:
        """(n, 2) grid positions (i, j) of the best-matching units of the rows of X."""
        flat = np.argmin(self.node_distances(X), axis=1)
        return np.stack(np.divmod(flat, self.cols), axis=1)

    def quantization_error(self, X) -> float:
        """Mean Euclidean distance between each sample and its best-matching unit's reference vector."""
        return float(self.node_distances(X).min(axis=1).mean())

    def topographic_error(self, X) -> float:
        """Fraction of samples whose best and second-best matching units are not grid neighbours.

        Neighbours are the 8-neighbourhood (MiniSom's rectangular rule: grid distance > 1.42 is an error, which
        on integer coordinates means a row or column difference above 1).
        """
        best_two = np.argsort(self.node_distances(X), axis=1)[:, :2]
        rows, cols = np.divmod(best_two, self.cols)
        apart = np.maximum(np.abs(rows[:, 0] - rows[:, 1]), np.abs(cols[:, 0] - cols[:, 1]))
        return float(np.mean(apart > 1))


class SOMClassifier:
    """Gesture classifier: a SOM on standardised features, nodes labelled by majority vote, with rejection.

    Seed 001 sec. 2.2: "the selected output unit means the nearest gesture among the previously learned
    gestures". Our reading, where the paper is silent:

    - Features are z-scored with the training mean and standard deviation (scale 1 for constant features),
      because the SNN pulse sums and the motion histograms have unrelated units.
    - A node is *labelled* if it wins at least one training sample; its label is the majority label of the
      samples it wins (ties: the smallest label). A node that wins none takes the label of the nearest
      labelled node (Euclidean distance between reference vectors) but stays marked unlabelled.
    - Rejection: a sample is "unidentified" (label 0) when its distance to the nearest *labelled* node exceeds
      ``threshold_ = reject_factor * quantile(d_train, reject_quantile)``, with d_train the training samples'
      distances to their best-matching units (which are labelled nodes by definition). One global threshold,
      not one per label, because a few takes per gesture give unstable per-label quantiles.
    - :meth:`predict` returns the label of the best-matching unit (labelled or not) unless rejected.
    - Negatives (ours: label 0, a motion that is none of the gestures, e.g. a user's own clip labelled
      none) train the map like any sample and vote like any label, so a node won mostly by negatives is
      labelled 0 and answers "unidentified" for what falls on it (ties: the smallest label, so 0); they
      take no part in the rejection threshold, which stays the gesture samples' (see :meth:`fit`).

    Caveat: when the map has about as many nodes as training samples, the nodes settle on the samples and
    d_train shrinks, so the threshold becomes strict; ``reject_factor`` is the knob.

    Args:
        rows, cols: map size (ours: 6 x 6 = 36 nodes, a few per gesture for 4 gestures and their variants).
        sigma: initial neighbourhood spread in grid units (ours: 1.5, a quarter of the map's side).
        learning_rate: initial learning rate (MiniSom default 0.5).
        num_iteration: single-sample updates (ours: 5000, about 50-100 passes over a dataset's takes).
        reject_quantile: quantile of the training distances the threshold starts from (ours: 0.95).
        reject_factor: multiple of that quantile (ours: 2); ``float("inf")`` disables rejection.
        seed: seed of the SOM (initialisation and sample order).
        feature_weights: optional (d,) positive weights multiplying the standardised features, so that a
            group of many features (e.g. 25 SNN pulse sums) does not outvote a group of few.

    Attributes:
        mean_, scale_: (d,) feature standardisation (scale_ already divided by feature_weights).
        som_: the trained :class:`SOM`.
        classes_: sorted distinct training labels.
        node_labels_: (rows * cols,) label of each node.
        node_labelled_: (rows * cols,) True for nodes that won a training sample.
        node_counts_: (rows * cols, len(classes_)) training samples of each class won by each node.
        threshold_: rejection distance, in standardised feature units.
        n_features_in_: d.
    """

    def __init__(self, rows: int = 6, cols: int = 6, sigma: float = 1.5, learning_rate: float = 0.5,
                 num_iteration: int = 5000, reject_quantile: float = 0.95, reject_factor: float = 2.0,
                 seed: int = 0, feature_weights=None):
        self.feature_weights = feature_weights
        self.rows = rows
        self.cols = cols
        self.sigma = sigma
        self.learning_rate = learning_rate
        self.num_iteration = num_iteration
        self.reject_quantile = reject_quantile
        self.reject_factor = reject_factor
        self.seed = seed

    def _check_params(self) -> None:
        quantile = self.reject_quantile
        if isinstance(quantile, bool) or not isinstance(quantile, (int, float, np.number)) or not 0 < quantile <= 1:
            raise InvalidArgument("reject_quantile", f"must be a number in (0, 1], not {quantile!r}")
        factor = self.reject_factor
        if isinstance(factor, bool) or not isinstance(factor, (int, float, np.number)) or np.isnan(factor) \
                or factor <= 0:
            raise InvalidArgument("reject_factor", f"must be a number > 0 (inf disables rejection), not {factor!r}")
        _check_int("num_iteration", self.num_iteration, 1)

    def fit(self, X, labels) -> "SOMClassifier":
        """Standardise, train the SOM, label its nodes and set the rejection threshold.

        Args:
            X: (n, d) feature vectors (e.g. SNN pulse sums and a motion histogram per take).
            labels: (n,) integer gesture labels 1-4, or 0 for a negative (none of the gestures: e.g. a
                user's clip of another motion). At least one sample must be a gesture.

        Returns:
            self.
        """
        self._check_params()
        features = _as_samples("X", X, np.shape(X)[1] if np.ndim(X) == 2 and np.shape(X)[1] else -1)
        targets = np.asarray(labels)
        if targets.shape != (len(features),):
            raise InvalidArgument("labels", f"must have shape ({len(features)},) like the rows of X, not {targets.shape}")
        if not np.issubdtype(targets.dtype, np.integer):
            if not np.issubdtype(targets.dtype, np.floating) or not np.all(targets == np.round(targets)):
                raise InvalidArgument("labels", "must be whole numbers (gesture 1-4)")
        targets = targets.astype(np.int64)
        if np.any(targets < UNIDENTIFIED):
            raise InvalidArgument("labels", f"must be >= {UNIDENTIFIED} (gestures 1-4; {UNIDENTIFIED}: none of them), "
                                            f"not {targets.min()}")
        if not np.any(targets > UNIDENTIFIED):
            raise InvalidArgument("labels", "must hold at least one gesture (1-4), not only negatives (0)")

        self.mean_ = features.mean(axis=0)
        std = features.std(axis=0)
        self.scale_ = np.where(std > 0, std, 1.0)
        self.n_features_in_ = features.shape[1]
        if self.feature_weights is not None:
            weights = np.asarray(self.feature_weights, dtype=float)
            if weights.shape != (self.n_features_in_,) or not np.all(np.isfinite(weights)) or np.any(weights <= 0):
                raise InvalidArgument("feature_weights", f"must be {self.n_features_in_} finite numbers > 0")
            # A weight w multiplies a standardised feature, i.e. divides its scale.
            self.scale_ = self.scale_ / weights
        standardized = (features - self.mean_) / self.scale_
        self.som_ = SOM(self.rows, self.cols, self.n_features_in_, sigma=self.sigma,
                        learning_rate=self.learning_rate, seed=self.seed).fit(standardized, self.num_iteration)

        self.classes_, class_index = np.unique(targets, return_inverse=True)
        distances = self.som_.node_distances(standardized)
        best = np.argmin(distances, axis=1)
        n_nodes = self.rows * self.cols
        counts = np.zeros((n_nodes, len(self.classes_)), dtype=np.int64)
        np.add.at(counts, (best, class_index.reshape(-1)), 1)
        self.node_counts_ = counts
        self.node_labelled_ = counts.sum(axis=1) > 0
        majority = self.classes_[np.argmax(counts, axis=1)]  # argmax: first (smallest) label on ties
        codebook = self.som_.weights_.reshape(n_nodes, -1)
        labelled = np.flatnonzero(self.node_labelled_)
        nearest_labelled = labelled[np.argmin(cdist(codebook, codebook[labelled]), axis=1)]
        self.node_labels_ = np.where(self.node_labelled_, majority, majority[nearest_labelled])
        # The threshold comes from the gesture samples alone: negatives may lie anywhere (they win nodes of
        # their own, labelled 0, rather than widening the gestures' acceptance radius).
        gestures = targets > UNIDENTIFIED
        train_distance = distances[np.flatnonzero(gestures), best[gestures]]
        self.threshold_ = float(self.reject_factor * np.quantile(train_distance, self.reject_quantile)) \
            if np.isfinite(self.reject_factor) else float("inf")
        return self

    def _standardized(self, X) -> np.ndarray:
        if not hasattr(self, "som_"):
            raise InvalidArgument("X", "cannot be classified before fit() was called")
        return (_as_samples("X", X, self.n_features_in_) - self.mean_) / self.scale_

    def _node_distances(self, X) -> np.ndarray:
        standardized = self._standardized(X)  # first: it reports a missing fit()
        return self.som_.node_distances(standardized)

    def predict_nodes(self, X) -> np.ndarray:
        """(n,) flat index ``i * cols + j`` of each sample's best-matching unit (the knowledge database key)."""
        return np.argmin(self._node_distances(X), axis=1)

    def distances(self, X) -> np.ndarray:
        """(n,) distance (standardised units) from each sample to the nearest labelled node; > threshold_ rejects."""
        return self._node_distances(X)[:, self.node_labelled_].min(axis=1)

    def predict(self, X) -> np.ndarray:
        """(n,) gesture label of each sample's best-matching unit, or 0 (unidentified) beyond ``threshold_``."""
        node_distances = self._node_distances(X)
        labels = self.node_labels_[np.argmin(node_distances, axis=1)]
        far = node_distances[:, self.node_labelled_].min(axis=1) > self.threshold_
        return np.where(far, UNIDENTIFIED, labels)


class SOMCommittee:
    """A committee of :class:`SOMClassifier` maps fitted on the same samples, each from its own seed, that
    votes: the verdict no longer hangs on one map's random initialisation and sample order (ours; seed 001
    uses one SOM).

    Member m (0-based) has the seed ``seed * members + m``, so the committee of seed s holds other maps
    than the committee of seed s + 1, and member 0 of seed 0 is the single SOM of seed 0. Every member sees
    the same standardised features (the same mean, scale and weights) and sets its own rejection threshold.

    - :meth:`predict`: each member names a label (its node's, or 0 beyond its threshold); the committee
      answers the label named most often, the smallest label on ties, so a tie between a gesture and
      "unidentified" stays unidentified.
    - The node (:meth:`predict_nodes`, the knowledge database's key), :meth:`distances` and the map's
      attributes (``rows``, ``cols``, ``node_labels_``, ``threshold_``, ...) are member 0's: one map names the
      nodes, as with a single SOM.

    Args:
        members: number of maps (>= 1; 1 is one SOMClassifier of ``seed``).
        seed: the committee's seed (see above).
        **som: the other SOMClassifier arguments (rows, cols, sigma, ..., feature_weights), the same for
            every member.

    Attributes:
        members_: the fitted SOMClassifier of each member.
    """

    def __init__(self, members: int = 7, seed: int = 0, **som):
        self.members = members
        self.seed = seed
        self.som_kwargs = som

    def member_seeds(self) -> list[int]:
        """The seed of each member: ``seed * members + m``."""
        members = _check_int("members", self.members, 1)
        seed = _check_int("seed", self.seed, 0)
        return [seed * members + m for m in range(members)]

    def fit(self, X, labels) -> "SOMCommittee":
        """Fits every member on the same samples (SOMClassifier.fit's arguments)."""
        self.members_ = [SOMClassifier(seed=seed, **self.som_kwargs).fit(X, labels) for seed in self.member_seeds()]
        return self

    def _first(self) -> SOMClassifier:
        if not hasattr(self, "members_"):
            raise InvalidArgument("X", "cannot be classified before fit() was called")
        return self.members_[0]

    def __getattr__(self, name: str):
        # The map's attributes (rows, cols, node_labels_, threshold_, som_, mean_, ...) are member 0's.
        if name.startswith("__") or name in ("members_", "members", "seed", "som_kwargs"):
            raise AttributeError(name)
        return getattr(self._first(), name)

    def votes(self, X) -> np.ndarray:
        """(members, n) the label each member names for each sample (0: unidentified): each member's
        SOMClassifier.predict, computed with one distance matrix over every member's nodes (the members
        share the standardisation: the same samples and weights give the same mean and scale)."""
        first = self._first()
        standardized = first._standardized(X)
        members = self.members_
        nodes = first.rows * first.cols
        codebook = np.vstack([member.som_.weights_.reshape(nodes, -1) for member in members])
        distances = cdist(standardized, codebook).reshape(len(standardized), len(members), nodes)
        node_labels = np.stack([member.node_labels_ for member in members])          # (members, nodes)
        labelled = np.stack([member.node_labelled_ for member in members])
        thresholds = np.array([member.threshold_ for member in members])
        best = np.argmin(distances, axis=2)                                           # (n, members)
        labels = np.take_along_axis(node_labels[None], best[:, :, None], axis=2)[:, :, 0]
        far = np.where(labelled[None], distances, np.inf).min(axis=2) > thresholds[None]
        return np.where(far, UNIDENTIFIED, labels).T

    def predict(self, X) -> np.ndarray:
        """(n,) the label named by most members (ties: the smallest label; 0 is unidentified)."""
        votes = self.votes(X)
        labels = np.union1d(self.members_[0].classes_, [UNIDENTIFIED])
        counts = (votes[:, :, None] == labels[None, None, :]).sum(axis=0)  # (n, labels)
        return labels[np.argmax(counts, axis=1)]  # argmax: the first (smallest) label on ties

    def predict_nodes(self, X) -> np.ndarray:
        """(n,) member 0's best-matching unit of each sample (SOMClassifier.predict_nodes)."""
        return self._first().predict_nodes(X)

    def distances(self, X) -> np.ndarray:
        """(n,) member 0's distance to its nearest labelled node (SOMClassifier.distances)."""
        return self._first().distances(X)
