"""General Regression Neural Network: the visuo-motor map from image features to joint angles (numpy/scipy only).

Seed 000 (Nope et al.), section 2.2.3: "The visual-motor map was built through the generalized regression
neural networks with a value of one in the smoothing parameter." A GRNN (Specht 1991, "A general regression
neural network", IEEE Trans. Neural Networks 2(6)) keeps every training pair (x_i, y_i) as a pattern unit and
predicts the kernel-weighted mean of the targets (the Nadaraya-Watson estimator)::

    w_i(x) = exp(-||x - x_i||^2 / (2 sigma^2))          (Specht's Eq. 5 with D_i^2 = ||x - x_i||^2)
    y(x)   = sum_i w_i(x) y_i / sum_i w_i(x)

with sigma the smoothing parameter (seed 000: 1). The features are z-scored with the training mean and
standard deviation first (``standardize=True``), so that sigma = 1 means "one standard deviation" for every
feature whatever its unit; the paper does not say whether it scaled its histograms.

Numerics. The weights are computed relative to the nearest training sample: with d_min^2 the smallest squared
distance, ``w_i = exp(-(||x - x_i||^2 - d_min^2) / (2 sigma^2))``. The common factor exp(-d_min^2 / 2 sigma^2)
cancels in the ratio, the largest weight is exactly 1, and a query far from every sample still gets the mean
of its nearest samples' targets instead of 0 / 0. Squared distances are summed from differences (scipy's
``cdist``), never from ``|x|^2 + |x_i|^2 - 2 x.x_i``, whose cancellation would cost digits for far queries.

Two evaluation paths give the same numbers (see :class:`GRNN`): a dense chunked one over all samples, and a
truncated one that visits, through a scipy ``cKDTree``, only the samples whose weight relative to the largest
is at least exp(-cutoff^2 / 2) (1.3e-14 for cutoff 8).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import scipy.sparse
from scipy.spatial import cKDTree
from scipy.spatial.distance import cdist

from gest_drake.errors import InvalidArgument

# The smoothing parameter sigma of the GRNN: "a value of one in the smoothing parameter" (seed 000, sec. 2.2.3).
PAPER_SIGMA = 1.0

# Dense path: at most this many query-by-sample distances per chunk (8 MB of float64), so that memory stays
# bounded for any number of queries while each chunk is still one large vectorised operation.
_DENSE_CHUNK_ELEMENTS = 1 << 20
# Truncated path: queries per cKDTree call, bounding the (query, neighbour) pairs held at once.
_TREE_CHUNK_ROWS = 512
# Relative margin on the ball radius so that the nearest sample (whose distance defines the radius) is always
# inside the ball despite rounding in the tree's own distance computation.
_RADIUS_MARGIN = 1e-9
# method="auto" (see GRNN), a rule read off measurements on 5000 samples x 3000 queries (Gaussian clouds and
# unions of 48 smooth curves, z-scored, d = 4..48, sigma = 0.05..1): the truncated path is taken only up to
# this many features. Beyond, the tree lost to the dense pass on Gaussian clouds even with 0.02% of the samples
# in the ball (KD-trees degrade with dimension), though it won 2-5x on the curves at sigma <= 0.2; at the
# paper's sigma = 1 it lost 10-30x everywhere (most samples lie in the ball) ...
_TREE_MAX_FEATURES = 8
# ... with at least this many training samples (ours, not measured: below, a dense pass costs little anyway) ...
_TREE_MIN_SAMPLES = 2000
# ... and only if a probe of the queries finds, on average, at most this fraction of the samples in the ball
# (measured: at 1.2-1.5% the tree was 4x faster in 4-D but 1.6x slower in 8-D; at 0.1-0.2%, 2-4x faster).
_TREE_MAX_BALL_FRACTION = 0.005
# Number of query rows probed for that fraction (evenly spaced through the queries: deterministic).
_TREE_PROBE_ROWS = 32

METHODS = ("auto", "dense", "tree")
# Lowest exponent passed to exp (see _kernel_average).
_EXP_FLOOR = -700.0


def _as_finite_matrix(name: str, value, *, allow_1d: bool = False) -> np.ndarray:
    """``value`` as a finite float64 array of shape (n, k) (or (n,) if ``allow_1d``), else InvalidArgument."""
    try:
        array = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise InvalidArgument(name, "must be an array of numbers") from None
    if array.ndim != 2 and not (allow_1d and array.ndim == 1):
        shape = "(n_samples, n_outputs) or (n_samples,)" if allow_1d else "(n_samples, n_features)"
        raise InvalidArgument(name, f"must have shape {shape}, not {array.shape}")
    if array.shape[0] == 0:
        raise InvalidArgument(name, "must have at least one row")
    if array.ndim == 2 and array.shape[1] == 0:
        raise InvalidArgument(name, "must have at least one column")
    if not np.all(np.isfinite(array)):
        raise InvalidArgument(name, "must be finite (it has NaN or infinite values)")
    return array


def check_positive(name: str, value) -> float:
    """``value`` as a finite positive float, else InvalidArgument."""
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise InvalidArgument(name, f"must be a number, not {value!r}") from None
    if not np.isfinite(number) or number <= 0:
        raise InvalidArgument(name, f"must be a finite number > 0, not {value!r}")
    return number


def _inverse_two_sigma_squared(sigma: float) -> np.float64:
    """1 / (2 sigma^2), +inf (not an error) when it overflows for a tiny sigma."""
    with np.errstate(over="ignore"):
        return np.float64(0.5) / np.float64(sigma) / np.float64(sigma)


def _kernel_average(sq_dist: np.ndarray, targets: np.ndarray, sigma: float) -> np.ndarray:
    """Nadaraya-Watson average of ``targets`` (n, k) with weights from squared distances (m, n), in place.

    Each row of ``sq_dist`` is shifted by its minimum first, so the largest weight of a row is exactly 1.
    """
    sq_dist -= sq_dist.min(axis=1, keepdims=True)
    inverse = _inverse_two_sigma_squared(sigma)
    if np.isfinite(inverse):
        sq_dist *= -inverse
        # exp underflows below -708 and numpy's exp is ~10x slower there; exp(-700) = 1e-304 instead of a
        # smaller number changes a prediction by < n * 1e-304 relative (the largest weight is 1).
        np.maximum(sq_dist, _EXP_FLOOR, out=sq_dist)
        weights = np.exp(sq_dist, out=sq_dist)
    else:  # sigma so small that 1 / (2 sigma^2) overflows: only the nearest samples (shifted distance 0) count
        weights = (sq_dist == 0.0).astype(np.float64)
    return (weights @ targets) / weights.sum(axis=1, keepdims=True)


def _shifted_weight_sparse(
    tree: cKDTree, train: np.ndarray, queries: np.ndarray, sigma: float, cutoff: float
) -> scipy.sparse.csr_matrix:
    """Sparse (m, n) matrix of the weights (largest of each row = 1) of the samples within the truncation ball.

    The ball of a query with nearest distance d_min has radius sqrt(d_min^2 + (cutoff sigma)^2): a sample
    outside it has ``||x - x_i||^2 - d_min^2 > (cutoff sigma)^2``, i.e. a relative weight below exp(-cutoff^2/2).
    """
    nearest, _ = tree.query(queries, k=1)
    radius = np.sqrt(nearest**2 + (cutoff * sigma) ** 2) * (1.0 + _RADIUS_MARGIN)
    neighbours = tree.query_ball_point(queries, radius)
    counts = np.fromiter((len(row) for row in neighbours), dtype=np.int64, count=len(neighbours))
    columns = np.fromiter((j for row in neighbours for j in row), dtype=np.int64, count=int(counts.sum()))
    rows = np.repeat(np.arange(len(queries)), counts)
    diff = queries[rows] - train[columns]
    sq_dist = np.einsum("ij,ij->i", diff, diff)
    starts = np.concatenate(([0], np.cumsum(counts)[:-1]))
    sq_dist -= np.repeat(np.minimum.reduceat(sq_dist, starts), counts)
    inverse = _inverse_two_sigma_squared(sigma)
    if np.isfinite(inverse):
        weights = np.exp(np.maximum(-inverse * sq_dist, _EXP_FLOOR))
    else:
        weights = (sq_dist == 0.0).astype(np.float64)
    indptr = np.concatenate(([0], np.cumsum(counts)))
    return scipy.sparse.csr_matrix((weights, columns, indptr), shape=(len(queries), len(train)))


class GRNN:
    """General Regression Neural Network (Specht 1991), a Nadaraya-Watson kernel regressor.

    Prediction for a query x: ``sum_i w_i y_i / sum_i w_i`` with ``w_i = exp(-||z - z_i||^2 / (2 sigma^2))``,
    where z are the (standardised) features. See the module docstring for the numerics.

    Evaluation paths (``method``):

    - ``"dense"``: all training samples, exact (only rounding error), in chunks of queries.
    - ``"tree"``: only the samples within the truncation ball (relative weight >= exp(-cutoff^2 / 2)), found
      with a cKDTree. Each dropped weight is below exp(-cutoff^2 / 2) times the largest, so the relative change
      of a prediction is at most n * exp(-cutoff^2 / 2) (n the number of samples) and, on real data, far less.
    - ``"auto"`` (default): the tree only where it pays, measured on 5000 samples x 3000 queries (see
      module constants): low dimension (<= 8 features), many samples (>= 2000), and a probe of 32 queries
      finding on average <= 0.5% of the samples in their truncation balls. KD-trees
      degrade in high dimension, and with the paper's sigma = 1 on z-scored features the ball holds most of
      the samples, so 36- or 48-dimensional histograms take the dense path.

    Args:
        sigma: smoothing parameter, in standard deviations of the features if ``standardize`` (seed 000,
            sec. 2.2.3: 1).
        standardize: z-score each feature with the training mean and standard deviation (features with
            standard deviation 0 keep scale 1). Ours: the paper does not say; it makes sigma unit-free.
        cutoff: truncation radius of the ``"tree"`` path in units of sigma (8: dropped weights < 1.3e-14).
        method: ``"auto"``, ``"dense"`` or ``"tree"`` (same predictions up to the truncation bound).

    Attributes:
        X_: (n, d) training features, standardised if ``standardize``.
        Y_: (n, k) training targets.
        mean_: (d,) feature means subtracted before the distance (zeros if not ``standardize``).
        scale_: (d,) feature scales divided by (ones if not ``standardize``).
        n_features_in_: d.
    """

    def __init__(self, sigma: float = PAPER_SIGMA, standardize: bool = True, cutoff: float = 8.0,
                 method: str = "auto"):
        self.sigma = sigma
        self.standardize = standardize
        self.cutoff = cutoff
        self.method = method

    def _check_params(self) -> tuple[float, float]:
        sigma = check_positive("sigma", self.sigma)
        cutoff = check_positive("cutoff", self.cutoff)
        if self.method not in METHODS:
            raise InvalidArgument("method", f"must be one of {', '.join(METHODS)}, not {self.method!r}")
        return sigma, cutoff

    def fit(self, X, Y) -> "GRNN":
        """Store the training pairs (a GRNN's "training" is memorisation) and the feature scaling.

        Args:
            X: (n, d) features, finite.
            Y: (n, k) targets (or (n,): then :meth:`predict` returns (m,)), finite.

        Returns:
            self.
        """
        self._check_params()
        features = _as_finite_matrix("X", X)
        targets = _as_finite_matrix("Y", Y, allow_1d=True)
        if targets.shape[0] != features.shape[0]:
            raise InvalidArgument("Y", f"must have one row per row of X ({features.shape[0]}), not {targets.shape[0]}")
        self._targets_1d = targets.ndim == 1
        if self.standardize:
            self.mean_ = features.mean(axis=0)
            std = features.std(axis=0)
            # A constant feature carries no information; scale 1 keeps it at 0 instead of dividing by 0.
            self.scale_ = np.where(std > 0, std, 1.0)
        else:
            self.mean_ = np.zeros(features.shape[1])
            self.scale_ = np.ones(features.shape[1])
        self.X_ = (features - self.mean_) / self.scale_
        self.Y_ = targets.reshape(len(targets), -1).copy()
        self.n_features_in_ = features.shape[1]
        self._tree = None
        return self

    def restore(self, X_: np.ndarray, Y_: np.ndarray, mean_: np.ndarray, scale_: np.ndarray) -> "GRNN":
        """Sets the learned state of an earlier :meth:`fit` (``X_`` already standardised), e.g. read from a
        file, so the GRNN predicts bit for bit what the fitted one did. Returns self.

        Raises:
            InvalidArgument: arrays that do not fit together, non-finite values or non-positive scales.
        """
        self._check_params()
        X_, Y_ = _as_finite_matrix("X_", X_), _as_finite_matrix("Y_", Y_)
        mean_, scale_ = (np.asarray(a, dtype=float) for a in (mean_, scale_))
        if len(Y_) != len(X_):
            raise InvalidArgument("Y_", f"must have one row per row of X_ ({len(X_)}), not {len(Y_)}")
        for name, value in (("mean_", mean_), ("scale_", scale_)):
            if value.shape != (X_.shape[1],) or not np.all(np.isfinite(value)):
                raise InvalidArgument(name, f"must be {X_.shape[1]} finite numbers, not shape {value.shape}")
        if np.any(scale_ <= 0):
            raise InvalidArgument("scale_", "must be positive")
        self.X_, self.Y_, self.mean_, self.scale_ = X_, Y_, mean_, scale_
        self.n_features_in_ = X_.shape[1]
        self._targets_1d = False
        self._tree = None
        return self

    def _check_fitted(self) -> None:
        if not hasattr(self, "X_"):
            raise InvalidArgument("X", "cannot be predicted before fit() was called")

    def transform_features(self, X) -> np.ndarray:
        """Features as the kernel sees them: ``(X - mean_) / scale_``, validated, shape (m, d)."""
        self._check_fitted()
        features = _as_finite_matrix("X", X)
        if features.shape[1] != self.n_features_in_:
            raise InvalidArgument("X", f"must have {self.n_features_in_} features (columns), not {features.shape[1]}")
        return (features - self.mean_) / self.scale_

    def _tree_index(self) -> cKDTree:
        if self._tree is None:
            self._tree = cKDTree(self.X_)
        return self._tree

    def chosen_method(self, X) -> str:
        """The path (``"dense"`` or ``"tree"``) :meth:`predict` takes for these queries."""
        sigma, cutoff = self._check_params()
        return self._choose(self.transform_features(X), sigma, cutoff)

    def _choose(self, queries: np.ndarray, sigma: float, cutoff: float) -> str:
        if self.method != "auto":
            return self.method
        n_samples, n_features = self.X_.shape
        if n_features > _TREE_MAX_FEATURES or n_samples < _TREE_MIN_SAMPLES:
            return "dense"
        # Exact in-ball counts of a few evenly spaced query rows (one small dense pass, no tree needed yet).
        probe = queries[np.linspace(0, len(queries) - 1, min(_TREE_PROBE_ROWS, len(queries))).astype(int)]
        sq_dist = cdist(probe, self.X_, "sqeuclidean")
        sq_dist -= sq_dist.min(axis=1, keepdims=True)
        in_ball = np.count_nonzero(sq_dist <= (cutoff * sigma) ** 2, axis=1)
        return "tree" if in_ball.mean() <= _TREE_MAX_BALL_FRACTION * n_samples else "dense"

    def predict(self, X) -> np.ndarray:
        """Kernel-weighted mean of the training targets for each query row.

        Args:
            X: (m, d) features, finite.

        Returns:
            (m, k) predictions ((m,) if fitted with 1-D targets).
        """
        sigma, cutoff = self._check_params()
        queries = self.transform_features(X)
        if self._choose(queries, sigma, cutoff) == "tree":
            prediction = self._predict_tree(queries, sigma, cutoff)
        else:
            prediction = self._predict_dense(queries, sigma)
        return prediction[:, 0] if self._targets_1d else prediction

    def _predict_dense(self, queries: np.ndarray, sigma: float) -> np.ndarray:
        prediction = np.empty((len(queries), self.Y_.shape[1]))
        rows = max(1, _DENSE_CHUNK_ELEMENTS // len(self.X_))
        for start in range(0, len(queries), rows):
            chunk = slice(start, start + rows)
            prediction[chunk] = _kernel_average(cdist(queries[chunk], self.X_, "sqeuclidean"), self.Y_, sigma)
        return prediction

    def _predict_tree(self, queries: np.ndarray, sigma: float, cutoff: float) -> np.ndarray:
        prediction = np.empty((len(queries), self.Y_.shape[1]))
        tree = self._tree_index()
        for start in range(0, len(queries), _TREE_CHUNK_ROWS):
            chunk = slice(start, start + _TREE_CHUNK_ROWS)
            weights = _shifted_weight_sparse(tree, self.X_, queries[chunk], sigma, cutoff)
            prediction[chunk] = (weights @ self.Y_) / np.asarray(weights.sum(axis=1))
        return prediction


def group_kfold_indices(groups, n_splits: int = 5) -> list[tuple[np.ndarray, np.ndarray]]:
    """Deterministic grouped K-fold: (train, test) index arrays with every group wholly in one test fold.

    Groups are dealt, largest first (ties: in order of first appearance), to the fold with the fewest samples so
    far (ties: lowest fold), like scikit-learn's ``GroupKFold``; no randomness.

    Args:
        groups: (n,) group id of each sample (e.g. the take a frame comes from); any hashable values numpy
            can sort.
        n_splits: number of folds, 2 <= n_splits <= number of distinct groups.

    Returns:
        ``n_splits`` pairs ``(train_indices, test_indices)``, both sorted.
    """
    labels = np.asarray(groups)
    if labels.ndim != 1 or len(labels) == 0:
        raise InvalidArgument("groups", f"must be a non-empty 1-D array of group ids, not shape {labels.shape}")
    if isinstance(n_splits, bool) or not isinstance(n_splits, (int, np.integer)) or n_splits < 2:
        raise InvalidArgument("n_splits", f"must be an integer >= 2, not {n_splits!r}")
    unique, first_seen, inverse, sizes = np.unique(labels, return_index=True, return_inverse=True,
                                                   return_counts=True)
    if len(unique) < n_splits:
        raise InvalidArgument("n_splits", f"must be at most the number of distinct groups ({len(unique)}), "
                                          f"not {n_splits}")
    # Largest groups first; equal sizes in order of first appearance (lexsort: last key is primary).
    order = np.lexsort((first_seen, -sizes))
    fold_of_group = np.empty(len(unique), dtype=np.int64)
    fold_sizes = np.zeros(n_splits, dtype=np.int64)
    for group in order:  # one step per group (a take), not per sample
        fold = int(np.argmin(fold_sizes))
        fold_of_group[group] = fold
        fold_sizes[fold] += sizes[group]
    fold_of_sample = fold_of_group[inverse.reshape(-1)]
    everything = np.arange(len(labels))
    return [(everything[fold_of_sample != fold], everything[fold_of_sample == fold]) for fold in range(n_splits)]


def select_sigma(
    X, Y, sigmas: Sequence[float], groups, n_splits: int = 5, standardize: bool = True
) -> tuple[float, dict[float, float]]:
    """Pick the GRNN smoothing parameter by grouped K-fold cross-validation.

    Each fold fits a GRNN (with ``standardize``; the scaling comes from the training folds only) and predicts
    the held-out groups exactly (dense path). The score of a sigma is the mean squared error over all
    held-out samples and all outputs. Frames of one take must share a group id, so that a take never sits in
    both a training and a test fold (neighbouring frames would otherwise make the smallest sigma look best).

    Args:
        X: (n, d) features.
        Y: (n, k) or (n,) targets.
        sigmas: candidate smoothing parameters (> 0).
        groups: (n,) group id per sample (see :func:`group_kfold_indices`).
        n_splits: number of folds.
        standardize: as :class:`GRNN`.

    Returns:
        ``(best_sigma, scores)``: the sigma with the lowest score (ties: the smallest sigma) and
        ``{sigma: mean squared error}`` for every candidate.
    """
    features = _as_finite_matrix("X", X)
    targets = _as_finite_matrix("Y", Y, allow_1d=True)
    targets = targets.reshape(len(targets), -1)
    if len(targets) != len(features):
        raise InvalidArgument("Y", f"must have one row per row of X ({len(features)}), not {len(targets)}")
    candidates = [check_positive("sigmas", s) for s in np.atleast_1d(np.asarray(sigmas, dtype=object))]
    if not candidates:
        raise InvalidArgument("sigmas", "must hold at least one candidate")
    if len(np.asarray(groups)) != len(features):
        raise InvalidArgument("groups", f"must have one id per row of X ({len(features)}), not {len(np.asarray(groups))}")
    squared_error = np.zeros(len(candidates))
    for train, test in group_kfold_indices(groups, n_splits):
        model = GRNN(standardize=standardize).fit(features[train], targets[train])
        queries = model.transform_features(features[test])
        # One distance matrix per chunk of held-out rows serves every candidate sigma.
        rows = max(1, _DENSE_CHUNK_ELEMENTS // len(train))
        for start in range(0, len(test), rows):
            chunk = slice(start, start + rows)
            sq_dist = cdist(queries[chunk], model.X_, "sqeuclidean")
            truth = targets[test][chunk]
            for index, sigma in enumerate(candidates):
                prediction = _kernel_average(sq_dist.copy(), model.Y_, sigma)
                squared_error[index] += np.sum((prediction - truth) ** 2)
    mse = squared_error / targets.size
    scores = {sigma: float(score) for sigma, score in zip(candidates, mse)}
    best = min(scores, key=lambda s: (scores[s], s))
    return best, scores
