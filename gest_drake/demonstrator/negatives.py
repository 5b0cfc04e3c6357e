"""Motions that are none of the four gestures (numpy only): the negatives a classifier must call
"unidentified" (``gest-drake dataset --negatives N``).

The take's gesture is :data:`NONE` (label 0 in training and evaluation) and its motion's
``random_terms`` name the kind (``{"negative": kind, ...}``):

- ``circle_cw``: rotating's circle, but clockwise on screen (abduction leads flexion);
- ``sweep``: the straight arm, raised in front to shoulder height, sweeps horizontally from the front
  to the side and back (shoulder abduction of a flexed shoulder);
- ``idle``: the arm hangs at the side and sways a little, with slow small random motion;
- ``face_touch``: the hand goes to the face (chin, cheek), rests there and comes back, once or twice;
- ``arms_cross``: the forearm folds across the chest, holds, and unfolds;
- ``shrug`` (realistic takes only, :data:`WEBCAM_NEGATIVE_KINDS`): the forearm comes up and out to the
  side, palm up, holds with a little jiggle, and drops, once to three times (the right arm's half of the
  real clips' "no gesture" shrug; the demonstrator's left arm does not move).

Realistic takes (``--realism``) perform them as the person of the real clips does (:func:`sample_webcam_negative`):
the circles as whole-arm circles beside the body or in front (clockwise), the sweeps slow and wide,
at 0.25-2 Hz for at least 1.25 cycles, after a rest and a raise from the hanging arm (MotionParams.style,
as the gestures' webcam variants).

Each is a function of time returning joint angles (T x 6, radians, gest_drake.robot.models.JOINT_NAMES
order), clipped to the demonstrator's joint limits; every parameter comes from the take's seed.
"""

from __future__ import annotations

import numpy as np

from dataclasses import replace

from gest_drake.demonstrator.motion import (LOWER, REST, UPPER, WEBCAM_FREQUENCY_HZ, MotionParams, blend_from_rest,
                                            log_uniform, sample_lead_in, smoothstep, webcam_cycles)

NONE = "none"
NEGATIVE_KINDS = ("circle_cw", "sweep", "idle", "face_touch", "arms_cross")
# The kinds of a realistic dataset's negatives, in the order its takes cycle through them.
WEBCAM_NEGATIVE_KINDS = ("circle_cw", "sweep", "shrug", "idle", "face_touch", "arms_cross")

_REST = REST
# Poses solved on the demonstrator's forward kinematics (nominal body): the hand at the chin, in front
# of the face; the hand at the left upper arm, forearm across the chest.
_FACE = np.array([1.218, -0.029, 0.658, 2.369, 0.0, 0.021])
_CROSS = np.array([0.317, -0.117, 1.309, 1.703, 0.0, 0.103])
# The shrug's forearm: up and out to the side of the body, the hand at the shoulder's height.
_SHRUG = np.array([0.3, 1.0, -0.8, 1.5, 1.0, 0.0])
_HOLD = {"face_touch": _FACE, "arms_cross": _CROSS, "shrug": _SHRUG}
_CIRCLE = dict(pose=np.array([0.90, 0.35, 0.0, 0.50, 0.0, 0.0]), amplitude=np.array([0.28, 0.28, 0, 0, 0, 0]))
# The circle beside the body (gest_drake.demonstrator.gestures.WEBCAM_VARIANTS' arm_side_circle), clockwise:
# the same joint amplitudes, the elbow's phase mirrored (2 pi - 2.409).
_SIDE_CIRCLE = dict(pose=np.array([0.0, 1.10, -1.50, 1.60, 0.0, 0.0]), amplitude=np.array([0, 0.532, 0, 0.696, 0, 0]),
                    phase=np.array([0, 0, 0, 2 * np.pi - 2.409, 0, 0]))
_SWEEP = dict(pose=np.array([1.57, 0.75, 0.0, 0.1, 0.0, 0.0]), amplitude=np.array([0.0, 0.65, 0.0, 0.05, 0.0, 0.0]))


def sample_negative_motion(kind: str, rng: np.random.Generator) -> MotionParams:
    """Draws a performance of the negative ``kind`` from ``rng``."""
    if kind == "shrug":  # realistic takes only
        return sample_webcam_negative(kind, rng)
    if kind not in NEGATIVE_KINDS:
        raise ValueError(f"negative kind must be one of {', '.join(NEGATIVE_KINDS)}, not {kind!r}")
    offset = tuple(float(o) for o in rng.normal(0.0, 0.05, size=6))
    sway = dict(frequency=rng.uniform(0.1, 0.5, size=(6, 2)).tolist(),
                amplitude=rng.uniform(0.01, 0.06, size=(6, 2)).tolist(),
                phase=rng.uniform(0, 2 * np.pi, size=(6, 2)).tolist())
    terms = dict(negative=kind, sway=sway)
    if kind in ("circle_cw", "sweep"):
        frequency = float(rng.uniform(0.5, 2.0))
        cycles = float(np.clip(np.round(frequency * rng.uniform(2.0, 5.0)), 2, 10))
        return MotionParams(frequency, float(rng.uniform(0.6, 1.4)), cycles, float(rng.uniform(0, 2 * np.pi)),
                            offset, terms)
    if kind == "idle":
        return MotionParams(1.0, float(rng.uniform(0.5, 1.2)), float(rng.uniform(2.5, 5.0)), 0.0, offset, terms)
    # face_touch, arms_cross: reach (0.5-1 s), hold (0.5-2 s), return (0.5-1 s), rest; once or twice.
    repeats = int(rng.integers(1, 3))
    terms.update(reach_s=float(rng.uniform(0.5, 1.0)), hold_s=float(rng.uniform(0.5, 2.0)),
                 rest_s=float(rng.uniform(0.3, 1.0)))
    period = 2 * terms["reach_s"] + terms["hold_s"] + terms["rest_s"]
    return MotionParams(1.0 / period, float(rng.uniform(0.92, 1.0)), float(repeats) + 0.25, 0.0, offset, terms)


def sample_webcam_negative(kind: str, rng: np.random.Generator, motion: MotionParams | None = None) -> MotionParams:
    """A realistic take's performance of the negative ``kind`` (module doc), drawn from ``rng``; ``motion``
    (the default take's draw of the kind, drawn when None) gives its pose offset and sway."""
    if kind not in WEBCAM_NEGATIVE_KINDS:
        raise ValueError(f"negative kind must be one of {', '.join(WEBCAM_NEGATIVE_KINDS)}, not {kind!r}")
    if motion is None:
        motion = sample_negative_motion("face_touch" if kind == "shrug" else kind, rng)
    terms = dict(motion.random_terms, negative=kind)
    if kind in ("circle_cw", "sweep"):
        frequency = log_uniform(rng, *WEBCAM_FREQUENCY_HZ)
        variant = ("arm_circle", "arm_side_circle")[int(rng.integers(2))] if kind == "circle_cw" else "sweep"
        amplitude = float(rng.uniform(*((0.8, 1.6) if variant == "arm_circle" else (0.8, 1.5))))
        style = dict(variant=variant, **sample_lead_in(rng))
        return replace(motion, frequency_hz=frequency, amplitude=amplitude, cycles=webcam_cycles(frequency, rng),
                       random_terms=terms, style=style)
    if kind == "idle":
        return replace(motion, cycles=float(rng.uniform(3.0, 6.0)), random_terms=terms)
    if kind == "shrug":  # up, a jiggling hold, down: one to three times
        repeats = int(rng.integers(1, 4))
        terms.update(reach_s=float(rng.uniform(0.3, 0.8)), hold_s=float(rng.uniform(0.2, 1.2)),
                     rest_s=float(rng.uniform(0.2, 1.0)))
        period = 2 * terms["reach_s"] + terms["hold_s"] + terms["rest_s"]
        return replace(motion, frequency_hz=1.0 / period, amplitude=float(rng.uniform(0.85, 1.0)),
                       cycles=float(repeats) + 0.25, random_terms=terms)
    return replace(motion, random_terms=terms)  # face_touch, arms_cross: as in default takes


def _sway(terms: dict, t: np.ndarray, scale: float) -> np.ndarray:
    sway = terms["sway"]
    freq, amp, phase = (np.asarray(sway[key])[None] for key in ("frequency", "amplitude", "phase"))
    return scale * np.sum(amp * np.sin(2 * np.pi * freq * t[:, None, None] + phase), axis=-1)


_smoothstep = smoothstep


def _periodic_negative(kind: str, motion: MotionParams, t: np.ndarray, offset: np.ndarray) -> np.ndarray:
    angle = 2 * np.pi * motion.frequency_hz * t[:, None] + motion.phase
    if kind == "sweep":
        return _SWEEP["pose"][None] + offset + motion.amplitude * _SWEEP["amplitude"][None] * np.sin(angle)
    if motion.style.get("variant") == "arm_side_circle":
        circle = _SIDE_CIRCLE
        return circle["pose"][None] + offset + motion.amplitude * circle["amplitude"][None] * np.sin(angle + circle["phase"])
    # Abduction leads flexion by a quarter period: clockwise on screen (rotating lags it).
    angle = angle + np.array([0, np.pi / 2, 0, 0, 0, 0])
    return _CIRCLE["pose"][None] + offset + motion.amplitude * _CIRCLE["amplitude"][None] * np.sin(angle)


def negative_trajectory(motion: MotionParams, times: np.ndarray) -> np.ndarray:
    """Joint angles (len(times) x 6, radians) of the negative motion ``motion`` at ``times`` (s)."""
    terms = motion.random_terms
    kind = terms.get("negative")
    t = np.asarray(times, dtype=float)
    offset = np.asarray(motion.pose_offset)[None]
    if kind in ("circle_cw", "sweep") and motion.style:  # a realistic take: after its lead-in
        q = blend_from_rest(_periodic_negative(kind, motion, t - motion.lead_s, offset), motion, t)
    elif kind in ("circle_cw", "sweep"):
        q = _periodic_negative(kind, motion, t, offset)
    elif kind == "idle":
        q = _REST[None] + offset + _sway(terms, t, motion.amplitude)
    elif kind in _HOLD:
        reach, hold, rest = terms["reach_s"], terms["hold_s"], terms["rest_s"]
        period = 2 * reach + hold + rest
        phase = np.mod(t, period)
        # 0 at rest, 1 at the held pose: up during the reach, held, down during the return.
        s = np.where(phase < reach, _smoothstep(phase / reach),
                     np.where(phase < reach + hold, 1.0, _smoothstep(1 - (phase - reach - hold) / reach)))
        s = np.where(phase >= 2 * reach + hold, 0.0, s) * motion.amplitude
        target = _HOLD[kind][None]
        jiggle = 2.0 if kind == "shrug" else 0.5  # a shrug's hold is not still
        q = (1 - s[:, None]) * _REST[None] + s[:, None] * target + offset * 0.5 + _sway(terms, t, jiggle)
    else:
        raise ValueError(f"not a negative motion: {kind!r}")
    return np.clip(q, LOWER, UPPER)
