"""Joint-space gestures of the demonstrator's right arm (numpy only).

The four gestures of seed 000, section 2, plus smooth random gestures for testing generalisation. Each
is a function of time that returns joint angles (T x 6, radians) in the order of
``gest_drake.robot.models.JOINT_NAMES``. Variation within a gesture (speed, amplitude, cycles, start
pose) comes from :class:`MotionParams`, which a take samples from its seed.

- 1 greeting ("hello"): the forearm, held up with the upper arm out to the side, swings side to side
  about the elbow (elbow flexion with a little shoulder abduction): an arc wider than tall.
- 2 fanning: with the forearm raised in front and the palm turned down, the hand moves up and down
  (elbow and wrist flexion): a path taller than wide.
- 3 rotating: the arm, raised in front, circles (shoulder flexion and abduction in quadrature) so that
  the hand circles counterclockwise on screen, as when cleaning a window.
- 4 closer/away: from a bent arm with the hand in front of the chest to a straight arm with the palm
  towards the camera and back, along the camera's line of sight (all six joints move): the hand's
  image size swings by a large factor while its image position moves little.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field

import numpy as np
from scipy.interpolate import CubicSpline

GESTURE_NAMES = {1: "greeting", 2: "fanning", 3: "rotating", 4: "closer_away"}
RANDOM = "random"

# Joint limits of the demonstrator's right arm, radians (models/demonstrator.sdf; a test checks they agree).
LOWER = np.array([-1.0, -0.3, -1.7, 0.0, -1.6, -1.2])
UPPER = np.array([3.0, 2.8, 1.7, 2.6, 1.6, 1.2])

# Centre pose and per-joint oscillation (amplitude, phase) of the periodic gestures 1-3.
_PERIODIC = {
    1: dict(pose=[0.0, 1.40, -1.50, 1.45, 0.0, 0.0], amplitude=[0.0, 0.10, 0.0, 0.50, 0.0, 0.0],
            phase=[0.0, 0.0, 0.0, 0.0, 0.0, 0.0]),
    2: dict(pose=[0.85, 0.30, 0.0, 1.30, 1.50, 0.0], amplitude=[0.0, 0.0, 0.0, 0.45, 0.0, 0.80],
            phase=[0.0, 0.0, 0.0, 0.0, 0.0, 0.0]),
    # Abduction lags flexion by a quarter period: counterclockwise on screen (positive signed area).
    3: dict(pose=[0.90, 0.35, 0.0, 0.50, 0.0, 0.0], amplitude=[0.28, 0.28, 0.0, 0.0, 0.0, 0.0],
            phase=[0.0, -np.pi / 2, 0.0, 0.0, 0.0, 0.0]),
}

# Gesture 4: keyframes from the retracted to the extended arm, solved (least squares on the
# demonstrator's forward kinematics, nominal body and camera) so that the hand stays on one camera ray.
_CLOSER_AWAY_KEYS = np.array([
    [0.556, 1.153, 0.000, 2.100, 0.200, 0.300],
    [0.857, 0.630, 0.245, 1.612, 0.525, -0.050],
    [1.038, 0.340, 0.218, 1.125, 0.850, -0.400],
    [1.235, 0.180, 0.099, 0.638, 1.175, -0.750],
    [1.450, 0.150, 0.000, 0.150, 1.500, -1.100],
])
_CLOSER_AWAY_SPLINE = CubicSpline(np.linspace(0.0, 1.0, len(_CLOSER_AWAY_KEYS)), _CLOSER_AWAY_KEYS, axis=0)


@dataclass(frozen=True)
class MotionParams:
    """How one performance of a gesture varies.

    Attributes:
        frequency_hz: cycles per second (speed).
        amplitude: scale of the oscillation (gestures 1-3) or of the reach (gesture 4, 1 = full reach).
        cycles: number of cycles performed; the take lasts cycles / frequency_hz seconds.
        phase: start phase, radians (where in the cycle the take starts).
        pose_offset: offset added to the gesture's centre pose, radians (6).
        random_terms: for random gestures only: per joint and term (6 x K) frequency, amplitude, phase.
    """

    frequency_hz: float
    amplitude: float
    cycles: float
    phase: float
    pose_offset: tuple = (0.0,) * 6
    random_terms: dict = field(default_factory=dict)

    @property
    def duration_s(self) -> float:
        return self.cycles / self.frequency_hz

    def to_json(self) -> dict:
        return asdict(self)

    @classmethod
    def from_json(cls, data: dict) -> "MotionParams":
        data = dict(data)
        data["pose_offset"] = tuple(data.get("pose_offset", (0.0,) * 6))
        return cls(**data)


def sample_motion(gesture, rng: np.random.Generator) -> MotionParams:
    """Draws a performance of ``gesture`` (1-4 or "random") from ``rng``."""
    if gesture == RANDOM:
        n_terms = 3
        centre = rng.uniform([0.3, 0.1, -0.6, 0.4, -0.8, -0.5], [1.4, 1.0, 0.6, 1.8, 0.8, 0.5])
        terms = dict(
            centre=centre.tolist(),
            frequency=rng.uniform(0.15, 0.9, size=(6, n_terms)).tolist(),
            amplitude=(rng.uniform(0.05, 0.25, size=(6, n_terms))).tolist(),
            phase=rng.uniform(0, 2 * np.pi, size=(6, n_terms)).tolist(),
        )
        return MotionParams(frequency_hz=1.0, amplitude=1.0, cycles=float(rng.uniform(2.5, 4.5)), phase=0.0,
                            random_terms=terms)
    if gesture not in GESTURE_NAMES:
        raise ValueError(f"gesture must be 1-4 or 'random', not {gesture!r}")
    offset = rng.normal(0.0, 0.06, size=6)
    if gesture == 4:
        offset *= 0.5  # the reach must stay on the camera ray
        amplitude = rng.uniform(0.8, 1.0)
    else:
        amplitude = rng.uniform(0.75, 1.25)
    return MotionParams(
        frequency_hz=float(rng.uniform(0.6, 1.2)),
        amplitude=float(amplitude),
        cycles=float(rng.integers(2, 5)),
        phase=float(rng.uniform(0, 2 * np.pi)),
        pose_offset=tuple(float(o) for o in offset),
    )


def joint_trajectory(gesture, motion: MotionParams, times: np.ndarray) -> np.ndarray:
    """Joint angles (len(times) x 6, radians) of ``gesture`` performed as ``motion`` at ``times`` (s)."""
    if gesture == "none":  # a motion that is none of the gestures (gest_drake.demonstrator.negatives)
        from gest_drake.demonstrator.negatives import negative_trajectory

        return negative_trajectory(motion, times)
    t = np.asarray(times, dtype=float)[:, None]
    if gesture == RANDOM:
        terms = motion.random_terms
        freq = np.asarray(terms["frequency"])[None]      # 1 x 6 x K
        amp = np.asarray(terms["amplitude"])[None]
        phase = np.asarray(terms["phase"])[None]
        wave = np.sum(amp * np.sin(2 * np.pi * freq * t[..., None] + phase), axis=-1)
        q = np.asarray(terms["centre"])[None] + wave
    elif gesture == 4:
        # One cycle: retracted -> extended -> retracted; s is the fraction of the reach.
        s = motion.amplitude * 0.5 * (1.0 - np.cos(2 * np.pi * motion.frequency_hz * t[:, 0] + motion.phase))
        q = _CLOSER_AWAY_SPLINE(s) + np.asarray(motion.pose_offset)[None]
    elif gesture in _PERIODIC:
        spec = _PERIODIC[gesture]
        angle = 2 * np.pi * motion.frequency_hz * t + motion.phase + np.asarray(spec["phase"])[None]
        q = (np.asarray(spec["pose"])[None] + np.asarray(motion.pose_offset)[None]
             + motion.amplitude * np.asarray(spec["amplitude"])[None] * np.sin(angle))
    else:
        raise ValueError(f"gesture must be 1-4 or 'random', not {gesture!r}")
    return np.clip(q, LOWER, UPPER)
