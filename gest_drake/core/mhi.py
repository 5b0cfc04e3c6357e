"""Motion history of the neuron responses and its histogram (seed 000, section 2.2.2, Eq. 4; numpy only).

Seed 000 integrates the neuron responses in time with Bobick & Davis's (2001) motion history image (MHI),
with a memory of 5 frames, and condenses it to a 36-bin histogram (Eq. 4): bin (s_i, alpha_j) is the mean
of the MHI of the channel tuned to speed s_i and pattern angle alpha_j.

Graded MHI (ours, generalising the binary one to responses in [0, 1]), with d = ``duration``::

    h_t = clip(max(r_t, h_{t-1} - 1/d), 0, 1),    h before the first frame = 0.

Correspondence with OpenCV's binary motion template, ``cv2.motempl.updateMotionHistory(silhouette, mhi,
timestamp, duration)``::

    mhi[silhouette != 0] = timestamp
    mhi[(silhouette == 0) & (mhi < timestamp - duration)] = 0

with ``mhi`` starting at 0, integer timestamps t = t_1, t_1 + 1, ... and t_1 >= d (so that the initial
zeros read as "no motion within the memory"): for a binary response (r_t = silhouette_t in {0, 1})

    h_t == clip((mhi_t - (t - d)) / d, 0, 1)   for every t,

i.e. a pixel that moves is set to "now" (1), and k frames after its last motion it reads 1 - k/d, which is
0 from k = d on (OpenCV keeps ``mhi = t - d`` at k = d, which normalises to 0, and clears it at k = d + 1).

"Keeping a response for its duration", precisely: a single pulse r = 1 at frame t0 (0 before and after)
gives h = 1 at t0, h = 1 - k/d at t0 + k for k = 0 .. d, and h = 0 exactly from t0 + d on; so h > 0 on
the d frames t0 .. t0 + d - 1. A graded pulse r < 1 decays the same way from r, reaching 0 after
ceil(r d) frames. Values that the subtraction leaves within 1e-9 of 0 are set to exactly 0 (otherwise
floating point would leave 1 - 5 * 0.2 = 5.6e-17 instead of 0).
"""

from __future__ import annotations

import numbers

import numpy as np

from gest_drake.errors import InvalidArgument

# Seed 000, sec. 2.2.2: "The memory used in the imitation was of 5 video segments".
PAPER_DURATION = 5
# The memory is defined per second: PAPER_DURATION frames at this rate (the synthetic default dataset's, so
# the paper's 5 frames hold there), i.e. 1/6 s; a video at fps f keeps it for 5 f / 30 frames.
REFERENCE_FPS = 30.0
# Rounding residue of repeated 1/d subtraction below which history is exactly 0 (see module doc).
_ZERO_TOLERANCE = 1e-9


def _check_duration(duration) -> float:
    if isinstance(duration, bool) or not isinstance(duration, numbers.Real) or not 0 < duration < np.inf:
        raise InvalidArgument("duration", f"must be a positive number of frames, not {duration!r}")
    return duration


def frames_of_memory(duration, fps: float, reference_fps: float = REFERENCE_FPS) -> float:
    """The MHI memory in frames of a video at ``fps`` for a memory of ``duration`` frames at ``reference_fps``
    (the same time span): ``duration * fps / reference_fps``; exactly ``duration`` at the reference rate."""
    duration = _check_duration(duration)
    if not (isinstance(fps, numbers.Real) and 0 < fps < np.inf):
        raise InvalidArgument("fps", f"must be a positive frame rate, not {fps!r}")
    if not (isinstance(reference_fps, numbers.Real) and 0 < reference_fps < np.inf):
        raise InvalidArgument("reference_fps", f"must be a positive frame rate, not {reference_fps!r}")
    return duration if fps == reference_fps else float(duration) * float(fps) / float(reference_fps)


def _check_finite(array, name: str) -> np.ndarray:
    array = np.asarray(array, dtype=float)
    if not np.all(np.isfinite(array)):
        raise InvalidArgument(name, "must be finite (it has NaN or infinite values)")
    return array


def mhi_step(history: np.ndarray, response: np.ndarray, duration: int = PAPER_DURATION) -> np.ndarray:
    """One frame of the graded MHI: ``clip(max(response, history - 1/duration), 0, 1)``.

    Args:
        history: the previous history (any shape), values in [0, 1]; zeros before the first frame.
        response: this frame's responses, same shape, finite (clipped to [0, 1]).
        duration: memory in frames, positive (seed 000: 5; fractional for a per-second memory,
            :func:`frames_of_memory`).

    Returns:
        The new history, float64, same shape, in [0, 1] (see the module doc for exact semantics).
    """
    duration = _check_duration(duration)
    history = _check_finite(history, "history")
    response = _check_finite(response, "response")
    if history.shape != response.shape:
        raise InvalidArgument("response", f"must have the history's shape {history.shape}, not {response.shape}")
    decayed = history - 1.0 / duration
    decayed[decayed < _ZERO_TOLERANCE] = 0.0
    return np.clip(np.maximum(response, decayed), 0.0, 1.0)


class MotionHistory:
    """A stateful MHI for scripts and tests (the Drake system keeps the history in its context and calls
    :func:`mhi_step`).

    Args:
        duration: memory in frames, positive (seed 000: 5).
    """

    def __init__(self, duration: int = PAPER_DURATION):
        self.duration = _check_duration(duration)
        self._history: np.ndarray | None = None

    def update(self, response: np.ndarray) -> np.ndarray:
        """Adds one frame's responses and returns (a copy of) the new history, same shape, in [0, 1].

        The first call fixes the shape; later calls must match it (until :meth:`reset`).
        """
        response = _check_finite(response, "response")
        if self._history is None:
            self._history = np.zeros(response.shape)
        self._history = mhi_step(self._history, response, self.duration)
        return self._history.copy()

    def reset(self) -> None:
        """Forgets all motion (and the shape)."""
        self._history = None

    @property
    def history(self) -> np.ndarray | None:
        """The current history (a copy), or None before the first update."""
        return None if self._history is None else self._history.copy()


def histogram(history: np.ndarray) -> np.ndarray:
    """Eq. 4 of seed 000: the mean of each channel's history over the receptive fields.

    ``h(s_i, alpha_j) = (1 / M) sum H(s_i, alpha_j, t)``, with M = N, the number of receptive fields (the
    sum runs over them).

    Args:
        history: (n_speeds, n_angles, N) MHI of the MST channels, e.g. (3, 12, N).

    Returns:
        (n_speeds * n_angles,) float64, speed-major: bins 0-11 are speed 0 at angles 0, 30, ..., 330,
        bins 12-23 speed 1, bins 24-35 speed 2 (36 bins for the paper's 3 x 12).
    """
    history = _check_finite(history, "history")
    if history.ndim != 3 or history.shape[2] < 1:
        raise InvalidArgument("history", f"must have shape (n_speeds, n_angles, N) with N >= 1, not {history.shape}")
    return history.mean(axis=2).reshape(-1)
