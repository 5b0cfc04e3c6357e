"""VideoSource: a video file or an array of frames, played as a camera would."""

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import LogVectorOutput

from gest_drake.errors import GestDrakeError
from gest_drake.systems.video_source import VideoSource
from gest_drake.video import write_video


def colour_frames(count=7, height=24, width=30, seed=0):
    return np.random.default_rng(seed).integers(0, 256, size=(count, height, width, 3), dtype=np.uint8)


def test_outputs_the_frame_shown_at_each_time():
    frames = colour_frames()
    source = VideoSource(frames, fps=10.0)
    context = source.CreateDefaultContext()
    assert source.num_input_ports() == 0
    for time, expected in [(0.0, 0), (0.099, 0), (0.1, 1), (0.35, 3), (0.6, 6), (5.0, 6)]:
        context.SetTime(time)
        image = source.GetOutputPort("image").Eval(context)
        np.testing.assert_array_equal(image.data[:, :, :3], frames[expected])
        assert np.all(image.data[:, :, 3] == 255)
        assert source.GetOutputPort("frame_index").Eval(context)[0] == expected
        assert source.GetOutputPort("frame_time").Eval(context)[0] == pytest.approx(expected / 10.0)


def test_images_of_two_contexts_are_their_own():
    """The frame is written into each context's own port value: evaluating another context, or another time,
    leaves an earlier value as it was."""
    frames = colour_frames()
    source = VideoSource(frames, fps=10.0)
    first, second = source.CreateDefaultContext(), source.CreateDefaultContext()
    first.SetTime(0.3)
    second.SetTime(0.5)
    image = source.GetOutputPort("image").Eval(first)
    held = image.data.copy()
    np.testing.assert_array_equal(source.GetOutputPort("image").Eval(second).data[:, :, :3], frames[5])
    np.testing.assert_array_equal(source.GetOutputPort("image").Eval(first).data, held)
    np.testing.assert_array_equal(held[:, :, :3], frames[3])


def test_simulation_ends_after_the_last_frame():
    source_frames = colour_frames(count=5)
    builder = DiagramBuilder()
    source = builder.AddNamedSystem("video_source", VideoSource(source_frames, fps=20.0))
    logger = LogVectorOutput(source.GetOutputPort("frame_index"), builder, publish_period=1 / 20.0)
    simulator = Simulator(builder.Build())
    status = simulator.AdvanceTo(100.0)
    assert status.reason() == status.ReturnReason.kReachedTerminationCondition
    assert simulator.get_context().get_time() == pytest.approx((5 - 1 + 0.9) / 20.0)
    np.testing.assert_array_equal(logger.FindLog(simulator.get_context()).data()[0], [0, 1, 2, 3, 4])


def test_the_end_is_one_event_not_one_per_frame():
    # the source's termination check fires at the end only: one publish over the whole video (it fired on
    # every frame before, each a simulator step and a Python call), and the simulation still ends there
    simulator = Simulator(VideoSource(colour_frames(count=7), fps=30.0))
    status = simulator.AdvanceTo(100.0)
    assert status.reason() == status.ReturnReason.kReachedTerminationCondition
    assert simulator.get_num_publishes() == 1
    assert simulator.get_context().get_time() == pytest.approx((7 - 1 + 0.9) / 30.0)


def test_reads_a_video_file_with_its_frame_rate(tmp_path):
    frames = np.zeros((4, 32, 48, 3), np.uint8)
    frames[..., 0] = 200
    frames[:, 8:16, 8:20, 1] = 180
    path = tmp_path / "clip.avi"
    write_video(path, frames, fps=15.0)
    source = VideoSource.from_file(path)
    assert source.fps == pytest.approx(15.0) and source.num_frames == 4
    context = source.CreateDefaultContext()
    assert np.abs(source.GetOutputPort("image").Eval(context).data[:, :, :3].astype(int) - frames[0]).mean() < 4


def test_odd_sized_frames_play():
    source = VideoSource(colour_frames(height=21, width=33), fps=30.0)
    image = source.GetOutputPort("image").Eval(source.CreateDefaultContext())
    assert (image.width(), image.height()) == (33, 21)


@pytest.mark.parametrize("frames, message", [
    (np.zeros((0, 20, 20, 3), np.uint8), "no frames"),
    (np.zeros((3, 20, 20), np.uint8), "greyscale"),
    (np.full((3, 20, 20, 3), 90, np.uint8), "greyscale"),
    (np.zeros((3, 20, 20, 3), np.float32), "uint8"),
    (np.zeros((3, 8, 8, 3), np.uint8), "16x16"),
])
def test_bad_frames_are_clear_errors(frames, message):
    with pytest.raises(GestDrakeError, match=message):
        VideoSource(frames, fps=30.0)


def test_bad_files_are_clear_errors(tmp_path):
    with pytest.raises(GestDrakeError, match="does not exist"):
        VideoSource.from_file(tmp_path / "missing.avi")
    not_video = tmp_path / "notes.avi"
    not_video.write_text("this is not a video")
    with pytest.raises(GestDrakeError, match="not a readable video"):
        VideoSource.from_file(not_video)
    with pytest.raises(GestDrakeError, match="frame rate"):
        VideoSource(colour_frames(), fps=0.0)
