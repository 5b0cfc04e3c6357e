"""Colour models: the probability of a target colour (skin, the paper's blue glove) per pixel, from an OpenCV
HSV look-up table (seed 001, section 2.1), and the RGB frame check every colour stage shares.

Its own module (numpy/OpenCV only) so the face detector, which checks a candidate face's skin with the
default skin model, and the hand tracker, which uses the face detector, need not import each other.
"""

from __future__ import annotations

import cv2
import numpy as np

from gest_drake.errors import InvalidArgument


def _circular_hue_distance(h: np.ndarray, centre: float) -> np.ndarray:
    d = np.abs(h - centre) % 180.0
    return np.minimum(d, 180.0 - d)


HUE_BINS, SAT_BINS, VAL_BINS = 45, 32, 32


class ColourModel:
    """Probability of the target colour per pixel, from a hue x saturation x value table (OpenCV HSV).

    Args:
        table: (45, 32, 32) float32 probabilities over OpenCV hue (0-180) x saturation x value (0-256)
            bins. Build one with :meth:`skin`, :meth:`glove` or :meth:`calibrate`.
        name: a label for reports.
    """

    def __init__(self, table: np.ndarray, name: str = "custom"):
        table = np.asarray(table, dtype=np.float32)
        if table.shape != (HUE_BINS, SAT_BINS, VAL_BINS):
            raise InvalidArgument("table", f"must be {(HUE_BINS, SAT_BINS, VAL_BINS)}, not {table.shape}")
        self.table = np.clip(table, 0.0, 1.0)
        # A 3-D table must be wrapped as a 3-D Mat: a bare (45, 32, 32) array reads as 45 x 32 x 32 channels.
        self._table255 = cv2.Mat(np.ascontiguousarray(self.table * 255.0, dtype=np.float32), wrap_channels=False)
        self.name = name

    @staticmethod
    def _bin_centres():
        h = (np.arange(HUE_BINS) + 0.5) * 180.0 / HUE_BINS
        s = (np.arange(SAT_BINS) + 0.5) * 256.0 / SAT_BINS
        v = (np.arange(VAL_BINS) + 0.5) * 256.0 / VAL_BINS
        return np.meshgrid(h, s, v, indexing="ij")

    @classmethod
    def skin(cls, hue_centre: float = 12.0, hue_sigma: float = 7.0, hue_sigma_dark: float = 300.0,
             sat_range: tuple = (25.0, 200.0), val_min: float = 10.0) -> "ColourModel":
        """Default skin model, light to dark skin.

        Hue (OpenCV units, 0-180) is Gaussian around ``hue_centre`` with standard deviation
        ``hue_sigma + hue_sigma_dark / V`` (hue is noisy on dark pixels, so its tolerance grows as the
        value V drops); saturation must lie in ``sat_range`` and value above ``val_min``.
        """
        h, s, v = cls._bin_centres()
        sigma = hue_sigma + hue_sigma_dark / np.maximum(v, 1.0)
        p = np.exp(-0.5 * (_circular_hue_distance(h, hue_centre) / sigma) ** 2)
        p = p * (s >= sat_range[0]) * (s <= sat_range[1]) * (v >= val_min)
        return cls(p, "skin")

    @classmethod
    def glove(cls, hue_centre: float = 113.0, hue_sigma: float = 8.0, hue_sigma_dark: float = 300.0,
              sat_min: float = 60.0, val_min: float = 10.0) -> "ColourModel":
        """The paper's blue glove (seed 001, sec. 2.1): hue around ``hue_centre`` (tolerance growing on dark
        pixels as for skin), saturated."""
        h, s, v = cls._bin_centres()
        sigma = hue_sigma + hue_sigma_dark / np.maximum(v, 1.0)
        p = np.exp(-0.5 * (_circular_hue_distance(h, hue_centre) / sigma) ** 2)
        return cls(p * (s >= sat_min) * (v >= val_min), "glove")

    @classmethod
    def calibrate(cls, frames: np.ndarray, masks: np.ndarray, prior: float = 0.5,
                  smoothing: float = 1.0) -> "ColourModel":
        """Fits the table from frames (N x H x W x 3 RGB uint8) with known target pixels (N x H x W bool).

        p(target | bin) by Bayes from the target and non-target histograms, each normalised and
        Gaussian-smoothed (``smoothing`` bins), with class prior ``prior``.
        """
        frames = np.asarray(frames)
        masks = np.asarray(masks, dtype=bool)
        if frames.ndim == 3:
            frames, masks = frames[None], masks[None]
        if frames.shape[:3] != masks.shape or frames.shape[-1] != 3:
            raise InvalidArgument("frames", f"must be N x H x W x 3 with masks N x H x W, not {frames.shape} "
                                  f"and {masks.shape}")
        if not masks.any():
            raise InvalidArgument("masks", "contain no target pixels")
        hsv = np.concatenate([cv2.cvtColor(np.ascontiguousarray(f, dtype=np.uint8), cv2.COLOR_RGB2HSV)
                              .reshape(-1, 3) for f in frames])
        idx = _bin_index(hsv)
        m = masks.reshape(-1)
        size = HUE_BINS * SAT_BINS * VAL_BINS
        fg = np.bincount(idx[m], minlength=size).astype(float).reshape(HUE_BINS, SAT_BINS, VAL_BINS)
        bg = np.bincount(idx[~m], minlength=size).astype(float).reshape(HUE_BINS, SAT_BINS, VAL_BINS)
        from scipy.ndimage import gaussian_filter

        fg = gaussian_filter(fg / fg.sum(), smoothing, mode=("wrap", "nearest", "nearest"))
        bg = gaussian_filter(bg / max(bg.sum(), 1.0), smoothing, mode=("wrap", "nearest", "nearest"))
        p = prior * fg / (prior * fg + (1 - prior) * bg + 1e-12)
        p[fg < 1e-7] = 0.0
        return cls(p, "calibrated")

    @classmethod
    def from_face(cls, frame_rgb: np.ndarray, face, prior: "ColourModel | None" = None,
                  weight: float = 0.7, highlight_value: int = 230) -> "ColourModel":
        """Skin model of a video, fitted to the central pixels (cheeks, nose) of a face found in one of its
        frames and blended with ``prior`` (the default skin model):
        ``p = weight * p_face + (1 - weight) * p_prior``.

        ``p_face`` is Gaussian in hue around the pixels' circular mean hue (standard deviation 1.5 times
        theirs, 3 to 10 OpenCV units, widened on dark bins as :meth:`skin` does), over their saturation range
        (5th to 95th percentile, widened by half) and above 0.6 times their 5th-percentile value; hue is
        taken from the pixels with saturation and value of 20 or more (on the others it is noise), and so is the
        saturation range (a face's own highlights would otherwise open it to grey wood and walls). When 5%
        or more of the face's pixels are over-exposed (value ``highlight_value`` or more), so is a lit hand:
        the bins of value 224 and up and saturation below the face's 95th percentile (at least 64) get
        ``p_face`` 0.9 whatever their hue (a near-white pixel's hue is noise).

        Args:
            frame_rgb: H x W x 3 uint8 RGB frame.
            face: a ``gest_drake.core.face.FaceBox`` of that frame.
            prior: model blended in (``ColourModel.skin()`` if None).
            weight: share of the face-fitted model, in [0, 1].

        Raises:
            InvalidArgument: if the face's central region is empty or has no chroma to fit.
        """
        if not 0.0 <= weight <= 1.0:
            raise InvalidArgument("weight", f"must be in [0, 1], not {weight}")
        frame = check_frame(frame_rgb)
        rows, cols = face.central(*frame.shape[:2])
        hsv = cv2.cvtColor(np.ascontiguousarray(frame[rows, cols]), cv2.COLOR_RGB2HSV).reshape(-1, 3).astype(float)
        chroma = hsv[(hsv[:, 1] >= 20) & (hsv[:, 2] >= 20)]
        if len(chroma) < 4:
            raise InvalidArgument("face", "has no skin-coloured pixels to fit (its centre is grey or dark)")
        angle = chroma[:, 0] * (np.pi / 90.0)  # OpenCV hue 0-180 is 0-360 degrees
        mean = np.arctan2(np.sin(angle).mean(), np.cos(angle).mean())
        hue_centre = float(np.degrees(mean) / 2.0) % 180.0
        spread = float(np.sqrt(np.mean(_circular_hue_distance(chroma[:, 0], hue_centre) ** 2)))
        sat_lo, sat_hi = np.percentile(chroma[:, 1], [5, 95])
        val_lo = float(np.percentile(hsv[:, 2], 5))
        h, s, v = cls._bin_centres()
        sigma = float(np.clip(1.5 * spread, 3.0, 10.0)) + 300.0 / np.maximum(v, 1.0)
        width = 0.5 * (sat_hi - sat_lo)
        fitted = np.exp(-0.5 * (_circular_hue_distance(h, hue_centre) / sigma) ** 2)
        fitted *= (s >= sat_lo - width) & (s <= sat_hi + width) & (v >= 0.6 * val_lo)
        if np.mean(hsv[:, 2] >= highlight_value) >= 0.05:
            fitted = np.where((v >= 224) & (s < max(64.0, float(sat_hi))), np.maximum(fitted, 0.9), fitted)
        prior = prior or cls.skin()
        return cls(weight * fitted + (1.0 - weight) * prior.table, "face-calibrated")

    def backproject_hsv(self, hsv: np.ndarray) -> np.ndarray:
        """Target probability of an OpenCV HSV image (H x W x 3 uint8) as H x W uint8, 255 = 1."""
        # calcBackProject writes the input's depth (uint8): the table is scaled to 0-255.
        return cv2.calcBackProject([hsv], [0, 1, 2], self._table255, [0, 180, 0, 256, 0, 256], 1.0)

    def probability_hsv(self, hsv: np.ndarray) -> np.ndarray:
        """Target probability (H x W float32 in [0, 1]) of an OpenCV HSV image (H x W x 3 uint8)."""
        return self.backproject_hsv(hsv).astype(np.float32) * np.float32(1.0 / 255.0)

    def probability(self, frame_rgb: np.ndarray) -> np.ndarray:
        """Target probability (H x W float32 in [0, 1]) of an RGB frame (H x W x 3 uint8)."""
        return self.probability_hsv(cv2.cvtColor(check_frame(frame_rgb), cv2.COLOR_RGB2HSV))

    def mask(self, frame_rgb: np.ndarray, threshold: float = 0.5) -> np.ndarray:
        """Target-colour pixels (H x W bool)."""
        return self.probability(frame_rgb) >= threshold


def _bin_index(hsv: np.ndarray) -> np.ndarray:
    h = np.minimum(hsv[:, 0].astype(np.int64) * HUE_BINS // 180, HUE_BINS - 1)
    s = hsv[:, 1].astype(np.int64) * SAT_BINS // 256
    v = hsv[:, 2].astype(np.int64) * VAL_BINS // 256
    return (h * SAT_BINS + s) * VAL_BINS + v


def check_frame(frame_rgb) -> np.ndarray:
    """Validates an RGB frame: H x W x 3 (or 4, alpha dropped) uint8, at least 8 x 8.

    Raises:
        InvalidArgument: otherwise.
    """
    frame = np.asarray(frame_rgb)
    if frame.ndim != 3 or frame.shape[2] not in (3, 4):
        raise InvalidArgument("frame_rgb", f"must be H x W x 3 RGB, not shape {frame.shape}")
    if frame.dtype != np.uint8:
        raise InvalidArgument("frame_rgb", f"must be uint8, not {frame.dtype}")
    if frame.shape[0] < 8 or frame.shape[1] < 8:
        raise InvalidArgument("frame_rgb", f"must be at least 8 x 8 pixels, not {frame.shape[1]} x {frame.shape[0]}")
    return np.ascontiguousarray(frame[..., :3])
