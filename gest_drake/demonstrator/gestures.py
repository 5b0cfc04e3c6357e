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

How people perform them on webcams (realistic takes, ``dataset --realism``; :data:`WEBCAM_VARIANTS`,
:func:`sample_webcam_motion`): the shared real clips show a person who starts with the arm hanging at
rest, raises it into the gesture and performs it with the whole arm, slowly (0.25-0.6 Hz): "vertical"
moves the hand up and down 3.5-5.5 hand sizes (a hand size: the tracked sqrt(area)), the circles are 2.5-4
hand sizes across. A realistic take therefore draws one of its gesture's variants, each still the paper's
gesture (fanning: the hand up and down, taller than wide; rotating: a counterclockwise circle on screen):

- fanning: ``hand_fan`` (the paper's: elbow and wrist), ``arm_front`` (shoulder flexion with the elbow:
  the raised arm moves the hand up and down in front of the body), ``arm_side`` (the upper arm out to
  the side, forearm up, shoulder abduction with the elbow: the hand goes up and down beside the head,
  as in the real clips);
- rotating: ``arm_circle`` (the paper's, up to 1.6x its size) and ``arm_side_circle`` (the hand circles
  beside the body at shoulder height, abduction and elbow in quadrature);
- greeting and closer/away: the paper's motion;

at 0.25-2 Hz (log-uniform; greeting and closer/away 0.5-2 Hz) for at least 1.25 cycles, after a rest of
0-1.2 s and a raise of 0.5-1.2 s from the hanging arm (most takes), sometimes lowered at the end
(MotionParams.style). Default takes have no style: their trajectories are the paper's, as always.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Callable

import numpy as np
from scipy.interpolate import CubicSpline

from gest_drake.core.gestures import GESTURES
from gest_drake.demonstrator.motion import (LOWER, UPPER, WEBCAM_FREQUENCY_HZ, MotionParams, blend_from_rest,
                                            log_uniform, sample_lead_in, webcam_cycles)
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


# How people perform the gestures on webcams (module doc), by motion key and variant name. The paper's
# motion is always one variant (under its own key). Poses solved on the demonstrator's forward kinematics
# (nominal body), sizes at amplitude 1: arm_front moves the hand 0.51 m up and down, arm_side 0.34 m
# (width a sixth of the height or less), arm_circle draws a 0.33 m circle, arm_side_circle 0.33 m.
# The real clips' person: "vertical" 0.45-0.6 m tall, circles 0.25-0.45 m across (their face box, 0.16-0.17
# m: the demonstrator's is 0.17 m); the ranges are centred on those sizes, and reach below and above.
WEBCAM_VARIANTS: dict[str, dict[str, Motion]] = {
    "forearm_swing": {"forearm_swing": MOTIONS["forearm_swing"]},
    "hand_fan": {
        "hand_fan": MOTIONS["hand_fan"],
        "arm_front": periodic_motion(pose=[0.90, 0.30, 0.0, 1.00, 0.0, 0.0],
                                     amplitude=[0.30, 0.0, 0.0, 0.30, 0.0, 0.25], webcam_amplitude_range=(0.8, 1.4)),
        "arm_side": periodic_motion(pose=[0.0, 1.00, -1.50, 1.45, 0.0, 0.0],
                                    amplitude=[0.0, 0.45, 0.0, -0.22, 0.0, 0.15], webcam_amplitude_range=(0.9, 1.9)),
    },
    "arm_circle": {
        "arm_circle": periodic_motion(pose=[0.90, 0.35, 0.0, 0.50, 0.0, 0.0],
                                      amplitude=[0.28, 0.28, 0.0, 0.0, 0.0, 0.0],
                                      phase=[0.0, -np.pi / 2, 0.0, 0.0, 0.0, 0.0],
                                      webcam_amplitude_range=(0.8, 1.6)),
        # Abduction and elbow from the inverse of their 2 x 2 Jacobian in the frontal plane at the pose, so the
        # hand draws a round circle (axis ratio 0.97-0.99), counterclockwise on screen, 0.33 m across.
        "arm_side_circle": periodic_motion(pose=[0.0, 1.10, -1.50, 1.60, 0.0, 0.0],
                                           amplitude=[0.0, 0.532, 0.0, 0.696, 0.0, 0.0],
                                           phase=[0.0, 0.0, 0.0, 2.409, 0.0, 0.0],
                                           webcam_amplitude_range=(0.8, 1.5)),
    },
    "reach_along_ray": {"reach_along_ray": MOTIONS["reach_along_ray"]},
}
# Greeting and closer/away: not in the real clips; kept at the tempo realistic takes always had.
WEBCAM_FREQUENCY_HZ_OTHERS = (0.5, 2.0)
# Amplitude of a realistic take's performance, for a variant without a range of its own.
WEBCAM_AMPLITUDE = (0.6, 1.4)


def _variants_of(gesture) -> dict[str, Motion]:
    """A gesture's webcam variants; a gesture without any (a registered fifth one): its motion alone."""
    key = GESTURES[gesture].motion
    return WEBCAM_VARIANTS.get(key) or {key: motion_of(gesture)}


def webcam_variant(gesture, variant: str) -> Motion:
    """The Motion of ``gesture``'s webcam variant ``variant`` (ValueError for an unknown one)."""
    variants = _variants_of(gesture)
    if variant not in variants:
        raise ValueError(f"gesture {gesture!r} has no webcam variant {variant!r} (it has: {', '.join(variants)})")
    return variants[variant]


def sample_webcam_motion(gesture, motion: MotionParams, rng: np.random.Generator) -> MotionParams:
    """A realistic take's performance of ``gesture`` (module doc), drawn from ``rng``; the default
    take's ``motion`` gives its start phase and pose offset."""
    variants = _variants_of(gesture)
    names = list(variants)
    variant = names[int(rng.integers(len(names)))]
    performed = variants[variant]
    amplitude_range = performed.webcam_amplitude_range or WEBCAM_AMPLITUDE
    low, high = WEBCAM_FREQUENCY_HZ if len(names) > 1 else WEBCAM_FREQUENCY_HZ_OTHERS
    frequency = log_uniform(rng, low, high)
    amplitude = float(rng.uniform(*amplitude_range))
    cycles = webcam_cycles(frequency, rng)
    style = dict(variant=variant, **sample_lead_in(rng))
    return replace(motion, frequency_hz=frequency, amplitude=amplitude, cycles=cycles, style=style)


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
    elif not motion.style:
        q = motion_of(gesture).trajectory(motion, t)
    else:  # a realistic take: its webcam variant, after the lead-in from rest (MotionParams.style)
        performed = webcam_variant(gesture, motion.style.get("variant", GESTURES[gesture].motion))
        q = blend_from_rest(performed.trajectory(motion, t - motion.lead_s), motion, t[:, 0])
    return np.clip(q, LOWER, UPPER)

