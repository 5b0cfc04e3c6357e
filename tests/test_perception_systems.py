"""System-level tests of the perception LeafSystems and the whole perception diagram."""

import numpy as np
import pytest
from pydrake.common.value import AbstractValue
from pydrake.systems.analysis import Simulator
from pydrake.systems.sensors import ImageRgba8U

from gest_drake.core.flow import affine_flow_field
from gest_drake.core.mhi import histogram, mhi_step
from gest_drake.core.neurons import neuron_responses
from gest_drake.demonstrator.scene import render_take
from gest_drake.demonstrator.take import sample_take, take_seed
from gest_drake.diagrams import build_perception_diagram, run_perception
from gest_drake.systems.perception import (AffineFlow, FlowField, HandSegmenter, MotionHistoryImage, SegmentedFrames,
                                           TunedNeurons)
from gest_drake.sources import FrameArray

W, H = 64, 48


def textured(seed=0):
    import cv2
    noise = np.random.default_rng(seed).random((H, W)).astype(np.float32)
    return np.clip(cv2.GaussianBlur(noise, (0, 0), 2.0) * 255 * 3 - 200, 0, 255).astype(np.uint8)


def test_hand_segmenter_ports_and_feedthrough():
    segmenter = HandSegmenter(W, H, fps=30.0)
    assert segmenter.num_input_ports() == 1 and segmenter.num_output_ports() == 4
    assert segmenter.GetOutputPort("hand_state").size() == 4 and segmenter.GetOutputPort("body").size() == 5
    for index in range(segmenter.num_output_ports()):
        assert not segmenter.HasDirectFeedthrough(0, index)  # outputs reflect the state: the last frame taken
    context = segmenter.CreateDefaultContext()
    np.testing.assert_array_equal(segmenter.GetOutputPort("hand_state").Eval(context), np.zeros(4))
    np.testing.assert_array_equal(segmenter.GetOutputPort("body").Eval(context), np.zeros(5))


def test_hand_segmenter_reports_nothing_on_a_frame_without_a_hand():
    segmenter = HandSegmenter(W, H, fps=30.0)
    context = segmenter.CreateDefaultContext()
    image = ImageRgba8U(W, H)
    image.mutable_data[:] = (40, 90, 160, 255)  # blue wall, no skin
    segmenter.GetInputPort("image").FixValue(context, AbstractValue.Make(image))
    Simulator(segmenter, context).AdvanceTo((2 + 0.15) / 30.0)  # three frames taken, at 0.1/30 + k/30
    hand = segmenter.GetOutputPort("hand_state").Eval(context)
    np.testing.assert_array_equal(hand, np.zeros(4))
    frames = segmenter.GetOutputPort("segmented_frames").Eval(context)
    assert frames.frame_count == 3 and frames.grey.shape == (H, W)
    assert not segmenter.GetOutputPort("hand_mask").Eval(context).any()


def test_affine_flow_system_equals_the_core_and_is_zero_without_a_hand():
    system = AffineFlow(W, H)
    assert system.HasDirectFeedthrough(0, 0)
    context = system.CreateDefaultContext()
    previous = textured()
    current = np.roll(previous, 1, axis=1)  # one pixel to the right
    mask = np.zeros((H, W), bool)
    mask[12:36, 16:48] = True
    system.GetInputPort("segmented_frames").FixValue(
        context, AbstractValue.Make(SegmentedFrames(previous, current, mask, mask, 2)))
    theta = system.GetOutputPort("theta").Eval(context)
    assert theta[3] == pytest.approx(1.0, abs=0.05) and abs(theta[0]) < 0.05
    field = system.GetOutputPort("flow_field").Eval(context)
    u, v = affine_flow_field(theta, H, W)
    np.testing.assert_array_equal(field.u[mask], u[mask])  # the field on the hand's box (zero outside it)
    np.testing.assert_array_equal(field.v[12:36, 16:48], v[12:36, 16:48])
    assert not field.u[:12].any() and not field.v[:, 48:].any()
    np.testing.assert_array_equal(field.mask, mask)
    assert field.box == (slice(12, 36), slice(16, 48))  # the flow is computed on the hand's box alone
    np.testing.assert_array_equal(field.u_box, u[field.box])
    system.GetInputPort("segmented_frames").FixValue(
        context, AbstractValue.Make(SegmentedFrames(None, current, np.zeros((H, W), bool), mask, 1)))
    np.testing.assert_array_equal(system.GetOutputPort("theta").Eval(context), np.zeros(6))


def test_tuned_neurons_on_the_flow_of_a_box_equal_the_core_on_the_whole_field():
    # the diagram's flow field holds the hand's box only (FlowField.on_box); the neurons' responses are
    # those of the whole field, zero outside the box, bit for bit, at a frame rate that scales the flow too
    mask = np.zeros((H, W), bool)
    mask[10:40, 10:50] = True
    mask[12, 11] = False
    u, v = affine_flow_field([0.2, 0.1, 0, -0.3, 0, -0.1], H, W)
    box = (slice(10, 40), slice(10, 50))
    field = FlowField.on_box(box, u[box].copy(), v[box].copy(), mask)
    whole_u, whole_v = np.zeros((H, W)), np.zeros((H, W))
    whole_u[box], whole_v[box] = u[box], v[box]
    np.testing.assert_array_equal(field.u, whole_u)
    np.testing.assert_array_equal(field.v, whole_v)
    for fps in (30.0, 20.0):
        system = TunedNeurons(W, H, fps=fps)
        context = system.CreateDefaultContext()
        system.GetInputPort("flow_field").FixValue(context, AbstractValue.Make(field))
        factor = fps / 30.0
        expected = neuron_responses(whole_u * factor, whole_v * factor, mask, system.fields) if fps != 30.0 \
            else neuron_responses(whole_u, whole_v, mask, system.fields)
        np.testing.assert_array_equal(system.GetOutputPort("mst").Eval(context), expected.mst)
        np.testing.assert_array_equal(system.GetOutputPort("v1_mt").Eval(context), expected.v1_mt)
        assert expected.v1_mt.max() > 0.1


def test_tuned_neurons_system_equals_the_core():
    system = TunedNeurons(W, H)
    context = system.CreateDefaultContext()
    mask = np.zeros((H, W), bool)
    mask[10:40, 10:50] = True
    u, v = affine_flow_field([0, 0.1, 0, 0, 0, -0.1], H, W)  # counterclockwise rotation
    system.GetInputPort("flow_field").FixValue(context, AbstractValue.Make(FlowField(u, v, mask)))
    expected = neuron_responses(u, v, mask, system.fields)
    np.testing.assert_array_equal(system.GetOutputPort("mst").Eval(context), expected.mst)
    np.testing.assert_array_equal(system.GetOutputPort("v1_mt").Eval(context), expected.v1_mt)
    assert system.HasDirectFeedthrough(0, 0)


def test_motion_history_system_steps_like_the_core():
    shape = (3, 12, 5)
    system = MotionHistoryImage(shape, fps=30.0, duration=5)
    context = system.CreateDefaultContext()
    assert not system.HasDirectFeedthrough(0, 0) and system.GetOutputPort("histogram").size() == 36
    response = np.random.default_rng(1).random(shape)
    system.GetInputPort("mst").FixValue(context, AbstractValue.Make(response))
    Simulator(system, context).AdvanceTo(0.25 / 30.0)  # one update, at 0.2 / 30
    expected = mhi_step(np.zeros(shape), response, 5)
    np.testing.assert_array_equal(system.GetOutputPort("history").Eval(context), expected)
    np.testing.assert_array_equal(system.GetOutputPort("histogram").Eval(context), histogram(expected))


@pytest.mark.parametrize("fps, frames_kept", [(30.0, 5), (60.0, 10), (15.0, 3)])
def test_motion_history_memory_is_a_time_not_a_frame_count(fps, frames_kept):
    # 5 frames at 30 fps = 1/6 s: a single full pulse is remembered for 1/6 s at any frame rate (at 15 fps:
    # 2.5 frames, so h = 1, 0.6, 0.2 on 3 frames and 0 from the 4th)
    system = MotionHistoryImage((3, 12, 2), fps=fps, duration=5)
    context = system.CreateDefaultContext()
    simulator = Simulator(system, context)
    pulse = np.ones((3, 12, 2))
    port = system.GetInputPort("mst")
    kept = []
    for k in range(14):
        port.FixValue(context, AbstractValue.Make(pulse if k == 0 else np.zeros_like(pulse)))
        simulator.AdvanceTo((k + 0.5) / fps)
        kept.append(float(system.GetOutputPort("history").Eval(context)[0, 0, 0]))
    assert sum(value > 0 for value in kept) == frames_kept
    assert kept[0] == 1.0 and kept[1] == pytest.approx(1 - 30.0 / (5 * fps))


def test_tuned_neurons_tune_speeds_per_second():
    # the same motion filmed at 15 and at 60 fps moves 4 times more pixels per frame at 15 fps: the
    # responses are the same, and equal the core's at 30 fps on the per-30-fps flow
    mask = np.zeros((H, W), bool)
    mask[10:40, 10:50] = True
    per_30fps = affine_flow_field([0.5, 0.1, 0, 1.5, 0, -0.1], H, W)
    responses = []
    for fps in (15.0, 60.0):
        system = TunedNeurons(W, H, fps=fps)
        context = system.CreateDefaultContext()
        u, v = (component * 30.0 / fps for component in per_30fps)
        system.GetInputPort("flow_field").FixValue(context, AbstractValue.Make(FlowField(u, v, mask)))
        responses.append(system.GetOutputPort("v1_mt").Eval(context))
    expected = neuron_responses(*per_30fps, mask, TunedNeurons(W, H).fields).v1_mt
    assert expected.max() > 0.5
    np.testing.assert_allclose(responses[0], expected, atol=1e-12)
    np.testing.assert_allclose(responses[1], expected, atol=1e-12)


@pytest.fixture(scope="module")
def rotating_take():
    return render_take(sample_take("v", 3, "validation", take_seed(0, 3, 20)))


def test_whole_perception_diagram_runs_a_video_end_to_end(rotating_take):
    take = rotating_take
    perception = build_perception_diagram(FrameArray(take.frames, take.spec.fps))
    result = run_perception(perception, keep_mst=True)
    T = len(take.frames)
    assert result["theta"].shape == (T, 6) and result["histogram"].shape == (T, 36)
    assert result["mst"].shape[:3] == (T, 3, 12)
    for name in ("centroid", "area", "theta", "histogram", "mst"):
        assert np.all(np.isfinite(result[name])), name
    assert result["found"].mean() > 0.9
    errors = np.linalg.norm(result["centroid"] - take.truth["hand_px"], axis=1)[result["found"]]
    assert np.median(errors) <= 2.0
    assert np.all(result["histogram"] >= 0) and result["histogram"].max() > 0


def test_the_same_motion_at_15_30_and_60_fps_fires_the_same_speed_rings():
    # One rotating take rendered at 15, 30 and 60 fps (the same motion in time): the share of the histogram in
    # each of the 3 speed rings. Per-second tuning (TunedNeurons scales the flow by fps / 30): measured
    # [0.21 0.56 0.23], [0.11 0.64 0.25], [0.10 0.65 0.26]; with per-frame speeds (before) the rings moved
    # with the frame rate: [0.12 0.27 0.61], [0.11 0.64 0.25], [0.68 0.31 0.01].
    import dataclasses

    spec = sample_take("v", 3, "validation", take_seed(0, 3, 20))
    rings = {}
    for fps in (15, 30, 60):
        take = render_take(dataclasses.replace(spec, fps=fps))
        histogram = run_perception(build_perception_diagram(FrameArray(take.frames, fps)))["histogram"]
        ring = histogram.reshape(-1, 3, 12).sum(axis=2).mean(axis=0)
        rings[fps] = ring / ring.sum()
    assert rings[30][1] > 0.5  # the middle ring (3 px per 1/30 s) carries this motion
    assert np.abs(rings[60] - rings[30]).sum() <= 0.1, rings
    assert np.abs(rings[15] - rings[30]).sum() <= 0.3, rings
