"""Motion history (gest_drake.core.mhi) against its definition, an independent re-implementation of OpenCV's
binary motion template, and a brute-force Eq. 4 histogram."""

from __future__ import annotations

import numpy as np
import pytest

from gest_drake.core.mhi import MotionHistory, histogram, mhi_step


def opencv_motion_history(silhouettes: np.ndarray, duration: int, first_timestamp: int) -> np.ndarray:
    """OpenCV's cv2.motempl.updateMotionHistory semantics in a plain loop, normalised to [0, 1].

    mhi starts at 0; at each timestamp t: mhi[silhouette] = t; mhi[(silhouette == 0) & (mhi < t - duration)] = 0;
    output (mhi - (t - duration)) / duration clipped to [0, 1].
    """
    mhi = np.zeros(silhouettes.shape[1:])
    out = []
    for k, silhouette in enumerate(silhouettes):
        t = first_timestamp + k
        mhi[silhouette != 0] = t
        mhi[(silhouette == 0) & (mhi < t - duration)] = 0
        out.append(np.clip((mhi - (t - duration)) / duration, 0.0, 1.0))
    return np.array(out)


@pytest.mark.parametrize("duration", [1, 2, 5, 7])
def test_single_pulse_is_kept_for_exactly_its_duration(duration):
    t0, frames = 3, 20
    history = MotionHistory(duration)
    trace = []
    for t in range(frames):
        trace.append(history.update(np.array([1.0 if t == t0 else 0.0]))[0])
    trace = np.array(trace)
    expected = np.zeros(frames)
    k = np.arange(duration)
    expected[t0 + k] = 1.0 - k / duration
    np.testing.assert_allclose(trace, expected, atol=1e-12)
    assert np.all(trace[t0 + duration :] == 0.0)  # exactly 0, no rounding residue
    assert np.all(trace[:t0] == 0.0)
    assert np.count_nonzero(trace) == duration
    assert trace[t0] == 1.0


def test_decays_monotonically_and_graded():
    d = 5
    h = mhi_step(np.zeros(3), np.array([0.5, 1.0, 0.4]), d)
    seq = [h]
    for _ in range(6):
        h = mhi_step(h, np.zeros(3), d)
        seq.append(h)
    seq = np.array(seq)
    assert np.all(np.diff(seq, axis=0) <= 0)
    np.testing.assert_allclose(seq[:, 0], [0.5, 0.3, 0.1, 0, 0, 0, 0], atol=1e-12)
    np.testing.assert_allclose(seq[:, 2], [0.4, 0.2, 0, 0, 0, 0, 0], atol=1e-12)
    assert seq[2, 2] == 0.0  # 0.4 - 2 * 0.2 is exactly 0
    # A weaker response does not lower a stronger memory; a stronger one replaces it.
    h = mhi_step(np.array([0.8, 0.3]), np.array([0.5, 0.9]), d)
    np.testing.assert_allclose(h, [0.6, 0.9])


def test_graded_rule_on_random_sequences():
    rng = np.random.default_rng(0)
    d = 4
    h = np.zeros((3, 12, 9))
    for _ in range(30):
        r = rng.random(h.shape) * (rng.random(h.shape) < 0.3)
        new = mhi_step(h, r, d)
        np.testing.assert_allclose(new, np.clip(np.maximum(r, h - 1 / d), 0, 1), atol=1e-9)
        assert new.dtype == np.float64 and new.min() >= 0 and new.max() <= 1
        h = new


@pytest.mark.parametrize("duration", [1, 2, 3, 5, 6])
def test_binary_responses_match_opencv_motion_templates(duration):
    rng = np.random.default_rng(duration)
    silhouettes = (rng.random((40, 3, 12, 10)) < rng.uniform(0.05, 0.5)).astype(np.uint8)
    reference = opencv_motion_history(silhouettes, duration, first_timestamp=duration)
    history = MotionHistory(duration)
    ours = np.array([history.update(s.astype(float)) for s in silhouettes])
    np.testing.assert_allclose(ours, reference, atol=1e-12)
    np.testing.assert_array_equal(ours == 0, reference == 0)
    np.testing.assert_array_equal(ours == 1, silhouettes == 1)


def test_reset_and_copies():
    history = MotionHistory(3)
    out = history.update(np.ones(4))
    out[:] = 7.0  # the returned array is a copy
    np.testing.assert_allclose(history.update(np.zeros(4)), 2 / 3)
    history.reset()
    assert history.history is None
    np.testing.assert_array_equal(history.update(np.zeros(5)), np.zeros(5))  # new shape after reset


def test_histogram_equals_brute_force_mean():
    rng = np.random.default_rng(3)
    h = rng.random((3, 12, 17))
    hist = histogram(h)
    assert hist.shape == (36,)
    for k in range(3):
        for p in range(12):
            total = 0.0
            for i in range(17):
                total += h[k, p, i]
            assert hist[12 * k + p] == pytest.approx(total / 17)


def test_bad_input():
    for duration in (0, -1, -2.5, float("inf"), float("nan"), True, "5", None):
        with pytest.raises(ValueError, match="duration"):
            MotionHistory(duration)
        with pytest.raises(ValueError, match="duration"):
            mhi_step(np.zeros(3), np.zeros(3), duration)
    with pytest.raises(ValueError, match="shape"):
        mhi_step(np.zeros((3, 12, 5)), np.zeros((3, 12, 6)), 5)
    with pytest.raises(ValueError, match="finite"):
        mhi_step(np.zeros(3), np.array([0.0, np.nan, 0.0]), 5)
    with pytest.raises(ValueError, match="finite"):
        mhi_step(np.array([np.inf, 0, 0]), np.zeros(3), 5)
    history = MotionHistory(5)
    history.update(np.zeros((3, 12, 4)))
    with pytest.raises(ValueError, match="shape"):
        history.update(np.zeros((3, 12, 5)))
    with pytest.raises(ValueError, match="finite"):
        history.update(np.full((3, 12, 4), np.nan))
    with pytest.raises(ValueError, match="shape"):
        histogram(np.zeros((36, 4)))
    with pytest.raises(ValueError, match="shape"):
        histogram(np.zeros((3, 12, 0)))
    with pytest.raises(ValueError, match="finite"):
        histogram(np.full((3, 12, 4), np.nan))


def test_empty_input_gives_zeros():
    assert np.all(histogram(np.zeros((3, 12, 8))) == 0)
    h = mhi_step(np.zeros((3, 12, 8)), np.zeros((3, 12, 8)), 5)
    assert np.all(h == 0) and np.all(np.isfinite(h))


def test_fractional_memory_and_frames_of_memory():
    from gest_drake.core.mhi import frames_of_memory

    # 5 frames at 30 fps is 1/6 s: 10 frames at 60 fps, 2.5 at 15 fps, exactly 5 at 30
    assert frames_of_memory(5, 30.0) == 5 and frames_of_memory(5, 60.0) == 10.0
    assert frames_of_memory(5, 15.0) == 2.5
    h = mhi_step(np.zeros(2), np.array([1.0, 0.5]), 2.5)
    h = mhi_step(h, np.zeros(2), 2.5)
    np.testing.assert_allclose(h, [0.6, 0.1])
    for fps in (0, -1, float("nan"), None):
        with pytest.raises(ValueError, match="fps"):
            frames_of_memory(5, fps)
