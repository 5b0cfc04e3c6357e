"""GestureJointSource: the demonstrator's joint angles as a function of time."""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from gest_drake.demonstrator.gestures import MotionParams, joint_trajectory


class GestureJointSource(LeafSystem):
    """Outputs the joint angles of a gesture performance at the context's time.

    Output port ``joint_angles`` (6, radians, order ``gest_drake.robot.models.JOINT_NAMES``): the
    demonstrator's right-arm configuration at time t (no inputs, no state).
    """

    def __init__(self, gesture, motion: MotionParams):
        super().__init__()
        self._gesture, self._motion = gesture, motion
        self.DeclareVectorOutputPort("joint_angles", BasicVector(6), self._calc_joint_angles,
                                     prerequisites_of_calc={self.time_ticket()})

    def _calc_joint_angles(self, context, output) -> None:
        q = joint_trajectory(self._gesture, self._motion, np.array([context.get_time()]))[0]
        output.SetFromVector(q)
