"""Frame sources: a streamed video file gives the frames of reading it whole, holding only a few at a
time; every source goes through the one perception-diagram builder; the demonstrator's camera is the
same take as its rendered video."""

from __future__ import annotations

import numpy as np
import pytest

from gest_drake.errors import GestDrakeError
from gest_drake.sources import DemonstratorCamera, FrameArray, FrameSource, VideoFile, as_frame_source
from gest_drake.video import VideoFrames, read_video, write_video


def colour_frames(count=23, height=24, width=32, seed=0):
    return np.random.default_rng(seed).integers(0, 256, size=(count, height, width, 3), dtype=np.uint8)


@pytest.fixture
def video(tmp_path):
    path = tmp_path / "clip.avi"
    write_video(path, colour_frames(), fps=12.0)
    return path


def test_streamed_frames_are_the_frames_read_whole(video):
    whole = read_video(video)
    frames = VideoFrames(video, buffer=3)
    assert frames.num_frames == len(whole) == 23 and (frames.width, frames.height) == (32, 24)
    for k in range(len(whole)):
        np.testing.assert_array_equal(frames.frame(k), whole[k])
        assert len(frames._buffer) <= 3  # memory: the working set, not the video
    np.testing.assert_array_equal(frames.frame(21), whole[21])  # recent: still buffered
    np.testing.assert_array_equal(frames.frame(2), whole[2])  # earlier: reopened and decoded again
    other = frames.reopened()
    np.testing.assert_array_equal(other.frame(0), whole[0])
    np.testing.assert_array_equal(frames.frame(3), whole[3])  # the two readers do not disturb each other
    with pytest.raises(IndexError):
        frames.frame(23)


def test_a_truncated_video_counts_only_its_decodable_frames(video, tmp_path):
    data = video.read_bytes()
    cut = tmp_path / "cut.avi"
    cut.write_bytes(data[: len(data) * 2 // 3])
    assert VideoFrames(cut).num_frames == len(read_video(cut)) < 23


def test_every_source_satisfies_the_interface(video):
    from gest_drake.demonstrator.take import sample_take, take_seed

    spec = sample_take("t", 1, "validation", take_seed(0, 1, 0))
    for source in (VideoFile(video), FrameArray(colour_frames(), 10.0), DemonstratorCamera(spec)):
        assert isinstance(source, FrameSource) and source.num_frames > 0
    camera = DemonstratorCamera(spec)
    assert camera.size == (spec.width, spec.height) and camera.intrinsics.shape == (3, 3)
    assert camera.camera_pose is not None and VideoFile(video).camera_pose is None
    assert as_frame_source(str(video)).num_frames == 23
    with pytest.raises(GestDrakeError, match="frame source"):
        as_frame_source(42)


def test_one_builder_for_every_source_and_the_same_observation(video):
    """The perception diagram of a file (streamed), of its frames in memory and of the file's path are
    the same, bit for bit; a source can feed several diagrams one after another."""
    from gest_drake.diagrams import build_perception_diagram, run_perception

    source = VideoFile(video)
    first = run_perception(build_perception_diagram(source))
    again = run_perception(build_perception_diagram(source))
    in_memory = run_perception(build_perception_diagram(FrameArray(read_video(video), 12.0)))
    for other in (again, in_memory):
        assert other.keys() == first.keys()
        for key in first:
            np.testing.assert_array_equal(other[key], first[key])


def test_the_demonstrator_camera_is_its_rendered_take():
    """Observed live from the simulated camera, a take gives the observation of its rendered frames."""
    import dataclasses

    from gest_drake.demonstrator.scene import render_take
    from gest_drake.demonstrator.take import sample_take, take_seed
    from gest_drake.observe import observe, observe_frames

    spec = dataclasses.replace(sample_take("t", 3, "validation", take_seed(0, 3, 0)), width=80, height=60)
    rendered = render_take(spec)
    live = observe(DemonstratorCamera(spec))
    recorded = observe_frames(rendered.frames, spec.fps)
    assert len(live["found"]) == len(rendered.frames)
    for key in recorded:
        np.testing.assert_array_equal(live[key], recorded[key])


def test_bad_sources_are_one_line_errors(tmp_path):
    with pytest.raises(GestDrakeError, match="does not exist"):
        VideoFile(tmp_path / "missing.avi")
    (tmp_path / "notes.avi").write_text("not a video")
    with pytest.raises(GestDrakeError, match="not a readable video"):
        VideoFile(tmp_path / "notes.avi")
    grey = np.repeat(colour_frames()[..., :1], 3, axis=-1)
    write_video(tmp_path / "grey.avi", grey, 10.0)
    with pytest.raises(GestDrakeError, match="greyscale"):
        VideoFile(tmp_path / "grey.avi")
    with pytest.raises(GestDrakeError, match="frame rate"):
        FrameArray(colour_frames(), 0.0)


class Generated:
    """The README's example of a frame source of one's own (frames computed when asked for)."""

    intrinsics = camera_pose = None

    def __init__(self, make_frame, count, width, height, fps=30.0):
        self.make_frame, self.num_frames, self.fps, self.name = make_frame, count, float(fps), "generated"
        self.width, self.height, self.size = width, height, (width, height)

    def frame(self, k):
        return self.make_frame(k)

    def reopened(self):
        return self

    def add_to(self, builder):
        from gest_drake.systems.video_source import VideoSource

        return builder.AddNamedSystem("video_source", VideoSource(self, self.fps, self.name)).GetOutputPort("image")


def test_a_source_of_ones_own_plugs_in_as_the_readme_says():
    from gest_drake.observe import observe

    frames = colour_frames(count=12)
    asked = []

    def make_frame(k):
        asked.append(k)
        return frames[k]

    generated = observe(Generated(make_frame, 12, 32, 24, fps=10.0))
    recorded = observe(FrameArray(frames, 10.0))
    assert isinstance(Generated(make_frame, 12, 32, 24), FrameSource) and sorted(set(asked)) == list(range(12))
    for key in recorded:
        np.testing.assert_array_equal(generated[key], recorded[key])
