"""V1/MT direction neurons and MST pattern neurons on a grid of circular receptive fields (numpy/scipy only).

Seed 000 (Nope et al.), section 2.2.2: the flow field of the hand pixels is pooled by circular receptive
fields (RFs) spread uniformly over the visual field with about 20% overlap, each RF's response being the
mean of the points inside it. Each RF feeds

- V1/MT direction neurons, tuned to 3 speeds x 12 directions (Figure 1): the RF's mean flow vector has
  magnitude ``I_s`` and angle ``I_theta``, and a neuron tuned to (s_k, theta_p) responds with Eq. 3;
- MST pattern neurons, tuned to 3 speeds x 12 *pattern angles*: the angle between the direction of the
  gradient of speed and the direction of motion (expansion 0, clockwise rotation 90, contraction 180,
  counterclockwise rotation 270 degrees), again through Eq. 3 with the pattern angle in place of the
  direction. A pure translation has no speed gradient, its pattern angle is undetermined (seed 000), and
  the MST neurons stay silent (a gate, see :class:`NeuronConfig`).

Frames and units (../DESIGN.md): the image frame has x to the right, y up, origin at the image centre, in
pixels; flow ``(u, v)`` is in pixels per frame in that frame (v > 0 is upward motion); angles are degrees,
counterclockwise positive, 0 along +x. Pixel rows/columns are converted only through
:func:`gest_drake.core.camera.pixel_to_image`.

Sign check of the pattern angle (image frame, y up). Counterclockwise rotation ``u = -w y, v = w x``
(w > 0): at a point on +x the motion points along +y (90 deg) and the speed ``w * radius`` grows outward,
so its gradient points along +x (0 deg): 0 - 90 = -90 = 270. Clockwise rotation ``u = w y, v = -w x``:
0 - (-90) = 90. Expansion ``u = k x, v = k y`` (k > 0): motion and gradient both outward, 0. Contraction
(k < 0): motion inward, gradient outward, 180.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
import scipy.sparse

from gest_drake.core.camera import pixel_to_image
from gest_drake.errors import InvalidArgument

# The image size the paper's parameters refer to (seed 001, section 3: 160 x 120); RF radii scale from it.
REFERENCE_WIDTH = 160
REFERENCE_HEIGHT = 120


@dataclass(frozen=True)
class NeuronConfig:
    """Receptive fields and Eq. 3 tuning of the V1/MT and MST neurons.

    Units: lengths in pixels, speeds in pixels per frame at reference_fps (per second, see below), angles in
    degrees (image frame, see module doc).
    Eq. 3 of seed 000 divides by sigma, not by 2 sigma^2, so ``sigma_speed`` is in (px/frame)^2 and
    ``sigma_angle`` in deg^2: ``G = exp(-(I_s - s_k)^2 / sigma_speed) * exp(-(dtheta)^2 / sigma_angle)``,
    with dtheta wrapped to [-180, 180). (A textbook Gaussian of standard deviation sd has sigma = 2 sd^2.)
    """

    # RF radius in px for a 160 x 120 image; other sizes scale it by sqrt(W H / (160 * 120)) (see
    # :meth:`radius_for`). Not given by the paper; 6 px (diameter 12 px, 7.5% of the width) is about the
    # width of a hand at 160 x 120, so a hand (150-400 px) spans several RFs. The MST neurons need this:
    # the mean speed gradient of an RF centred on the centre of a rotation or expansion cancels out.
    # It gives 263 RFs at any image size (15 rows of 17-18, the border ones partly outside the image).
    rf_radius_px: float = 6.0
    # Overlap of neighbouring RFs as a fraction of the diameter: "circular, uniformly distributed in the
    # visual field, approximate overlap of 20%" (seed 000, sec. 2.2.2). Neighbouring centres are
    # 2 r (1 - overlap) apart on a hexagonal grid. (A square grid at that spacing would leave gaps:
    # its deepest hole is 1.13 r from the nearest centre, the hexagonal grid's only 0.92 r.)
    rf_overlap: float = 0.2
    # Preferred speeds s_k, px/frame: "at least 3 ranges of speed" (seed 000, sec. 2.2.2; Figure 1's
    # 3 rings). Values ours: a hand waving at 1 Hz with a 25 px amplitude at 160 x 120 and 30 fps peaks
    # at 2 pi * 25 / 30 = 5.2 px/frame; slow strokes and turning points go down to 0.3 px/frame. With
    # sigma_speed below, the best-tuned ring responds above 0.5 from 0 to 6 px/frame and neighbouring
    # rings cross near half maximum (at 2 and 4 px/frame: exp(-1 / 1.5) = 0.51).
    speeds_px_per_frame: tuple[float, ...] = (1.0, 3.0, 5.0)
    # Preferred directions (V1/MT) and pattern angles (MST): 12, 30 degrees apart, 0 = +x,
    # counterclockwise (seed 000, Figure 1: "0 deg ... increases to 30 deg in a counterclockwise direction").
    n_directions: int = 12
    # sigma_s of Eq. 3 (seed 000), (px/frame)^2; value ours (see speeds above). Equivalent sd 0.87 px/frame.
    sigma_speed: float = 1.5
    # sigma_theta of Eq. 3 (seed 000), deg^2; value ours: neighbouring directions (30 deg apart) cross at
    # half maximum, exp(-15^2 / sigma) = 0.5 -> sigma = 225 / ln 2 = 325 deg^2 (equivalent sd 12.7 deg).
    sigma_angle: float = 325.0
    # Minimum hand pixels in an RF for it to respond (ours): fewer give a mean of 0 and a count of 0.
    min_pixels: int = 10
    # Minimum RF mean speed, px/frame, for a direction to be defined (ours): below it the angle of the
    # mean flow is noise and every neuron of the RF is silent (Eq. 3 alone would let a still hand fire
    # direction 0 of the slowest ring at exp(-1 / 1.5) = 0.51).
    min_speed_px_per_frame: float = 0.1
    # MST gate (ours; seed 000: "a pure translation will produce a non-determination of this angle").
    # Gate variable g = |mean grad s| * r / I_s: the relative change of speed across one RF radius.
    # g <= mst_gate_low -> 0, g >= mst_gate_high -> 1, smoothstep in between. For a rotation or
    # expansion g = r / (distance to its centre), so RFs up to 5 radii from the centre pass fully;
    # a translation has g = 0.
    mst_gate_low: float = 0.05
    mst_gate_high: float = 0.2
    # The frame rate the per-frame speeds above are given at (ours): the tuning is per second, so speeds
    # are (1, 3, 5) px per 1/30 s = (30, 90, 150) px/s (sigma_speed, min_speed_px_per_frame likewise), in
    # the working frame's px (gest_drake.core.view). The Drake system (gest_drake.systems.perception.
    # TunedNeurons) scales a video's flow by fps / reference_fps (px per 1/30 s) before the tuning; at 30 fps (the
    # synthetic default dataset's rate) nothing changes.
    reference_fps: float = 30.0

    def __post_init__(self):
        if not self.rf_radius_px > 0:
            raise InvalidArgument("rf_radius_px", f"must be positive, not {self.rf_radius_px}")
        if not 0.0 <= self.rf_overlap < 0.5:
            raise InvalidArgument("rf_overlap", f"must be in [0, 0.5), not {self.rf_overlap}")
        if len(self.speeds_px_per_frame) < 1 or not all(s >= 0 for s in self.speeds_px_per_frame):
            raise InvalidArgument("speeds_px_per_frame", f"must be non-negative speeds, not {self.speeds_px_per_frame}")
        if int(self.n_directions) != self.n_directions or self.n_directions < 1:
            raise InvalidArgument("n_directions", f"must be a positive integer, not {self.n_directions}")
        if not (self.sigma_speed > 0 and self.sigma_angle > 0):
            raise InvalidArgument("sigma_speed", "and sigma_angle must be positive")
        if self.min_pixels < 1:
            raise InvalidArgument("min_pixels", f"must be at least 1, not {self.min_pixels}")
        if self.min_speed_px_per_frame < 0:
            raise InvalidArgument("min_speed_px_per_frame", "must be non-negative")
        if not 0 <= self.mst_gate_low < self.mst_gate_high:
            raise InvalidArgument("mst_gate_low", "must satisfy 0 <= mst_gate_low < mst_gate_high")
        if not 0 < self.reference_fps < np.inf:
            raise InvalidArgument("reference_fps", f"must be a positive frame rate, not {self.reference_fps}")

    @property
    def directions_deg(self) -> np.ndarray:
        """Preferred directions / pattern angles, degrees: 0, 30, ..., 330 for 12."""
        return np.arange(self.n_directions) * (360.0 / self.n_directions)

    @property
    def speeds(self) -> np.ndarray:
        return np.asarray(self.speeds_px_per_frame, dtype=float)

    def radius_for(self, width: int, height: int) -> float:
        """RF radius in px for a ``width`` x ``height`` image (scaled from 160 x 120 by the linear size)."""
        return float(self.rf_radius_px * np.sqrt(width * height / (REFERENCE_WIDTH * REFERENCE_HEIGHT)))


def wrap_degrees(angle: np.ndarray) -> np.ndarray:
    """Wraps angles in degrees to [-180, 180)."""
    return np.mod(np.asarray(angle, dtype=float) + 180.0, 360.0) - 180.0


def tuning(intensity_speed: np.ndarray, intensity_angle: np.ndarray, config: NeuronConfig) -> np.ndarray:
    """Eq. 3 of seed 000 for every preferred speed and angle.

    ``G(s_k, theta_p) = exp(-(I_s - s_k)^2 / sigma_s) * exp(-wrap(I_theta - theta_p)^2 / sigma_theta)``.

    Args:
        intensity_speed: I_s, px/frame, shape (N,).
        intensity_angle: I_theta (or the pattern angle alpha), degrees, shape (N,).
        config: preferred speeds/angles and sigmas.

    Returns:
        (n_speeds, n_directions, N) responses in (0, 1].
    """
    i_s = np.asarray(intensity_speed, dtype=float)
    i_a = np.asarray(intensity_angle, dtype=float)
    # Separable: 3 + 12 exponentials per RF instead of 36.
    speed_factor = np.exp(-((i_s[None, :] - config.speeds[:, None]) ** 2) / config.sigma_speed)
    angle_factor = np.exp(-(wrap_degrees(i_a[None, :] - config.directions_deg[:, None]) ** 2) / config.sigma_angle)
    return speed_factor[:, None, :] * angle_factor[None, :, :]


class ReceptiveFields:
    """Circular RFs on a hexagonal grid covering a ``width`` x ``height`` image.

    Attributes:
        width, height: the image size, px.
        radius: RF radius, px (``config.radius_for(width, height)``).
        spacing: distance between neighbouring centres, ``2 r (1 - overlap)``.
        centres: (N, 2) RF centres in the image frame (x right, y up, origin at the image centre).
        membership: scipy.sparse CSR (N, H*W) of 0/1 (float64): pixel p (row-major, ``row * W + col``)
            lies in RF i when its centre is within ``radius`` of RF i's centre.
        config: the :class:`NeuronConfig` it was built with.
        min_pixels: fewer mask pixels than this in an RF give it mean 0 and count 0.

    The grid is a triangular lattice centred on the image centre (rows ``spacing * sqrt(3) / 2`` apart,
    every other row shifted by half a spacing); a centre is kept when it lies within one radius of the
    image's pixel-centre rectangle and its circle holds at least one pixel. Every point is within
    ``spacing / sqrt(3) = 0.92 r`` of a lattice point, so every pixel lies in at least one RF.
    """

    def __init__(self, width: int, height: int, config: NeuronConfig | None = None):
        config = config or NeuronConfig()
        if int(width) != width or int(height) != height or width < 1 or height < 1:
            raise InvalidArgument("width", f"and height must be positive integers, not {width} x {height}")
        self.config = config
        self.width = int(width)
        self.height = int(height)
        self.min_pixels = int(config.min_pixels)
        self.radius = config.radius_for(self.width, self.height)
        self.spacing = 2.0 * self.radius * (1.0 - config.rf_overlap)
        r, d = self.radius, self.spacing
        dy = d * np.sqrt(3.0) / 2.0
        half_w, half_h = (self.width - 1) / 2.0, (self.height - 1) / 2.0
        n_rows = int(np.ceil((half_h + r) / dy))
        n_cols = int(np.ceil((half_w + r) / d)) + 1
        j, k = np.meshgrid(np.arange(-n_rows, n_rows + 1), np.arange(-n_cols, n_cols + 1), indexing="ij")
        xs = (k + 0.5 * (j % 2)) * d
        ys = j * dy
        centres = np.stack([xs.ravel(), ys.ravel()], axis=1)
        # Distance from each centre to the rectangle of pixel centres.
        gap = np.maximum(np.abs(centres) - np.array([half_w, half_h]), 0.0)
        centres = centres[np.hypot(gap[:, 0], gap[:, 1]) <= r]
        # Sort top-to-bottom, left-to-right (reading order) for readable indices.
        centres = centres[np.lexsort((centres[:, 0], -centres[:, 1]))]

        # Candidate pixels: a (2R+1)^2 box around each centre (vectorised over RFs and box offsets).
        col_c = centres[:, 0] + half_w
        row_c = half_h - centres[:, 1]
        reach = int(np.ceil(r)) + 1
        off = np.arange(-reach, reach + 1)
        cols = np.rint(col_c)[:, None, None] + off[None, None, :]
        rows = np.rint(row_c)[:, None, None] + off[None, :, None]
        cols, rows = np.broadcast_arrays(cols, rows)
        rf_index = np.broadcast_to(np.arange(len(centres))[:, None, None], cols.shape)
        inside = (
            (cols >= 0) & (cols < self.width) & (rows >= 0) & (rows < self.height)
            & ((cols - col_c[:, None, None]) ** 2 + (rows - row_c[:, None, None]) ** 2 <= r * r + 1e-9)
        )
        rf_index, rows, cols = rf_index[inside], rows[inside].astype(np.int64), cols[inside].astype(np.int64)
        membership = scipy.sparse.csr_matrix(
            (np.ones(rf_index.size), (rf_index, rows * self.width + cols)),
            shape=(len(centres), self.width * self.height),
        )
        keep = np.diff(membership.indptr) > 0
        self.membership = membership[keep].tocsr()
        self.membership.sort_indices()
        self.centres = centres[keep]
        self.pixels_per_field = np.diff(self.membership.indptr)
        # Column view for pooling a band of image rows (see neuron_responses): entry e of the CSC form
        # says pixel _entry_pixel[e] lies in RF _entry_rf[e], pixels in increasing order.
        csc = self.membership.tocsc()
        csc.sort_indices()
        self._col_ptr = csc.indptr.astype(np.int64)
        self._entry_rf = csc.indices.astype(np.int64)
        self._entry_pixel = np.repeat(np.arange(self.width * self.height, dtype=np.int64), np.diff(csc.indptr))

    @property
    def count(self) -> int:
        """N, the number of receptive fields."""
        return int(self.centres.shape[0])

    def pixel_coordinates(self) -> np.ndarray:
        """(H, W, 2) image-frame coordinates of every pixel centre."""
        rows, cols = np.mgrid[0 : self.height, 0 : self.width]
        return pixel_to_image(cols, rows, self.width, self.height)

    def _crop_entries(self, mask: np.ndarray) -> tuple[tuple[slice, slice], np.ndarray, np.ndarray]:
        """The (RF, pixel) pairs of the mask pixels, with pixels indexed in the mask's bounding box.

        Returns (crop, rf, local): ``mask[crop]`` is the bounding box of the mask; ``rf[e]`` is the RF of
        pair e and ``local[e]`` its pixel's row-major index in the bounding box. Only the band of image
        rows the box spans is searched (the CSC entries of those pixels are contiguous). Empty arrays and
        an empty crop when the mask is empty.
        """
        c0, r0, box_width, box_height = cv2.boundingRect(np.ascontiguousarray(mask).view(np.uint8))
        if box_width == 0:
            empty = np.zeros(0, dtype=np.int64)
            return (slice(0, 0), slice(0, 0)), empty, empty
        r1, c1 = r0 + box_height, c0 + box_width
        a, b = self._col_ptr[r0 * self.width], self._col_ptr[r1 * self.width]
        pixel = self._entry_pixel[a:b]
        rf = self._entry_rf[a:b]
        inside = mask.ravel()[pixel]
        pixel, rf = pixel[inside], rf[inside]
        row, col = np.divmod(pixel, self.width)
        return (slice(r0, r1), slice(c0, c1)), rf, (row - r0) * (c1 - c0) + (col - c0)

    def _pool_stack(self, stack: np.ndarray, weight_column: int = 0) -> tuple[np.ndarray, np.ndarray]:
        """Pools the columns of ``stack`` (H*W, k) whose column ``weight_column`` is the 0/1 mask.

        Returns the (N, k) per-RF means (zeroed where too few pixels) and the (N,) counts.
        """
        sums = self.membership @ stack
        counts = sums[:, weight_column]
        ok = counts >= self.min_pixels
        means = np.where(ok[:, None], sums / np.where(ok, counts, 1.0)[:, None], 0.0)
        return means, np.where(ok, counts, 0.0)

    def pool(self, values: np.ndarray, mask: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Mean of ``values`` over the ``mask`` pixels inside each RF.

        Args:
            values: (H, W) floats; pixels outside the mask are ignored (they may be NaN).
            mask: (H, W) booleans.

        Returns:
            means (N,) and counts (N,) (float); RFs with fewer than ``min_pixels`` mask pixels get 0, 0.
        """
        values, mask = self._check(values, "values"), self._check_mask(mask)
        if not np.all(np.isfinite(values[mask])):
            raise InvalidArgument("values", "must be finite on the mask pixels")
        stack = np.stack([mask.ravel().astype(float), np.where(mask, values, 0.0).ravel()], axis=1)
        means, counts = self._pool_stack(stack)
        return means[:, 1], counts

    def _check(self, array: np.ndarray, name: str) -> np.ndarray:
        array = np.asarray(array, dtype=float)
        if array.shape != (self.height, self.width):
            raise InvalidArgument(name, f"must have shape {(self.height, self.width)} (H x W), not {array.shape}")
        return array

    def _check_mask(self, mask: np.ndarray) -> np.ndarray:
        mask = np.asarray(mask)
        if mask.shape != (self.height, self.width):
            raise InvalidArgument("mask", f"must have shape {(self.height, self.width)} (H x W), not {mask.shape}")
        if mask.dtype != bool:
            raise InvalidArgument("mask", f"must be a boolean array, not {mask.dtype}")
        return mask


@dataclass(frozen=True)
class NeuronResponses:
    """Responses of one frame, all float64 in [0, 1], shaped (n_speeds, n_directions, N).

    Attributes:
        v1_mt: direction neurons: [k, p, i] = speed s_k, direction 30 p degrees, RF i.
        mst: pattern neurons: [k, p, i] = speed s_k, pattern angle 30 p degrees, RF i.
    """

    v1_mt: np.ndarray
    mst: np.ndarray


def speed_gradient(u: np.ndarray, v: np.ndarray, mask: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Spatial gradient of the speed ``s = sqrt(u^2 + v^2)`` in the image frame, px^-1 (per frame).

    Central differences: ``ds/dx = (s[r, c+1] - s[r, c-1]) / 2`` and, y being up (rows down),
    ``ds/dy = (s[r-1, c] - s[r+1, c]) / 2``. Valid only where the pixel and its four neighbours are all
    in the mask (image border pixels never are); elsewhere the gradient is 0 and ``valid`` False.

    Returns:
        (gx, gy, valid), each (H, W).
    """
    return _speed_gradient(np.where(mask, u, 0.0), np.where(mask, v, 0.0), mask, zero_outside=True)


def _speed_gradient(u: np.ndarray, v: np.ndarray, mask: np.ndarray,
                    zero_outside: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`speed_gradient` of a flow already zero outside ``mask``. With ``zero_outside`` False the
    gradient is left as computed where ``valid`` is False (the neurons read it only where valid): two
    full-box ``np.where`` passes fewer."""
    s = np.hypot(u, v)
    if not zero_outside:
        valid = np.zeros(mask.shape, dtype=bool)
        valid[1:-1, 1:-1] = mask[1:-1, 1:-1] & mask[1:-1, 2:] & mask[1:-1, :-2] & mask[2:, 1:-1] & mask[:-2, 1:-1]
        gx = np.zeros_like(s)
        gy = np.zeros_like(s)
        np.subtract(s[1:-1, 2:], s[1:-1, :-2], out=gx[1:-1, 1:-1])
        gx *= 0.5
        np.subtract(s[:-2, 1:-1], s[2:, 1:-1], out=gy[1:-1, 1:-1])
        gy *= 0.5
        return gx, gy, valid
    gx = np.zeros_like(s)
    gy = np.zeros_like(s)
    valid = np.zeros(mask.shape, dtype=bool)
    valid[1:-1, 1:-1] = mask[1:-1, 1:-1] & mask[1:-1, 2:] & mask[1:-1, :-2] & mask[2:, 1:-1] & mask[:-2, 1:-1]
    inner = valid[1:-1, 1:-1]
    gx[1:-1, 1:-1] = np.where(inner, 0.5 * (s[1:-1, 2:] - s[1:-1, :-2]), 0.0)
    gy[1:-1, 1:-1] = np.where(inner, 0.5 * (s[:-2, 1:-1] - s[2:, 1:-1]), 0.0)
    return gx, gy, valid


def _smoothstep(x: np.ndarray, low: float, high: float) -> np.ndarray:
    t = np.clip((x - low) / (high - low), 0.0, 1.0)
    return t * t * (3.0 - 2.0 * t)


def neuron_responses(
    u: np.ndarray, v: np.ndarray, mask: np.ndarray, fields: ReceptiveFields, config: NeuronConfig | None = None
) -> NeuronResponses:
    """V1/MT and MST responses of one flow field.

    Per RF i (means over the mask pixels inside it, RFs with fewer than ``min_pixels`` being silent):
    mean flow ``(U_i, V_i)``, ``I_s = |(U_i, V_i)|``, ``I_theta = atan2(V_i, U_i)``;
    ``v1_mt = G(I_s, I_theta)`` (Eq. 3). Mean speed gradient ``(Gx_i, Gy_i)`` over the mask pixels whose
    neighbours are in the mask (:func:`speed_gradient`), pattern angle
    ``alpha = atan2(Gy_i, Gx_i) - I_theta``; ``mst = G(I_s, alpha) * gate(|grad| r / I_s)`` (see
    :class:`NeuronConfig`). RFs with ``I_s < min_speed_px_per_frame`` are silent in both.

    Args:
        u, v: (H, W) x- and y-velocity, px/frame, image frame (y up); read only on the mask (may be NaN
            elsewhere) and must be finite there.
        mask: (H, W) booleans, the hand pixels.
        fields: the RF grid of this image size.
        config: tuning (speeds, angles, sigmas, gates); default: the config ``fields`` was built with.
            RF geometry and ``min_pixels`` always come from ``fields``.

    Returns:
        :class:`NeuronResponses`; all zeros for an empty mask.
    """
    u = fields._check(u, "u")
    v = fields._check(v, "v")
    mask = fields._check_mask(mask)
    crop, rf, local = fields._crop_entries(mask)
    return _responses_in_box(u[crop], v[crop], mask[crop], rf, local, fields, config or fields.config)


def neuron_responses_on_box(u_box: np.ndarray, v_box: np.ndarray, box: tuple[slice, slice], mask: np.ndarray,
                            fields: ReceptiveFields, config: NeuronConfig | None = None) -> NeuronResponses:
    """:func:`neuron_responses` of a flow given on a box of the image only (what the flow computes:
    gest_drake.core.flow.affine_flow_field_box): the same responses as of the H x W field that is ``u_box``,
    ``v_box`` on ``box`` (rows, cols slices) and anything elsewhere, without making it.

    Raises:
        InvalidArgument: if ``box`` does not hold the mask's bounding box or the arrays are not its shape.
    """
    mask = fields._check_mask(mask)
    rows, cols = box
    shape = (rows.stop - rows.start, cols.stop - cols.start)
    u_box, v_box = np.asarray(u_box, dtype=float), np.asarray(v_box, dtype=float)
    if u_box.shape != shape or v_box.shape != shape:
        raise InvalidArgument("u_box", f"and v_box must have the box's shape {shape}, not {u_box.shape}, {v_box.shape}")
    crop, rf, local = fields._crop_entries(mask)
    if crop[0].stop > crop[0].start and not (rows.start <= crop[0].start and crop[0].stop <= rows.stop
                                             and cols.start <= crop[1].start and crop[1].stop <= cols.stop):
        raise InvalidArgument("box", f"{box} does not hold the mask's bounding box {crop}")
    inner = (slice(crop[0].start - rows.start, crop[0].stop - rows.start),
             slice(crop[1].start - cols.start, crop[1].stop - cols.start)) if crop[0].stop > crop[0].start else crop
    return _responses_in_box(u_box[inner], v_box[inner], mask[crop], rf, local, fields, config or fields.config)


def _responses_in_box(u: np.ndarray, v: np.ndarray, box_mask: np.ndarray, rf: np.ndarray, local: np.ndarray,
                      fields: ReceptiveFields, config: NeuronConfig) -> NeuronResponses:
    """The responses from the flow on the mask's bounding box (``u``, ``v``, ``box_mask`` of its shape) and
    the box's (RF, pixel) pairs (ReceptiveFields._crop_entries)."""
    n = fields.count
    # Everything per pixel is computed in the mask's bounding box (small for a hand).
    uu = np.where(box_mask, u, 0.0)
    vv = np.where(box_mask, v, 0.0)
    if not (np.isfinite(uu).all() and np.isfinite(vv).all()):
        raise InvalidArgument("u", "and v must be finite on the mask pixels")
    gx, gy, valid = _speed_gradient(uu, vv, box_mask, zero_outside=False)
    counts = np.bincount(rf, minlength=n).astype(float)
    sum_u = np.bincount(rf, weights=uu.ravel()[local], minlength=n)
    sum_v = np.bincount(rf, weights=vv.ravel()[local], minlength=n)
    on_grad = valid.ravel()[local]
    grad_rf, grad_local = rf[on_grad], local[on_grad]
    grad_counts = np.bincount(grad_rf, minlength=n).astype(float)
    sum_gx = np.bincount(grad_rf, weights=gx.ravel()[grad_local], minlength=n)
    sum_gy = np.bincount(grad_rf, weights=gy.ravel()[grad_local], minlength=n)
    flow_ok = counts >= fields.min_pixels
    grad_ok = flow_ok & (grad_counts >= fields.min_pixels)
    mean_u = np.where(flow_ok, sum_u / np.maximum(counts, 1.0), 0.0)
    mean_v = np.where(flow_ok, sum_v / np.maximum(counts, 1.0), 0.0)
    mean_gx = np.where(grad_ok, sum_gx / np.maximum(grad_counts, 1.0), 0.0)
    mean_gy = np.where(grad_ok, sum_gy / np.maximum(grad_counts, 1.0), 0.0)

    i_s = np.hypot(mean_u, mean_v)
    moving = flow_ok & (i_s >= max(config.min_speed_px_per_frame, 1e-12))
    v1_mt = np.zeros((config.speeds.size, config.n_directions, n))
    mst = np.zeros_like(v1_mt)
    active = np.flatnonzero(moving)  # Eq. 3 only where an RF responds at all (a hand covers few).
    if active.size:
        i_s = i_s[active]
        i_theta = np.degrees(np.arctan2(mean_v[active], mean_u[active]))
        v1_mt[:, :, active] = tuning(i_s, i_theta, config)
        gx_a, gy_a = mean_gx[active], mean_gy[active]
        gate = _smoothstep(np.hypot(gx_a, gy_a) * fields.radius / i_s, config.mst_gate_low, config.mst_gate_high)
        gated = np.flatnonzero(grad_ok[active] & (gate > 0))
        if gated.size:
            alpha = np.degrees(np.arctan2(gy_a[gated], gx_a[gated])) - i_theta[gated]
            mst[:, :, active[gated]] = tuning(i_s[gated], alpha, config) * gate[gated]
    return NeuronResponses(v1_mt=v1_mt, mst=mst)


def response_maps(responses_channel: np.ndarray, fields: ReceptiveFields, height: int, width: int) -> np.ndarray:
    """Paints one channel's RF responses as an (H, W) image, each pixel the max over the RFs holding it.

    For seed 000's Figure 1 (3 rings of speeds x 12 angles of such images).

    Args:
        responses_channel: (N,) responses of one (speed, angle) channel, e.g. ``responses.mst[k, p]``.
        fields: the RF grid they come from.
        height, width: the image size (must be the grid's).
    """
    values = np.asarray(responses_channel, dtype=float)
    if (height, width) != (fields.height, fields.width):
        raise InvalidArgument(
            "height", f"and width must be the fields' {fields.height} x {fields.width}, not {height} x {width}"
        )
    if values.shape != (fields.count,):
        raise InvalidArgument("responses_channel", f"must have shape ({fields.count},), not {values.shape}")
    m = fields.membership
    per_entry = np.repeat(values, np.diff(m.indptr))
    out = np.full(height * width, -np.inf)
    np.maximum.at(out, m.indices, per_entry)
    out[~np.isfinite(out)] = 0.0
    return out.reshape(height, width)
