"""Imitation quality indicators (seed 000, sec. 2.3.2, Table 1) and the poll tables (Tables 2-3).

Seed 000 follows the end effector's path and scores "the percentile adjustment to certain geometric shapes
of the trajectory": gesture 1 (greeting) "two parables (two way movements) where the dependent variable
is the Y axes. Although the parables are different, they can coincide"; gesture 2 (fanning) two parabolas
with X dependent; gesture 3 (rotating) an ellipse; gesture 4 (closer/away) "the change in time of the
hand size could approximate to a Gaussian curve". The paper gives no formula; "percent adjustment" is
read as 100 x R^2 of the best fit, clipped to [0, 100] (../DESIGN.md, "Indicators"). Exact definitions:

Greeting and fanning (:func:`greeting_indicator`, :func:`fanning_indicator`). With u the independent and
v the dependent coordinate (greeting: u = x, v = y, i.e. ``y = c0 + c1 x + c2 x^2``; fanning: u = y,
v = x), the path is split into *strokes* at every turning point of u: a local extremum of u(t) that
stands out by at least ``turning_prominence`` x (max u - min u) (scipy.signal.find_peaks prominence, so
that noise wiggles, whose prominence is the noise amplitude, make no stroke). One back-and-forth cycle
is two strokes, the paper's "two parabolas (two way movements)"; a path of several cycles gives a stroke
per one-way movement, each fitted by its own parabola (the paper: the parabolas differ, but may
coincide). A turning point's sample starts the next stroke, so the strokes partition the path; strokes
shorter than ``min_stroke_points`` are left out (a parabola through 3 points is exact and says nothing).
Each stroke k is fitted by least squares (numpy.polynomial.Polynomial.fit), and::

    R^2 = 1 - sum_k SS_res,k / sum_k SS_tot,k,   SS_tot,k = sum_{i in k} (v_i - mean_k v)^2.

This pooled R^2 is the R^2 of the piecewise model as a whole (its null model is one constant per stroke),
equal to the usual R^2 for one stroke. Unlike the point-weighted mean of per-stroke R^2 it weights a
stroke by its variation, so a short, nearly flat stroke (whose own R^2 is mostly noise) cannot drag the
score down. Properties worth knowing: R^2 is invariant to scaling u and v, so an axis-aligned ellipse
(or circle) traced at constant angular speed, split into its two halves, scores
``100 (8 / (9 pi^2)) / (1/2 - 4/pi^2) = 95.09`` (a half ellipse is nearly a parabola); a rotated ellipse
scores more (its linear part is explained). A straight, tilted line is a degenerate parabola and scores
100; a path whose v never varies has SS_tot = 0 and scores 0 (reason given).

Rotating (:func:`rotating_indicator`). An ellipse fitted by geometric (orthogonal) distance:
scipy.optimize.least_squares over (centre, semi-axes, angle) with the residuals the signed orthogonal
distances d_i of the points (foot points by Eberly's robust bisection, vectorised) and their analytic
Jacobian (envelope theorem), initialised by the ellipse-specific algebraic fit of Fitzgibbon et al.
(Halir & Flusser's stable form), the semi-axes bounded by ``max_semi_axis_to_extent``. The score is::

    R^2 = 1 - sum_i d_i^2 / SS_line,   SS_line = sum_i (distance of p_i to the principal-axis line)^2
                                              = n * (smallest eigenvalue of the points' covariance).

The null model is the best line, not the centroid: a line segment is a degenerate ellipse (minor axis
0), so ``1 - sum d^2 / sum ||p - mean||^2`` scores a straight path about 100. Against the line, an exact
ellipse scores 100, an exact line 0 (collinear, reason given), and a noisy line about
``100 * 2 / pi = 63.7`` (the best flat ellipse runs a branch at distance b = E|e| on each side of the
line, leaving residuals |e| - b: 1 - Var|e| / E[e^2] = 2/pi for Gaussian noise e), while a circle of radius r
with noise sd sigma scores about ``100 (1 - 2 sigma^2 / r^2)``. Both sums are also kept
(:class:`EllipseFit`), ``centroid_ss`` too, so the centroid-based ratio can be computed if wanted.
Shape only: an arc swept back and forth lies on an ellipse as exactly as a full turn does (a waving
hand's arc scores 100); ``EllipseFit.coverage``, the share of the ellipse's phase the points visit, tells
them apart and is left out of the score (seed 000 scores the shape).

Closer/away (:func:`closer_away_indicator`). The hand's apparent size is taken as the square root of its
apparent area (``hand_area_px``): a length proportional to 1 / depth, and variance-stabilised (the
segmentation error of the area grows with the contour, i.e. with sqrt(area), so the error of sqrt(area)
is about constant and plain least squares fits it fairly). The series is split into approach-and-retreat
cycles at every valley of the size (find_peaks of -size, prominence ``peak_prominence`` x the size range;
the valley's sample starts the next cycle), so a recording that starts or ends near the hand's closest
point begins or ends with a half cycle (splitting only between consecutive peaks folded that half cycle
into the next one, a valley and a peak that no one Gaussian fits: the demonstrator's own hand scored 75
on the default dataset, 98 with the valleys), and each cycle of at least
``min_cycle_points`` samples is fitted by scipy.optimize.curve_fit with
``s(t) = a + b exp(-(t - t0)^2 / (2 w^2))`` (b >= 0, w > 0, t0 within the cycle's span widened by half
its duration so that a half cycle at the recording's edge still fits). R^2 is pooled over the cycles as
for the parabolas.

Degenerate input: malformed arguments (wrong shape, NaN or infinite values, fewer than ``min_points``
samples, non-increasing times, negative areas) raise :class:`~gest_drake.errors.InvalidArgument`.
Well-formed but shapeless input (a path that does not move, collinear points for the ellipse, a hand
size that never changes) gives a score of 0 with the ``reason`` filled in: the automated observer scores
a robot that did not move as 0 rather than stopping the evaluation. Scores are never NaN.

Poll tables: :func:`confusion_table` counts (executed gesture x identified gesture, plus an
"unidentified" column), :func:`row_percentages` turns counts into Table 2's row percentages, and
:func:`recognition_rates` gives its diagonal. Seed 000's Table 3 is the second poll question ("did the
robot imitate the gesture?", YES rates). The paper's figures and which gesture each indicator scores
live in the gesture registry, gest_drake.core.gestures (which dispatches: ``indicator(gesture, ...)``).
"""

from __future__ import annotations

import numbers
import warnings
from dataclasses import dataclass

import numpy as np
import scipy.optimize
import scipy.signal
from numpy.polynomial import Polynomial
from numpy.polynomial import polynomial as power_series

from gest_drake.errors import InvalidArgument

# Below this fraction of the coordinates' magnitude a spread counts as none (floating point, not physics).
_RELATIVE_TOLERANCE = 1e-12


@dataclass(frozen=True)
class IndicatorConfig:
    """Segmentation and validation settings of the indicators (not given by seed 000 sec. 2.3.2; ours).

    Set fields by keyword; every indicator takes one (``None``: these defaults).
    """

    # Fewest samples a path (or size series) may have. A parabola needs 3, an ellipse 5, a Gaussian 4;
    # 6 leaves at least one redundant sample for the ellipse, the most demanding shape.
    min_points: int = 6
    # A turning point of the independent coordinate must stand out (find_peaks prominence) by this
    # fraction of that coordinate's extent over the path. Noise extrema have the prominence of the noise
    # (a few percent); real turns of a back-and-forth gesture have close to the full extent. 0.25 keeps
    # a stroke whose amplitude drops to a quarter of the widest one.
    turning_prominence: float = 0.25
    # Strokes with fewer samples are left out: 3 fix a parabola exactly, a 4th is the first check.
    min_stroke_points: int = 4
    # A peak of hand size must stand out by this fraction of the size range (as ``turning_prominence``).
    peak_prominence: float = 0.25
    # Cycles with fewer samples are left out: 4 fix the Gaussian's parameters, a 5th is the first check.
    min_cycle_points: int = 5
    # Largest semi-axis of the rotating indicator's ellipse, as a multiple of the path's extent along its
    # principal axis. Any path that goes at least a quarter of the way round an ellipse satisfies 1.0;
    # without a bound, a nearly straight path drives the fit to ever larger, flatter ellipses (the
    # optimiser wanders towards infinity) that only hug its noise.
    max_semi_axis_to_extent: float = 1.0
    # Evaluations allowed to each nonlinear fit (ellipse, Gaussian); exact shapes need a handful.
    max_evaluations: int = 2000

    def __post_init__(self):
        for name in ("min_points", "min_stroke_points", "min_cycle_points", "max_evaluations"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < 1:
                raise InvalidArgument(name, f"must be an integer >= 1, not {value!r}")
        if self.min_points < 6:
            raise InvalidArgument("min_points", f"must be at least 6 (an ellipse needs 5 points), not {self.min_points}")
        if not (isinstance(self.max_semi_axis_to_extent, numbers.Real) and self.max_semi_axis_to_extent >= 0.5):
            raise InvalidArgument("max_semi_axis_to_extent", f"must be at least 0.5 (an ellipse spans twice its "
                                  f"semi-axis), not {self.max_semi_axis_to_extent!r}")
        for name in ("turning_prominence", "peak_prominence"):
            value = getattr(self, name)
            if not (isinstance(value, numbers.Real) and 0.0 < value < 1.0):
                raise InvalidArgument(name, f"must be a fraction in (0, 1), not {value!r}")


_DEFAULT_CONFIG = IndicatorConfig()


# ----------------------------------------------------------------------------------------------------
# Validation


def indicator_config(config: IndicatorConfig | None) -> IndicatorConfig:
    """``config``, or the defaults for None (InvalidArgument for anything else)."""
    if config is None:
        return _DEFAULT_CONFIG
    if not isinstance(config, IndicatorConfig):
        raise InvalidArgument("config", f"must be an IndicatorConfig or None, not {type(config).__name__}")
    return config


def check_path(path_xy, config: IndicatorConfig) -> np.ndarray:
    """The path as a (T, 2) float array of at least ``config.min_points`` finite points (InvalidArgument)."""
    path = np.asarray(path_xy, dtype=float)
    if path.ndim != 2 or path.shape[1] != 2:
        raise InvalidArgument("path_xy", f"must have shape (T, 2), not {path.shape}")
    if path.shape[0] < config.min_points:
        raise InvalidArgument("path_xy", f"must have at least {config.min_points} points, not {path.shape[0]}")
    if not np.all(np.isfinite(path)):
        raise InvalidArgument("path_xy", "must be finite (it has NaN or infinite values)")
    return path


def _check_series(values, name: str, config: IndicatorConfig) -> np.ndarray:
    series = np.asarray(values, dtype=float)
    if series.ndim != 1:
        raise InvalidArgument(name, f"must have shape (T,), not {series.shape}")
    if series.shape[0] < config.min_points:
        raise InvalidArgument(name, f"must have at least {config.min_points} samples, not {series.shape[0]}")
    if not np.all(np.isfinite(series)):
        raise InvalidArgument(name, "must be finite (it has NaN or infinite values)")
    return series


def _check_times(times, num_samples: int, config: IndicatorConfig) -> np.ndarray:
    if times is None:
        return np.arange(num_samples, dtype=float)
    times = _check_series(times, "times", config)
    if times.shape[0] != num_samples:
        raise InvalidArgument("times", f"must have one time per sample ({num_samples}), not {times.shape[0]}")
    if np.any(np.diff(times) <= 0.0):
        raise InvalidArgument("times", "must be strictly increasing")
    return times


def _is_negligible(spread: float, magnitude: float) -> bool:
    return spread <= _RELATIVE_TOLERANCE * max(1.0, magnitude)


def _score(residual_ss: float, total_ss: float) -> float:
    """100 x (1 - residual / total), clipped to [0, 100]; total must be > 0."""
    return float(np.clip(100.0 * (1.0 - residual_ss / total_ss), 0.0, 100.0))


def _segment_bounds(boundaries: np.ndarray, num_samples: int, min_points: int) -> list[tuple[int, int]]:
    """Half-open segments [start, stop) between boundaries (each boundary starts a segment), long enough."""
    edges = np.concatenate([[0], np.asarray(boundaries, dtype=int), [num_samples]])
    return [(int(a), int(b)) for a, b in zip(edges[:-1], edges[1:]) if b - a >= min_points]


# ----------------------------------------------------------------------------------------------------
# Parabolas (gestures 1 and 2)


@dataclass(frozen=True)
class ParabolaStroke:
    """One one-way movement and its parabola ``v = c0 + c1 u + c2 u^2`` (u independent, v dependent).

    Attributes:
        start: index of the stroke's first sample in the path.
        stop: one past its last sample.
        coefficients: (c0, c1, c2), power series in the raw coordinate u (pixels).
        u_first: u at the stroke's start (its extreme value on that side), where the fitted curve starts.
        u_last: u at the stroke's end, where the fitted curve ends.
        residual_ss: sum of squared residuals of v (px^2).
        total_ss: sum of squared deviations of v from the stroke's mean (px^2).
    """

    start: int
    stop: int
    coefficients: tuple[float, float, float]
    u_first: float
    u_last: float
    residual_ss: float
    total_ss: float


@dataclass(frozen=True)
class ParabolaFit:
    """Result of the greeting (v = y) or fanning (v = x) indicator, see the module doc.

    Attributes:
        dependent_axis: 1 when y = f(x) (greeting), 0 when x = f(y) (fanning).
        strokes: the fitted strokes, in path order.
        residual_ss: sum of the strokes' residual_ss.
        total_ss: sum of the strokes' total_ss.
        score: 100 x (1 - residual_ss / total_ss) clipped to [0, 100]; 0 when ``reason`` is set.
        reason: why the score is 0 without a fit ("" when the fit is meaningful).
    """

    dependent_axis: int
    strokes: tuple[ParabolaStroke, ...]
    residual_ss: float
    total_ss: float
    score: float
    reason: str = ""

    def stroke_curves(self, num: int = 50) -> list[np.ndarray]:
        """Each stroke's fitted parabola as ``num`` points (num, 2), image frame, in the stroke's direction."""
        num = _check_count(num)
        curves = []
        for stroke in self.strokes:
            u = np.linspace(stroke.u_first, stroke.u_last, num)
            v = power_series.polyval(u, stroke.coefficients)
            xy = np.empty((num, 2))
            xy[:, 1 - self.dependent_axis] = u
            xy[:, self.dependent_axis] = v
            curves.append(xy)
        return curves

    def curve(self, num: int = 50) -> np.ndarray:
        """All strokes' fitted parabolas, ``num`` points each, concatenated in path order: (strokes * num, 2)."""
        curves = self.stroke_curves(num)
        return np.concatenate(curves) if curves else np.empty((0, 2))


def _check_count(num) -> int:
    if isinstance(num, bool) or not isinstance(num, numbers.Integral) or num < 2:
        raise InvalidArgument("num", f"must be an integer >= 2, not {num!r}")
    return int(num)


def _turning_points(u: np.ndarray, prominence_fraction: float) -> np.ndarray:
    """Sorted indices of the maxima and minima of u that stand out by the fraction of u's extent."""
    prominence = prominence_fraction * float(np.ptp(u))
    maxima, _ = scipy.signal.find_peaks(u, prominence=prominence)
    minima, _ = scipy.signal.find_peaks(-u, prominence=prominence)
    return np.sort(np.concatenate([maxima, minima]))


def _fit_stroke(u: np.ndarray, v: np.ndarray, start: int, stop: int) -> ParabolaStroke:
    total_ss = float(np.sum((v - v.mean()) ** 2))
    if _is_negligible(float(np.ptp(u)), float(np.max(np.abs(u)))):
        # u does not move in this stroke: no function of u explains v beyond its mean.
        coefficients = (float(v.mean()), 0.0, 0.0)
        residual_ss = total_ss
    else:
        # Polynomial.fit maps u to [-1, 1] before the least squares, which keeps it well conditioned.
        # A stroke whose u takes only two distinct values is rank deficient: least squares still gives the
        # best (minimum-norm) fit, so numpy's RankWarning says nothing the residual does not.
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", np.exceptions.RankWarning)
            parabola = Polynomial.fit(u, v, 2)
        residual_ss = float(np.sum((v - parabola(u)) ** 2))
        raw = np.zeros(3)
        converted = parabola.convert().coef
        raw[: converted.size] = converted
        coefficients = (float(raw[0]), float(raw[1]), float(raw[2]))
    # The curve runs between the stroke's extreme values of u, in the direction of motion.
    rising = u[-1] >= u[0]
    u_first, u_last = (float(u.min()), float(u.max())) if rising else (float(u.max()), float(u.min()))
    return ParabolaStroke(start, stop, coefficients, u_first, u_last, min(residual_ss, total_ss), total_ss)


def _fit_parabolas(path: np.ndarray, dependent_axis: int, config: IndicatorConfig) -> ParabolaFit:
    u = path[:, 1 - dependent_axis]
    v = path[:, dependent_axis]
    magnitude = float(np.max(np.abs(path)))
    if _is_negligible(float(np.max(np.ptp(path, axis=0))), magnitude):
        return ParabolaFit(dependent_axis, (), 0.0, 0.0, 0.0, "the path does not move")
    if _is_negligible(float(np.ptp(u)), magnitude):
        # A single stroke along v alone: not a function of u at all.
        stroke = _fit_stroke(u, v, 0, len(u))
        return ParabolaFit(dependent_axis, (stroke,), stroke.residual_ss, stroke.total_ss, 0.0,
                           f"the {'xy'[1 - dependent_axis]} coordinate does not move")
    bounds = _segment_bounds(_turning_points(u, config.turning_prominence), len(u), config.min_stroke_points)
    if not bounds:
        return ParabolaFit(dependent_axis, (), 0.0, 0.0, 0.0,
                           f"no stroke has {config.min_stroke_points} points")
    strokes = tuple(_fit_stroke(u[a:b], v[a:b], a, b) for a, b in bounds)
    residual_ss = float(sum(s.residual_ss for s in strokes))
    total_ss = float(sum(s.total_ss for s in strokes))
    if _is_negligible(total_ss, magnitude**2 * len(u)):
        return ParabolaFit(dependent_axis, strokes, residual_ss, total_ss, 0.0,
                           f"the {'xy'[dependent_axis]} coordinate does not vary within the strokes")
    return ParabolaFit(dependent_axis, strokes, residual_ss, total_ss, _score(residual_ss, total_ss))


def greeting_indicator(path_xy: np.ndarray, config: IndicatorConfig | None = None) -> ParabolaFit:
    """Gesture 1: parabolas ``y = f(x)`` fitted per stroke (seed 000 sec. 2.3.2; see the module doc).

    Args:
        path_xy: (T, 2) end-effector path in the image frame (x right, y up), pixels, finite.
        config: segmentation settings (None: defaults).

    Returns:
        The fit; ``.score`` in [0, 100].

    Raises:
        InvalidArgument: a malformed path (shape, too few points, NaN).
    """
    config = indicator_config(config)
    return _fit_parabolas(check_path(path_xy, config), 1, config)


def fanning_indicator(path_xy: np.ndarray, config: IndicatorConfig | None = None) -> ParabolaFit:
    """Gesture 2: parabolas ``x = f(y)`` fitted per stroke (seed 000 sec. 2.3.2; see the module doc).

    Args:
        path_xy: (T, 2) end-effector path in the image frame (x right, y up), pixels, finite.
        config: segmentation settings (None: defaults).

    Returns:
        The fit; ``.score`` in [0, 100].

    Raises:
        InvalidArgument: a malformed path (shape, too few points, NaN).
    """
    config = indicator_config(config)
    return _fit_parabolas(check_path(path_xy, config), 0, config)


# ----------------------------------------------------------------------------------------------------
# Ellipse (gesture 3)


@dataclass(frozen=True)
class EllipseFit:
    """Result of the rotating indicator: the geometric-distance ellipse, see the module doc.

    Attributes:
        center: (2,) centre, image frame, pixels.
        semi_axes: (major, minor), pixels, major >= minor >= 0.
        angle: direction of the major axis, radians counterclockwise from +x, in [0, pi).
        residual_ss: sum of squared orthogonal distances of the points to the ellipse (px^2).
        line_ss: sum of squared distances to the best (principal-axis) line (px^2), the null model.
        centroid_ss: sum of squared distances to the centroid (px^2), for reference.
        score: 100 x (1 - residual_ss / line_ss) clipped to [0, 100]; 0 when ``reason`` is set.
        reason: why the score is 0 without a fit ("" when the fit is meaningful).
        coverage: fraction of the ellipse's 36 ten-degree phase sectors that the points' foot points
            visit; not part of the score (which measures shape only), but it tells a rotation (1.0) from
            an arc swept back and forth, which lies on an ellipse as exactly (a waving hand's arc: 0.1-0.3).
    """

    center: np.ndarray
    semi_axes: tuple[float, float]
    angle: float
    residual_ss: float
    line_ss: float
    centroid_ss: float
    score: float
    reason: str = ""
    coverage: float = 0.0

    def point_at(self, phase: np.ndarray) -> np.ndarray:
        """Points of the ellipse at parameter angles ``phase`` (radians), shape (..., 2)."""
        phase = np.asarray(phase, dtype=float)
        major, minor = self.semi_axes
        local = np.stack([major * np.cos(phase), minor * np.sin(phase)], axis=-1)
        c, s = np.cos(self.angle), np.sin(self.angle)
        return local @ np.array([[c, s], [-s, c]]) + self.center

    def curve(self, num: int = 100) -> np.ndarray:
        """The fitted ellipse as ``num`` points (num, 2), closed (first point repeated last)."""
        return self.point_at(np.linspace(0.0, 2.0 * np.pi, _check_count(num)))


def _conic_to_ellipse(conic: np.ndarray) -> tuple[np.ndarray, float, float, float] | None:
    """(centre, major, minor, angle) of ``A x^2 + B xy + C y^2 + D x + E y + F = 0``, None if no ellipse."""
    a, b, c, d, e, f = conic
    quadratic = np.array([[a, b / 2.0], [b / 2.0, c]])
    if np.linalg.det(quadratic) <= 0.0:
        return None
    center = np.linalg.solve(2.0 * quadratic, -np.array([d, e]))
    value_at_center = f + 0.5 * (d * center[0] + e * center[1])
    eigenvalues, eigenvectors = np.linalg.eigh(quadratic)
    squared_axes = -value_at_center / eigenvalues
    if np.any(squared_axes <= 0.0):
        return None
    # eigh sorts ascending: the smaller eigenvalue belongs to the major axis.
    major, minor = np.sqrt(squared_axes)
    angle = float(np.arctan2(eigenvectors[1, 0], eigenvectors[0, 0]))
    return center, float(major), float(minor), angle


def _algebraic_ellipse(points: np.ndarray) -> tuple[np.ndarray, float, float, float] | None:
    """Fitzgibbon's direct ellipse fit in Halir & Flusser's numerically stable form (points normalised)."""
    x, y = points[:, 0], points[:, 1]
    quadratic_part = np.column_stack([x * x, x * y, y * y])
    linear_part = np.column_stack([x, y, np.ones_like(x)])
    s1 = quadratic_part.T @ quadratic_part
    s2 = quadratic_part.T @ linear_part
    s3 = linear_part.T @ linear_part
    try:
        linear_from_quadratic = -np.linalg.solve(s3, s2.T)
    except np.linalg.LinAlgError:
        return None
    reduced = s1 + s2 @ linear_from_quadratic
    # Multiply by the inverse of the constraint matrix of 4AC - B^2 = 1.
    reduced = np.array([reduced[2] / 2.0, -reduced[1], reduced[0] / 2.0])
    eigenvalues, eigenvectors = np.linalg.eig(reduced)
    eigenvectors = np.real(eigenvectors)
    constraint = 4.0 * eigenvectors[0] * eigenvectors[2] - eigenvectors[1] ** 2
    if not np.any(constraint > 0.0):
        return None
    quadratic_coefficients = eigenvectors[:, int(np.argmax(constraint))]
    conic = np.concatenate([quadratic_coefficients, linear_from_quadratic @ quadratic_coefficients])
    return _conic_to_ellipse(conic)


# Phase sectors of the fitted ellipse counted by EllipseFit.coverage (10 degrees each).
_COVERAGE_BINS = 36
# Bisection steps of the foot-point search: the bracket shrinks by 2^-100, far below double precision
# even for an axis ratio of 1e6 (bracket length up to about ratio^2).
_BISECTION_STEPS = 100


def _foot_points(local: np.ndarray, major: float, minor: float) -> np.ndarray:
    """Closest points of the ellipse (x / major)^2 + (y / minor)^2 = 1 to points (n, 2) in its own frame.

    Eberly's robust method ("Distance from a point to an ellipse", 2013), vectorised over the points:
    reflect into the first quadrant with the longer axis first, then the foot point is
    ``(r0 y0 / (s + r0), y1 / (s + 1))`` (in units where the shorter semi-axis is 1) with s the root of a
    decreasing function on a known bracket, found by bisection (scipy >= 1.11 has no elementwise
    bracketing root finder; ``scipy.optimize.elementwise`` needs 1.15). Points on an axis have closed forms.
    """
    swap = minor > major
    e0, e1 = (minor, major) if swap else (major, minor)
    ordered = local[:, ::-1] if swap else local
    y0, y1 = np.abs(ordered[:, 0]), np.abs(ordered[:, 1])
    z0, z1 = y0 / e0, y1 / e1
    ratio = (e0 / e1) ** 2
    inside = z0**2 + z1**2 - 1.0 < 0.0
    lo = z1 - 1.0
    hi = np.where(inside, 0.0, np.hypot(ratio * z0, z1) - 1.0)
    for _ in range(_BISECTION_STEPS):
        mid = 0.5 * (lo + hi)
        value = (ratio * z0 / (mid + ratio)) ** 2 + (z1 / (mid + 1.0)) ** 2 - 1.0
        above = value > 0.0
        lo = np.where(above, mid, lo)
        hi = np.where(above, hi, mid)
    root = 0.5 * (lo + hi)
    foot0 = ratio * y0 / (root + ratio)
    foot1 = y1 / (root + 1.0)
    # On the minor axis (y0 = 0): the nearest point is the minor vertex.
    on_minor_axis = (y0 == 0.0) & (y1 > 0.0)
    foot0 = np.where(on_minor_axis, 0.0, foot0)
    foot1 = np.where(on_minor_axis, e1, foot1)
    # On the major axis (y1 = 0): inside the evolute's cusp the foot is off the axis, else the vertex.
    on_major_axis = y1 == 0.0
    numerator, denominator = e0 * y0, e0**2 - e1**2
    off_axis = on_major_axis & (numerator < denominator)
    with np.errstate(divide="ignore", invalid="ignore"):
        relative = np.where(off_axis, numerator / np.where(denominator > 0.0, denominator, 1.0), 1.0)
    foot0 = np.where(on_major_axis, np.where(off_axis, e0 * relative, e0), foot0)
    foot1 = np.where(on_major_axis, np.where(off_axis, e1 * np.sqrt(np.clip(1.0 - relative**2, 0.0, 1.0)), 0.0), foot1)
    foot = np.column_stack([foot0, foot1]) * np.where(ordered < 0.0, -1.0, 1.0)
    return foot[:, ::-1] if swap else foot


def _ellipse_geometry(params: np.ndarray, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Signed orthogonal distances (n,) of the points to the ellipse ``params`` and their Jacobian (n, 5).

    params = (cx, cy, major, minor, angle). By the envelope theorem the derivative of a distance is minus
    the unit normal at the foot point dotted with the derivative of the ellipse point at fixed phase.
    """
    cx, cy, major, minor, angle = params
    c, s = np.cos(angle), np.sin(angle)
    rotation = np.array([[c, -s], [s, c]])
    local = (points - np.array([cx, cy])) @ rotation
    foot = _foot_points(local, major, minor)
    normal = foot / np.array([major**2, minor**2])
    normal /= np.linalg.norm(normal, axis=1, keepdims=True)
    distances = np.sum(normal * (local - foot), axis=1)
    cos_phase, sin_phase = foot[:, 0] / major, foot[:, 1] / minor
    # Derivatives of the ellipse point at fixed phase, dotted with the normal in the ellipse's frame:
    # centre (the global normal R n), semi-axes, and the angle (a quarter turn of the foot point).
    jacobian = -np.column_stack([
        normal @ rotation.T,
        normal[:, 0] * cos_phase,
        normal[:, 1] * sin_phase,
        normal[:, 1] * foot[:, 0] - normal[:, 0] * foot[:, 1],
    ])
    return distances, jacobian


def _fit_ellipse_geometric(points: np.ndarray, config: IndicatorConfig) -> tuple[np.ndarray, float, float, float, float, float]:
    """(centre, major, minor, angle, residual_ss, coverage) of the orthogonal-distance ellipse (points normalised)."""
    initial = _algebraic_ellipse(points)
    if initial is None:
        # No algebraic ellipse (e.g. points on a hyperbola-like arc): start from the covariance ellipse,
        # whose semi-axes sqrt(2 lambda) are exact for points spread evenly in angle on an ellipse.
        eigenvalues, eigenvectors = np.linalg.eigh(np.cov(points.T, bias=True))
        initial = (points.mean(axis=0), float(np.sqrt(2.0 * eigenvalues[1])),
                   float(np.sqrt(2.0 * eigenvalues[0])), float(np.arctan2(eigenvectors[1, 1], eigenvectors[0, 1])))
    center, major, minor, angle = initial
    principal = np.linalg.eigh(points.T @ points)[1][:, 1]
    max_semi_axis = config.max_semi_axis_to_extent * float(np.ptp(points @ principal))
    # A floor on the semi-axes keeps the foot-point search finite; least_squares needs a feasible start.
    min_semi_axis = 1e-6 * max_semi_axis
    major, minor = (float(np.clip(v, 1.001 * min_semi_axis, 0.999 * max_semi_axis)) for v in (major, minor))
    start = np.array([center[0], center[1], major, minor, angle])
    lower = np.array([-np.inf, -np.inf, min_semi_axis, min_semi_axis, -np.inf])
    upper = np.array([np.inf, np.inf, max_semi_axis, max_semi_axis, np.inf])
    result = scipy.optimize.least_squares(
        lambda p: _ellipse_geometry(p, points)[0], start, jac=lambda p: _ellipse_geometry(p, points)[1],
        bounds=(lower, upper), method="trf", x_scale="jac", ftol=1e-12, xtol=1e-12, gtol=1e-12,
        max_nfev=config.max_evaluations,
    )
    start_ss = float(np.sum(_ellipse_geometry(start, points)[0] ** 2))
    params = result.x if 2.0 * result.cost <= start_ss else start
    residual_ss = float(np.sum(_ellipse_geometry(params, points)[0] ** 2))
    cx, cy, major, minor, angle = params
    c, s = np.cos(angle), np.sin(angle)
    foot = _foot_points((points - params[:2]) @ np.array([[c, -s], [s, c]]), major, minor)
    phase = np.arctan2(foot[:, 1] / minor, foot[:, 0] / major)
    visited = np.unique(np.floor((phase + np.pi) / (2.0 * np.pi) * _COVERAGE_BINS).astype(int) % _COVERAGE_BINS)
    coverage = visited.size / _COVERAGE_BINS
    if minor > major:
        major, minor, angle = minor, major, angle + np.pi / 2.0
    return np.array([cx, cy]), float(major), float(minor), float(np.mod(angle, np.pi)), residual_ss, coverage


def fit_ellipse(path_xy: np.ndarray, config: IndicatorConfig | None = None) -> EllipseFit:
    """Fits an ellipse to points by orthogonal distance and scores it (the rotating indicator).

    Args:
        path_xy: (T, 2) points, image frame (x right, y up), pixels, finite.
        config: settings (None: defaults).

    Returns:
        The fit; ``.score`` is 100 x (1 - residual_ss / line_ss) clipped to [0, 100] (module doc).

    Raises:
        InvalidArgument: malformed points (shape, too few, NaN).
    """
    config = indicator_config(config)
    path = check_path(path_xy, config).copy()
    path.setflags(write=False)
    centroid = path.mean(axis=0)
    deviations = path - centroid
    centroid_ss = float(np.sum(deviations**2))
    eigenvalues = np.linalg.eigvalsh(deviations.T @ deviations)
    line_ss = float(max(eigenvalues[0], 0.0))
    magnitude = float(np.max(np.abs(path)))
    if _is_negligible(centroid_ss, magnitude**2 * len(path)):
        return EllipseFit(centroid, (0.0, 0.0), 0.0, 0.0, line_ss, centroid_ss, 0.0, "the path does not move")
    if line_ss <= 1e-9 * eigenvalues[1]:
        # Collinear to within rounding: the best ellipse is the segment itself, no better than the line.
        direction = np.linalg.eigh(deviations.T @ deviations)[1][:, 1]
        along = deviations @ direction
        return EllipseFit(centroid, (float(np.ptp(along)) / 2.0, 0.0), float(np.mod(np.arctan2(direction[1], direction[0]), np.pi)),
                          line_ss, line_ss, centroid_ss, 0.0, "the points are collinear")
    # Fit in normalised coordinates (centred, unit RMS radius) for conditioning, then scale back.
    scale = float(np.sqrt(centroid_ss / len(path)))
    center, major, minor, angle, residual_ss, coverage = _fit_ellipse_geometric(deviations / scale, config)
    residual_ss *= scale**2
    return EllipseFit(center * scale + centroid, (major * scale, minor * scale), angle, residual_ss, line_ss,
                      centroid_ss, _score(residual_ss, line_ss), coverage=coverage)


def rotating_indicator(path_xy: np.ndarray, config: IndicatorConfig | None = None) -> EllipseFit:
    """Gesture 3: the path's geometric-distance ellipse (seed 000 sec. 2.3.2); same as :func:`fit_ellipse`."""
    return fit_ellipse(path_xy, config)


# ----------------------------------------------------------------------------------------------------
# Gaussian of hand size over time (gesture 4)


@dataclass(frozen=True)
class GaussianCycle:
    """One approach-and-retreat cycle and its Gaussian ``s(t) = baseline + amplitude exp(-(t-t0)^2/(2 w^2))``.

    Attributes:
        start: index of the cycle's first sample.
        stop: one past its last sample.
        baseline: a, in sqrt(px^2) = px.
        amplitude: b >= 0, px.
        peak_time: t0, in the unit of ``times`` (frames when no times were given).
        width: w > 0, same unit.
        t_first: time of the cycle's first sample.
        t_last: time of its last sample.
        residual_ss: sum of squared residuals (px^2).
        total_ss: sum of squared deviations from the cycle's mean size (px^2).
    """

    start: int
    stop: int
    baseline: float
    amplitude: float
    peak_time: float
    width: float
    t_first: float
    t_last: float
    residual_ss: float
    total_ss: float

    def __call__(self, t: np.ndarray) -> np.ndarray:
        """The fitted size (px) at times t."""
        t = np.asarray(t, dtype=float)
        return self.baseline + self.amplitude * np.exp(-((t - self.peak_time) ** 2) / (2.0 * self.width**2))


@dataclass(frozen=True)
class GaussianFit:
    """Result of the closer/away indicator, see the module doc.

    Attributes:
        cycles: the fitted cycles, in time order.
        residual_ss: sum of the cycles' residual_ss.
        total_ss: sum of the cycles' total_ss.
        score: 100 x (1 - residual_ss / total_ss) clipped to [0, 100]; 0 when ``reason`` is set.
        reason: why the score is 0 without a fit ("" when the fit is meaningful).
    """

    cycles: tuple[GaussianCycle, ...]
    residual_ss: float
    total_ss: float
    score: float
    reason: str = ""

    def cycle_curves(self, num: int = 50) -> list[np.ndarray]:
        """Each cycle's fitted Gaussian as ``num`` points (num, 2) of (time, size in px)."""
        num = _check_count(num)
        curves = []
        for cycle in self.cycles:
            t = np.linspace(cycle.t_first, cycle.t_last, num)
            curves.append(np.column_stack([t, cycle(t)]))
        return curves

    def curve(self, num: int = 50) -> np.ndarray:
        """All cycles' fitted Gaussians, ``num`` points each, in time order: (cycles * num, 2) of (t, px)."""
        curves = self.cycle_curves(num)
        return np.concatenate(curves) if curves else np.empty((0, 2))


def _gaussian(t: np.ndarray, baseline: float, amplitude: float, peak_time: float, width: float) -> np.ndarray:
    return baseline + amplitude * np.exp(-((t - peak_time) ** 2) / (2.0 * width**2))


def _gaussian_jacobian(t: np.ndarray, baseline: float, amplitude: float, peak_time: float, width: float) -> np.ndarray:
    offset = t - peak_time
    bump = np.exp(-(offset**2) / (2.0 * width**2))
    return np.column_stack([np.ones_like(t), bump, amplitude * bump * offset / width**2,
                            amplitude * bump * offset**2 / width**3])


def _fit_cycle(t: np.ndarray, size: np.ndarray, start: int, stop: int, config: IndicatorConfig) -> tuple[GaussianCycle, bool]:
    """The cycle's Gaussian and whether the fit converged (if not, the constant model stands in)."""
    total_ss = float(np.sum((size - size.mean()) ** 2))
    # Normalised time (cycle spans [0, 1]) and size (unit range) keep curve_fit well conditioned.
    t_origin, duration = float(t[0]), float(t[-1] - t[0])
    size_origin, size_range = float(size.min()), float(np.ptp(size))
    if size_range == 0.0:
        return GaussianCycle(start, stop, float(size[0]), 0.0, float(t[np.argmax(size)]), duration, float(t[0]),
                             float(t[-1]), 0.0, 0.0), True
    tau = (t - t_origin) / duration
    level = (size - size_origin) / size_range
    above = level - level.min()
    peak0 = float(np.sum(above * tau) / np.sum(above))
    width0 = float(np.sqrt(np.sum(above * (tau - peak0) ** 2) / np.sum(above)))
    min_width = 1e-3 * float(np.min(np.diff(tau)))
    start_params = [0.0, 1.0, float(tau[np.argmax(level)]), max(width0, 2.0 * min_width)]
    lower = [-np.inf, 0.0, -0.5, min_width]
    upper = [np.inf, np.inf, 1.5, np.inf]
    converged = True
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", scipy.optimize.OptimizeWarning)
            params, _ = scipy.optimize.curve_fit(
                _gaussian, tau, level, p0=start_params, jac=_gaussian_jacobian, bounds=(lower, upper),
                method="trf", ftol=1e-12, xtol=1e-12, gtol=1e-12, max_nfev=config.max_evaluations,
            )
    except RuntimeError:
        converged = False
        params = np.array([float(level.mean()), 0.0, start_params[2], start_params[3]])
    residual_ss = float(np.sum((level - _gaussian(tau, *params)) ** 2)) * size_range**2
    baseline, amplitude, peak, width = params
    cycle = GaussianCycle(start, stop, float(size_origin + baseline * size_range), float(amplitude * size_range),
                          float(t_origin + peak * duration), float(width * duration), float(t[0]), float(t[-1]),
                          min(residual_ss, total_ss), total_ss)
    return cycle, converged


def closer_away_indicator(size: np.ndarray, times: np.ndarray | None = None,
                          config: IndicatorConfig | None = None) -> GaussianFit:
    """Gesture 4: a Gaussian of sqrt(hand area) over time per approach-and-retreat cycle (module doc).

    Args:
        size: (T,) apparent hand area per frame, px^2 (``hand_area_px``), finite, >= 0; the indicator
            fits its square root.
        times: (T,) strictly increasing sample times (any unit), or None for frame indices 0 .. T-1.
        config: segmentation settings (None: defaults).

    Returns:
        The fit; ``.score`` in [0, 100].

    Raises:
        InvalidArgument: malformed size or times (shape, too few, NaN, negative area, times not increasing).
    """
    config = indicator_config(config)
    area = _check_series(size, "size", config)
    if np.any(area < 0.0):
        raise InvalidArgument("size", "must be a non-negative area in px^2 (it has negative values)")
    t = _check_times(times, area.shape[0], config)
    linear_size = np.sqrt(area)
    if _is_negligible(float(np.ptp(linear_size)), float(np.max(linear_size))):
        return GaussianFit((), 0.0, 0.0, 0.0, "the hand size does not change")
    # Every valley of the size (the hand at its farthest) starts the next cycle, including the valleys
    # before the first peak and after the last one: a recording that starts or ends near the hand's
    # closest point then begins or ends with a half cycle instead of folding it into its neighbour.
    boundaries, _ = scipy.signal.find_peaks(-linear_size, prominence=config.peak_prominence * float(np.ptp(linear_size)))
    bounds = _segment_bounds(boundaries, len(linear_size), config.min_cycle_points)
    if not bounds:
        return GaussianFit((), 0.0, 0.0, 0.0, f"no cycle has {config.min_cycle_points} points")
    fits = [_fit_cycle(t[a:b], linear_size[a:b], a, b, config) for a, b in bounds]
    cycles = tuple(cycle for cycle, _ in fits)
    residual_ss = float(sum(c.residual_ss for c in cycles))
    total_ss = float(sum(c.total_ss for c in cycles))
    if _is_negligible(total_ss, float(np.max(linear_size)) ** 2 * len(linear_size)):
        return GaussianFit(cycles, residual_ss, total_ss, 0.0, "the hand size does not vary within the cycles")
    reason = "" if all(ok for _, ok in fits) else "a cycle's Gaussian fit did not converge (scored as its mean)"
    return GaussianFit(cycles, residual_ss, total_ss, _score(residual_ss, total_ss), reason)


# ----------------------------------------------------------------------------------------------------
# Poll tables (seed 000, Tables 2-3)


def _check_labels(labels) -> np.ndarray:
    labels = np.asarray(labels)
    if labels.ndim != 1 or labels.size == 0 or not np.issubdtype(labels.dtype, np.integer):
        raise InvalidArgument("labels", f"must be a non-empty sequence of integers, not {labels!r}")
    if np.any(labels == 0) or np.unique(labels).size != labels.size:
        raise InvalidArgument("labels", "must be distinct and non-zero (0 means unidentified)")
    return labels


def _check_label_array(values, name: str) -> np.ndarray:
    array = np.asarray(values)
    if array.ndim != 1:
        raise InvalidArgument(name, f"must have shape (n,), not {array.shape}")
    if array.size and not np.issubdtype(array.dtype, np.integer):
        if not (np.issubdtype(array.dtype, np.floating) and np.all(np.isfinite(array)) and np.all(array == np.round(array))):
            raise InvalidArgument(name, "must hold integer gesture labels")
    return array.astype(np.int64)


def confusion_table(true: np.ndarray, predicted: np.ndarray, labels: tuple[int, ...]) -> np.ndarray:
    """Counts of (executed, identified) gestures, as seed 000's Table 2 but in counts.

    Args:
        true: (n,) executed gestures, each in ``labels``.
        predicted: (n,) identified gestures, each in ``labels`` or 0 for unidentified ("other").
        labels: the gesture labels, in row/column order (gest_drake.core.gestures.GESTURES.ids).

    Returns:
        (L, L + 1) int64 counts: row i = executed labels[i], column j < L = identified labels[j], last
        column = unidentified.

    Raises:
        InvalidArgument: lengths differ, or a label outside ``labels`` (or 0 for ``predicted``).
    """
    labels = _check_labels(labels)
    true = _check_label_array(true, "true")
    predicted = _check_label_array(predicted, "predicted")
    if true.shape != predicted.shape:
        raise InvalidArgument("predicted", f"must have the length of true ({true.size}), not {predicted.size}")
    order = np.argsort(labels)
    sorted_labels = labels[order]
    num = labels.size

    def positions(values: np.ndarray, name: str, allow_zero: bool) -> np.ndarray:
        where = np.clip(np.searchsorted(sorted_labels, values), 0, num - 1)
        found = sorted_labels[where] == values
        index = order[where]
        if allow_zero:
            index = np.where(values == 0, num, index)
            found |= values == 0
        if not np.all(found):
            bad = values[~found][0]
            allowed = "labels or 0 (unidentified)" if allow_zero else "labels"
            raise InvalidArgument(name, f"must hold only {allowed} {tuple(labels.tolist())}, not {bad}")
        return index

    rows = positions(true, "true", allow_zero=False)
    cols = positions(predicted, "predicted", allow_zero=True)
    counts = np.bincount(rows * (num + 1) + cols, minlength=num * (num + 1))
    return counts.reshape(num, num + 1).astype(np.int64)


def _check_table(table) -> np.ndarray:
    table = np.asarray(table, dtype=float)
    if table.ndim != 2 or table.shape[1] != table.shape[0] + 1:
        raise InvalidArgument("table", f"must have shape (L, L + 1), not {table.shape}")
    if not np.all(np.isfinite(table)) or np.any(table < 0.0):
        raise InvalidArgument("table", "must hold finite, non-negative counts")
    empty = np.flatnonzero(table.sum(axis=1) == 0.0)
    if empty.size:
        raise InvalidArgument("table", f"has no answers in row {int(empty[0])} (no percentage is defined)")
    return table


def row_percentages(table: np.ndarray) -> np.ndarray:
    """Each row of a :func:`confusion_table` as percentages of its total (seed 000 Table 2's form).

    Raises:
        InvalidArgument: not (L, L + 1), negative or non-finite, or a row with no answers.
    """
    table = _check_table(table)
    return 100.0 * table / table.sum(axis=1, keepdims=True)


def recognition_rates(table: np.ndarray) -> np.ndarray:
    """(L,) percent of each executed gesture identified as itself: the diagonal of Table 2 (seed 000).

    Raises:
        InvalidArgument: not (L, L + 1), negative or non-finite, or a row with no answers.
    """
    percentages = row_percentages(table)
    return np.diagonal(percentages).copy()
