"""V1/MT and MST neurons (gest_drake.core.neurons) against independent truths: brute-force pooling, Eq. 3
by hand, translating patches and the four motion patterns of seed 000's Figure 1."""

from __future__ import annotations

import numpy as np
import pytest

from gest_drake.core.camera import pixel_to_image
from gest_drake.core.neurons import (
    NeuronConfig,
    ReceptiveFields,
    neuron_responses,
    response_maps,
    tuning,
)

W, H = 160, 120


@pytest.fixture(scope="module")
def fields() -> ReceptiveFields:
    return ReceptiveFields(W, H, NeuronConfig())


def image_xy(width: int = W, height: int = H) -> tuple[np.ndarray, np.ndarray]:
    rows, cols = np.mgrid[0:height, 0:width]
    xy = pixel_to_image(cols, rows, width, height)
    return xy[..., 0], xy[..., 1]


def flow_from_theta(theta, width: int = W, height: int = H) -> tuple[np.ndarray, np.ndarray]:
    """The affine flow of Eq. 1-2: theta = [v0, vx, vy, u0, ux, uy], u = u0 + ux x + uy y, v = v0 + vx x + vy y."""
    v0, vx, vy, u0, ux, uy = theta
    x, y = image_xy(width, height)
    return u0 + ux * x + uy * y, v0 + vx * x + vy * y


def theta_about(cx: float, cy: float, a: float, b: float, c: float, d: float) -> list[float]:
    """theta of the flow (u, v) = [[a, b], [c, d]] (x - cx, y - cy): a linear pattern centred at (cx, cy)."""
    return [-(c * cx + d * cy), c, d, -(a * cx + b * cy), a, b]


def disc(cx: float, cy: float, radius: float) -> np.ndarray:
    x, y = image_xy()
    return np.hypot(x - cx, y - cy) <= radius


def octagon(cx: float, cy: float, circumradius: float) -> np.ndarray:
    """Regular octagon mask by a vectorised point-in-convex-polygon test (left of every CCW edge)."""
    x, y = image_xy()
    angles = np.radians(22.5 + 45.0 * np.arange(8))
    vx, vy = cx + circumradius * np.cos(angles), cy + circumradius * np.sin(angles)
    ex, ey = np.roll(vx, -1) - vx, np.roll(vy, -1) - vy
    cross = ex[:, None, None] * (y[None] - vy[:, None, None]) - ey[:, None, None] * (x[None] - vx[:, None, None])
    return np.all(cross >= 0, axis=0)


# ----------------------------------------------------------------------------------------- receptive fields


@pytest.mark.parametrize("size", [(160, 120), (64, 48), (320, 240), (97, 31)])
def test_fields_cover_every_pixel(size):
    width, height = size
    f = ReceptiveFields(width, height)
    per_pixel = np.asarray(f.membership.sum(axis=0)).ravel()
    assert per_pixel.shape == (width * height,)
    assert per_pixel.min() >= 1
    assert f.membership.shape == (f.count, width * height)
    assert f.centres.shape == (f.count, 2)


def test_radius_scales_with_image_size():
    assert ReceptiveFields(160, 120).radius == pytest.approx(6.0)
    assert ReceptiveFields(320, 240).radius == pytest.approx(12.0)
    assert ReceptiveFields(80, 60).radius == pytest.approx(3.0)


def test_neighbours_overlap_by_twenty_percent_of_the_diameter(fields):
    c = fields.centres
    dist = np.hypot(*(c[:, None, :] - c[None, :, :]).transpose(2, 0, 1))
    np.fill_diagonal(dist, np.inf)
    nearest = dist.min(axis=1)
    diameter = 2 * fields.radius
    overlap = (diameter - nearest) / diameter
    np.testing.assert_allclose(overlap, 0.2, atol=1e-9)
    # Hexagonal grid: interior RFs have six neighbours at that distance.
    neighbours = np.sum(np.isclose(dist, nearest.min()), axis=1)
    interior = np.all(np.abs(c) < np.array([W / 2 - 2 * diameter, H / 2 - 2 * diameter]), axis=1)
    assert interior.sum() > 20
    assert np.all(neighbours[interior] == 6)


def test_membership_is_the_disc_by_brute_force(fields):
    x, y = image_xy()
    for i in [0, fields.count // 3, fields.count // 2, fields.count - 1]:
        cx, cy = fields.centres[i]
        truth = (np.hypot(x - cx, y - cy) <= fields.radius).ravel()
        row = fields.membership[i].toarray().ravel() > 0
        np.testing.assert_array_equal(row, truth)


def test_pool_equals_brute_force_mean(fields):
    rng = np.random.default_rng(0)
    values = rng.normal(size=(H, W))
    mask = rng.random((H, W)) < 0.3
    values_with_nan = np.where(mask, values, np.nan)  # outside the mask is ignored
    means, counts = fields.pool(values_with_nan, mask)
    x, y = image_xy()
    for i in [1, 50, 120, 200, fields.count - 2]:
        inside = (np.hypot(x - fields.centres[i, 0], y - fields.centres[i, 1]) <= fields.radius) & mask
        if inside.sum() >= fields.min_pixels:
            assert counts[i] == inside.sum()
            assert means[i] == pytest.approx(values[inside].mean())
        else:
            assert counts[i] == 0 and means[i] == 0


def test_pool_min_pixels():
    f = ReceptiveFields(W, H, NeuronConfig(min_pixels=10))
    x, y = image_xy()
    i = f.count // 2
    d = np.hypot(x - f.centres[i, 0], y - f.centres[i, 1])
    order = np.argsort(d.ravel())
    for n, expect in [(9, 0), (10, 10)]:
        mask = np.zeros(H * W, bool)
        mask[order[:n]] = True  # the n pixels nearest RF i's centre: all inside it
        means, counts = f.pool(np.full((H, W), 2.5), mask.reshape(H, W))
        assert counts[i] == expect
        assert means[i] == (2.5 if expect else 0.0)


# ------------------------------------------------------------------------------------------------- Eq. 3


def test_eq3_by_hand():
    config = NeuronConfig(speeds_px_per_frame=(1.0, 3.0, 5.0), sigma_speed=1.5, sigma_angle=325.0)
    g = tuning(np.array([2.0, 3.0]), np.array([45.0, 350.0]), config)
    assert g.shape == (3, 12, 2)
    # I_s = 2, I_theta = 45 at s = 1, theta = 30: exp(-1 / 1.5) exp(-15^2 / 325)
    # = 0.5134171 * 0.5004199 = 0.2569242.
    assert g[0, 1, 0] == pytest.approx(0.2569242, abs=1e-6)
    # ... at s = 5, theta = 90: exp(-9 / 1.5) exp(-45^2 / 325) = 0.0024788 * 0.0019679 = 4.8780e-6.
    assert g[2, 3, 0] == pytest.approx(4.8780e-6, rel=1e-3)
    # I_s = 3, I_theta = 350 at s = 3, theta = 0: the difference wraps to -10 deg: 1 * exp(-100 / 325) = 0.7351414.
    assert g[1, 0, 1] == pytest.approx(0.7351414, abs=1e-6)
    # ... and at theta = 330: difference +20: exp(-400 / 325) = 0.2920678.
    assert g[1, 11, 1] == pytest.approx(0.2920678, abs=1e-6)


def test_eq3_through_neuron_responses(fields):
    # A uniform flow of speed 2 at 45 deg filling the whole image: every RF sees I_s = 2, I_theta = 45.
    angle = np.radians(45.0)
    u, v = np.full((H, W), 2 * np.cos(angle)), np.full((H, W), 2 * np.sin(angle))
    r = neuron_responses(u, v, np.ones((H, W), bool), fields)
    full = fields.pixels_per_field >= fields.min_pixels
    np.testing.assert_allclose(r.v1_mt[0, 1, full], 0.2569242, atol=1e-6)
    # s = 1, theta = 90: exp(-1 / 1.5) exp(-45^2 / 325) = 0.5134171 * 0.0019679 = 0.0010104.
    np.testing.assert_allclose(r.v1_mt[0, 3, full], 0.0010104, atol=1e-7)


# -------------------------------------------------------------------------------------- V1/MT and MST


@pytest.mark.parametrize("ring,speed", [(0, 0.4), (0, 1.0), (1, 3.0), (1, 2.4), (2, 5.0), (2, 6.0)])
@pytest.mark.parametrize("direction", range(12))
def test_translation_fires_its_direction_and_speed(fields, direction, ring, speed):
    angle = np.radians(30.0 * direction + 3.0)  # slightly off the preferred direction
    u, v = flow_from_theta([speed * np.sin(angle), 0, 0, speed * np.cos(angle), 0, 0])
    mask = disc(-12.0, 7.0, 22.0)
    r = neuron_responses(u, v, mask, fields)
    total = r.v1_mt.sum(axis=2)
    assert np.unravel_index(np.argmax(total), total.shape) == (ring, direction)
    assert r.mst.max() < 1e-6


@pytest.mark.parametrize(
    "name,matrix,expected_angle",
    [
        ("expansion", (0.05, 0.0, 0.0, 0.05), 0),
        ("contraction", (-0.05, 0.0, 0.0, -0.05), 180),
        ("clockwise", (0.0, 0.05, -0.05, 0.0), 90),  # u = w (y - cy), v = -w (x - cx)
        ("counterclockwise", (0.0, -0.05, 0.05, 0.0), 270),  # u = -w (y - cy), v = w (x - cx)
    ],
)
def test_figure1_octagon_fires_its_pattern_angle(fields, name, matrix, expected_angle):
    cx, cy = 9.0, -6.0
    u, v = flow_from_theta(theta_about(cx, cy, *matrix))
    mask = octagon(cx, cy, 40.0)
    r = neuron_responses(u, v, mask, fields)
    per_angle = r.mst.sum(axis=(0, 2))
    assert np.argmax(per_angle) == expected_angle // 30, (name, per_angle.round(2))
    # Clearly: the preferred angle carries most of the MST activity, and it is substantial.
    assert per_angle[expected_angle // 30] > 0.5 * per_angle.sum()
    assert per_angle[expected_angle // 30] > 5.0


def test_response_ranges_on_random_flows(fields):
    rng = np.random.default_rng(1)
    for _ in range(5):
        theta = rng.normal(scale=[2, 0.05, 0.05, 2, 0.05, 0.05])
        u, v = flow_from_theta(theta)
        u = u + rng.normal(scale=0.3, size=u.shape)
        v = v + rng.normal(scale=0.3, size=v.shape)
        mask = rng.random((H, W)) < 0.7
        r = neuron_responses(u, v, mask, fields)
        for a in (r.v1_mt, r.mst):
            assert a.shape == (3, 12, fields.count) and a.dtype == np.float64
            assert np.all(np.isfinite(a)) and a.min() >= 0 and a.max() <= 1


def test_still_hand_and_empty_mask_are_silent(fields):
    zero = np.zeros((H, W))
    for mask in (disc(0, 0, 20), np.zeros((H, W), bool)):
        r = neuron_responses(zero, zero, mask, fields)
        assert np.all(r.v1_mt == 0) and np.all(r.mst == 0)
    r = neuron_responses(np.full((H, W), np.nan), np.full((H, W), np.nan), np.zeros((H, W), bool), fields)
    assert np.all(r.v1_mt == 0) and np.all(r.mst == 0)


def test_only_rfs_with_hand_pixels_respond(fields):
    mask = disc(30.0, 20.0, 10.0)
    u, v = flow_from_theta([1, 0, 0, 1, 0, 0])
    r = neuron_responses(np.where(mask, u, np.nan), np.where(mask, v, np.nan), mask, fields)
    _, counts = fields.pool(np.ones((H, W)), mask)
    assert np.all(r.v1_mt[:, :, counts == 0] == 0)
    assert np.all(r.v1_mt.max(axis=(0, 1))[counts > 0] > 0.1)


def test_bad_input(fields):
    u = np.zeros((H, W))
    mask = np.ones((H, W), bool)
    with pytest.raises(ValueError, match="shape"):
        neuron_responses(np.zeros((H, W + 1)), u, mask, fields)
    with pytest.raises(ValueError, match="shape"):
        neuron_responses(u, u, np.ones((H - 1, W), bool), fields)
    with pytest.raises(ValueError, match="boolean"):
        neuron_responses(u, u, np.ones((H, W)), fields)
    bad = u.copy()
    bad[60, 80] = np.nan
    with pytest.raises(ValueError, match="finite"):
        neuron_responses(bad, u, mask, fields)
    with pytest.raises(ValueError, match="finite"):
        fields.pool(bad, mask)
    with pytest.raises(ValueError):
        NeuronConfig(rf_overlap=0.7)
    with pytest.raises(ValueError):
        NeuronConfig(sigma_angle=0.0)
    with pytest.raises(ValueError):
        ReceptiveFields(0, 10)


def test_response_maps_paint_the_max_over_overlapping_fields(fields):
    values = (np.arange(fields.count) % 7) / 7.0
    image = response_maps(values, fields, H, W)
    assert image.shape == (H, W)
    x, y = image_xy()
    rng = np.random.default_rng(2)
    for r, c in zip(rng.integers(0, H, 30), rng.integers(0, W, 30)):
        inside = np.hypot(fields.centres[:, 0] - x[r, c], fields.centres[:, 1] - y[r, c]) <= fields.radius
        assert image[r, c] == pytest.approx(values[inside].max())
    with pytest.raises(ValueError):
        response_maps(values, fields, H + 1, W)
    with pytest.raises(ValueError):
        response_maps(values[:-1], fields, H, W)



def test_responses_on_a_box_equal_the_whole_fields_bit_for_bit(fields):
    # the perception diagram hands the neurons the flow on the hand's box only (FlowField.on_box): the same
    # responses as of the whole field, whatever lies outside the box; a box that misses part of the mask
    # is refused
    from gest_drake.core.neurons import neuron_responses_on_box
    from gest_drake.errors import InvalidArgument

    rng = np.random.default_rng(3)
    cx, cy = 9.0, -6.0
    u, v = flow_from_theta(theta_about(cx, cy, 0.0, -0.05, 0.05, 0.0))
    u, v = u + rng.normal(scale=0.2, size=u.shape), v + rng.normal(scale=0.2, size=v.shape)
    mask = octagon(cx, cy, 40.0)
    rows, cols = np.flatnonzero(mask.any(axis=1)), np.flatnonzero(mask.any(axis=0))
    expected = neuron_responses(u, v, mask, fields)
    assert expected.mst.max() > 0.5
    for grow in (0, 3):  # the mask's bounding box, and a larger box
        box = (slice(rows[0] - grow, rows[-1] + 1 + grow), slice(cols[0] - grow, cols[-1] + 1 + grow))
        r = neuron_responses_on_box(u[box], v[box], box, mask, fields)
        np.testing.assert_array_equal(r.v1_mt, expected.v1_mt)
        np.testing.assert_array_equal(r.mst, expected.mst)
    empty = neuron_responses_on_box(np.zeros((0, 0)), np.zeros((0, 0)), (slice(0, 0), slice(0, 0)),
                                    np.zeros((H, W), bool), fields)
    assert not empty.v1_mt.any() and not empty.mst.any()
    short = (slice(rows[0] + 1, rows[-1] + 1), slice(cols[0], cols[-1] + 1))
    with pytest.raises(InvalidArgument, match="box"):
        neuron_responses_on_box(u[short], v[short], short, mask, fields)
