"""Affine optical flow (gest_drake.core.flow) against exactly known affine motions of an analytic texture."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from gest_drake.core.camera import pixel_to_image
from gest_drake.core.flow import FlowConfig, affine_flow, affine_flow_field, affine_flow_status

H, W = 120, 160
COLS, ROWS = np.meshgrid(np.arange(W), np.arange(H))
XY = pixel_to_image(COLS, ROWS, W, H)
X, Y = XY[..., 0], XY[..., 1]

# A smooth random texture: a sum of plane waves (wavelengths 8-30 px), so any warp of it is exact.
_rng = np.random.default_rng(7)
_K = 12
_ANGLE = _rng.uniform(0, np.pi, _K)
_WAVENUMBER = 2 * np.pi / _rng.uniform(8, 30, _K)
_PHASE = _rng.uniform(0, 2 * np.pi, _K)


def texture(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Grey level (about 128 +- 90) of the texture at image-frame points."""
    kx, ky = _WAVENUMBER * np.cos(_ANGLE), _WAVENUMBER * np.sin(_ANGLE)
    return 128 + 90 / np.sqrt(_K) * np.sin(kx * x[..., None] + ky * y[..., None] + _PHASE).sum(-1)


def moved_pair(theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(previous, current) float32 frames: each image-frame point p moves to p + flow(p), flow from theta."""
    v0, vx, vy, u0, ux, uy = theta
    forward = np.eye(2) + np.array([[ux, uy], [vx, vy]])
    # current(q) = previous(p) with q = forward p + t, so sample the texture at p = forward^-1 (q - t).
    q = np.stack([X - u0, Y - v0], axis=-1)
    p = q @ np.linalg.inv(forward).T
    return texture(X, Y).astype(np.float32), texture(p[..., 0], p[..., 1]).astype(np.float32)


def rotation_theta(degrees: float, centre_xy: tuple[float, float] = (0.0, 0.0)) -> np.ndarray:
    """theta of a counterclockwise (image frame) rotation about centre_xy (image frame, pixels)."""
    a = np.deg2rad(degrees)
    linear = np.array([[np.cos(a) - 1, -np.sin(a)], [np.sin(a), np.cos(a) - 1]])  # flow = linear (p - c)
    ux, uy, vx, vy = linear.ravel()
    u0, v0 = -linear @ np.asarray(centre_xy)
    return np.array([v0, vx, vy, u0, ux, uy])


def assert_theta_close(estimate: np.ndarray, truth: np.ndarray, mask: np.ndarray) -> None:
    """Within 5% of each parameter, with floors of 0.02 px (translation) and 1e-3 (linear part).

    u0 and v0 are the flow extrapolated to the image centre: for a mask away from it they also carry the
    linear part's tolerance times the distance (the lever arm) from the centre to the mask's centroid.
    """
    tolerance = 0.05 * np.abs(truth) + [0.02, 1e-3, 1e-3, 0.02, 1e-3, 1e-3]
    cx, cy = np.abs(X[mask].mean()), np.abs(Y[mask].mean())
    tolerance[0] += cx * tolerance[1] + cy * tolerance[2]
    tolerance[3] += cx * tolerance[4] + cy * tolerance[5]
    assert estimate.shape == (6,) and estimate.dtype == np.float64
    assert np.all(np.abs(estimate - truth) <= tolerance), (estimate, truth, np.abs(estimate - truth) / tolerance)


FULL = np.ones((H, W), dtype=bool)
DISC = (X - 20) ** 2 + (Y - 10) ** 2 <= 9.8 ** 2  # ~300 px, off centre
PATCH = np.zeros((H, W), dtype=bool)
PATCH[30:70, 50:90] = True
MASKS = {"full": FULL, "disc": DISC, "patch": PATCH}

MOTIONS = {
    "translate_half": np.array([0.3, 0, 0, 0.5, 0, 0]),
    "translate_4px": np.array([-2.5, 0, 0, 4.0, 0, 0]),  # 4.7 px: needs coarse to fine
    "rotate_centre": rotation_theta(2.0),
    "rotate_off_centre": rotation_theta(-3.0, (20.0, 10.0)),
    "expand": np.array([0, 0, 0.03, 0, 0.03, 0]),
    "contract": np.array([0, 0, -0.03, 0, -0.03, 0]),
    "general": np.array([0.8, 0.01, -0.02, -1.2, 0.015, 0.025]),
}


def test_disc_size() -> None:
    assert 280 <= DISC.sum() <= 320


@pytest.mark.parametrize("mask_name", list(MASKS))
@pytest.mark.parametrize("motion", list(MOTIONS))
def test_recovers_known_affine_motion(motion: str, mask_name: str) -> None:
    previous, current = moved_pair(MOTIONS[motion])
    theta, ok = affine_flow_status(previous, current, MASKS[mask_name])
    assert ok
    assert_theta_close(theta, MOTIONS[motion], MASKS[mask_name])


def test_uint8_frames_and_small_hand() -> None:
    """A ~150-pixel hand moving ~3 px in 8-bit frames, the case the perception chain runs every frame."""
    truth = np.array([1.0, 0, 0, 2.6, 0, 0])
    previous, current = moved_pair(truth)
    hand = (X - 20) ** 2 + (Y - 10) ** 2 <= 6.9 ** 2
    assert 140 <= hand.sum() <= 160
    theta = affine_flow(np.rint(previous).astype(np.uint8), np.rint(current).astype(np.uint8), hand)
    assert np.abs(theta[[0, 3]] - truth[[0, 3]]).max() < 0.05


def test_still_pairs_give_zero_motion() -> None:
    previous, _ = moved_pair(np.zeros(6))
    for mask in MASKS.values():
        np.testing.assert_allclose(affine_flow(previous, previous, mask), 0.0, atol=1e-9)
    rng = np.random.default_rng(3)
    noisy = [previous + rng.normal(0, 1.0, previous.shape).astype(np.float32) for _ in range(2)]
    for mask in MASKS.values():
        u, v = affine_flow_field(affine_flow(noisy[0], noisy[1], mask), H, W)
        assert np.hypot(u, v)[mask].max() < 0.03  # pixels per frame, anywhere on the mask


def test_degenerate_inputs_give_finite_zeros() -> None:
    previous, current = moved_pair(MOTIONS["translate_half"])
    tiny = np.zeros((H, W), dtype=bool)
    tiny[50:53, 50:53] = True  # 9 px < min_pixels
    uniform = np.full((H, W), 100, dtype=np.uint8)
    nan_frame = previous.copy()
    nan_frame[40:80, 40:80] = np.nan
    cases = [
        (previous, current, np.zeros((H, W), dtype=bool)),
        (previous, current, tiny),
        (uniform, uniform, FULL),
        (uniform, uniform, DISC),
        (nan_frame, current, PATCH),
    ]
    for prev, cur, mask in cases:
        theta, ok = affine_flow_status(prev, cur, mask)
        assert not ok
        assert theta.shape == (6,) and np.all(theta == 0.0)
    # A straight edge: only the motion across it is observable (rank deficient), so no estimate.
    edge = np.where(COLS < 80, 50.0, 200.0).astype(np.float32)
    edge = cv2.GaussianBlur(edge, (0, 0), 2.0)
    theta, ok = affine_flow_status(edge, np.roll(edge, 1, axis=1), PATCH)
    assert np.all(np.isfinite(theta)) and (not ok or abs(theta[3] - 1.0) < 0.1)


def test_signs_in_the_image_frame() -> None:
    previous, _ = moved_pair(np.zeros(6))
    right = np.roll(previous, 2, axis=1)  # content moves to higher columns: right
    up = np.roll(previous, -2, axis=0)  # content moves to lower rows: up the screen
    assert affine_flow(previous, right, PATCH)[3] > 1.5
    assert affine_flow(previous, up, PATCH)[0] > 1.5
    ccw = affine_flow(*moved_pair(rotation_theta(3.0)), FULL)
    assert ccw[1] > 0 and ccw[5] < 0  # vx > 0, uy < 0


def test_config_is_frozen_and_shapes_checked() -> None:
    config = FlowConfig()
    with pytest.raises(AttributeError):
        config.levels = 1  # type: ignore[misc]
    with pytest.raises(ValueError):
        affine_flow(np.zeros((10, 10)), np.zeros((10, 10)), np.ones((10, 11), dtype=bool))


def test_flow_field_matches_theta() -> None:
    theta = MOTIONS["general"]
    u, v = affine_flow_field(theta, H, W)
    assert u.shape == v.shape == (H, W)
    r, c = 17, 131
    x, y = pixel_to_image(c, r, W, H)
    assert u[r, c] == pytest.approx(theta[3] + theta[4] * x + theta[5] * y)
    assert v[r, c] == pytest.approx(theta[0] + theta[1] * x + theta[2] * y)


def test_agrees_with_farneback_affine_fit() -> None:
    """Peer check: an affine least-squares fit to OpenCV's dense Farneback flow over the mask."""
    truth = MOTIONS["general"]
    previous, current = moved_pair(truth)
    flow = cv2.calcOpticalFlowFarneback(np.clip(previous, 0, 255).astype(np.uint8),
                                        np.clip(current, 0, 255).astype(np.uint8), None,
                                        0.5, 3, 15, 5, 5, 1.2, 0)
    mask = PATCH
    design = np.stack([np.ones(mask.sum()), X[mask], Y[mask]], axis=1)
    u_fit = np.linalg.lstsq(design, flow[..., 0][mask], rcond=None)[0]
    v_fit = np.linalg.lstsq(design, -flow[..., 1][mask], rcond=None)[0]  # Farneback's dy is down the rows
    peer = np.concatenate([v_fit, u_fit])
    ours = affine_flow(previous, current, mask)
    u_ours, v_ours = affine_flow_field(ours, H, W)
    u_peer, v_peer = affine_flow_field(peer, H, W)
    assert np.abs(u_ours - u_peer)[mask].max() < 0.25 and np.abs(v_ours - v_peer)[mask].max() < 0.25


def test_flow_field_on_the_mask_box_equals_the_full_field_there():
    from gest_drake.core.flow import affine_flow_field, affine_flow_field_on

    theta = np.array([0.3, 0.01, -0.02, -0.7, 0.03, 0.005])
    mask = np.zeros((40, 50), bool)
    mask[5:20, 30:45] = True
    mask[7, 31] = False
    u, v = affine_flow_field_on(theta, mask)
    full_u, full_v = affine_flow_field(theta, 40, 50)
    np.testing.assert_array_equal(u[5:20, 30:45], full_u[5:20, 30:45])
    np.testing.assert_array_equal(v[5:20, 30:45], full_v[5:20, 30:45])
    outside = np.ones((40, 50), bool)
    outside[5:20, 30:45] = False
    assert not u[outside].any() and not v[outside].any()
    empty_u, empty_v = affine_flow_field_on(theta, np.zeros((40, 50), bool))
    assert not empty_u.any() and not empty_v.any()
