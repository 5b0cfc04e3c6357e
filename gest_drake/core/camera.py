"""Pinhole projection and the project's one image frame.

Image frame (../DESIGN.md): x to the right, y up, origin at the image centre, in pixels. Drake's camera
frame C: X right, Y down, Z forward (optical axis), metres. Pixel (row r, column c) has its centre at
column coordinate u = c and row coordinate v = r; the image centre is ((W - 1) / 2, (H - 1) / 2). Every
conversion between rows/columns and the image frame goes through this module.

Drake's ``CameraInfo`` puts the principal point at (W/2 - 0.5, H/2 - 0.5), but its VTK renderer draws the
optical axis at pixel (W/2 - 1, H/2 - 1): half a pixel up and left of that (measured: a sphere on the
optical axis of a 160 x 120 camera has its pixel centroid at column 79.0, row 59.0, and one of a 161 x 121
camera at 79.5, 59.5; tests/test_demonstrator.py checks it). :func:`project` applies that offset, so
projected points land on the pixels that the renderer draws.
"""

from __future__ import annotations

import numpy as np

# Where Drake's VTK renderer draws a point, relative to Drake's own intrinsics, in pixels (see above).
RENDERER_PIXEL_OFFSET = 0.5


def intrinsics(width: int, height: int, fov_y_rad: float) -> np.ndarray:
    """Returns the 3x3 intrinsic matrix K of a centred pinhole camera, as Drake's ``CameraInfo`` builds it."""
    focal = height / 2.0 / np.tan(fov_y_rad / 2.0)
    return np.array([[focal, 0.0, width / 2.0 - 0.5], [0.0, focal, height / 2.0 - 0.5], [0.0, 0.0, 1.0]])


def pixel_to_image(u: np.ndarray, v: np.ndarray, width: int, height: int) -> np.ndarray:
    """Converts column/row coordinates (u right, v down) to the image frame (x right, y up, centred)."""
    u = np.asarray(u, dtype=float)
    v = np.asarray(v, dtype=float)
    return np.stack([u - (width - 1) / 2.0, (height - 1) / 2.0 - v], axis=-1)


def image_to_pixel(xy: np.ndarray, width: int, height: int) -> tuple[np.ndarray, np.ndarray]:
    """Inverse of :func:`pixel_to_image`: image-frame points (..., 2) to (u, v) column/row coordinates."""
    xy = np.asarray(xy, dtype=float)
    return xy[..., 0] + (width - 1) / 2.0, (height - 1) / 2.0 - xy[..., 1]


def project(points_camera: np.ndarray, K: np.ndarray, width: int, height: int) -> np.ndarray:
    """Projects points in Drake's camera frame (..., 3), metres, to the image frame (..., 2), pixels.

    Points at or behind the camera (Z <= 0) project to NaN; callers decide what that means.
    """
    p = np.asarray(points_camera, dtype=float)
    z = p[..., 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        u = K[0, 0] * p[..., 0] / z + K[0, 2] - RENDERER_PIXEL_OFFSET
        v = K[1, 1] * p[..., 1] / z + K[1, 2] - RENDERER_PIXEL_OFFSET
    behind = ~(z > 0)
    u = np.where(behind, np.nan, u)
    v = np.where(behind, np.nan, v)
    return pixel_to_image(u, v, width, height)


def unproject(xy: np.ndarray, K: np.ndarray, width: int, height: int) -> np.ndarray:
    """The inverse of :func:`project`: image-frame points (..., 2), pixels, to the directions (..., 3) of
    their rays in Drake's camera frame, scaled to unit depth (Z = 1), so ``project(d * unproject(xy))``
    is ``xy`` for every depth d > 0."""
    u, v = image_to_pixel(xy, width, height)
    x = (u - K[0, 2] + RENDERER_PIXEL_OFFSET) / K[0, 0]
    y = (v - K[1, 2] + RENDERER_PIXEL_OFFSET) / K[1, 1]
    return np.stack([x, y, np.ones_like(x)], axis=-1)


def mask_centroid(mask: np.ndarray) -> np.ndarray:
    """Returns the centroid of a boolean mask (H x W) in the image frame, or NaNs when the mask is empty."""
    rows, cols = np.nonzero(mask)
    if rows.size == 0:
        return np.array([np.nan, np.nan])
    height, width = mask.shape
    return pixel_to_image(cols.mean(), rows.mean(), width, height)


def signed_area(path_xy: np.ndarray) -> float:
    """Shoelace signed area of a closed polygon in the image frame: positive when counterclockwise."""
    x, y = np.asarray(path_xy, dtype=float).T
    return 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))
