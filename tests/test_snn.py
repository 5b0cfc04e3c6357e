"""The 5 x 5 spiking network (gest_drake.core.snn) against hand-derived geometry, the RBF formula, the Hebbian
rule's causality and the paper's reported behaviour (sequential firing, interpolation of missed detections)."""

from __future__ import annotations

import numpy as np
import pytest

from gest_drake.core.camera import pixel_to_image
from gest_drake.core.snn import N_NEURONS, SNNConfig, SpikingGrid, grid_centres
from gest_drake.errors import InvalidArgument

SIZE = (160, 120)
CENTRES = grid_centres(SIZE)
NO_WEIGHTS = np.zeros((N_NEURONS, N_NEURONS))
# The 16 outer cells of the grid, counterclockwise on screen from the top-left corner: a circle at 5 x 5.
OUTER_RING = [0, 5, 10, 15, 20, 21, 22, 23, 24, 19, 14, 9, 4, 3, 2, 1]


def four_neighbours(index: int) -> list[int]:
    row, col = divmod(index, 5)
    return [i for i in range(N_NEURONS) if abs(i // 5 - row) + abs(i % 5 - col) == 1]


def still(index: int, frames: int = 60):
    return np.repeat(CENTRES[index][None, :], frames, axis=0), np.ones(frames, bool)


def test_grid_centres_are_the_cell_centres_of_a_5x5_tiling():
    # A 160-pixel row splits into 5 cells of 32 columns; cell k's centre column is 32 k + 15.5 (pixel
    # centres at integer columns), and rows likewise with 24-row cells; row 0 of the grid is the top row.
    cols, rows = np.meshgrid(32 * np.arange(5) + 15.5, 24 * np.arange(5) + 11.5)
    expected = pixel_to_image(cols.ravel(), rows.ravel(), *SIZE)
    np.testing.assert_allclose(CENTRES, expected, atol=1e-12)
    np.testing.assert_allclose(CENTRES[12], [0.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(CENTRES[0], [-64.0, 48.0])


def test_input_is_the_radial_basis_of_the_distance_in_width_units():
    grid = SpikingGrid()
    hand = np.array([10.0, -7.0])
    sigma = SNNConfig().sigma_in
    expected = np.exp(-np.sum((hand - CENTRES) ** 2, axis=1) / SIZE[0] ** 2 / (2 * sigma**2))
    np.testing.assert_allclose(grid.input_currents(hand, True, SIZE), expected, rtol=1e-12)
    assert np.all(grid.input_currents(np.array([np.nan, np.nan]), False, SIZE) == 0.0)


@pytest.mark.parametrize("index", [12, 7, 0, 19])
def test_still_hand_fires_its_neuron_most_and_its_four_neighbours_next(index):
    sums = SpikingGrid().pulse_sums(*still(index), SIZE)
    neighbours = four_neighbours(index)
    others = [i for i in range(N_NEURONS) if i != index and i not in neighbours]
    assert sums[index] > sums[neighbours].max()
    assert sums[neighbours].min() > 0
    assert sums[neighbours].min() > sums[others].max()


@pytest.mark.parametrize("row", [1, 2, 4])
@pytest.mark.parametrize("direction", [1, -1])
def test_horizontal_sweep_fires_one_row_in_order(row, direction):
    frames = 50
    x = np.linspace(-SIZE[0] / 2, SIZE[0] / 2, frames)[::direction]
    path = np.stack([x, np.full(frames, CENTRES[5 * row, 1])], axis=1)
    pulses = SpikingGrid().run(path, np.ones(frames, bool), SIZE)
    row_neurons = list(range(5 * row, 5 * row + 5))[::direction]
    first = [np.flatnonzero(pulses[:, i])[0] for i in row_neurons]  # every row neuron fires
    mean_time = [np.flatnonzero(pulses[:, i]).mean() for i in row_neurons]
    assert np.all(np.diff(first) > 0) and np.all(np.diff(mean_time) > 0)
    per_row = pulses.sum(axis=0).reshape(5, 5).sum(axis=1)
    assert per_row[row] > np.delete(per_row, row).max()


def test_hand_never_found_gives_no_pulses_and_no_nan():
    grid = SpikingGrid()
    path = np.full((30, 2), np.nan)
    found = np.zeros(30, bool)
    pulses = grid.run(path, found, SIZE)
    assert pulses.shape == (30, N_NEURONS) and np.all(pulses == 0.0)
    trained = SpikingGrid().fit([(CENTRES[OUTER_RING * 3], np.ones(48, bool))], SIZE)
    assert np.all(trained.pulse_sums(path, found, SIZE) == 0.0)
    assert np.all(trained.pulse_rates(path, found, SIZE) == 0.0)


def test_nan_where_found_is_an_error():
    path = np.zeros((5, 2))
    path[2] = np.nan
    with pytest.raises(InvalidArgument, match="hand_path"):
        SpikingGrid().run(path, np.ones(5, bool), SIZE)
    found = np.ones(5, bool)
    found[2] = False
    assert np.all(np.isfinite(SpikingGrid().run(path, found, SIZE)))


def test_circle_and_vertical_line_are_distinguishable():
    grid = SpikingGrid()
    t = np.linspace(0, 4 * np.pi, 60)
    circle = np.stack([0.25 * SIZE[0] * np.cos(t), 0.3 * SIZE[1] * np.sin(t)], axis=1)
    line = np.stack([np.zeros(60), 0.4 * SIZE[1] * np.sin(t)], axis=1)
    found = np.ones(60, bool)
    circle_cols = grid.pulse_sums(circle, found, SIZE).reshape(5, 5).sum(axis=0)
    line_cols = grid.pulse_sums(line, found, SIZE).reshape(5, 5).sum(axis=0)
    # The line (x = 0) stays in the middle column; the circle swings to the columns left and right of it.
    assert line_cols[2] >= 0.8 * line_cols.sum()
    assert min(circle_cols[1], circle_cols[3]) >= 0.2 * circle_cols.sum()
    rates_circle = grid.pulse_rates(circle, found, SIZE)
    rates_line = grid.pulse_rates(line, found, SIZE)
    rates_circle_later = grid.pulse_rates(np.roll(circle, 7, axis=0), found, SIZE)  # same shape, other phase
    assert np.linalg.norm(rates_circle - rates_line) > 3 * np.linalg.norm(rates_circle - rates_circle_later)


def test_pulse_rates_are_sums_over_frames():
    grid = SpikingGrid()
    path, found = still(7, 40)
    np.testing.assert_array_equal(grid.pulse_rates(path, found, SIZE), grid.pulse_sums(path, found, SIZE) / 40)
    with pytest.raises(InvalidArgument):
        grid.pulse_rates(np.zeros((0, 2)), np.zeros(0, bool), SIZE)


def test_step_is_pure_and_matches_run():
    grid = SpikingGrid()
    t = np.linspace(0, 2 * np.pi, 25)
    path = np.stack([40 * np.cos(t), 30 * np.sin(t)], axis=1)
    found = np.arange(25) % 4 != 3
    weights = SpikingGrid().fit([(CENTRES[OUTER_RING * 2], np.ones(32, bool))], SIZE).weights_
    state = grid.initial_state()
    stepped = []
    for xy, seen in zip(path, found):
        before = state.membrane.copy()
        new_state, pulses = grid.step(state, xy, seen, SIZE, weights)
        np.testing.assert_array_equal(state.membrane, before)  # the old state is untouched
        state = new_state
        stepped.append(pulses)
    np.testing.assert_array_equal(np.array(stepped), grid.run(path, found, SIZE, weights))


def test_deterministic():
    takes = [(CENTRES[OUTER_RING * 3], np.ones(48, bool)), (CENTRES[[2, 7, 12, 17, 22] * 4], np.ones(20, bool))]
    a = SpikingGrid().fit(takes, SIZE)
    b = SpikingGrid().fit(takes, SIZE)
    np.testing.assert_array_equal(a.weights_, b.weights_)
    np.testing.assert_array_equal(a.run(*takes[0], SIZE), b.run(*takes[0], SIZE))


def test_same_path_scaled_to_320x240_gives_the_same_pulses_and_weights():
    t = np.linspace(0, 4 * np.pi, 70)
    path = np.stack([50 * np.cos(t) + 5, 35 * np.sin(t) - 3], axis=1)
    found = np.arange(70) % 5 != 0
    small = SpikingGrid().fit([(path, found)], (160, 120))
    large = SpikingGrid().fit([(2 * path, found)], (320, 240))
    np.testing.assert_array_equal(small.weights_, large.weights_)
    np.testing.assert_array_equal(small.run(path, found, (160, 120)), large.run(2 * path, found, (320, 240)))
    np.testing.assert_array_equal(grid_centres((320, 240)), 2 * CENTRES)


def test_hebbian_weights_point_along_the_trajectory():
    # Hand one cell per step along row 2, left to right: neuron i fires at step k and i + 1 at k + 1, so
    # p_{i+1}(t) p_i(t-1) = 1 and the rule strengthens i -> i+1 (weights_[i+1, i]), never i+1 -> i.
    config = SNNConfig()
    grid = SpikingGrid(config).fit([(CENTRES[[10, 11, 12, 13, 14] * 4], np.ones(20, bool))], SIZE)
    w = grid.weights_
    for i in range(10, 14):
        assert w[i + 1, i] > 0.5 * config.weight_max
        assert w[i, i + 1] == 0.0
    assert np.all(np.diag(w) == 0.0)
    assert np.all((w >= 0) & (w <= config.weight_max))
    assert np.all(w.sum(axis=1) <= config.weight_max * (1 + 1e-12))


def test_trained_network_interpolates_missed_detections_of_a_circle():
    # Seed 001, Fig. 6: detections one grid cell apart around the outer ring, every other one missing.
    laps = 3
    sequence = np.array(OUTER_RING * laps)
    path = CENTRES[sequence]
    grid = SpikingGrid().fit([(path, np.ones(len(sequence), bool))], SIZE)
    found = np.arange(len(sequence)) % 2 == 0
    tail = 10  # the hand leaves: not found for 10 more steps
    test_path = np.concatenate([path, np.full((tail, 2), np.nan)])
    test_found = np.concatenate([found, np.zeros(tail, bool)])
    trained = grid.run(test_path, test_found, SIZE)
    untrained = grid.run(test_path, test_found, SIZE, weights=NO_WEIGHTS)
    steps = np.arange(len(sequence))
    missing = steps[~found]
    # The neuron where the hand would have been fires in its turn in the trained network ...
    assert trained[missing, sequence[missing]].mean() >= 0.75
    # ... while an untrained network fires nothing at all on the steps without a detection.
    assert np.all(untrained[missing] == 0.0)
    # Both fire every detected neuron in its turn, and neither keeps firing once the hand has gone.
    present = steps[found]
    assert np.all(trained[present, sequence[present]] == 1.0)
    assert np.all(untrained[present, sequence[present]] == 1.0)
    assert np.all(trained[len(sequence) + 3 :] == 0.0)


def test_partial_fit_continues_and_fit_restarts():
    ring = (CENTRES[OUTER_RING], np.ones(16, bool))
    once = SpikingGrid().fit([ring], SIZE)
    twice = SpikingGrid().fit([ring, ring], SIZE)
    continued = SpikingGrid().fit([ring], SIZE).partial_fit([ring], SIZE)
    np.testing.assert_array_equal(continued.weights_, twice.weights_)
    assert not np.array_equal(once.weights_, twice.weights_)
    np.testing.assert_array_equal(SpikingGrid().fit([ring], SIZE).fit([ring], SIZE).weights_, once.weights_)


@pytest.mark.parametrize(
    "call",
    [
        lambda g: g.run(np.zeros((4, 3)), np.ones(4, bool), SIZE),
        lambda g: g.run(np.zeros((4, 2)), np.ones(3, bool), SIZE),
        lambda g: g.run(np.zeros((4, 2)), np.ones(4, bool), (0, 120)),
        lambda g: g.run(np.zeros((4, 2)), np.ones(4, bool), SIZE, weights=np.zeros((5, 5))),
        lambda g: g.run(np.zeros((4, 2)), np.ones(4, bool), SIZE, weights=np.full((25, 25), np.nan)),
        lambda g: g.fit([np.zeros((4, 2))], SIZE),
        lambda g: SNNConfig(threshold=-1.0),
        lambda g: SNNConfig(membrane_decay=1.5),
    ],
)
def test_bad_input_is_invalid_argument(call):
    with pytest.raises(InvalidArgument):
        call(SpikingGrid())


# ---------------------------------------------------------------------------------------- the clock

def _circle_at(fps: float, seconds: float = 3.0, hz: float = 0.8) -> np.ndarray:
    t = np.arange(int(round(seconds * fps))) / fps
    return np.stack([50 * np.cos(2 * np.pi * hz * t) - 20, 40 * np.sin(2 * np.pi * hz * t)], axis=1)


def test_clock_at_the_video_rate_is_the_per_frame_network_bit_for_bit():
    path = _circle_at(30.0)
    found = np.ones(len(path), bool)
    found[10:14] = False
    weights = SpikingGrid().fit([(path, np.ones(len(path), bool))], SIZE).weights_
    clocked = SpikingGrid(clock_hz=30.0)
    np.testing.assert_array_equal(clocked.run(path, found, SIZE, weights, fps=30.0),
                                  SpikingGrid().run(path, found, SIZE, weights))
    np.testing.assert_array_equal(SpikingGrid(clock_hz=30.0).fit([(path, found)], SIZE, fps=30.0).weights_,
                                  SpikingGrid().fit([(path, found)], SIZE).weights_)


def test_the_same_motion_at_15_20_and_60_fps_fires_at_the_same_rates():
    # Tolerance: at 15 and 20 fps the steps between frames see interpolated (chord) positions and the
    # last step of the take falls a little earlier; the rates of 25 neurons differ by at most 5% of
    # their sum (measured: 2%; 60 fps steps every other frame: the 30 fps positions, 0%).
    clocked = SpikingGrid(clock_hz=30.0)
    weights = clocked.fit([(_circle_at(30.0), np.ones(90, bool))], SIZE, fps=30.0).weights_
    reference = clocked.pulse_rates(_circle_at(30.0), np.ones(90, bool), SIZE, weights, fps=30.0)
    assert reference.sum() > 0.5
    for fps in (15.0, 20.0, 60.0):
        path = _circle_at(fps)
        rates = clocked.pulse_rates(path, np.ones(len(path), bool), SIZE, weights, fps=fps)
        assert np.abs(rates - reference).sum() <= 0.05 * reference.sum(), fps
    # without the clock (the paper's network) 15 fps fires at other rates: the test can tell
    per_frame = SpikingGrid()
    slow = per_frame.pulse_rates(_circle_at(15.0), np.ones(45, bool), SIZE, weights)
    assert np.abs(slow - per_frame.pulse_rates(_circle_at(30.0), np.ones(90, bool), SIZE, weights)).sum() \
        > 0.05 * reference.sum()


def test_frame_by_frame_clock_steps_give_the_offline_pulses():
    rng = np.random.default_rng(3)
    clocked = SpikingGrid(clock_hz=30.0).fit([(_circle_at(30.0), np.ones(90, bool))], SIZE, fps=30.0)
    for fps in (12.0, 20.0, 45.0):
        path = _circle_at(fps)
        found = rng.random(len(path)) > 0.25
        path[~found] = np.nan
        offline = clocked.run(path, found, SIZE, fps=fps)
        state, previous, online = clocked.initial_state(), (False, np.zeros(2)), []
        for k in range(len(path)):
            state, pulses = clocked.step_frame(state, k, fps, previous, path[k], found[k], SIZE, clocked.weights_)
            online.append(pulses)
            previous = (found[k], path[k])
        np.testing.assert_array_equal(np.array(online), offline)
        assert offline.sum() > 0


def test_clock_steps_interpolate_between_frames():
    from gest_drake.core.snn import clock_steps, step_count

    path = np.array([[0.0, 0.0], [10.0, 20.0], [20.0, 0.0]])
    positions, found, frames = clock_steps(path, np.array([True, True, False]), fps=15.0, clock_hz=30.0)
    # steps at 0, 1/30, 2/30, 3/30 and 4/30 s; frames at 0, 1/15 and 2/15 s: step 1 halfway from frame 0
    # to frame 1 (interpolated), step 3 halfway from frame 1 to the undetected frame 2 (half way or more:
    # the later frame's detection, none)
    assert step_count(3, 15.0, 30.0) == 5
    np.testing.assert_array_equal(frames, [0, 1, 1, 2, 2])
    np.testing.assert_allclose(positions[:3], [[0, 0], [5, 10], [10, 20]])
    np.testing.assert_array_equal(found, [True, True, True, False, False])
    with pytest.raises(InvalidArgument, match="fps"):
        SpikingGrid(clock_hz=30.0).run(path, np.ones(3, bool), SIZE)
