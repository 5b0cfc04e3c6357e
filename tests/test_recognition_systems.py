"""System-level tests of the learned stages and the arm: fixed inputs, evaluated outputs, port sizes,
the feedthrough each is meant to have, and agreement with the numpy cores they wrap."""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

from gest_drake.core.features import TAKE_FEATURES, TakeSums, angle_distribution, direction_distribution, frame_features
from gest_drake.systems.recognition import GestureClassifier, VisuomotorMap

SHAPE = (3, 12, 7)


def _inputs(rng):
    return dict(histogram=rng.random(36), v1_mt=rng.random(SHAPE), hand_state=np.array([1.0, 12.0, -7.0, 140.0]),
                theta=rng.normal(0, 0.3, 6))


def test_visuomotor_map_is_the_grnn_of_the_frame_features_clipped_and_smoothed(small_model):
    from gest_drake.core.features import smooth_joint_angles

    lower, upper = np.full(6, -0.1), np.full(6, 0.1)
    fps = 30.0
    system = VisuomotorMap(small_model.grnn, "default", 120, SHAPE, lower, upper, fps, smoothing=0.3)
    context = system.CreateDefaultContext()
    assert [system.get_input_port(i).get_name() for i in range(4)] == ["histogram", "v1_mt", "hand_state", "theta"]
    assert system.GetOutputPort("joint_angles").size() == 6
    rng = np.random.default_rng(0)
    raws = []
    simulator = Simulator(system, context)
    for k in range(3):  # three frames of different inputs, each taken at (k + 0.25) / fps
        inputs = _inputs(rng)
        for name, value in inputs.items():
            port = system.GetInputPort(name)
            port.FixValue(context, AbstractValue.Make(value) if name == "v1_mt" else value)
        row = frame_features("default", inputs["histogram"], direction_distribution(inputs["v1_mt"]),
                             inputs["hand_state"], inputs["theta"], 120)
        raws.append(np.clip(small_model.grnn.predict(row[None])[0], lower, upper))
        np.testing.assert_array_equal(system.GetOutputPort("raw_joint_angles").Eval(context), raws[-1])
        simulator.AdvanceTo((k + 0.5) / fps)
    np.testing.assert_allclose(system.GetOutputPort("joint_angles").Eval(context),
                               smooth_joint_angles(np.array(raws), 0.3)[-1], rtol=0, atol=1e-15)
    raw, smoothed = system.GetOutputPort("raw_joint_angles"), system.GetOutputPort("joint_angles")
    assert system.get_input_port(4).get_name() == "gesture"
    assert all(system.HasDirectFeedthrough(i, raw.get_index()) for i in range(5))
    assert not any(system.HasDirectFeedthrough(i, smoothed.get_index()) for i in range(5))


def test_visuomotor_map_takes_the_grnn_of_the_recognised_gesture(small_model):
    lower, upper = np.full(6, -np.pi), np.full(6, np.pi)
    system = VisuomotorMap(small_model.grnn, "default", 120, SHAPE, lower, upper, 30.0,
                           gesture_grnns=small_model.gesture_grnns)
    context = system.CreateDefaultContext()
    inputs = _inputs(np.random.default_rng(3))
    for name, value in inputs.items():
        system.GetInputPort(name).FixValue(context, AbstractValue.Make(value) if name == "v1_mt" else value)
    row = frame_features("default", inputs["histogram"], direction_distribution(inputs["v1_mt"]),
                         inputs["hand_state"], inputs["theta"], 120)[None]
    raw = system.GetOutputPort("raw_joint_angles")
    np.testing.assert_array_equal(raw.Eval(context), small_model.grnn.predict(row)[0])  # gesture port unconnected
    outputs = {}
    for gesture in (0, 1, 2, 3, 4):
        system.GetInputPort("gesture").FixValue(context, [float(gesture), 5.0, 0.7])
        grnn = small_model.gesture_grnns.get(gesture, small_model.grnn)
        np.testing.assert_array_equal(raw.Eval(context), grnn.predict(row)[0])
        outputs[gesture] = raw.Eval(context).copy()
    assert len({tuple(outputs[g]) for g in (1, 2, 3, 4)}) == 4  # four different maps


def test_gesture_classifier_accumulates_the_take_like_the_core(small_model):
    fps = 30.0
    recogniser = small_model.recogniser
    system = GestureClassifier(recogniser, (160, 120), SHAPE, fps)
    assert system.GetOutputPort("pulses").size() == 25
    assert system.GetOutputPort("take_features").size() == TAKE_FEATURES["default"]
    assert system.GetOutputPort("gesture").size() == 3
    assert not any(system.HasDirectFeedthrough(i, o) for i in range(3) for o in range(3))
    context = system.CreateDefaultContext()
    rng = np.random.default_rng(1)
    inputs = _inputs(rng)
    system.GetInputPort("hand_state").FixValue(context, inputs["hand_state"])
    system.GetInputPort("v1_mt").FixValue(context, AbstractValue.Make(inputs["v1_mt"]))
    system.GetInputPort("histogram").FixValue(context, inputs["histogram"])
    frames = 6
    Simulator(system, context).AdvanceTo((frames - 1 + 0.5) / fps)  # updates at (k + 0.3) / fps, k = 0..5
    # The same six frames through the cores.
    snn, state, sums = recogniser.snn, recogniser.snn.initial_state(), TakeSums.empty()
    for _ in range(frames):
        state, pulses = snn.step(state, inputs["hand_state"][1:3], True, (160, 120), snn.weights_)
        sums = sums.add(inputs["hand_state"], direction_distribution(inputs["v1_mt"]),
                        angle_distribution(inputs["histogram"]), pulses, 120, fps)
    np.testing.assert_array_equal(system.GetOutputPort("pulses").Eval(context), state.pulses)
    np.testing.assert_allclose(system.GetOutputPort("take_features").Eval(context), sums.features("default"))
    verdict = recogniser.classify(sums.features("default"))
    np.testing.assert_allclose(system.GetOutputPort("gesture").Eval(context),
                               [verdict.gesture, verdict.node, verdict.distance])


def test_arm_follows_its_joint_positions_in_scene_graph():
    from gest_drake.core.kinematics import forward_kinematics
    from gest_drake.robot.kinematics import load_arm_chain
    from gest_drake.systems.arm import add_arm

    q = np.array([0.5, 0.3, -0.2, 1.1, 0.4, -0.3])
    builder = DiagramBuilder()
    source = builder.AddSystem(ConstantVectorSource(q))
    arm = add_arm(builder, source.get_output_port())
    builder.ExportOutput(arm.scene_graph.get_query_output_port(), "query")
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    query = diagram.GetOutputPort("query").Eval(context)
    inspector = query.inspector()
    plant = arm.plant
    tool = plant.GetBodyByName("tool")
    frame_id = plant.GetBodyFrameIdOrThrow(tool.index())
    X_WT = query.GetPoseInWorld(frame_id)
    p_TE = plant.GetFrameByName("end_effector").GetFixedPoseInBodyFrame().translation()
    np.testing.assert_allclose(X_WT.multiply(p_TE), forward_kinematics(load_arm_chain(), q), atol=1e-12)
    assert inspector.num_geometries() > 5


def test_gesture_classifier_at_20_fps_steps_the_snn_clock_like_the_offline_features(small_model):
    # A moving hand fed frame by frame at 20 fps: the system's SNN takes the 30 Hz clock's steps between
    # frames (three steps every two frames), and its take features are what the whole take gives at once.
    from conftest import circling_hand, feed_classifier

    from gest_drake.core.features import take_features

    fps, frames = 20.0, 13
    recogniser = small_model.recogniser
    assert recogniser.snn.clock_hz == 30.0
    system = GestureClassifier(recogniser, (160, 120), SHAPE, fps)
    context = system.CreateDefaultContext()
    rng = np.random.default_rng(5)
    hand = circling_hand(frames, fps, 40.0, 30.0, 140.0)
    hand[4, 0] = 0.0  # one missed detection
    v1_mt = rng.random((frames,) + SHAPE)
    histogram = rng.random((frames, 36))
    pulses = feed_classifier(system, context, fps, hand, v1_mt, histogram)
    offline = recogniser.snn.run(hand[:, 1:3], hand[:, 0] > 0.5, (160, 120), fps=fps)
    np.testing.assert_array_equal(np.array(pulses), offline)
    expected = take_features("default", hand, direction_distribution(v1_mt), histogram, offline, 120, fps)
    np.testing.assert_allclose(system.GetOutputPort("take_features").Eval(context), expected, rtol=1e-9, atol=1e-12)
