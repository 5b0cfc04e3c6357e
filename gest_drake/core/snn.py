"""The 5 x 5 spiking neural network of seed 001 (Kubota et al.), section 2.2 (numpy only).

Seed 001 places N = 25 spiking neurons on a planar grid over the image (its Fig. 3), feeds the i-th neuron
the hand position G(t) through a radial basis function, trains the lateral weights by Hebbian learning "because
the adjacent neurons along the trajectory of the human hand position are easily fired", and gives the SOM "the
sum of pulse outputs from SNN". It gives no equations and no constants. We use the simple spike response
model of Kubota's group, one step per hand position G(t) (a video frame, or one SSGA-1 detection)::

    input_i(t)      = exp(-||g(t) - c_i||^2 / (2 sigma_in^2))   if the hand is found at t, else 0
    refractory_i(t) = gamma_ref * refractory_i(t-1) + p_i(t-1)
    h_i(t)          = gamma * h_i(t-1) + sum_j w_ij p_j(t-1) + input_i(t) - R * refractory_i(t)
    p_i(t)          = 1 if h_i(t) > threshold else 0

and the Hebbian rule (``fit``), applied after every step while training::

    w_ij <- clip(gamma_w * w_ij + xi * p_i(t) * p_j(t-1), 0, w_max),    w_ii = 0,
    then w_i. <- w_i. * min(1, w_max / sum_j w_ij)      (synaptic normalisation of each neuron's inputs).

The normalisation is our addition: plain Hebbian learning is unstable (every connection between neurons
that fire near each other grows to w_max, and several learned inputs together then fire a neuron with no
hand in sight and keep the network firing). With the sum of a neuron's incoming weights at most w_max,
below the threshold, lateral pulses alone never fire a neuron.

All lengths are normalised by the image width: g(t) = G(t) / W with G in the image frame (x right, y up,
origin at the image centre, pixels; see gest_drake.core.camera), and the grid centres c_i are the centres
of the 5 x 5 cells that tile the image, so 160 x 120 and 320 x 240 give bit for bit the same pulses for the
same (scaled) path.

The network's clock (ours, issue 14: the same motion filmed at 15 and at 60 fps gives the same pulses).
Seed 001 steps the network once per detection, i.e. once per video frame, so its dynamics (membrane leak,
refractory trace, Hebbian window) last a number of *frames*; the paper preset keeps that
(``clock_hz=None``). The default preset's network steps on a clock of its own, ``CLOCK_HZ`` = 30 steps per
second whatever the video's frame rate, so every constant above is per 1/30 s: a membrane time constant
of -1 / (30 ln 0.7) = 0.093 s, a refractory one of 0.028 s. Step j is at time j / 30 s; it is taken when
the first frame at or after it arrives (frame k at k / fps), with the hand position interpolated linearly
between that frame and the one before (:func:`clock_steps`; found when both are found, else the nearer
frame's detection). At 30 fps every step is a frame and the position that frame's own: the per-frame
network, bit for bit; at 60 fps every other frame is stepped, at 15 fps two steps per frame.

Neuron order: i = 5 * row + column, row 0 at the top of the image (largest y), column 0 at the left
(smallest x), i.e. the order in which the grid reads on screen.

Why the constants interpolate (seed 001, Fig. 6: "SNN interpolated the detected hand positions"): the
threshold is above one step of input, or its residual, in a grid neighbour of the hand, so an untrained
network fires only where the hand is seen; the learned lateral weights alone stay below the threshold,
but a learned pulse from the neuron that fired in the previous step plus the residual potential that the
last detection left in its grid neighbours is above it, so a neuron on a trained trajectory fires in its
turn even in a step where the hand was not detected. One step is one detection G(t); when detections are
one grid cell apart (the paper's separate detections), the trained network fires 54-100 % of the skipped
neurons of a circle with every other detection missing, in their turn, and an untrained one none.
"""

from __future__ import annotations

import functools

import numbers
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from gest_drake.errors import InvalidArgument

# Seed 001, sec. 2.2: "spiking neurons are arranged on a planar grid (Fig. 3) and N = 25".
GRID_ROWS = 5
GRID_COLUMNS = 5
N_NEURONS = GRID_ROWS * GRID_COLUMNS
# Ours: steps per second of the default preset's network (module docstring): the synthetic default
# dataset's frame rate, where a step is a frame.
CLOCK_HZ = 30.0
_EPS = 1e-9  # slack of the step/frame comparisons (j fps / clock is exact for whole rates; it guards the rest)


def _check_rate(name: str, value) -> float:
    if isinstance(value, bool) or not isinstance(value, numbers.Real) or not np.isfinite(value) or value <= 0:
        raise InvalidArgument(name, f"must be a positive number of frames per second, not {value!r}")
    return float(value)


def step_count(frames: int, fps: float, clock_hz: float) -> int:
    """Number of clock steps in ``frames`` frames at ``fps``: steps j = 0, 1, ... with j / clock_hz at or
    before the last frame's time (frames - 1) / fps; 0 for no frames."""
    if frames <= 0:
        return 0
    return int(np.floor((frames - 1) * float(clock_hz) / float(fps) + _EPS)) + 1


def frame_of_steps(steps: np.ndarray, fps: float, clock_hz: float) -> np.ndarray:
    """The frame that takes each clock step: the first frame at or after its time, ceil(j fps / clock)."""
    u = np.asarray(steps, dtype=float) * float(fps) / float(clock_hz)
    return np.maximum(np.ceil(u - _EPS), 0).astype(int)


def steps_of_frame(frame: int, fps: float, clock_hz: float) -> np.ndarray:
    """The clock steps frame ``frame`` takes (those whose first frame at or after them it is), ascending."""
    if frame == 0:
        return np.zeros(1, dtype=int)
    first = step_count(frame, fps, clock_hz)      # the steps taken by frames 0 .. frame - 1
    return np.arange(first, step_count(frame + 1, fps, clock_hz))


def _weights(steps: np.ndarray, frames: np.ndarray, fps: float, clock_hz: float) -> np.ndarray:
    # The share of the way from frame k - 1 to frame k at which each step lies (1: at frame k itself).
    u = np.asarray(steps, dtype=float) * float(fps) / float(clock_hz)
    return np.where(frames == 0, 1.0, u - (frames - 1))


def _interpolate(w, previous_found, previous_xy, found, xy):
    """Hand positions and found flags at steps a share ``w`` of the way from the previous frame to the
    taking one: interpolated where both are found, else the nearer frame's detection (if any)."""
    w = np.asarray(w, dtype=float)
    exact = w >= 1.0 - _EPS
    both = ~exact & previous_found & found
    use_previous = ~exact & ~both & previous_found & (w < 0.5)
    use_this = ~both & ~use_previous & found & (exact | (w >= 0.5))
    positions = np.zeros((len(w), 2))
    positions[use_this] = np.broadcast_to(xy, (len(w), 2))[use_this]
    positions[use_previous] = np.broadcast_to(previous_xy, (len(w), 2))[use_previous]
    if np.any(both):
        wb = w[both][:, None]
        positions[both] = ((1.0 - wb) * np.broadcast_to(previous_xy, (len(w), 2))[both]
                           + wb * np.broadcast_to(xy, (len(w), 2))[both])
    return positions, both | use_previous | use_this


def clock_steps(hand_path: np.ndarray, found: np.ndarray, fps: float, clock_hz: float):
    """The hand at every clock step of a video (module docstring), from its per-frame positions.

    Args:
        hand_path: (T, 2) positions (NaN allowed where not found); found: (T,) booleans.
        fps, clock_hz: the video's frame rate and the network's.

    Returns:
        (positions (J, 2), found (J,), frame (J,): the frame that takes each step), J = step_count(T).
    """
    hand_path = np.asarray(hand_path, dtype=float)
    found = np.asarray(found, bool)
    steps = np.arange(step_count(len(hand_path), fps, clock_hz))
    frames = frame_of_steps(steps, fps, clock_hz)
    before = np.maximum(frames - 1, 0)
    positions, step_found = _interpolate(_weights(steps, frames, fps, clock_hz), found[before],
                                         hand_path[before], found[frames], hand_path[frames])
    return positions, step_found, frames


def frame_clock_steps(frame: int, fps: float, clock_hz: float, previous_found: bool, previous_xy, found: bool, xy):
    """The hand at the clock steps frame ``frame`` takes (what :func:`clock_steps` gives for them), for a
    network fed frame by frame: (positions (n, 2), found (n,)), n = 0, 1, 2 ..."""
    steps = steps_of_frame(int(frame), fps, clock_hz)
    frames = np.full(len(steps), int(frame))
    xy = np.asarray(xy, dtype=float)
    previous_xy = np.asarray(previous_xy, dtype=float)
    return _interpolate(_weights(steps, frames, fps, clock_hz), np.full(len(steps), bool(previous_found)),
                        previous_xy[None], np.full(len(steps), bool(found)), xy[None])


@dataclass(frozen=True)
class SNNConfig:
    """Constants of the spike response model and its Hebbian learning (module docstring).

    Seed 001 (sec. 2.2) gives none of them: every value here is our choice, made so that the model shows
    the behaviour the paper reports (sequential firing along the hand's path, interpolation of missed
    detections, Fig. 6). Lengths are in units of the image width.
    """

    # Ours: RBF width, a little over half the horizontal grid spacing (1/5 of the width): the hand drives its
    # own neuron with 1, a horizontal neighbour with 0.19, a vertical one (3/20 of the width away at 4:3) with
    # 0.40 and a diagonal one with 0.08, so a hand held still fires its 4-neighbours, and only them, too.
    sigma_in: float = 0.11
    # Ours: membrane leak gamma per step; about 3 steps of memory, enough to integrate a neighbour's input
    # to threshold (0.19 / (1 - 0.7) = 0.63 > 0.6) yet short enough that activity dies when the hand is gone.
    membrane_decay: float = 0.7
    # Ours: above one step of a vertical neighbour's input (0.40) and its residual, so one detection fires
    # only its own neuron and an untrained network never fires where no hand was seen in the last steps.
    threshold: float = 0.6
    # Ours: refractory strength R; a pulse's worth of potential, so a neuron under constant input fires
    # periodically (about every other step at input 1) at a rate that grows with its input (rate coding).
    refractory_strength: float = 1.0
    # Ours: decay of the refractory trace per step (short: the own pulse acts for about 2 steps).
    refractory_decay: float = 0.3
    # Ours: Hebbian rate xi; two or three passes of a gesture bring a used connection to weight_max.
    hebbian_rate: float = 0.25
    # Ours: weight decay gamma_w per training step; slow forgetting (half-life about 700 steps, tens of
    # gestures) so that new gestures add to the memory rather than overwrite it.
    weight_decay: float = 0.999
    # Ours: bound of each weight and of the sum of one neuron's incoming weights (synaptic normalisation),
    # just below the threshold: a learned pulse alone never fires a neuron (no reverberation without a hand),
    # a learned pulse plus the residual potential of the last detection does (module docstring).
    weight_max: float = 0.57
    # Ours: passes over the training takes in fit (1: learn each take once, as the robot does trial by trial).
    epochs: int = 1

    def __post_init__(self):
        positive = ("sigma_in", "threshold", "weight_max")
        unit = ("membrane_decay", "refractory_decay", "weight_decay")
        for name in positive + unit + ("refractory_strength", "hebbian_rate"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, numbers.Real) or not np.isfinite(value):
                raise InvalidArgument(name, f"must be a finite number, not {value!r}")
        for name in positive:
            if getattr(self, name) <= 0:
                raise InvalidArgument(name, f"must be positive, not {getattr(self, name)!r}")
        for name in unit:
            if not 0 <= getattr(self, name) <= 1:
                raise InvalidArgument(name, f"must be in [0, 1], not {getattr(self, name)!r}")
        for name in ("refractory_strength", "hebbian_rate"):
            if getattr(self, name) < 0:
                raise InvalidArgument(name, f"must be >= 0, not {getattr(self, name)!r}")
        if isinstance(self.epochs, bool) or not isinstance(self.epochs, numbers.Integral) or self.epochs < 1:
            raise InvalidArgument("epochs", f"must be an integer >= 1, not {self.epochs!r}")


@dataclass(frozen=True)
class SNNState:
    """The network's memory between frames: membrane h(t), pulses p(t) and refractory trace, each (25,)."""

    membrane: np.ndarray
    pulses: np.ndarray
    refractory: np.ndarray


def _check_image_size(image_size) -> tuple[int, int]:
    try:
        width, height = (int(v) for v in image_size)
        ok = all(float(v) == int(v) for v in image_size) and width >= 1 and height >= 1
    except (TypeError, ValueError):
        ok = False
    if not ok:
        raise InvalidArgument("image_size", f"must be (width, height), two positive integers, not {image_size!r}")
    return width, height


def grid_centres(image_size: Sequence[int]) -> np.ndarray:
    """Centres c_i of the 25 neurons in the image frame (x right, y up, origin at the centre), pixels.

    The centres of the 5 x 5 cells that tile the image (seed 001, Fig. 3: neurons spread over the image),
    in neuron order (row 0 at the top, column 0 at the left).

    Args:
        image_size: (width, height) in pixels.

    Returns:
        (25, 2) float64.
    """
    width, height = _check_image_size(image_size)
    return _normalised_centres(width, height) * width


@functools.lru_cache(maxsize=16)
def _normalised_centres(width: int, height: int) -> np.ndarray:
    # Cell centres as fractions of the width: x = (k - 2) / 5, y = (2 - r) / 5 * H / W. Computed from the
    # aspect ratio only, so images of the same aspect give bit-identical centres. Cached (one per image
    # size, read-only): the Drake classifier asks for them every frame.
    column = (np.arange(GRID_COLUMNS) - (GRID_COLUMNS - 1) / 2.0) / GRID_COLUMNS
    row = ((GRID_ROWS - 1) / 2.0 - np.arange(GRID_ROWS)) / GRID_ROWS * (height / width)
    ys, xs = np.meshgrid(row, column, indexing="ij")
    centres = np.stack([xs.ravel(), ys.ravel()], axis=1)
    centres.setflags(write=False)
    return centres


def _check_weights(weights) -> np.ndarray:
    weights = np.asarray(weights, dtype=float)
    if weights.shape != (N_NEURONS, N_NEURONS):
        raise InvalidArgument("weights", f"must have shape ({N_NEURONS}, {N_NEURONS}), not {weights.shape}")
    if not np.all(np.isfinite(weights)):
        raise InvalidArgument("weights", "must be finite (it has NaN or infinite values)")
    return weights


def _check_path(hand_path, found) -> tuple[np.ndarray, np.ndarray]:
    hand_path = np.asarray(hand_path, dtype=float)
    if hand_path.ndim != 2 or hand_path.shape[1] != 2:
        raise InvalidArgument("hand_path", f"must have shape (T, 2), not {hand_path.shape}")
    found = np.asarray(found)
    if found.shape != (hand_path.shape[0],) or found.dtype.kind not in "bi":
        raise InvalidArgument("found", f"must be T = {hand_path.shape[0]} booleans, not {found.dtype} {found.shape}")
    if found.dtype.kind == "i" and not np.all((found == 0) | (found == 1)):
        raise InvalidArgument("found", "must be booleans (or 0/1)")
    found = found.astype(bool)
    if not np.all(np.isfinite(hand_path[found])):
        raise InvalidArgument("hand_path", "must be finite on every frame where found is true")
    return hand_path, found


def _normalise_incoming(weights: np.ndarray, bound: float) -> np.ndarray:
    # Synaptic normalisation: scale each neuron's incoming weights down so that they sum to at most bound.
    total = weights.sum(axis=1, keepdims=True)
    return weights * np.minimum(1.0, bound / np.maximum(total, np.finfo(float).tiny))


class SpikingGrid:
    """The 5 x 5 spiking neural network of seed 001, sec. 2.2, with Hebbian lateral weights.

    Args:
        config: the model's constants; ``SNNConfig()`` when None.
        clock_hz: steps per second of the network's own clock (module docstring; the default preset's:
            ``CLOCK_HZ``), or None for one step per frame (seed 001, the paper preset). With a clock,
            :meth:`run`, :meth:`fit` and the rest need the video's ``fps``.

    Attributes:
        weights_: (25, 25) lateral weights w_ij (from neuron j to neuron i) learned by :meth:`fit`.
    """

    def __init__(self, config: SNNConfig | None = None, clock_hz: float | None = None):
        self.config = config
        self.clock_hz = None if clock_hz is None else _check_rate("clock_hz", clock_hz)

    def _steps(self, hand_path, found, fps):
        """(positions, found, frame of each step) the network steps through: the frames themselves without
        a clock, the clock's steps with one."""
        if self.clock_hz is None:
            return hand_path, found, None
        if fps is None:
            raise InvalidArgument("fps", f"is needed: the network steps at {self.clock_hz:g} Hz")
        hand_path, found = _check_path(hand_path, found)
        return clock_steps(hand_path, found, _check_rate("fps", fps), self.clock_hz)

    def steps_in(self, frames: int, fps: float | None = None) -> int:
        """How many steps the network takes over ``frames`` frames (``frames`` itself without a clock)."""
        return int(frames) if self.clock_hz is None else step_count(int(frames), _check_rate("fps", fps),
                                                                     self.clock_hz)

    @property
    def _config(self) -> SNNConfig:
        return SNNConfig() if self.config is None else self.config

    def initial_state(self) -> SNNState:
        """The resting network: zero membrane, no pulses, no refractory trace."""
        return SNNState(np.zeros(N_NEURONS), np.zeros(N_NEURONS), np.zeros(N_NEURONS))

    def input_currents(self, hand_xy: np.ndarray, found: bool, image_size: Sequence[int]) -> np.ndarray:
        """Radial-basis input of the 25 neurons to one hand position (zeros when the hand is not found).

        Args:
            hand_xy: (2,) hand position in the image frame, pixels (ignored, may be NaN, if not found).
            found: whether the hand was detected in this frame.
            image_size: (width, height) in pixels.

        Returns:
            (25,) float64 in [0, 1].
        """
        width, height = _check_image_size(image_size)
        if not found:
            return np.zeros(N_NEURONS)
        hand_xy = np.asarray(hand_xy, dtype=float)
        if hand_xy.shape != (2,) or not np.all(np.isfinite(hand_xy)):
            raise InvalidArgument("hand_xy", f"must be a finite (x, y) when found, not {hand_xy!r}")
        return self._currents(hand_xy[None, :] / width, _normalised_centres(width, height))[0]

    def _currents(self, positions: np.ndarray, centres: np.ndarray) -> np.ndarray:
        # positions (T, 2) and centres (25, 2), both in width units -> (T, 25).
        squared = np.sum((positions[:, None, :] - centres[None, :, :]) ** 2, axis=-1)
        return np.exp(-squared / (2.0 * self._config.sigma_in**2))

    def _advance(self, state: SNNState, current: np.ndarray, weights: np.ndarray) -> SNNState:
        # One frame of the spike response model (module docstring), vectorised over the 25 neurons.
        cfg = self._config
        refractory = cfg.refractory_decay * state.refractory + state.pulses
        membrane = (
            cfg.membrane_decay * state.membrane
            + weights @ state.pulses
            + current
            - cfg.refractory_strength * refractory
        )
        pulses = (membrane > cfg.threshold).astype(float)
        return SNNState(membrane, pulses, refractory)

    def step(
        self,
        state: SNNState,
        hand_xy: np.ndarray,
        found: bool,
        image_size: Sequence[int],
        weights: np.ndarray,
    ) -> tuple[SNNState, np.ndarray]:
        """One frame of the network; pure (``state`` is not changed).

        Args:
            state: the state after the previous frame (:meth:`initial_state` before the first).
            hand_xy: (2,) hand position in the image frame, pixels (ignored, may be NaN, if not found).
            found: whether the hand was detected in this frame.
            image_size: (width, height) in pixels.
            weights: (25, 25) lateral weights w_ij, from neuron j to neuron i.

        Returns:
            The new state and this frame's pulses p(t), (25,) of 0.0 / 1.0.
        """
        weights = _check_weights(weights)
        for name in ("membrane", "pulses", "refractory"):
            value = np.asarray(getattr(state, name), dtype=float)
            if value.shape != (N_NEURONS,) or not np.all(np.isfinite(value)):
                raise InvalidArgument("state", f"{name} must be {N_NEURONS} finite numbers")
        new = self._advance(state, self.input_currents(hand_xy, bool(found), image_size), weights)
        return new, new.pulses.copy()

    def step_frame(self, state: SNNState, frame: int, fps: float, previous: tuple, hand_xy: np.ndarray, found: bool,
                   image_size: Sequence[int], weights: np.ndarray) -> tuple[SNNState, np.ndarray]:
        """One video frame of the network, fed frame by frame: without a clock, :meth:`step`; with one,
        the clock steps the frame takes (:func:`frame_clock_steps`), so a video fed frame by frame gives
        :meth:`run`'s pulses.

        Args:
            state: the state after the previous frame.
            frame: this frame's index in the video (0 for the first).
            fps: the video's frame rate (ignored without a clock).
            previous: (found, (x, y)) of the previous frame (ignored for frame 0 or without a clock).
            hand_xy, found, image_size, weights: as :meth:`step`.

        Returns:
            The new state and this frame's pulses (summed over its steps with a clock), (25,).
        """
        if self.clock_hz is None:
            return self.step(state, hand_xy, found, image_size, weights)
        positions, step_found = frame_clock_steps(int(frame), _check_rate("fps", fps), self.clock_hz,
                                                  bool(previous[0]), previous[1], bool(found), hand_xy)
        total = np.zeros(N_NEURONS)
        for position, seen in zip(positions, step_found):
            state, pulses = self.step(state, position, bool(seen), image_size, weights)
            total += pulses
        return state, total

    def _default_weights(self, weights) -> np.ndarray:
        if weights is not None:
            return _check_weights(weights)
        learned = getattr(self, "weights_", None)
        return np.zeros((N_NEURONS, N_NEURONS)) if learned is None else learned

    def _all_currents(self, hand_path, found, image_size) -> np.ndarray:
        width, height = _check_image_size(image_size)
        hand_path, found = _check_path(hand_path, found)
        currents = np.zeros((hand_path.shape[0], N_NEURONS))
        if np.any(found):
            currents[found] = self._currents(hand_path[found] / width, _normalised_centres(width, height))
        return currents

    def run(
        self,
        hand_path: np.ndarray,
        found: np.ndarray,
        image_size: Sequence[int],
        weights: np.ndarray | None = None,
        fps: float | None = None,
    ) -> np.ndarray:
        """Runs the network over one gesture from rest.

        Args:
            hand_path: (T, 2) hand positions G(t) in the image frame, pixels; rows where ``found`` is false
                are ignored (NaN allowed there).
            found: (T,) booleans, whether the hand was detected in each frame.
            image_size: (width, height) in pixels.
            weights: (25, 25) lateral weights; None uses the learned ``weights_`` (zeros before ``fit``).
            fps: the video's frame rate (needed with a clock, ignored without).

        Returns:
            (T, 25) pulses of each frame: 0.0 / 1.0 without a clock; with one, the pulses of the steps
            the frame takes, summed (0, 1, 2 ... per neuron).
        """
        weights = self._default_weights(weights)
        positions, step_found, frames = self._steps(hand_path, found, fps)
        currents = self._all_currents(positions, step_found, image_size)
        state = self.initial_state()
        pulses = np.zeros_like(currents)
        for t in range(currents.shape[0]):  # the recurrence: step t needs step t-1
            state = self._advance(state, currents[t], weights)
            pulses[t] = state.pulses
        if frames is None:
            return pulses
        per_frame = np.zeros((len(np.asarray(found)), N_NEURONS))
        np.add.at(per_frame, frames, pulses)
        return per_frame

    def pulse_sums(
        self,
        hand_path: np.ndarray,
        found: np.ndarray,
        image_size: Sequence[int],
        weights: np.ndarray | None = None,
        fps: float | None = None,
    ) -> np.ndarray:
        """The SOM input of seed 001, sec. 2.2: each neuron's number of pulses over the gesture, (25,).

        Arguments as :meth:`run`.
        """
        return self.run(hand_path, found, image_size, weights, fps).sum(axis=0)

    def pulse_rates(
        self,
        hand_path: np.ndarray,
        found: np.ndarray,
        image_size: Sequence[int],
        weights: np.ndarray | None = None,
        fps: float | None = None,
    ) -> np.ndarray:
        """:meth:`pulse_sums` divided by the number of steps (T frames without a clock), so takes of
        different length (and, with a clock, frame rate) compare, (25,).

        Arguments as :meth:`run`; T must be at least 1.
        """
        pulses = self.run(hand_path, found, image_size, weights, fps)
        if pulses.shape[0] == 0:
            raise InvalidArgument("hand_path", "must have at least one frame for a pulse rate")
        if self.clock_hz is None:
            return pulses.mean(axis=0)
        return pulses.sum(axis=0) / self.steps_in(pulses.shape[0], fps)

    def fit(self, paths: Sequence[tuple[np.ndarray, np.ndarray]], image_size: Sequence[int],
            fps=None) -> "SpikingGrid":
        """Learns the lateral weights from zero by Hebbian learning over the training takes, in order.

        Deterministic (no randomness): each take runs from rest with the weights learned so far, and every
        step applies the Hebbian rule and the normalisation of the module docstring (no self-connection).

        Args:
            paths: training takes, each ``(hand_path (T, 2), found (T,))`` as in :meth:`run`.
            image_size: (width, height) in pixels, shared by all takes.
            fps: with a clock, the takes' frame rate (one number, or one per take); ignored without.

        Returns:
            self, with ``weights_`` (25, 25).
        """
        self.weights_ = np.zeros((N_NEURONS, N_NEURONS))
        return self.partial_fit(paths, image_size, fps)

    def partial_fit(
        self, paths: Sequence[tuple[np.ndarray, np.ndarray]], image_size: Sequence[int], fps=None
    ) -> "SpikingGrid":
        """Like :meth:`fit`, but continues from the weights learned so far (trial after trial)."""
        if isinstance(paths, (str, bytes)) or not isinstance(paths, Sequence):
            raise InvalidArgument("paths", "must be a list of (hand_path, found) pairs")
        rates = list(fps) if isinstance(fps, (list, tuple, np.ndarray)) else [fps] * len(paths)
        if len(rates) != len(paths):
            raise InvalidArgument("fps", f"must be one frame rate or one per take ({len(paths)}), not {len(rates)}")
        takes = []
        for k, take in enumerate(paths):
            if not isinstance(take, (tuple, list)) or len(take) != 2:
                raise InvalidArgument("paths", f"item {k} must be a (hand_path, found) pair")
            positions, step_found, _ = self._steps(take[0], take[1], rates[k])
            takes.append(self._all_currents(positions, step_found, image_size))
        cfg = self._config
        weights = np.array(self._default_weights(None), dtype=float)
        off_diagonal = 1.0 - np.eye(N_NEURONS)
        for _ in range(cfg.epochs):
            for currents in takes:
                state = self.initial_state()
                for t in range(currents.shape[0]):
                    previous = state.pulses
                    state = self._advance(state, currents[t], weights)
                    hebb = cfg.hebbian_rate * np.outer(state.pulses, previous)
                    weights = np.clip(cfg.weight_decay * weights + hebb * off_diagonal, 0.0, cfg.weight_max)
                    weights = _normalise_incoming(weights, cfg.weight_max)
        self.weights_ = weights
        return self
