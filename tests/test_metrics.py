"""Tests of the imitation quality indicators and poll tables (gest_drake.core.metrics, seed 000 sec. 2.3)."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from scipy.spatial import cKDTree

from gest_drake.core import metrics
from gest_drake.core.gestures import indicator
from gest_drake.errors import InvalidArgument

# R^2 of the best parabola y = f(x) through a half ellipse traced at constant angular speed, in the
# continuum limit (module doc of metrics): with theta uniform on [0, pi], x = cos, y = sin, the cos term
# drops out by symmetry, and R^2 = Cov(sin, cos^2)^2 / (Var(cos^2) Var(sin)) = (1/(9 pi^2)) / ((1/8)(1/2 - 4/pi^2)).
HALF_ELLIPSE_PARABOLA_SCORE = 100.0 * (8.0 / (9.0 * np.pi**2)) / (0.5 - 4.0 / np.pi**2)


def _rotation(angle: float) -> np.ndarray:
    return np.array([[np.cos(angle), -np.sin(angle)], [np.sin(angle), np.cos(angle)]])


def _greeting_path(samples_per_stroke: int = 40, strokes: int = 5, amplitude: float = 100.0):
    """A waving path: x = A cos(phase) back and forth, each one-way stroke on its own parabola y = f(x).

    Rightward strokes follow y = 50 (1 - x^2/A^2) + 0.2 x, leftward ones 30 (1 - x^2/A^2) + 0.2 x: different
    parabolas meeting at the turning points x = +-A (seed 000: "the parables are different, they can
    coincide"). The phase grid hits every turning point exactly, and the path starts mid-stroke.
    """
    phase = np.pi * (np.arange(strokes * samples_per_stroke + 1) + samples_per_stroke // 2) / samples_per_stroke
    x = amplitude * np.cos(phase)
    leftward = np.sin(phase) > 1e-12  # dx/dphase < 0
    bump = 1.0 - (x / amplitude) ** 2
    y = np.where(leftward, 30.0 * bump, 50.0 * bump) + 0.2 * x
    return np.column_stack([x, y]), leftward


def _ellipse_points(num, center, major, minor, angle, phase=None):
    phase = np.linspace(0.0, 2.0 * np.pi, num, endpoint=False) if phase is None else phase
    local = np.column_stack([major * np.cos(phase), minor * np.sin(phase)])
    return local @ _rotation(angle).T + np.asarray(center)


def _gaussian_cycles(specs, baseline=20.0, dt=1.0 / 30.0):
    """Concatenated cycles sqrt(area) = baseline + b exp(-(t - t0)^2 / (2 w^2)), t0 at 0.55-0.6 of each.

    Each cycle starts farther (in widths) from its peak than the previous one ends, so the minimum of size
    between two peaks is exactly a cycle's first sample (the split the indicator must find).
    """
    sizes, times, starts, t_start = [], [], [], 0.0
    for amplitude, peak_fraction, width, duration in specs:
        t = t_start + np.arange(int(round(duration / dt))) * dt
        starts.append(sum(len(s) for s in sizes))
        sizes.append(baseline + amplitude * np.exp(-((t - t_start - peak_fraction * duration) ** 2) / (2 * width**2)))
        times.append(t)
        t_start = t[-1] + dt
    return np.concatenate(sizes), np.concatenate(times), starts


GAUSSIAN_SPECS = [(30.0, 0.55, 0.15, 1.2), (25.0, 0.6, 0.12, 1.0), (35.0, 0.58, 0.18, 1.5)]


# ---------------------------------------------------------------------------------------------------
# Greeting and fanning


def test_greeting_exact_parabolic_strokes_score_100_and_recover_each_parabola():
    path, leftward = _greeting_path()
    fit = metrics.greeting_indicator(path)
    assert fit.reason == ""
    assert fit.score == pytest.approx(100.0, abs=1e-9)
    # 5 full strokes + the half stroke the path starts with = 6 one-way movements.
    assert len(fit.strokes) == 6
    for stroke in fit.strokes:
        left = leftward[stroke.start + 1]
        # y = h (1 - x^2 / A^2) + 0.2 x, power series (h, 0.2, -h / A^2).
        expected = (30.0, 0.2, -30.0e-4) if left else (50.0, 0.2, -50.0e-4)
        np.testing.assert_allclose(stroke.coefficients, expected, atol=1e-9)


def test_fanning_is_greeting_with_axes_swapped():
    path, _ = _greeting_path()
    fit = metrics.fanning_indicator(path[:, ::-1])
    assert fit.score == pytest.approx(100.0, abs=1e-9)
    assert fit.dependent_axis == 0
    # The greeting indicator on the same (vertical) path splits at y's turns and fits y = f(x): not 100.
    assert metrics.greeting_indicator(path[:, ::-1]).score < 90.0


@pytest.mark.parametrize("noise_fraction", [0.01, 0.02])
def test_parabola_indicators_stay_high_under_small_noise(noise_fraction):
    # Extent 200 px. Per stroke Var(y) >= 30^2/8 + (0.2 * 100)^2/2 = 312 px^2 (sin^2 bump plus tilt);
    # noise sd 2-4 px in y, plus about as much through x (|dy/dx| <= 1.2), gives R^2 >= 1 - 2*16/312 = 0.9.
    path, _ = _greeting_path()
    rng = np.random.default_rng(7)
    noisy = path + rng.normal(0.0, noise_fraction * 200.0, path.shape)
    assert metrics.greeting_indicator(noisy).score > 90.0
    assert metrics.fanning_indicator(noisy[:, ::-1]).score > 90.0
    # Noise must not split strokes: still 6 one-way movements.
    assert len(metrics.greeting_indicator(noisy).strokes) == 6


def test_ellipse_scored_as_parabolas_matches_the_half_ellipse_value():
    # Axis-aligned ellipse, 3 turns at constant angular speed: strokes are its halves, R^2 is scale free.
    phase = np.linspace(0.0, 6.0 * np.pi, 3 * 4000 + 1)
    ellipse = np.column_stack([100.0 * np.cos(phase), 50.0 * np.sin(phase)])
    greeting = metrics.greeting_indicator(ellipse)
    fanning = metrics.fanning_indicator(ellipse[:, ::-1])
    assert len(greeting.strokes) == 6
    assert greeting.score == pytest.approx(HALF_ELLIPSE_PARABOLA_SCORE, abs=0.01)
    assert fanning.score == pytest.approx(HALF_ELLIPSE_PARABOLA_SCORE, abs=0.01)
    assert greeting.score < 96.0


def test_parabola_curve_lies_on_the_fitted_strokes():
    path, _ = _greeting_path()
    fit = metrics.greeting_indicator(path)
    curves = fit.stroke_curves(25)
    assert len(curves) == len(fit.strokes) and all(c.shape == (25, 2) for c in curves)
    second = fit.strokes[1]
    x = curves[1][:, 0]
    np.testing.assert_allclose(curves[1][:, 1], second.coefficients[0] + second.coefficients[1] * x
                               + second.coefficients[2] * x**2, atol=1e-9)
    # The curve follows the stroke's direction of motion from one turning point to the other.
    assert np.sign(x[-1] - x[0]) == np.sign(path[second.stop - 1, 0] - path[second.start, 0])
    assert fit.curve(25).shape == (25 * len(fit.strokes), 2)


# ---------------------------------------------------------------------------------------------------
# Ellipse


def test_exact_rotated_ellipse_scores_100_and_recovers_parameters():
    # Several turns at varying angular speed: the same ellipse, any phase sampling.
    phase = np.linspace(0.0, 3.0 * 2.0 * np.pi, 301) + 0.4 * np.sin(np.linspace(0.0, 9.0, 301))
    points = _ellipse_points(0, (12.0, -7.0), 80.0, 40.0, 3.6, phase=phase)
    fit = metrics.rotating_indicator(points)
    assert fit.reason == ""
    assert fit.score == pytest.approx(100.0, abs=1e-9)
    np.testing.assert_allclose(fit.center, (12.0, -7.0), atol=1e-7)
    np.testing.assert_allclose(fit.semi_axes, (80.0, 40.0), atol=1e-7)
    assert fit.angle == pytest.approx(3.6 - np.pi, abs=1e-9)  # the major axis direction, in [0, pi)
    # The sampled curve satisfies the generating ellipse's equation.
    local = (fit.curve(50) - (12.0, -7.0)) @ _rotation(3.6)
    np.testing.assert_allclose((local[:, 0] / 80.0) ** 2 + (local[:, 1] / 40.0) ** 2, 1.0, atol=1e-9)


def test_coverage_tells_a_rotation_from_an_arc_swept_back_and_forth():
    # An arc of an ellipse lies exactly on one ellipse, so it scores 100; coverage tells it apart.
    # Phases in (0.01, pi/2 - 0.01) fall in sectors 18..26 of 36 (sector = floor((phase + pi) / 10 deg));
    # the fit may return the angle pi instead of 0, shifting the phases by pi: still 9 sectors.
    sweep = 0.01 + (np.pi / 2 - 0.02) * (1 - np.cos(np.linspace(0.0, 6 * np.pi, 181))) / 2
    arc = metrics.rotating_indicator(_ellipse_points(0, (0.0, 0.0), 60.0, 45.0, 0.0, phase=sweep))
    assert arc.score == pytest.approx(100.0, abs=1e-9)
    np.testing.assert_allclose(arc.semi_axes, (60.0, 45.0), atol=1e-6)
    assert arc.coverage == pytest.approx(9 / 36)
    full = metrics.rotating_indicator(_ellipse_points(100, (0.0, 0.0), 60.0, 30.0, 0.3))
    assert full.coverage == 1.0


def test_ellipse_fit_agrees_with_opencv_on_noisy_points():
    # Noise sd 1% of the major semi-axis, 200 points. Both fits are consistent estimators: they differ by
    # sampling error O(sd / sqrt(n)) = 0.06 px and the algebraic fit's bias O(sd^2 / minor) = 0.02 px,
    # so 0.5 px (centre), 0.5 px (axes) and 0.5 degree (angle) leave a margin of several times that.
    rng = np.random.default_rng(3)
    points = _ellipse_points(200, (300.0, 180.0), 80.0, 45.0, 0.6) + rng.normal(0.0, 0.8, (200, 2))
    fit = metrics.fit_ellipse(points)
    (cx, cy), (width, height), angle_deg = cv2.fitEllipse(points.astype(np.float32))
    np.testing.assert_allclose(fit.center, (cx, cy), atol=0.5)
    axes = sorted([width / 2.0, height / 2.0], reverse=True)
    np.testing.assert_allclose(fit.semi_axes, axes, atol=0.5)
    # OpenCV's angle is that of its "width" axis; the major axis is 90 degrees off if width is the minor.
    major_deg = angle_deg if width >= height else angle_deg + 90.0
    difference = (np.degrees(fit.angle) - major_deg + 90.0) % 180.0 - 90.0
    assert abs(difference) < 0.5
    # And both are close to the truth.
    np.testing.assert_allclose(fit.semi_axes, (80.0, 45.0), atol=0.5)


def test_noisy_ellipse_scores_high():
    # Circle of radius r with noise sd sigma: about 100 (1 - 2 sigma^2 / r^2) = 99.7 for sigma = 2% r ...
    rng = np.random.default_rng(5)
    circle = _ellipse_points(200, (0.0, 0.0), 50.0, 50.0, 0.0) + rng.normal(0.0, 1.0, (200, 2))
    assert metrics.rotating_indicator(circle).score == pytest.approx(100.0 * (1 - 2 * 1.0 / 2500), abs=0.2)
    # ... and a flat ellipse (axis ratio 0.3) with sd 2% of its extent: 100 (1 - sigma^2 / (b^2/2 + sigma^2)).
    flat = _ellipse_points(200, (0.0, 0.0), 100.0, 30.0, 1.0) + rng.normal(0.0, 4.0, (200, 2))
    expected = 100.0 * (1.0 - 16.0 / (30.0**2 / 2 + 16.0))
    assert metrics.rotating_indicator(flat).score == pytest.approx(expected, abs=2.0)
    assert metrics.rotating_indicator(flat).score > 90.0


def test_ellipse_residual_is_the_orthogonal_distance():
    # Brute force: the nearest of 50 000 points of the fitted ellipse (spacing < 0.01 px), by cKDTree;
    # points inside, outside, near the centre and on the axes of a flat ellipse.
    rng = np.random.default_rng(8)
    points = np.concatenate([
        _ellipse_points(120, (5.0, 2.0), 90.0, 20.0, 0.4) + rng.normal(0.0, 6.0, (120, 2)),
        [[5.0, 2.0], [5.0 + 30.0 * np.cos(0.4), 2.0 + 30.0 * np.sin(0.4)]],
    ])
    fit = metrics.fit_ellipse(points)
    distances, _ = cKDTree(fit.curve(50_000)).query(points)
    assert fit.residual_ss == pytest.approx(np.sum(distances**2), rel=1e-4)
    assert fit.line_ss == pytest.approx(len(points) * np.linalg.eigvalsh(np.cov(points.T, bias=True))[0])


def test_ellipse_distance_jacobian_matches_finite_differences():
    # The fit's analytic Jacobian (envelope theorem) against central differences of the distances.
    rng = np.random.default_rng(9)
    points = rng.normal(0.0, 1.0, (40, 2)) * (1.5, 0.7)
    params = np.array([0.1, -0.2, 1.3, 0.6, 0.5])
    _, jacobian = metrics._ellipse_geometry(params, points)
    step = 1e-6
    numeric = np.column_stack([
        (metrics._ellipse_geometry(params + step * e, points)[0] - metrics._ellipse_geometry(params - step * e, points)[0])
        / (2 * step) for e in np.eye(5)
    ])
    np.testing.assert_allclose(jacobian, numeric, atol=1e-6)


def test_straight_line_is_a_poor_ellipse():
    line = np.column_stack([np.linspace(-100.0, 100.0, 200), np.zeros(200)]) @ _rotation(0.6).T
    exact = metrics.rotating_indicator(line)
    assert exact.score == 0.0 and exact.reason == "the points are collinear"
    # With noise the best ellipse is a flat one whose branches at +-b absorb part of the noise:
    # 1 - Var|e| / E[e^2] = 2/pi for Gaussian e, i.e. about 63.7 (module doc), against 99.7 for a circle.
    rng = np.random.default_rng(11)
    noisy = metrics.rotating_indicator(line + rng.normal(0.0, 2.0, line.shape))
    assert 100.0 * 2.0 / np.pi - 8.0 < noisy.score < 100.0 * 2.0 / np.pi + 8.0
    assert noisy.score < 72.0


# ---------------------------------------------------------------------------------------------------
# Gaussian of hand size


def test_exact_gaussian_cycles_score_100_and_recover_parameters():
    size, times, starts = _gaussian_cycles(GAUSSIAN_SPECS)
    assert all(size[s] < size[s - 1] for s in starts[1:])  # the generator's precondition (docstring)
    fit = metrics.closer_away_indicator(size**2, times)
    assert fit.reason == ""
    assert fit.score == pytest.approx(100.0, abs=1e-9)
    assert [c.start for c in fit.cycles] == starts
    cycle_start_times = times[starts]
    for cycle, (amplitude, peak_fraction, width, duration), t_start in zip(fit.cycles, GAUSSIAN_SPECS, cycle_start_times):
        assert cycle.baseline == pytest.approx(20.0, abs=1e-6)
        assert cycle.amplitude == pytest.approx(amplitude, abs=1e-6)
        assert cycle.peak_time == pytest.approx(t_start + peak_fraction * duration, abs=1e-8)
        assert cycle.width == pytest.approx(width, abs=1e-8)
    curve = fit.curve(30)
    assert curve.shape == (90, 2)
    first = fit.cycles[0]
    np.testing.assert_allclose(curve[:30, 1], 20.0 + 30.0 * np.exp(-((curve[:30, 0] - first.peak_time) ** 2) / (2 * 0.15**2)),
                               atol=1e-6)


def test_a_recording_that_starts_and_ends_near_the_closest_point_scores_100():
    """Cut the three exact cycles just after the first peak and just before the last one: the recording
    starts with a retreat and ends with an approach, half cycles split off at the valleys (splitting only
    between peaks would fit the first valley and the second peak with one Gaussian)."""
    size, times, starts = _gaussian_cycles(GAUSSIAN_SPECS)
    first_peak, last_peak = int(np.argmax(size[:starts[1]])), starts[2] + int(np.argmax(size[starts[2]:]))
    cut = slice(first_peak + 2, last_peak - 2)
    fit = metrics.closer_away_indicator(size[cut] ** 2, times[cut])
    assert fit.reason == "" and fit.score == pytest.approx(100.0, abs=1e-6)
    assert [c.start for c in fit.cycles] == [0, starts[1] - cut.start, starts[2] - cut.start]
    # a plateau at the closest point with small wiggles on it is one cycle, not several
    frames = np.arange(90.0)
    plateau = 10.0 + 5.0 * np.exp(-(((frames - 45.0) / 14.0) ** 4)) + 0.05 * np.sin(frames * 1.7)
    assert len(metrics.closer_away_indicator(plateau ** 2).cycles) == 1


def test_single_cycle_without_times_uses_frames():
    frames = np.arange(60.0)
    size = 15.0 + 10.0 * np.exp(-((frames - 31.0) ** 2) / (2 * 6.0**2))
    fit = metrics.closer_away_indicator(size**2)
    assert fit.score == pytest.approx(100.0, abs=1e-9)
    assert fit.cycles[0].peak_time == pytest.approx(31.0, abs=1e-8)
    assert fit.cycles[0].width == pytest.approx(6.0, abs=1e-8)


def test_gaussian_indicator_stays_high_under_small_noise():
    # Noise sd 2% of the size range (0.7 px) against a per-cycle variance of tens of px^2: R^2 > 0.97.
    size, times, _ = _gaussian_cycles(GAUSSIAN_SPECS)
    rng = np.random.default_rng(2)
    noisy = size + rng.normal(0.0, 0.02 * np.ptp(size), size.shape)
    fit = metrics.closer_away_indicator(noisy**2, times)
    assert fit.score > 90.0
    assert len(fit.cycles) == 3


# ---------------------------------------------------------------------------------------------------
# Dispatch and robustness


def test_the_registry_dispatches_to_the_four_fits():
    path, _ = _greeting_path()
    rng = np.random.default_rng(0)
    noisy = path + rng.normal(0.0, 3.0, path.shape)
    size, times, _ = _gaussian_cycles(GAUSSIAN_SPECS)
    assert indicator(1, noisy) == metrics.greeting_indicator(noisy).score
    assert indicator(2, noisy) == metrics.fanning_indicator(noisy).score
    assert indicator(3, noisy) == metrics.rotating_indicator(noisy).score
    hand_path = np.zeros((len(size), 2))
    assert indicator(4, hand_path, size**2, times) == metrics.closer_away_indicator(size**2, times).score
    with pytest.raises(InvalidArgument, match="^size is required"):
        indicator(4, hand_path)
    with pytest.raises(InvalidArgument, match="^gesture must be one of"):
        indicator(5, noisy)
    with pytest.raises(InvalidArgument, match="^size must have one value per path point"):
        indicator(4, noisy, size**2, times)


@pytest.mark.parametrize("function", [metrics.greeting_indicator, metrics.fanning_indicator, metrics.rotating_indicator])
def test_bad_paths_raise_and_still_paths_score_zero(function):
    path, _ = _greeting_path()
    with_nan = path.copy()
    with_nan[3, 1] = np.nan
    with pytest.raises(InvalidArgument, match="^path_xy must be finite"):
        function(with_nan)
    with pytest.raises(InvalidArgument, match="^path_xy must have at least 6 points, not 5"):
        function(path[:5])
    with pytest.raises(InvalidArgument, match=r"^path_xy must have shape \(T, 2\)"):
        function(path[:, :1])
    still = function(np.full((30, 2), 7.0))
    assert still.score == 0.0 and still.reason == "the path does not move"


def test_degenerate_parabola_paths_score_zero_with_a_reason():
    vertical = np.column_stack([np.zeros(40), 50.0 * np.sin(np.linspace(0, 6, 40))])
    fit = metrics.greeting_indicator(vertical)
    assert fit.score == 0.0 and fit.reason == "the x coordinate does not move"
    flat = np.column_stack([100.0 * np.cos(np.linspace(0, 9, 60)), np.full(60, 3.0)])
    fit = metrics.greeting_indicator(flat)
    assert fit.score == 0.0 and fit.reason == "the y coordinate does not vary within the strokes"


def test_bad_sizes_and_times_raise_and_constant_size_scores_zero():
    size, times, _ = _gaussian_cycles(GAUSSIAN_SPECS)
    with pytest.raises(InvalidArgument, match="^size must be a non-negative area"):
        metrics.closer_away_indicator(-(size**2), times)
    with pytest.raises(InvalidArgument, match="^times must be strictly increasing"):
        metrics.closer_away_indicator(size**2, times[::-1])
    with pytest.raises(InvalidArgument, match="^times must have one time per sample"):
        metrics.closer_away_indicator(size**2, times[:-1])
    with pytest.raises(InvalidArgument, match="^size must be finite"):
        metrics.closer_away_indicator(np.where(np.arange(len(size)) == 4, np.nan, size), times)
    fit = metrics.closer_away_indicator(np.full(50, 400.0))
    assert fit.score == 0.0 and fit.reason == "the hand size does not change"


def test_indicator_config_validates():
    with pytest.raises(InvalidArgument, match="^turning_prominence must be a fraction"):
        metrics.IndicatorConfig(turning_prominence=1.5)
    with pytest.raises(InvalidArgument, match="^min_points must be at least 6"):
        metrics.IndicatorConfig(min_points=3)
    with pytest.raises(InvalidArgument, match="^config must be an IndicatorConfig"):
        metrics.greeting_indicator(np.zeros((10, 2)), config={"min_points": 6})


def test_indicators_are_deterministic():
    rng = np.random.default_rng(4)
    points = _ellipse_points(150, (0.0, 0.0), 60.0, 25.0, 0.3) + rng.normal(0.0, 1.5, (150, 2))
    first, second = metrics.rotating_indicator(points), metrics.rotating_indicator(points.copy())
    assert first.score == second.score and np.array_equal(first.center, second.center)
    assert first.semi_axes == second.semi_axes and first.angle == second.angle
    size, times, _ = _gaussian_cycles(GAUSSIAN_SPECS)
    noisy = size + rng.normal(0.0, 0.5, size.shape)
    assert metrics.closer_away_indicator(noisy**2, times) == metrics.closer_away_indicator(noisy**2, times)


# ---------------------------------------------------------------------------------------------------
# Poll tables


def test_confusion_table_on_a_hand_made_example():
    true = [1, 1, 1, 2, 2, 3, 3, 3, 4, 4]
    predicted = [1, 2, 0, 2, 2, 3, 1, 3, 0, 0]
    expected = np.array([
        [1, 1, 0, 0, 1],
        [0, 2, 0, 0, 0],
        [1, 0, 2, 0, 0],
        [0, 0, 0, 0, 2],
    ])
    table = metrics.confusion_table(true, predicted, (1, 2, 3, 4))
    np.testing.assert_array_equal(table, expected)
    np.testing.assert_allclose(metrics.recognition_rates(table), [100 / 3, 100.0, 200 / 3, 0.0])
    np.testing.assert_allclose(metrics.row_percentages(table)[3], [0, 0, 0, 0, 100.0])
    # Labels in another order reorder rows and columns; the unidentified column stays last.
    reordered = metrics.confusion_table(true, predicted, labels=(4, 3, 2, 1))
    np.testing.assert_array_equal(reordered, expected[::-1][:, [3, 2, 1, 0, 4]])


def test_confusion_table_rejects_unknown_labels():
    with pytest.raises(InvalidArgument, match=r"^predicted must hold only labels or 0"):
        metrics.confusion_table([1, 2], [1, 7], (1, 2, 3, 4))
    with pytest.raises(InvalidArgument, match=r"^true must hold only labels"):
        metrics.confusion_table([0, 2], [1, 2], (1, 2, 3, 4))
    with pytest.raises(InvalidArgument, match="^predicted must have the length of true"):
        metrics.confusion_table([1, 2], [1], (1, 2, 3, 4))
    with pytest.raises(InvalidArgument, match="^table has no answers in row 2"):
        metrics.recognition_rates(metrics.confusion_table([1, 2, 4], [1, 2, 4], (1, 2, 3, 4)))


def test_paper_tables_are_consistent():
    from gest_drake.core.gestures import GESTURES, PAPER_TABLE1_MEAN, paper_table2

    # Table 2's rows are percentages of each gesture's answers (rounded to 0.1: sums within 0.15 of 100).
    table2 = paper_table2()
    np.testing.assert_allclose(table2.sum(axis=1), 100.0, atol=0.15)
    np.testing.assert_array_equal(np.diagonal(table2), [g.paper.recognition for g in GESTURES])
    assert PAPER_TABLE1_MEAN == round(np.mean([g.paper.table1 for g in GESTURES]), 1)
    # Seed 000 sec. 3.2: "The average successful in recognition was 60%" (62% later): the diagonal's mean.
    assert np.mean([g.paper.recognition for g in GESTURES]) == pytest.approx(62.0, abs=0.1)
