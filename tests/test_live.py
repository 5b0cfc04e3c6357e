"""Live imitation (`gest-drake imitate --camera N`) against a fake capture device: the newest frame is
taken and older ones dropped, verdict changes are reported, Ctrl-C ends it with a summary, a missing
camera is one line."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from gest_drake.cli import main
from gest_drake.sources import CAPTURE_ENVIRONMENT, FakeCapture, LiveCamera, NewestFrame
from gest_drake.training import dataset_takes
from gest_drake.video import read_video


@pytest.fixture(scope="module")
def rotating_video(small_dataset):
    takes = dataset_takes(small_dataset, "validation")
    return next(path for path, label in zip(takes.video_paths(), takes.labels) if label == 3)


@pytest.fixture
def fake_camera_module(tmp_path, monkeypatch, rotating_video):
    """GEST_DRAKE_CAPTURE names a factory (in a module of its own) playing the rotating take at 30 fps,
    looping, for at most FAKE_LIMIT frames."""
    (tmp_path / "fake_camera.py").write_text(textwrap.dedent(f"""
        import os
        from gest_drake.sources import FakeCapture

        def make(index):
            limit = int(os.environ.get("FAKE_LIMIT", "0")) or None
            return FakeCapture({str(rotating_video)!r}, fps=30.0, loop=True, limit=limit)
    """))
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.setenv(CAPTURE_ENVIRONMENT, "fake_camera:make")
    return tmp_path


class InstantCapture:
    """A capture device whose frames are all there at once: frame n is a flat image of value n."""

    def __init__(self, count: int):
        self.count, self.read_count = count, 0

    def isOpened(self):  # noqa: N802
        return True

    def read(self):
        if self.read_count >= self.count:
            return False, None
        self.read_count += 1
        frame = np.zeros((20, 24, 3), np.uint8)
        frame[..., 0] = self.read_count
        frame[..., 2] = 100
        return True, frame

    def get(self, prop):
        return 0.0

    def release(self):
        pass


def test_the_newest_frame_is_handed_out_and_the_rest_dropped():
    capture = InstantCapture(10)
    ok, first = capture.read()
    frames = NewestFrame(capture, first, "instant")
    frames.start()
    frames._thread.join(5.0)  # the device has delivered everything: only the newest is kept
    index, rgb, _ = frames.newer_than(-1)
    assert index == 9 and rgb[0, 0, 2] == 10  # RGB: the BGR frame's blue channel held its number
    assert frames.newer_than(index) is None  # ended: nothing newer will come
    assert (frames.delivered, frames.taken) == (10, 1)
    frames.close()


def test_live_imitation_reports_changes_and_accounts_for_every_frame(small_model, rotating_video):
    import cv2

    changes, threads = [], []

    def changed(change):
        changes.append(change)
        threads.append(cv2.getNumThreads())

    previous = cv2.getNumThreads()
    cv2.setNumThreads(2)
    try:
        with LiveCamera(0, capture=lambda index: FakeCapture(rotating_video, fps=30.0, loop=True)) as camera:
            from gest_drake.live import imitate_live

            summary = imitate_live(camera, small_model, on_change=changed, max_frames=90)
        # the loop runs OpenCV on one thread (set once, gest_drake.core.opencv_threads.one_thread), and the
        # caller's setting is back afterwards
        assert threads and set(threads) == {1} and cv2.getNumThreads() == 2
    finally:
        cv2.setNumThreads(previous)
    assert summary.frames == 90 and summary.stopped_by == "frame limit"
    assert summary.dropped == summary.delivered - summary.frames >= 0
    assert summary.lag_s.shape == (90,) and np.all(summary.lag_s >= 0)
    assert np.all(np.diff(summary.camera_frames) >= 1)  # each imitated frame is newer than the last
    assert changes == summary.verdicts and changes[0]["frame"] == 0
    assert all(a["gesture"] != b["gesture"] for a, b in zip(changes, changes[1:]))
    assert summary.gesture == changes[-1]["gesture"]


def test_a_camera_faster_than_the_diagram_drops_frames(small_model, rotating_video):
    from gest_drake.live import imitate_live

    # 2000 frames/s: far faster than the diagram (a few ms a frame), so most frames must be dropped
    with LiveCamera(0, capture=lambda index: FakeCapture(rotating_video, fps=2000.0, loop=True)) as camera:
        summary = imitate_live(camera, small_model, max_frames=30)
    assert summary.frames == 30 and summary.dropped > 0
    assert np.any(np.diff(summary.camera_frames) > 1)


def test_imitate_camera_on_the_command_line(small_model, fake_camera_module, monkeypatch, capsys):
    monkeypatch.setenv("FAKE_LIMIT", "120")
    assert main(["imitate", "--camera", "0", "--model", str(small_model.folder)]) == 0
    captured = capsys.readouterr()
    lines = captured.out.strip().splitlines()
    assert lines[0].startswith("frame 0 (") and "stopped by end of stream" in lines[-1]
    assert "watching camera 0" in captured.err
    monkeypatch.setenv("FAKE_LIMIT", "60")
    assert main(["imitate", "--camera", "0", "--model", str(small_model.folder), "--json"]) == 0
    records = [json.loads(line) for line in capsys.readouterr().out.strip().splitlines()]
    summary = records[-1]["summary"]
    assert summary["frames"] + summary["dropped"] == summary["delivered"] <= 60
    assert [r["gesture"] for r in records[:-1]] == [v["gesture"] for v in summary["verdicts"]]


def test_ctrl_c_ends_a_live_imitation_with_a_summary(small_model, fake_camera_module):
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(fake_camera_module)] + sys.path))
    process = subprocess.Popen([sys.executable, "-m", "gest_drake", "imitate", "--camera", "0", "--model",
                                str(small_model.folder)], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                               text=True, env=env)
    try:
        first = process.stdout.readline()  # the first verdict: the loop is running
        assert first.startswith("frame 0 ("), first + process.stderr.read()
        process.send_signal(signal.SIGINT)
        out, err = process.communicate(timeout=120)
    finally:
        process.kill()
    assert process.returncode == 0, err
    assert "stopped by interrupt" in out and "Traceback" not in err


def test_a_missing_camera_is_one_line(small_model, capsys, monkeypatch):
    monkeypatch.delenv(CAPTURE_ENVIRONMENT, raising=False)
    assert main(["imitate", "--camera", "9", "--model", str(small_model.folder)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["gest-drake: error: --camera 9: no camera with this index can be opened"]
    assert main(["imitate", "--model", str(small_model.folder)]) == 2
    assert "give a video file or --camera N" in capsys.readouterr().err


def test_help_says_how_to_fake_the_camera(capsys):
    assert main(["imitate", "--help"]) == 0
    text = " ".join(capsys.readouterr().out.split())
    assert "--camera N" in text and CAPTURE_ENVIRONMENT in text and "FakeCapture" in text


def test_fake_capture_delivers_at_its_rate_on_a_fake_clock(rotating_video):
    """The fake device's schedule, on a clock the test moves: it waits for a frame not yet due, and a
    late reader gets the frame due now (those in between are gone)."""
    now = [0.0]
    slept = []

    def sleep(seconds):
        slept.append(seconds)
        now[0] += seconds

    frames = read_video(rotating_video)
    capture = FakeCapture(frames, fps=10.0, clock=lambda: now[0], sleep=sleep)
    ok, first = capture.read()
    assert ok and np.array_equal(first[..., ::-1], frames[0]) and not slept
    ok, second = capture.read()  # frame 1 is due at 0.1 s: it waits
    assert np.array_equal(second[..., ::-1], frames[1]) and slept == [pytest.approx(0.1)]
    now[0] = 0.55  # late: frames 2-4 are gone, frame 5 is due now
    ok, late = capture.read()
    assert np.array_equal(late[..., ::-1], frames[5]) and len(slept) == 1
    now[0] = 100.0
    assert capture.read() == (False, None)  # past the end, no loop
