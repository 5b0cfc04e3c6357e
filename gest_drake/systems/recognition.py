"""The learned stages as thin LeafSystems: the GRNN visuo-motor map (seed 000, section 2.2.3) and the
SNN + SOM gesture classifier (seed 001, section 2.2).

Timing (gest_drake.systems.timing): the perception outputs of frame k are ready from t_k + 0.2 / fps;
the classifier takes them at t_k + 0.25 / fps, the visuo-motor map's smoothing (which reads the
classifier's verdict) at t_k + 0.3 / fps.
"""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import BasicVector, LeafSystem

from gest_drake.core.features import (FRAME_FEATURES, TAKE_FEATURES, TAKE_SUMS_SIZE, TakeSums, angle_distribution,
                                      direction_distribution, frame_features)
from gest_drake.core.presets import Preset, preset_of
from gest_drake.core.snn import N_NEURONS, SNNState
from gest_drake.systems.timing import CLASSIFY_OFFSET, SMOOTH_OFFSET


def _responses_port(system: LeafSystem, name: str, shape: tuple):
    return system.DeclareAbstractInputPort(name, AbstractValue.Make(np.zeros(shape)))


class VisuomotorMap(LeafSystem):
    """GRNN from perception features to the arm's 6 joint angles, frame by frame (seed 000, sec. 2.2.3).

    Input ports (frame k's perception outputs): ``histogram`` (36), ``v1_mt`` (3 x 12 x N ndarray),
    ``hand_state`` (4: found, x, y, area; image frame), ``theta`` (6); and ``gesture`` (3, the
    GestureClassifier's output after frame k: [gesture id or 0, node, distance]; may stay unconnected).
    Output ports:
        raw_joint_angles (6): frame k's features mapped by ``gesture_grnns[gesture]`` (the GRNN of the
            gesture recognised so far, gest_drake.model.GestureModel.joint_angles) or, with no such GRNN,
            no gesture or the port unconnected, by ``grnn``; clipped to the arm's limits (radians,
            JOINT_NAMES order); direct feedthrough from the inputs only.
        joint_angles (6): their exponential moving average y_k = a raw_k + (1 - a) y_{k-1}
            (the preset's visuomotor_smoothing; a = 1 is the raw output), a discrete state
            updated at t_k + 0.3 / fps: frames 0..k from then, no direct feedthrough.
    """

    def __init__(self, grnn, preset: Preset | str, image_height: int, neuron_shape: tuple, lower: np.ndarray,
                 upper: np.ndarray, fps: float = 30.0, smoothing: float | None = None,
                 gesture_grnns: dict | None = None):
        super().__init__()
        preset = preset_of(preset)
        self._grnn, self._preset, self._height = grnn, preset, int(image_height)
        self._gesture_grnns = dict(gesture_grnns or {})
        self._lower, self._upper = np.asarray(lower, float), np.asarray(upper, float)
        self._alpha = preset.visuomotor_smoothing if smoothing is None else float(smoothing)
        self._histogram = self.DeclareVectorInputPort("histogram", 36)
        self._v1_mt = _responses_port(self, "v1_mt", neuron_shape)
        self._hand = self.DeclareVectorInputPort("hand_state", 4)
        self._theta = self.DeclareVectorInputPort("theta", 6)
        self._gesture = self.DeclareVectorInputPort("gesture", 3)
        inputs = {port.ticket() for port in (self._histogram, self._v1_mt, self._hand, self._theta, self._gesture)}
        self._raw = self.DeclareVectorOutputPort("raw_joint_angles", BasicVector(6), self._calc_raw,
                                                 prerequisites_of_calc=inputs)
        # State: the smoothed joint angles and whether a frame has been taken yet.
        self._smoothed = self.DeclareDiscreteState(7)
        self.DeclareVectorOutputPort("joint_angles", BasicVector(6), self._calc_smoothed,
                                     prerequisites_of_calc={self.discrete_state_ticket(self._smoothed)})
        self.DeclarePeriodicDiscreteUpdateEvent(1.0 / fps, SMOOTH_OFFSET / fps, self._update)
        self.feature_count = FRAME_FEATURES[preset.name]

    def _calc_raw(self, context, output) -> None:
        row = frame_features(self._preset, self._histogram.Eval(context),
                             direction_distribution(self._v1_mt.Eval(context)), self._hand.Eval(context),
                             self._theta.Eval(context), self._height)
        gesture = (int(round(self._gesture.Eval(context)[0]))
                   if self._gesture_grnns and self._gesture.HasValue(context) else 0)
        q = self._gesture_grnns.get(gesture, self._grnn).predict(row[None, :])[0]
        output.SetFromVector(np.clip(q, self._lower, self._upper))

    def _update(self, context, discrete_state) -> None:
        raw = self._raw.Eval(context)
        state = context.get_discrete_state(self._smoothed).value()
        smoothed = raw if state[6] < 0.5 else self._alpha * raw + (1.0 - self._alpha) * state[:6]
        discrete_state.get_mutable_vector(self._smoothed).SetFromVector(np.append(smoothed, 1.0))

    def _calc_smoothed(self, context, output) -> None:
        output.SetFromVector(context.get_discrete_state(self._smoothed).value()[:6])


class GestureClassifier(LeafSystem):
    """The SNN (5 x 5, seed 001 sec. 2.2) fed by the hand position, and the SOM classifier of the take
    so far. The SNN steps on the preset's clock (gest_drake.core.snn: once per frame for the paper's,
    at 30 Hz for the default's, the hand interpolated between this frame and the previous one).

    Input ports (frame k's perception outputs): ``hand_state`` (4), ``v1_mt`` (3 x 12 x N ndarray),
    ``histogram`` (36), and ``body`` (5, the person's face: the body unit of the take features,
    gest_drake.core.features; optional: unconnected, no face is known). Discrete state: the SNN's
    membrane, pulses and refractory trace (25 each) and the
    take's running sums (gest_drake.core.features.TakeSums), updated at t_k + 0.3 / fps. Output ports
    (state only, frames 0..k from t_k + 0.3 / fps):
        pulses (25): the SNN's pulses of frame k (summed over the clock steps frame k takes).
        take_features: the SOM input of the take so far (TAKE_FEATURES[preset]).
        gesture (3): [gesture id or 0 = unidentified, SOM node (row * cols + col), distance to it].
    """

    def __init__(self, recogniser, image_size: tuple[int, int], neuron_shape: tuple, fps: float):
        super().__init__()
        self._recogniser = recogniser
        self._size = (int(image_size[0]), int(image_size[1]))
        self._fps = float(fps)
        self._hand = self.DeclareVectorInputPort("hand_state", 4)
        self._v1_mt = _responses_port(self, "v1_mt", neuron_shape)
        self._histogram = self.DeclareVectorInputPort("histogram", 36)
        self._body = self.DeclareVectorInputPort("body", 5)
        initial = recogniser.snn.initial_state()
        self._snn = self.DeclareDiscreteState(np.concatenate([initial.membrane, initial.pulses, initial.refractory]))
        self._sums = self.DeclareDiscreteState(TAKE_SUMS_SIZE)
        # the previous frame's hand [found, x, y]: the SNN's clock steps between two frames (gest_drake.core.snn)
        self._previous = self.DeclareDiscreteState(3)
        self._frame_pulses = self.DeclareDiscreteState(N_NEURONS)  # frame k's pulses, summed over its steps
        state = {self.discrete_state_ticket(self._snn), self.discrete_state_ticket(self._sums),
                 self.discrete_state_ticket(self._previous), self.discrete_state_ticket(self._frame_pulses)}
        self.DeclareVectorOutputPort("pulses", BasicVector(N_NEURONS), self._calc_pulses,
                                     prerequisites_of_calc=state)
        self.DeclareVectorOutputPort("take_features", BasicVector(TAKE_FEATURES[preset_of(recogniser.preset).name]),
                                     self._calc_features, prerequisites_of_calc=state)
        self.DeclareVectorOutputPort("gesture", BasicVector(3), self._calc_gesture, prerequisites_of_calc=state)
        self.DeclarePeriodicDiscreteUpdateEvent(1.0 / fps, CLASSIFY_OFFSET / fps, self._update)

    def _snn_state(self, context) -> SNNState:
        v = context.get_discrete_state(self._snn).value()
        return SNNState(v[:N_NEURONS].copy(), v[N_NEURONS:2 * N_NEURONS].copy(), v[2 * N_NEURONS:].copy())

    def _take_sums(self, context) -> TakeSums:
        return TakeSums(context.get_discrete_state(self._sums).value().copy())

    def _update(self, context, discrete_state) -> None:
        hand = self._hand.Eval(context)
        found = hand[0] > 0.5
        previous = context.get_discrete_state(self._previous).value()
        sums = self._take_sums(context)
        snn, pulses = self._recogniser.snn.step_frame(self._snn_state(context), int(sums["frames"][0]), self._fps,
                                                      (previous[0] > 0.5, previous[1:3].copy()), hand[1:3], found,
                                                      self._size, self._recogniser.snn.weights_)
        sums = sums.add(hand, direction_distribution(self._v1_mt.Eval(context)),
                                            angle_distribution(self._histogram.Eval(context)), pulses,
                                            self._size[1], self._fps,
                                            self._body.Eval(context) if self._body.HasValue(context) else None)
        discrete_state.get_mutable_vector(self._snn).SetFromVector(
            np.concatenate([snn.membrane, snn.pulses, snn.refractory]))
        discrete_state.get_mutable_vector(self._sums).SetFromVector(sums.vector)
        discrete_state.get_mutable_vector(self._previous).SetFromVector([float(found), hand[1], hand[2]])
        discrete_state.get_mutable_vector(self._frame_pulses).SetFromVector(pulses)

    def _calc_pulses(self, context, output) -> None:
        output.SetFromVector(context.get_discrete_state(self._frame_pulses).value())

    def _calc_features(self, context, output) -> None:
        output.SetFromVector(self._take_sums(context).features(self._recogniser.preset))

    def _calc_gesture(self, context, output) -> None:
        verdict = self._recogniser.classify(self._take_sums(context).features(self._recogniser.preset))
        output.SetFromVector([verdict.gesture, verdict.node, verdict.distance])
