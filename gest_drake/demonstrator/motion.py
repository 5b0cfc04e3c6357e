"""One performance of a motion of the demonstrator's right arm: its parameters and the arm's joint limits
(numpy only). gest_drake.demonstrator.gestures (the gestures' motions) and
gest_drake.demonstrator.negatives (motions that are none of them) build on it."""

from __future__ import annotations

from dataclasses import asdict, dataclass, field

import numpy as np

# Joint limits of the demonstrator's right arm, radians (models/demonstrator.sdf; a test checks they agree).
LOWER = np.array([-1.0, -0.3, -1.7, 0.0, -1.6, -1.2])
UPPER = np.array([3.0, 2.8, 1.7, 2.6, 1.6, 1.2])
# Tempo (Hz) of realistic takes: the person of the real clips is slow (0.25-0.6 Hz), the issue asks 0.5-2.
WEBCAM_FREQUENCY_HZ = (0.25, 2.0)
WEBCAM_MIN_CYCLES = 1.25
# The arm hanging at the side, relaxed (the start and end of a realistic take's performance, the idle negative).
REST = np.array([0.05, 0.12, 0.0, 0.2, 0.0, 0.0])


@dataclass(frozen=True)
class MotionParams:
    """How one performance of a gesture varies.

    Attributes:
        frequency_hz: cycles per second (speed).
        amplitude: scale of the oscillation (periodic motions) or of the reach (the reach along the
            camera ray, 1 = full reach).
        cycles: number of cycles performed; the take lasts cycles / frequency_hz seconds.
        phase: start phase, radians (where in the cycle the take starts).
        pose_offset: offset added to the gesture's centre pose, radians (6).
        random_terms: for random gestures only: per joint and term (6 x K) frequency, amplitude, phase;
            for negatives, their kind and parameters (gest_drake.demonstrator.negatives).
        style: how a realistic (webcam-like) take performs it (empty for default takes): ``variant`` (the
            name of one of the gesture's webcam variants, gest_drake.demonstrator.gestures.WEBCAM_VARIANTS)
            and the person's lead-in and ending: ``rest_s`` (the arm hangs at rest), ``raise_s`` (it rises
            into the motion), then the cycles, then ``lower_s`` (back to rest) and ``rest_after_s``.
    """

    frequency_hz: float
    amplitude: float
    cycles: float
    phase: float
    pose_offset: tuple = (0.0,) * 6
    random_terms: dict = field(default_factory=dict)
    style: dict = field(default_factory=dict)

    @property
    def lead_s(self) -> float:
        """Seconds before the cycles start: rest and raise (0 for default takes)."""
        return float(self.style.get("rest_s", 0.0)) + float(self.style.get("raise_s", 0.0))

    @property
    def tail_s(self) -> float:
        """Seconds after the cycles: lowering the arm and resting (0 for default takes)."""
        return float(self.style.get("lower_s", 0.0)) + float(self.style.get("rest_after_s", 0.0))

    @property
    def duration_s(self) -> float:
        if not self.style:  # default takes: exactly the cycles, as always
            return self.cycles / self.frequency_hz
        return self.lead_s + self.cycles / self.frequency_hz + self.tail_s

    def to_json(self) -> dict:
        data = asdict(self)
        if not data["style"]:  # a default take's JSON stays what it was before webcam styles existed
            del data["style"]
        return data

    @classmethod
    def from_json(cls, data: dict) -> "MotionParams":
        data = dict(data)
        data["pose_offset"] = tuple(data.get("pose_offset", (0.0,) * 6))
        return cls(**data)


def smoothstep(x: np.ndarray) -> np.ndarray:
    """0 below 0, 1 above 1, 3x^2 - 2x^3 between: a start and stop without a jerk in velocity."""
    x = np.clip(x, 0.0, 1.0)
    return x * x * (3 - 2 * x)


def performance_envelope(motion: MotionParams, times: np.ndarray) -> np.ndarray:
    """(T,) share of the motion the arm performs at ``times`` (s): 0 at rest, 1 in the cycles; the
    smooth raise before them and the lowering after (MotionParams.style; all ones without a style)."""
    t = np.asarray(times, dtype=float)
    style = motion.style
    if not style:
        return np.ones_like(t)
    rest, raise_s = float(style.get("rest_s", 0.0)), float(style.get("raise_s", 0.0))
    up = smoothstep((t - rest) / raise_s) if raise_s > 0 else (t >= rest).astype(float)
    end = motion.lead_s + motion.cycles / motion.frequency_hz
    lower = float(style.get("lower_s", 0.0))
    if lower <= 0:
        return up
    down = smoothstep((end + lower - t) / lower)
    return np.minimum(up, down)


def blend_from_rest(q: np.ndarray, motion: MotionParams, times: np.ndarray) -> np.ndarray:
    """Joint angles ``q`` (T x 6) blended with the hanging arm (REST) by the performance envelope
    (gest_drake.demonstrator.motion.performance_envelope: the rest, raise, lowering of the style)."""
    share = performance_envelope(motion, times)[:, None]
    rest = REST[None] + 0.3 * np.asarray(motion.pose_offset)[None]
    return (1.0 - share) * rest + share * q


def sample_lead_in(rng: np.random.Generator, share: float = 0.8, lower_share: float = 0.4) -> dict:
    """The person's lead-in and ending of a realistic take (MotionParams.style keys): with probability
    ``share`` a rest of 0-1.2 s and a raise of 0.5-1.2 s from the hanging arm, with ``lower_share`` the
    arm lowered (0.5-1 s) and resting (0-0.5 s) at the end."""
    style = {}
    if rng.random() < share:
        style.update(rest_s=float(rng.uniform(0.0, 1.2)), raise_s=float(rng.uniform(0.5, 1.2)))
    if rng.random() < lower_share:
        style.update(lower_s=float(rng.uniform(0.5, 1.0)), rest_after_s=float(rng.uniform(0.0, 0.5)))
    return style


def webcam_cycles(frequency: float, rng: np.random.Generator) -> float:
    """Cycles of a realistic take at ``frequency`` Hz: 2.5-6 s of the motion, at least 1.25 cycles, in
    quarter cycles."""
    return float(np.clip(np.round(4 * frequency * rng.uniform(2.5, 6.0)) / 4, WEBCAM_MIN_CYCLES, 10.0))


def log_uniform(rng: np.random.Generator, low: float, high: float) -> float:
    return float(np.exp(rng.uniform(np.log(low), np.log(high))))
