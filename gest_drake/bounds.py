"""Bounds (and defaults) of the numeric settings, in one light module, so the command line checks them
while parsing: before importing the heavy modules, creating a folder or printing anything.

README, "Commands", lists them. Below 64x48 the receptive-field grid and the tracker have too few pixels;
below 10 fps a take is shorter than the motion history's five-frame memory; beyond 1920x1080, 120 fps
or 1000 takes a dataset's rendering time and memory grow without telling more.
"""

from __future__ import annotations

import numpy as np

from gest_drake.errors import InvalidArgument

SEED_MAX = 2**32 - 1
JOBS_MAX = 64
SSGA_BUDGET_MAX = 1_000_000
FRAME_MAX = 10_000_000

PAPER_PER_GESTURE = 35  # seed 000, section 2: 35 videos per gesture ...
PAPER_TRAIN_PER_GESTURE = 12  # ... of which 12 for training and 23 for validation
MAX_TAKES = 1000  # per gesture, and of random motion
MIN_SIZE = (64, 48)
MAX_SIZE = (1920, 1080)
FPS_RANGE = (10.0, 120.0)
# Bytes held per pixel of a take's frame while it renders and is written: RGB frames, the renderer's
# RGBA and label images, the hand masks and their compression. Measured: the peak RSS of rendering and
# writing one 88-frame take at 320x240 grew by 184 MB, 27 bytes per pixel and frame; rounded up.
RENDER_BYTES_PER_PIXEL = 32


def parse_size(size) -> tuple[int, int]:
    """Reads a video size given as ``"WIDTHxHEIGHT"`` or as a (width, height) pair of ints, within
    :data:`MIN_SIZE` and :data:`MAX_SIZE`.

    Raises:
        InvalidArgument: for anything else (``"0x0"``, ``"abc"``, ``(160,)``, ``"8x8"``, ...).
    """
    allowed = f"from {MIN_SIZE[0]}x{MIN_SIZE[1]} to {MAX_SIZE[0]}x{MAX_SIZE[1]}"
    problem = f"must be WIDTHxHEIGHT in pixels, {allowed}, such as 160x120, not {size!r}"
    if isinstance(size, str):
        parts = size.lower().split("x")
        if len(parts) != 2 or not all(part.strip().isdigit() for part in parts):
            raise InvalidArgument("size", problem)
        width, height = (int(part) for part in parts)
    else:
        try:
            width, height = size
        except (TypeError, ValueError):
            raise InvalidArgument("size", problem) from None
        if not all(isinstance(v, (int, np.integer)) and not isinstance(v, bool) for v in (width, height)):
            raise InvalidArgument("size", problem)
    if not (MIN_SIZE[0] <= width <= MAX_SIZE[0] and MIN_SIZE[1] <= height <= MAX_SIZE[1]):
        raise InvalidArgument("size", f"{width}x{height} is outside the sizes allowed, {allowed}")
    return int(width), int(height)
