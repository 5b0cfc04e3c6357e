"""A webcam's image pipeline applied to a rendered frame (numpy and OpenCV only).

What a cheap webcam does to the light that reaches it, in order: white balance off by a colour cast,
auto-exposure that lets bright windows clip, a lens that vignettes and is a little soft, sensor noise
that grows with the signal (shot noise) plus read noise, with chroma noise, and Motion-JPEG compression
at a low quality (blocks, ringing, 4:2:0 chroma). Motion blur is not here: the renderer averages
sub-frames over the exposure (gest_drake.demonstrator.webcam), before this pipeline.

Every random draw comes from the frame's generator (gest_drake.core.noise.frame_rng), so a frame is the
same whenever it is computed.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np


@dataclass(frozen=True)
class WebcamLook:
    """The pipeline's parameters for one take (drawn by the take's seed).

    Attributes:
        exposure_ev: exposure relative to the render, stops (positive: brighter, highlights clip); with
            ``auto_exposure``, relative to the auto-exposed level.
        white_balance: per-channel gains (R, G, B) of the colour cast, applied in linear light.
        gamma: the tone curve's exponent from linear light to the output (about 1 / 2.2).
        contrast: S-curve strength around mid-grey (0: none).
        saturation: colour saturation factor (1: unchanged; webcams often wash colours out).
        vignetting: relative darkening at the image corners (in linear light), around ``light_centre``.
        light_centre: where the image is brightest, as a share of the half width and height from the
            centre (x right, y down): uneven room light and lens falloff together.
        black_level: the level black is lifted to (0-255): webcams lift the shadows.
        lens_blur_px: Gaussian sigma of the lens softness, pixels at 320 px of width (scaled with width).
        shot_noise: shot-noise strength: sigma^2 = shot_noise * level + read_noise^2 (grey levels).
        read_noise: read noise, grey levels.
        chroma_noise: share of the noise that differs between channels.
        gain_jitter: per-frame relative exposure flicker (standard deviation).
        jpeg_quality: JPEG quality of the Motion-JPEG compression (0-100).
        auto_exposure: the mean grey level (0-255) the webcam's auto-exposure brings each frame to, before
            vignetting and noise (0: off, the gain is ``exposure_ev`` alone). A webcam meters the whole
            picture: a white wall lit by a window comes out light grey with the person darker, not clipped
            to white (the shared real clips' frames have a mean grey level of 86-147; a fixed exposure put
            the wall of a quarter of the realistic takes above 190, and a face-calibrated skin model that
            accepts an over-exposed hand then takes the whole wall for skin).
    """

    exposure_ev: float = 0.0
    white_balance: tuple = (1.0, 1.0, 1.0)
    gamma: float = 1 / 2.2
    contrast: float = 0.0
    saturation: float = 1.0
    vignetting: float = 0.0
    light_centre: tuple = (0.0, 0.0)
    black_level: float = 0.0
    lens_blur_px: float = 0.0
    shot_noise: float = 0.0
    read_noise: float = 0.0
    chroma_noise: float = 0.0
    gain_jitter: float = 0.0
    jpeg_quality: int = 95
    auto_exposure: float = 0.0

    def to_json(self) -> dict:
        extra = dict(auto_exposure=self.auto_exposure) if self.auto_exposure else {}  # old takes' JSON as it was
        return dict(exposure_ev=self.exposure_ev, white_balance=list(self.white_balance), gamma=self.gamma,
                    contrast=self.contrast, saturation=self.saturation, vignetting=self.vignetting,
                    light_centre=list(self.light_centre), black_level=self.black_level,
                    lens_blur_px=self.lens_blur_px, shot_noise=self.shot_noise, read_noise=self.read_noise,
                    chroma_noise=self.chroma_noise, gain_jitter=self.gain_jitter, jpeg_quality=self.jpeg_quality,
                    **extra)

    @classmethod
    def from_json(cls, data: dict) -> "WebcamLook":
        data = dict(data)
        data["white_balance"] = tuple(data["white_balance"])
        data["light_centre"] = tuple(data["light_centre"])
        return cls(**data)


_VIGNETTE_CACHE: dict = {}


def _vignette(width: int, height: int, strength: float, gamma: float, centre=(0.0, 0.0)) -> np.ndarray:
    """The vignetting factor on output levels (H x W x 1): 1 - strength r^2 in linear light, r = 1 at
    the corners' distance from the centre, around ``centre`` (shares of the half width and height)."""
    key = (width, height, float(strength), float(gamma), tuple(float(c) for c in centre))
    if key not in _VIGNETTE_CACHE:
        y, x = np.mgrid[0:height, 0:width].astype(np.float32)
        cx, cy = (width - 1) / 2 * (1 + centre[0]), (height - 1) / 2 * (1 + centre[1])
        r2 = np.minimum(((x - cx) ** 2 + (y - cy) ** 2) / (((width - 1) / 2) ** 2 + ((height - 1) / 2) ** 2), 1.5)
        if len(_VIGNETTE_CACHE) > 8:
            _VIGNETTE_CACHE.clear()
        _VIGNETTE_CACHE[key] = np.power(1.0 - strength * r2, gamma).astype(np.float32)[..., None]
    return _VIGNETTE_CACHE[key]


def tone_lut(look: WebcamLook, gain: float) -> np.ndarray:
    """The per-channel tone curve (1 x 256 x 3 uint8): rendered level -> linear light -> white balance
    and exposure (x ``gain``) -> clipping -> the output curve (gamma, S-curve)."""
    level = np.arange(256, dtype=np.float64)[:, None] / 255.0
    linear = level ** 2.2 * np.asarray(look.white_balance, np.float64)[None] * gain
    out = np.clip(linear, 0.0, 1.0) ** look.gamma
    out = out + look.contrast * out * (1 - out) * (2 * out - 1)
    out = look.black_level / 255.0 + (1 - look.black_level / 255.0) * out
    return np.clip(np.rint(255.0 * out), 0, 255).astype(np.uint8)[None]


def auto_exposure_gain(frame: np.ndarray, look: WebcamLook, target: float) -> float:
    """The gain (linear light) that brings the mean grey level of ``frame`` (H x W x 3 uint8 RGB) after the
    tone curve of ``look`` to ``target`` (0-255), by bisection on its logarithm (within 1/64 stop, gains
    1/16 to 16), metered on every 4th row and column."""
    sample = np.ascontiguousarray(frame[::4, ::4, :3])
    lo, hi = -4.0, 4.0
    for _ in range(9):
        mid = 0.5 * (lo + hi)
        level = float(cv2.cvtColor(cv2.LUT(sample, tone_lut(look, 2.0 ** mid)), cv2.COLOR_RGB2GRAY).mean())
        lo, hi = (mid, hi) if level < target else (lo, mid)
    return float(2.0 ** (0.5 * (lo + hi)))


def apply_webcam(frame: np.ndarray, look: WebcamLook, rng: np.random.Generator) -> np.ndarray:
    """Returns the frame a webcam with ``look`` would deliver for the rendered ``frame``.

    Args:
        frame: H x W x 3 RGB, uint8 or float in [0, 255] (a float frame is an average of sub-frames).
        look: the take's pipeline parameters.
        rng: the frame's generator (noise and exposure flicker).

    Returns:
        H x W x 3 uint8 RGB, after a JPEG round trip at ``look.jpeg_quality``.
    """
    height, width = frame.shape[:2]
    frame = np.asarray(frame)[..., :3]
    if frame.dtype != np.uint8:
        frame = np.clip(np.rint(frame), 0, 255).astype(np.uint8)
    gain = 2.0 ** look.exposure_ev * (1.0 + look.gain_jitter * rng.standard_normal())
    if look.auto_exposure > 0:
        gain *= auto_exposure_gain(frame, look, look.auto_exposure)
    toned = cv2.LUT(np.ascontiguousarray(frame), tone_lut(look, gain))
    out = toned.astype(np.float32)
    if look.vignetting > 0:
        out *= _vignette(width, height, look.vignetting, look.gamma, look.light_centre)
    grey = cv2.cvtColor(out, cv2.COLOR_RGB2GRAY)
    if look.saturation != 1.0:
        out = cv2.addWeighted(out, float(look.saturation), cv2.merge([grey, grey, grey]),
                              1.0 - float(look.saturation), 0.0)
    sigma = look.lens_blur_px * width / 320.0
    if sigma > 0.05:
        out = cv2.GaussianBlur(out, (0, 0), sigma)
    if look.shot_noise > 0 or look.read_noise > 0:
        # Shot noise grows with the level; chroma noise is blotchy (drawn at half resolution).
        std = cv2.sqrt(np.maximum(grey, 0.0) * np.float32(look.shot_noise) + np.float32(look.read_noise ** 2))
        c = np.float32(look.chroma_noise)
        luma = rng.standard_normal((height, width), dtype=np.float32) * (std * (1 - c))
        chroma = rng.standard_normal(((height + 1) // 2, (width + 1) // 2, 3), dtype=np.float32)
        chroma = cv2.resize(chroma, (width, height), interpolation=cv2.INTER_LINEAR) * (std * c)[..., None]
        out += luma[..., None]
        out += chroma
    image = np.clip(out, 0, 255).astype(np.uint8)
    ok, encoded = cv2.imencode(".jpg", cv2.cvtColor(image, cv2.COLOR_RGB2BGR),
                               [cv2.IMWRITE_JPEG_QUALITY, int(look.jpeg_quality)])
    if not ok:
        raise RuntimeError("OpenCV could not JPEG-encode a frame")
    return cv2.cvtColor(cv2.imdecode(encoded, cv2.IMREAD_COLOR), cv2.COLOR_BGR2RGB)
