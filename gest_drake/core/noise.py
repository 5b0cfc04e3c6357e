"""Camera sensor noise (numpy only): exposure flicker and additive Gaussian noise on 8-bit images."""

from __future__ import annotations

import numpy as np


def frame_rng(seed: int, frame_index: int) -> np.random.Generator:
    """The noise generator of one frame: depends only on the take's seed and the frame's index."""
    return np.random.default_rng(np.random.SeedSequence([int(seed), int(frame_index)]))


def add_sensor_noise(image: np.ndarray, sigma: float, gain_jitter: float, rng: np.random.Generator) -> np.ndarray:
    """Returns ``image`` (H x W x C uint8) with a random gain and additive Gaussian noise, as uint8.

    Args:
        image: the clean frame; an alpha channel (C = 4) is passed through unchanged.
        sigma: standard deviation of the additive noise, in grey levels.
        gain_jitter: standard deviation of the frame's relative exposure gain (1 + N(0, gain_jitter)).
        rng: the frame's generator (see :func:`frame_rng`).
    """
    if sigma < 0 or gain_jitter < 0:
        raise ValueError("noise sigma and gain jitter must be non-negative")
    colour = image[..., :3].astype(np.float32)
    gain = np.float32(1.0 + gain_jitter * rng.standard_normal())
    noisy = colour * gain + np.float32(sigma) * rng.standard_normal(colour.shape, dtype=np.float32)
    out = image.copy()
    out[..., :3] = np.clip(np.rint(noisy), 0, 255).astype(np.uint8)
    return out
