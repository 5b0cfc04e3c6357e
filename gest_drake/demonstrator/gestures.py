"""Joint-space gestures of the demonstrator's right arm (numpy only).

The four gestures of seed 000, section 2, plus smooth random gestures for testing generalisation. Each
is a function of time that returns joint angles (T x 6, radians) in the order of
``gest_drake.robot.models.JOINT_NAMES``. Variation within a gesture (speed, amplitude, cycles, start
pose) comes from :class:`MotionParams`, which a take samples from its seed.

Which gestures exist is the gesture registry's business (gest_drake.core.gestures.GESTURES); each entry
names the key of its motion in :data:`MOTIONS`, registered here: ``forearm_swing`` (gesture 1),
``hand_fan`` (2), ``arm_circle`` (3), ``reach_along_ray`` (4). A new gesture adds a :class:`Motion`
(:func:`periodic_motion` for an oscillation about a pose) under the key its entry names.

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

from dataclasses import dataclass
from typing import Callable

import numpy as np
from scipy.interpolate import CubicSpline

from gest_drake.core.gestures import GESTURES
from gest_drake.demonstrator.motion import LOWER, UPPER, MotionParams
from gest_drake.demonstrator.negatives import NONE, negative_trajectory

RANDOM = "random"


@dataclass(frozen=True)
class Motion:
    """How the demonstrator performs a gesture.

    Attributes:
        trajectory: ``trajectory(motion, t)`` -> joint angles (T x 6, radians, before clipping to the
            limits) of a performance ``motion`` (MotionParams) at times ``t`` (T x 1, seconds).
        amplitude_range: a performance's amplitude is drawn uniformly from this range.
        pose_offset_scale: scale of the random offset (normal, 0.06 rad per joint) of the centre pose.
        webcam_amplitude_range: the amplitude range of a realistic (webcam-like) take, or None for
            gest_drake.demonstrator.webcam's default.
    """

    trajectory: Callable[[MotionParams, np.ndarray], np.ndarray]
    amplitude_range: tuple[float, float] = (0.75, 1.25)
    pose_offset_scale: float = 1.0
    webcam_amplitude_range: tuple[float, float] | None = None


def periodic_motion(pose, amplitude, phase=(0.0,) * 6, **variation) -> Motion:
    """A motion that oscillates the joints about ``pose`` (6, rad), joint j by ``amplitude[j]`` (rad)
    with phase ``phase[j]``, at the performance's frequency and scaled by its amplitude.

    ``variation``: Motion's amplitude_range, pose_offset_scale."""
    pose, amplitude, phase = (np.asarray(v, dtype=float)[None] for v in (pose, amplitude, phase))

    def trajectory(motion: MotionParams, t: np.ndarray) -> np.ndarray:
        angle = 2 * np.pi * motion.frequency_hz * t + motion.phase + phase
        return pose + np.asarray(motion.pose_offset)[None] + motion.amplitude * amplitude * np.sin(angle)

    return Motion(trajectory, **variation)


# Gesture 4: keyframes from the retracted to the extended arm, solved (least squares on the
# demonstrator's forward kinematics, nominal body and camera) so that the hand stays on one camera ray.
_REACH_KEYS = np.array([
    [0.556, 1.153, 0.000, 2.100, 0.200, 0.300],
    [0.857, 0.630, 0.245, 1.612, 0.525, -0.050],
    [1.038, 0.340, 0.218, 1.125, 0.850, -0.400],
    [1.235, 0.180, 0.099, 0.638, 1.175, -0.750],
    [1.450, 0.150, 0.000, 0.150, 1.500, -1.100],
])
_REACH_SPLINE = CubicSpline(np.linspace(0.0, 1.0, len(_REACH_KEYS)), _REACH_KEYS, axis=0)


def _reach_along_ray(motion: MotionParams, t: np.ndarray) -> np.ndarray:
    # One cycle: retracted -> extended -> retracted; s is the fraction of the reach.
    s = motion.amplitude * 0.5 * (1.0 - np.cos(2 * np.pi * motion.frequency_hz * t[:, 0] + motion.phase))
    return _REACH_SPLINE(s) + np.asarray(motion.pose_offset)[None]


# The motions, by the key a gesture's registry entry names.
MOTIONS: dict[str, Motion] = {
    "forearm_swing": periodic_motion(pose=[0.0, 1.40, -1.50, 1.45, 0.0, 0.0],
                                     amplitude=[0.0, 0.10, 0.0, 0.50, 0.0, 0.0]),
    "hand_fan": periodic_motion(pose=[0.85, 0.30, 0.0, 1.30, 1.50, 0.0],
                                amplitude=[0.0, 0.0, 0.0, 0.45, 0.0, 0.80]),
    # Abduction lags flexion by a quarter period: counterclockwise on screen (positive signed area).
    "arm_circle": periodic_motion(pose=[0.90, 0.35, 0.0, 0.50, 0.0, 0.0],
                                  amplitude=[0.28, 0.28, 0.0, 0.0, 0.0, 0.0],
                                  phase=[0.0, -np.pi / 2, 0.0, 0.0, 0.0, 0.0]),
    # the reach must stay on the camera ray: a smaller offset, nearly full reach
    "reach_along_ray": Motion(_reach_along_ray, amplitude_range=(0.8, 1.0), pose_offset_scale=0.5,
                              webcam_amplitude_range=(0.6, 1.0)),
}


def motion_of(gesture) -> Motion:
    """The demonstrator's motion for a gesture id (ValueError for an unknown gesture or motion)."""
    if isinstance(gesture, bool) or gesture not in GESTURES:
        raise ValueError(f"gesture must be one of {GESTURES.ids} or {RANDOM!r}, not {gesture!r}")
    key = GESTURES[gesture].motion
    if key not in MOTIONS:
        raise ValueError(f"gesture {gesture} ({GESTURES[gesture].name}) names the motion {key!r}, which "
                         f"gest_drake.demonstrator.gestures.MOTIONS does not have")
    return MOTIONS[key]


def sample_motion(gesture, rng: np.random.Generator) -> MotionParams:
    """Draws a performance of ``gesture`` (a registered id or "random") from ``rng``."""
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
    performed = motion_of(gesture)
    offset = rng.normal(0.0, 0.06, size=6) * performed.pose_offset_scale
    amplitude = rng.uniform(*performed.amplitude_range)
    return MotionParams(
        frequency_hz=float(rng.uniform(0.6, 1.2)),
        amplitude=float(amplitude),
        cycles=float(rng.integers(2, 5)),
        phase=float(rng.uniform(0, 2 * np.pi)),
        pose_offset=tuple(float(o) for o in offset),
    )


def joint_trajectory(gesture, motion: MotionParams, times: np.ndarray) -> np.ndarray:
    """Joint angles (len(times) x 6, radians) of ``gesture`` performed as ``motion`` at ``times`` (s)."""
    if gesture == NONE:  # a motion that is none of the gestures (gest_drake.demonstrator.negatives)
        return negative_trajectory(motion, times)
    t = np.asarray(times, dtype=float)[:, None]
    if gesture == RANDOM:
        terms = motion.random_terms
        freq = np.asarray(terms["frequency"])[None]      # 1 x 6 x K
        amp = np.asarray(terms["amplitude"])[None]
        phase = np.asarray(terms["phase"])[None]
        wave = np.sum(amp * np.sin(2 * np.pi * freq * t[..., None] + phase), axis=-1)
        q = np.asarray(terms["centre"])[None] + wave
    else:
        q = motion_of(gesture).trajectory(motion, t)
    return np.clip(q, LOWER, UPPER)
