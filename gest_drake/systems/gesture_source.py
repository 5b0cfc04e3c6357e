"""GestureJointSource: a performer's joint angles as a function of time."""

from __future__ import annotations

from typing import Callable

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem


class GestureJointSource(LeafSystem):
    """Outputs the joint angles of a gesture performance at the context's time.

    Output port ``joint_angles`` (6, radians, order ``gest_drake.robot.models.JOINT_NAMES``): the
    performer's right-arm configuration at time t (no inputs, no state).

    Args:
        joint_angles_at: maps times (T,) in seconds to joint angles (T x 6), e.g. the demonstrator's
            ``functools.partial(gest_drake.demonstrator.gestures.joint_trajectory, gesture, motion)``.
    """

    def __init__(self, joint_angles_at: Callable[[np.ndarray], np.ndarray]):
        super().__init__()
        self._joint_angles_at = joint_angles_at
        self.DeclareVectorOutputPort("joint_angles", BasicVector(6), self._calc_joint_angles,
                                     prerequisites_of_calc={self.time_ticket()})

    def _calc_joint_angles(self, context, output) -> None:
        output.SetFromVector(self._joint_angles_at(np.array([context.get_time()]))[0])
