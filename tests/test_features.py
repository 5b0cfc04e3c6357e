"""Per-frame and per-take features: hand-derived values for simple paths, streaming equals batch,
independence of the image size."""

from __future__ import annotations

import numpy as np
import pytest

from gest_drake.core.features import (FRAME_FEATURES, TAKE_FEATURES, TakeSums, angle_distribution,
                                      direction_distribution, frame_features, running_take_features, take_features)
from gest_drake.errors import InvalidArgument


def _circle(T=90, radius=20.0, omega=0.2, centre=(10.0, -5.0), area=150.0, ccw=True):
    phase = omega * np.arange(T) * (1 if ccw else -1)
    hand = np.zeros((T, 4))
    hand[:, 0] = 1
    hand[:, 1] = centre[0] + radius * np.cos(phase)
    hand[:, 2] = centre[1] + radius * np.sin(phase)
    hand[:, 3] = area
    return hand


# Where the five path descriptors sit in the default preset's take features (after 25 + 12 + 12).
PATH = slice(49, 54)
RHYTHM = slice(54, 61)


def _zeros(T, n):
    return np.zeros((T, n))


def test_rotation_of_a_circle_is_its_signed_angular_step():
    # cross(a - m, b - m) / (var x + var y) = r^2 sin(omega) / r^2 per frame for a circle sampled over
    # whole turns; the features are per cycle of the rhythm: times fps / (2 pi f), the speed times fps / f.
    T = int(round(4 * 2 * np.pi / 0.2))
    for fps in (30.0, 12.5):
        for ccw in (True, False):
            hand = _circle(T=T, omega=2 * np.pi * 4 / T, ccw=ccw)
            f = take_features("default", hand, _zeros(T, 12), _zeros(T, 36), _zeros(T, 25), image_height=120, fps=fps)
            anisotropy, rotation, size_var, extent, speed = f[PATH]
            omega = 2 * np.pi * 4 / T
            # per cycle: the rhythm's peak is the spectrum bin (0.1 Hz apart) nearest 4 turns over T frames
            cycle_hz = round(4 * fps / T, 1)
            assert rotation == pytest.approx(fps * np.sin(omega) * (1 if ccw else -1) / (2 * np.pi * cycle_hz),
                                             rel=1e-9)
            assert abs(anisotropy) < 1e-9 and size_var == pytest.approx(0.0, abs=1e-9)
            # extent sqrt(var x + var y) = r; mean s = sqrt(area); both divided by the image height.
            assert extent == pytest.approx(20.0 / np.sqrt(150.0), rel=1e-9)
            assert speed == pytest.approx(fps * 2 * 20.0 * np.sin(omega / 2) / np.sqrt(150.0) / cycle_hz, rel=1e-9)


def test_anisotropy_and_size_variation_by_hand():
    T = 200
    t = np.arange(T)
    hand = np.zeros((T, 4))
    hand[:, 0] = 1
    hand[:, 1] = 30 * np.sin(0.1 * t)          # horizontal sweep, std 30 / sqrt 2
    hand[:, 2] = 3 * np.sin(0.1 * t + 0.5)     # small vertical wobble, std 3 / sqrt 2
    side = 10 + 2 * np.sign(np.sin(0.05 * t))  # hand size alternates 8 and 12 px
    hand[:, 3] = side ** 2
    f = take_features("default", hand, _zeros(T, 12), _zeros(T, 36), _zeros(T, 25), image_height=120, fps=30.0)
    x, y = hand[:, 1], hand[:, 2]
    path = f[PATH]
    # (std x - std y) / mean size: about (30 - 3) / sqrt 2 / 10.7 = 1.8 hand sizes
    assert path[0] == pytest.approx((x.std() - y.std()) / side.mean(), rel=1e-6)
    assert path[0] > 1.5
    assert path[2] == pytest.approx(side.std() / side.mean(), rel=1e-9)
    assert abs(path[1]) < 0.1   # barely turning (turns per cycle)


def test_anisotropy_of_a_hand_that_hardly_moves_is_small():
    """A hand that stays in place (moving in depth) has a path anisotropy near 0 whatever the direction
    of its jitter: the log ratio of spreads used before gave it up to +-3."""
    T = 120
    t = np.arange(T)
    hand = np.zeros((T, 4))
    hand[:, 0] = 1
    hand[:, 2] = 0.5 * np.sin(0.3 * t)         # half a pixel of vertical jitter, no horizontal motion
    hand[:, 3] = (12 + 3 * np.sin(0.2 * t)) ** 2
    path = take_features("default", hand, _zeros(T, 12), _zeros(T, 36), _zeros(T, 25), image_height=120, fps=30.0)[PATH]
    assert -0.05 < path[0] < 0.0     # -(0.5 / sqrt 2) / 12: a thirtieth of a hand size


def test_streaming_equals_the_whole_take_and_misses_are_skipped():
    rng = np.random.default_rng(0)
    T = 60
    hand = _circle(T=T)
    hand[rng.random(T) < 0.3, 0] = 0           # the hand is lost on some frames
    direction, histogram, pulses = rng.random((T, 12)), rng.random((T, 36)), rng.integers(0, 2, (T, 25))
    whole = take_features("default", hand, direction, histogram, pulses, 120, 30.0)
    sums = TakeSums.empty()
    for k in range(T):
        sums = sums.add(hand[k], direction[k], angle_distribution(histogram[k]), pulses[k], 120, 30.0)
    np.testing.assert_allclose(sums.features("default"), whole, rtol=1e-12, atol=1e-14)
    assert whole.shape == (TAKE_FEATURES["default"],)
    np.testing.assert_allclose(take_features("paper", hand, direction, histogram, pulses, 120, 30.0), pulses.mean(axis=0))


def test_running_features_are_those_of_each_prefix_of_the_take():
    rng = np.random.default_rng(1)
    T = 40
    hand = _circle(T=T)
    hand[rng.random(T) < 0.3, 0] = 0
    direction, histogram, pulses = rng.random((T, 12)), rng.random((T, 36)), rng.integers(0, 2, (T, 25))
    for preset in ("paper", "default"):
        rows = running_take_features(preset, hand, direction, histogram, pulses, 120, 30.0)
        assert rows.shape == (T, TAKE_FEATURES[preset])
        for k in (0, 7, T - 1):  # row k: the take cut after frame k
            expected = take_features(preset, hand[:k + 1], direction[:k + 1], histogram[:k + 1], pulses[:k + 1], 120, 30.0)
            np.testing.assert_allclose(rows[k], expected, rtol=1e-12, atol=1e-14)


def test_features_do_not_depend_on_the_image_size():
    T = 50
    hand = _circle(T=T)
    double = hand.copy()
    double[:, 1:3] *= 2
    double[:, 3] *= 4
    theta = np.tile([0.5, 0, 0, -1.0, 0, 0], (T, 1))
    args = (_zeros(T, 12), _zeros(T, 36), _zeros(T, 25))
    np.testing.assert_allclose(take_features("default", hand, *args, 120, 30.0),
                               take_features("default", double, *args, 240, 30.0))
    small = frame_features("default", _zeros(T, 36), _zeros(T, 12), hand, theta, 120)
    large = frame_features("default", _zeros(T, 36), _zeros(T, 12), double, 2 * theta, 240)
    np.testing.assert_allclose(small, large)
    assert small.shape == (T, FRAME_FEATURES["default"])


def test_not_found_and_empty_takes_give_zeros_not_nan():
    T = 10
    hand = np.zeros((T, 4))
    f = take_features("default", hand, _zeros(T, 12), _zeros(T, 36), _zeros(T, 25), 120, 30.0)
    assert np.all(np.isfinite(f)) and not f.any()
    assert not TakeSums.empty().features("default").any()
    rows = frame_features("default", _zeros(T, 36), _zeros(T, 12), hand, _zeros(T, 6), 120)
    assert not rows.any()


def test_distributions_and_bad_input():
    v1 = np.zeros((3, 12, 4))
    v1[1, 2] = 0.5
    v1[2, 2, :2] = 1.0
    np.testing.assert_allclose(direction_distribution(v1), np.eye(12)[2] * 1.0)
    np.testing.assert_allclose(angle_distribution(np.arange(36.0)), np.arange(12) * 3 + 36)
    assert frame_features("paper", np.ones(36)).shape == (36,)
    with pytest.raises(InvalidArgument, match="preset"):
        frame_features("fancy", np.ones(36))
    with pytest.raises(InvalidArgument, match="finite"):
        frame_features("paper", np.full(36, np.nan))


def test_rhythm_of_a_periodic_and_of_a_two_tone_motion():
    """A 1 Hz circle puts (nearly) all its power within 0.2 Hz of 1 Hz and in the band holding 1 Hz; a
    path mixing 0.4 Hz and 2.3 Hz splits its power between two far bands."""
    from gest_drake.core.features import SPECTRUM_HZ, N_BANDS

    T, fps = 120, 30.0
    t = np.arange(T) / fps
    hand = np.zeros((T, 4))
    hand[:, 0], hand[:, 3] = 1, 150.0
    hand[:, 1], hand[:, 2] = 20 * np.cos(2 * np.pi * t), 20 * np.sin(2 * np.pi * t)
    rhythm = take_features("default", hand, _zeros(T, 12), _zeros(T, 36), _zeros(T, 25), 120, fps)[RHYTHM]
    bands, share = rhythm[:N_BANDS], rhythm[N_BANDS]
    assert share > 0.85 and bands.sum() == pytest.approx(1.0)  # 4 s of signal: 0.25 Hz resolution, some leakage
    band_of = np.searchsorted(np.linspace(0, len(SPECTRUM_HZ), N_BANDS + 1).astype(int)[1:],
                              np.argmin(np.abs(SPECTRUM_HZ - 1.0)), side="right")
    assert np.argmax(bands) == band_of
    mixed = hand.copy()
    mixed[:, 1] = 20 * np.sin(2 * np.pi * 0.4 * t)
    mixed[:, 2] = 20 * np.sin(2 * np.pi * 2.3 * t)
    rhythm = take_features("default", mixed, _zeros(T, 12), _zeros(T, 36), _zeros(T, 25), 120, fps)[RHYTHM]
    assert rhythm[N_BANDS] < 0.7 and np.sort(rhythm[:N_BANDS])[-2] > 0.25


def test_smoothing_is_the_exponential_moving_average_by_hand():
    from gest_drake.core.features import smooth_joint_angles

    q = np.array([[0.0] * 6, [1.0] * 6, [1.0] * 6, [0.0] * 6])
    y = smooth_joint_angles(q, 0.25)
    # y0 = q0; y1 = 0.25; y2 = 0.25 + 0.75 * 0.25 = 0.4375; y3 = 0.75 * 0.4375 = 0.328125
    np.testing.assert_allclose(y[:, 0], [0.0, 0.25, 0.4375, 0.328125])
    np.testing.assert_array_equal(smooth_joint_angles(q, 1.0), q)
    with pytest.raises(InvalidArgument, match="alpha"):
        smooth_joint_angles(q, 0.0)


def test_the_same_motion_at_15_30_and_60_fps_gives_the_same_take_features():
    # A hand circling counterclockwise at 0.8 Hz for 3 s while its size swings, filmed at three frame
    # rates: the path descriptors are per second and the SNN steps on its own 30 Hz clock, so the take
    # features agree. Tolerance 3% (relative; the pulse rates: 5% of their sum, a pulse or two of 90
    # steps on a threshold's edge): per frame the hand
    # moves along a chord of the circle, sin(w) / w and 2 sin(w/2) / w short of the arc (1.8% for the
    # angular step at 15 fps), and the SNN sees chord positions between frames.
    from gest_drake.core.snn import SpikingGrid

    def features_at(fps):
        t = np.arange(int(round(3.0 * fps))) / fps
        angle = 2 * np.pi * 0.8 * t
        side = 12 + 2 * np.sin(2 * np.pi * 0.4 * t)
        hand = np.column_stack([np.ones_like(t), 30 * np.cos(angle) - 10, 25 * np.sin(angle), side ** 2])
        snn = SpikingGrid(clock_hz=30.0)
        pulses = snn.run(hand[:, 1:3], np.ones(len(t), bool), (160, 120), fps=fps)
        return take_features("default", hand, _zeros(len(t), 12), _zeros(len(t), 36), pulses, 120, fps)

    reference = features_at(30.0)
    assert reference[PATH][1] > 0.9  # counterclockwise, about one turn per cycle
    for fps in (15.0, 60.0):
        f = features_at(fps)
        np.testing.assert_allclose(f[PATH], reference[PATH], rtol=0.03, atol=1e-9)
        assert np.abs(f[:25] - reference[:25]).sum() <= 0.05 * reference[:25].sum()
        np.testing.assert_allclose(f[RHYTHM], reference[RHYTHM], atol=0.03)
    # the paper preset's per-frame pulses are not per second: its SNN sees a 15 fps video otherwise
    assert not np.allclose(take_features("paper", *_paper_inputs(15.0)), take_features("paper", *_paper_inputs(30.0)),
                           atol=0.02)


def _paper_inputs(fps):
    from gest_drake.core.snn import SpikingGrid

    t = np.arange(int(round(3.0 * fps))) / fps
    angle = 2 * np.pi * 0.8 * t
    hand = np.column_stack([np.ones_like(t), 30 * np.cos(angle) - 10, 25 * np.sin(angle), np.full_like(t, 144.0)])
    pulses = SpikingGrid().run(hand[:, 1:3], np.ones(len(t), bool), (160, 120))
    return hand, _zeros(len(t), 12), _zeros(len(t), 36), pulses, 120, fps
