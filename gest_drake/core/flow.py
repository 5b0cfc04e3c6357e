"""Affine optical flow on the hand pixels (seed 000, sec. 2.2.2, Eq. 1-2; after Santos-Victor & Sandini 1996).

The flow of the hand is one affine field in the image frame (x right, y up, origin at the image centre,
pixels; see :mod:`gest_drake.core.camera`), with theta in the paper's order (Eq. 2)::

    theta = [v0, vx, vy, u0, ux, uy],   u = u0 + ux*x + uy*y,   v = v0 + vx*x + vy*y   (pixels per frame)

Eq. 1 is the brightness constancy constraint I_x u + I_y v + I_t = 0 with that model substituted, one row
per hand pixel of the previous frame, solved by least squares. It is solved coarse to fine on a Gaussian
pyramid with Gauss-Newton refinement at every level: the current frame is sampled where the estimate moves
each hand pixel, and Eq. 1 is solved for the correction from what is left (I_t). The derivatives are those
of the previous frame, so one pseudo-inverse per level serves all its iterations. Only the bounding box of
the mask plus a margin is processed.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import cv2
import numpy as np
from scipy import ndimage

from gest_drake.core.camera import pixel_to_image
from gest_drake.core.opencv_threads import single_threaded


@dataclass(frozen=True)
class FlowConfig:
    """Parameters of :func:`affine_flow`. Seed 000 (sec. 2.2.2) fixes only the model (Eq. 1-2) and that it
    is computed on the hand pixels; everything below is numerical detail the paper leaves open."""

    # Pyramid levels, finest included (not in the paper): level k halves the image k times, so motions of
    # about 2**(levels - 1) pixels stay within the linearisation of Eq. 1 at the coarsest level. Levels
    # with fewer than `min_pixels` hand pixels are not built.
    levels: int = 3
    # Gauss-Newton iterations per level (not in the paper). A level stops early once a correction changes
    # the displacement (at the mask's centre and corners, this level's pixels) by less than the tolerance.
    iterations: int = 5
    tolerance_px: float = 0.01
    # The same at the coarser levels (not in the paper), looser: they only seed the finer ones.
    coarse_tolerance_px: float = 0.05
    # Standard deviation (pixels) of the Gaussian applied to both frames before taking derivatives (not in
    # the paper; Eq. 1 needs differentiable images). 0 disables it.
    derivative_sigma: float = 1.0
    # Fewest hand pixels for an estimate (not in the paper): below it affine_flow returns zero motion and
    # affine_flow_status reports False (the hand is not found).
    min_pixels: int = 12
    # Fewest pixels for the full affine model at a coarse level (not in the paper): coarse levels with fewer
    # (a small hand one or two octaves down) estimate only the translation u0, v0; the finest level always
    # estimates all six parameters.
    min_pixels_affine: int = 64
    # Margin (full-resolution pixels) added around the mask's bounding box (not in the paper): room for the
    # motion and for the derivative and pyramid kernels.
    margin: int = 10
    # Degenerate systems (not in the paper): the normal matrix of Eq. 1 (normalised coordinates) is rejected
    # when its smallest/largest singular value ratio is below `min_conditioning` (rank deficient, e.g. a
    # straight edge) or its trace per pixel is below `min_gradient` (grey levels^2 / pixel^2: no texture).
    min_conditioning: float = 1e-6
    min_gradient: float = 1e-4


# Central-difference stencil (up, left, centre, right, down) -> (I_y, I_x, I); dI/dy = -dI/drow (y up).
_STENCIL = np.array([[0.5, 0, 0], [0, -0.5, 0], [0, 0, 1], [0, 0.5, 0], [-0.5, 0, 0]])
_ROW_COLUMN_SIGN = np.array([[-1.0], [1.0]])  # [v, u] (y up) -> [row, column] displacement
_TRANSLATION = np.array([0, 3])  # the translation parameters v0, u0 of theta


def _pseudo_inverse(jac: np.ndarray, config: FlowConfig) -> np.ndarray | None:
    """(J^T J)^-1 J^T for the rows `jac` (n x k) of Eq. 1, or None when the system is degenerate."""
    normal = jac.T @ jac
    if not np.trace(normal) >= config.min_gradient * len(jac):  # also rejects NaN
        return None
    rcond, inverse = cv2.invert(normal, flags=cv2.DECOMP_SVD)
    if not rcond >= config.min_conditioning:
        return None
    return inverse @ jac.T


def _refine_level(prev: np.ndarray, cur: np.ndarray, mask: np.ndarray, origin: tuple[float, float],
                  theta: np.ndarray, affine: bool, fine: bool, config: FlowConfig) -> np.ndarray | None:
    """Gauss-Newton refinement of theta on one pyramid level, or None if the system is degenerate.

    Args:
        prev, cur: float32 crops of this level. mask: boolean hand pixels of `prev` in the crop, none on
            the crop's outer ring (where the derivatives are one-sided).
        origin: image-frame (x, y) of crop pixel (0, 0), in this level's pixels.
        theta: the estimate (paper order, in this level's pixels per frame).
        affine: solve all six parameters, else the translation only (the linear part is kept).
        fine: the full-resolution level: sample `cur` with cubic splines (accurate to ~0.01 px) and stop at
            `tolerance_px`; else bilinearly with OpenCV (fast, but quantised to 1/32 px and biased by a few
            hundredths of a pixel on fine texture) and stop at `coarse_tolerance_px`.
    """
    height, width = prev.shape
    index = np.flatnonzero(mask)
    if index.size < config.min_pixels:
        return None
    rows, cols = np.divmod(index, width)  # rows ascending
    # I_y, I_x (central differences; dI/dy = -dI/drow, y up) and I at the hand pixels, 3 x n.
    stencil = prev.ravel().take(index[:, None] + np.array([-width, -1, 0, 1, width]))  # up, left, centre, ...
    samples = (stencil @ _STENCIL).T
    # Coordinates normalised to [-1, 1] over the mask's bounding box keep the 6 x 6 system well conditioned.
    c_lo, c_hi, r_lo, r_hi = cols.min(), cols.max(), rows[0], rows[-1]
    c_mid, r_mid = 0.5 * (c_lo + c_hi), 0.5 * (r_lo + r_hi)
    scale = max(0.5 * float(max(c_hi - c_lo, r_hi - r_lo)), 1.0)
    basis = np.empty((3, index.size))  # [1, xi, eta], xi = (x - xc) / scale, eta = (y - yc) / scale
    basis[0] = 1.0
    basis[1] = (cols - c_mid) / scale
    basis[2] = (r_mid - rows) / scale  # y grows as the row falls
    xc, yc = c_mid + origin[0], origin[1] - r_mid
    # Eq. 1 rows [I_y, x I_y, y I_y, I_x, x I_x, y I_x] (normalised coordinates), as columns: 6 x n.
    jac = (samples[:2, None, :] * basis[None, :, :]).reshape(6, -1)
    jac = jac if affine else jac[_TRANSLATION]
    solver = _pseudo_inverse(jac.T, config)
    if solver is None:
        return None
    # phi: theta in normalised coordinates, [v, u] = phi @ basis; signed: [row, column] displacement.
    phi = theta.reshape(2, 3) @ np.array([[1.0, 0.0, 0.0], [xc, scale, 0.0], [yc, 0.0, scale]])
    pixels = np.array([rows, cols], dtype=np.float64)
    # A pixel's displacement is at most sum(|phi|) per axis (|xi|, |eta| <= 1): room left in the crop.
    room_r, room_c = float(min(r_lo, height - 1 - r_hi)), float(min(c_lo, width - 1 - c_hi))
    if fine:
        coeffs = ndimage.spline_filter(cur.astype(np.float64), order=3, mode="mirror")
    tolerance = (config.tolerance_px if fine else config.coarse_tolerance_px) ** 2
    for _ in range(config.iterations):
        where = pixels + (phi * _ROW_COLUMN_SIGN) @ basis  # (row, column) in `cur` of each hand pixel
        if fine:
            warped = ndimage.map_coordinates(coeffs, where, order=3, prefilter=False, mode="mirror")
        else:
            warped = cv2.remap(cur, where[1].astype(np.float32), where[0].astype(np.float32), cv2.INTER_LINEAR,
                               borderMode=cv2.BORDER_REPLICATE).ravel()
        rhs = samples[2] - warped  # -I_t of Eq. 1 for the motion left after the warp
        (a, b, c), (d, e, f) = phi.tolist()
        if abs(a) + abs(b) + abs(c) <= room_r and abs(d) + abs(e) + abs(f) <= room_c:
            step = solver @ rhs
        else:  # some pixels may have left the crop: solve on the others
            valid = ((where >= 0) & (where <= [[height - 1], [width - 1]])).all(axis=0)
            if np.count_nonzero(valid) < config.min_pixels:
                return None
            step = _pseudo_inverse(jac[:, valid].T, config)
            if step is None:
                return None
            step = step @ rhs[valid]
        if affine:
            phi += step.reshape(2, 3)
        else:
            phi[:, 0] += step
        if step @ step < tolerance:
            break
    theta = phi / [1.0, scale, scale]
    theta[:, 0] -= theta[:, 1] * xc + theta[:, 2] * yc
    return theta.reshape(-1) if np.isfinite(theta).all() else None


def _inner(hand: np.ndarray) -> np.ndarray:
    """The hand pixels of a pyramid level, without the level's outer ring (a contiguous copy)."""
    inner = np.array(hand, dtype=bool)
    inner[0] = inner[-1] = False
    inner[:, 0] = inner[:, -1] = False
    return inner


@functools.lru_cache(maxsize=8)
def _frame_origin(width: int, height: int) -> tuple[float, float]:
    """Image-frame (x, y) of pixel (row 0, column 0); x grows with the column, y falls with the row."""
    x, y = pixel_to_image(0.0, 0.0, width, height)
    return float(x), float(y)


@single_threaded
def affine_flow_status(previous: np.ndarray, current: np.ndarray, mask: np.ndarray,
                       config: FlowConfig = FlowConfig()) -> tuple[np.ndarray, bool]:
    """Like :func:`affine_flow`, also telling whether the estimate is valid.

    Returns:
        (theta, ok): ok is False, and theta zero, when the mask has fewer than ``config.min_pixels`` pixels
        or the system of Eq. 1 is degenerate at full resolution (no texture, rank deficient, non-finite).
    """
    zero = np.zeros(6)
    mask8 = np.ascontiguousarray(mask, dtype=bool).view(np.uint8)
    if previous.shape != mask8.shape or current.shape != mask8.shape:
        raise ValueError(f"frames {previous.shape}, {current.shape} and mask {mask8.shape} differ in shape")
    if cv2.countNonZero(mask8) < config.min_pixels:
        return zero, False
    height, width = mask8.shape
    c0, r0, w, h = cv2.boundingRect(mask8)
    c1, r1 = min(c0 + w + config.margin, width), min(r0 + h + config.margin, height)
    c0, r0 = max(c0 - config.margin, 0), max(r0 - config.margin, 0)
    prev = np.asarray(previous[r0:r1, c0:c1], dtype=np.float32)
    cur = np.asarray(current[r0:r1, c0:c1], dtype=np.float32)
    if config.derivative_sigma > 0:
        prev = cv2.GaussianBlur(prev, (0, 0), config.derivative_sigma)
        cur = cv2.GaussianBlur(cur, (0, 0), config.derivative_sigma)
    hand = mask8[r0:r1, c0:c1].astype(bool)
    pyramid = [(np.ascontiguousarray(prev), np.ascontiguousarray(cur), _inner(hand))]
    while len(pyramid) < config.levels and min(hand.shape) >= 8:
        # pyrDown centres output pixel j on input pixel 2j, so coordinates simply halve from level to level,
        # and a level's hand pixels are those whose centre is on the hand one level down.
        hand = hand[::2, ::2]
        inner = _inner(hand)
        if cv2.countNonZero(inner.view(np.uint8)) < config.min_pixels:
            break  # too few hand pixels at this level
        pyramid.append((cv2.pyrDown(pyramid[-1][0]), cv2.pyrDown(pyramid[-1][1]), inner))
    x0, y0 = _frame_origin(width, height)
    x0, y0 = x0 + c0, y0 - r0  # image-frame position of the crop's pixel (0, 0)
    theta = zero
    for level in range(len(pyramid) - 1, -1, -1):
        p, c, m = pyramid[level]
        f = 2.0 ** level
        scaled = theta / [f, 1.0, 1.0, f, 1.0, 1.0]  # the translation scales with the level, not the rest
        affine = level == 0 or cv2.countNonZero(m.view(np.uint8)) >= config.min_pixels_affine
        refined = _refine_level(p, c, m, (x0 / f, y0 / f), scaled, affine, level == 0, config)
        if refined is None:
            if level == 0:
                return zero, False
            continue
        theta = refined * [f, 1.0, 1.0, f, 1.0, 1.0]
    return theta, True


def affine_flow(previous: np.ndarray, current: np.ndarray, mask: np.ndarray,
                config: FlowConfig = FlowConfig()) -> np.ndarray:
    """Affine optical flow of the masked pixels between two frames (seed 000, Eq. 1-2).

    Args:
        previous: greyscale frame H x W (uint8 or float) in which `mask` marks the hand.
        current: the next greyscale frame, H x W.
        mask: boolean H x W, the hand pixels of `previous` (the pixels Eq. 1 is written for).
        config: numerical parameters.

    Returns:
        theta = [v0, vx, vy, u0, ux, uy] (float64, shape (6,)), image frame (x right, y up, centred),
        pixels per frame: u = u0 + ux*x + uy*y, v = v0 + vx*x + vy*y. Zeros (never NaN) when the mask is
        too small or the system is degenerate (see :func:`affine_flow_status`).
    """
    return affine_flow_status(previous, current, mask, config)[0]


def affine_flow_field(theta: np.ndarray, height: int, width: int) -> tuple[np.ndarray, np.ndarray]:
    """The flow field (u, v) that theta implies at every pixel, each H x W, image frame, pixels per frame.

    Args:
        theta: [v0, vx, vy, u0, ux, uy] as returned by :func:`affine_flow`.
        height, width: the image size.
    """
    v0, vx, vy, u0, ux, uy = np.asarray(theta, dtype=float)
    # Separable: x depends on the column only, y on the row only (one broadcast add, no meshgrid).
    x, y = _pixel_axes(int(width), int(height))
    return np.add.outer(uy * y, u0 + ux * x), np.add.outer(vy * y, v0 + vx * x)


def affine_flow_field_box(theta: np.ndarray, mask: np.ndarray) -> tuple[tuple[slice, slice], np.ndarray, np.ndarray]:
    """:func:`affine_flow_field` on the bounding box of ``mask`` (H x W bool) only: (box, u, v), ``box`` the
    (rows, cols) slices of the box in the image and ``u``, ``v`` the field there (the box's shape; empty
    slices and 0 x 0 arrays for an empty mask). What the neurons read: they average the flow and its
    gradient over mask pixels."""
    height, width = mask.shape
    c0, r0, w, h = cv2.boundingRect(np.ascontiguousarray(mask).view(np.uint8))
    if w == 0:
        return (slice(0, 0), slice(0, 0)), np.zeros((0, 0)), np.zeros((0, 0))
    v0, vx, vy, u0, ux, uy = np.asarray(theta, dtype=float)
    x, y = _pixel_axes(int(width), int(height))
    x, y = x[c0:c0 + w], y[r0:r0 + h]
    return (slice(r0, r0 + h), slice(c0, c0 + w)), np.add.outer(uy * y, u0 + ux * x), np.add.outer(vy * y, v0 + vx * x)


def affine_flow_field_on(theta: np.ndarray, mask: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """:func:`affine_flow_field` on the bounding box of ``mask`` (H x W bool) only, zero elsewhere (H x W
    each; :func:`affine_flow_field_box` gives the box's values alone)."""
    return whole_field(*affine_flow_field_box(theta, mask), mask.shape)


def whole_field(box: tuple[slice, slice], u_box: np.ndarray, v_box: np.ndarray,
                shape: tuple[int, int]) -> tuple[np.ndarray, np.ndarray]:
    """The H x W (``shape``) fields that are ``u_box``, ``v_box`` on ``box`` (rows, cols slices) and zero
    elsewhere."""
    u, v = np.zeros(shape), np.zeros(shape)
    u[box], v[box] = u_box, v_box
    return u, v


@functools.lru_cache(maxsize=8)
def _pixel_axes(width: int, height: int) -> tuple[np.ndarray, np.ndarray]:
    """Image-frame x of every column and y of every row (read-only, cached per image size)."""
    x = pixel_to_image(np.arange(width), np.zeros(width), width, height)[:, 0]
    y = pixel_to_image(np.zeros(height), np.arange(height), width, height)[:, 1]
    x.flags.writeable = y.flags.writeable = False
    return x, y
