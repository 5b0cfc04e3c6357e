"""One performance of a motion of the demonstrator's right arm: its parameters and the arm's joint limits
(numpy only). gest_drake.demonstrator.gestures (the gestures' motions) and
gest_drake.demonstrator.negatives (motions that are none of them) build on it."""

from __future__ import annotations

from dataclasses import asdict, dataclass, field

import numpy as np

# Joint limits of the demonstrator's right arm, radians (models/demonstrator.sdf; a test checks they agree).
LOWER = np.array([-1.0, -0.3, -1.7, 0.0, -1.6, -1.2])
UPPER = np.array([3.0, 2.8, 1.7, 2.6, 1.6, 1.2])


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
