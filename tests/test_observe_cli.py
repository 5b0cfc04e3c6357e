"""`gest-drake observe` and `gest-drake figure neurons` on good and bad videos: a clear one-line error
(exit status 2) or a "not found" state with zero motion, never NaN, never a half-written file."""

from __future__ import annotations

import numpy as np
import pytest

from gest_drake.cli import main
from gest_drake.store import load_npz
from gest_drake.video import write_video


def _error_line(capsys) -> str:
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("gest-drake: error: ") and "Traceback" not in err[0], err
    return err[0]


def _still_room(frames: int, width: int, height: int) -> np.ndarray:
    """A lit green wall with a grey box: no skin colour anywhere."""
    rng = np.random.default_rng(3)
    room = np.empty((frames, height, width, 3), np.uint8)
    room[:] = (70, 150, 90)
    room[:, height // 3: height // 2, width // 4: width // 2] = (120, 120, 120)
    noise = rng.integers(-3, 4, room.shape)
    return np.clip(room.astype(int) + noise, 0, 255).astype(np.uint8)


def test_frames_without_a_hand_give_not_found_and_zero_motion(tmp_path, capsys):
    from gest_drake.observe import observe_video

    video = tmp_path / "room.avi"
    write_video(video, _still_room(12, 160, 120), 30.0)
    out = tmp_path / "room.npz"
    # The command says so in one line and writes nothing; the Python API gives the "not found" state.
    assert main(["observe", str(video), "--out", str(out), "--json"]) == 2  # --json: no progress bars
    assert f"no hand (no person) was found in {video} on any of its 12 frames" in _error_line(capsys)
    assert not out.exists()
    result = observe_video(video)
    assert not result["found"].any()
    for key in ("centroid", "area", "theta", "histogram"):
        assert np.all(np.isfinite(result[key])) and not result[key].any(), key


def test_an_odd_size_video_plays(tmp_path):
    video = tmp_path / "odd.avi"
    room = _still_room(6, 97, 61)
    for k in range(6):  # a moving patch of skin: observe refuses a clip with no hand in it
        room[k, 20:32, 40 + 3 * k:50 + 3 * k] = (224, 172, 140)
    write_video(video, room, 25.0)
    out = tmp_path / "odd.npz"
    assert main(["observe", str(video), "--out", str(out)]) == 0
    result = load_npz(out)
    assert result["theta"].shape == (6, 6) and float(result["fps"]) == pytest.approx(25.0)


def test_bad_videos_are_one_line_errors_and_write_nothing(tmp_path, capsys):
    out = tmp_path / "out.npz"
    missing = tmp_path / "missing.avi"
    assert main(["observe", str(missing), "--out", str(out)]) == 2
    assert "missing.avi does not exist" in _error_line(capsys)
    text = tmp_path / "notes.avi"
    text.write_text("this is not a video\n")
    assert main(["observe", str(text), "--out", str(out)]) == 2
    assert "notes.avi is not a readable video" in _error_line(capsys)
    empty = tmp_path / "empty.avi"
    empty.write_bytes(b"")
    assert main(["observe", str(empty), "--out", str(out)]) == 2
    assert "empty.avi" in _error_line(capsys)
    grey = tmp_path / "grey.avi"
    frames = np.repeat(np.random.default_rng(0).integers(0, 255, (5, 48, 64, 1), dtype=np.uint8), 3, axis=3)
    write_video(grey, frames, 30.0)
    assert main(["observe", str(grey), "--out", str(out)]) == 2
    assert "greyscale" in _error_line(capsys)
    assert not out.exists() and not list(tmp_path.glob(".out*"))


def test_figure_neurons_draws_the_paper_figure_for_a_frame(tmp_path, capsys):
    from gest_drake.demonstrator.scene import render_take
    from gest_drake.demonstrator.take import sample_take, take_seed

    take = render_take(sample_take("f", 3, "validation", take_seed(0, 3, 31)))
    video = tmp_path / "take.avi"
    write_video(video, take.frames, take.spec.fps)
    png = tmp_path / "neurons.png"
    assert main(["figure", "neurons", str(video), "--frame", "20", "--out", str(png)]) == 0
    import matplotlib.image

    image = matplotlib.image.imread(png)
    assert image.shape[0] > 800 and image.shape[1] > 800  # 9 x 9.6 inches at 100 dpi
    capsys.readouterr()
    assert main(["figure", "neurons", str(video), "--frame", str(len(take.frames)), "--out",
                 str(tmp_path / "late.png")]) == 2
    assert "--frame must be a frame index from 0 to" in _error_line(capsys)
    assert main(["figure", "neurons", str(video), "--frame", "3", "--out", str(tmp_path / "x.jpg")]) == 2
    assert "--out must name a .png file" in _error_line(capsys)
    assert not (tmp_path / "late.png").exists()


def test_neuron_figure_puts_each_channel_at_its_angle(tmp_path):
    """Only the channel at 90 degrees on the outer ring fires: the bright tile must be straight above
    the centre, at the outer ring (the paper's layout: 0 degrees on the right, counterclockwise)."""
    import matplotlib.image

    from gest_drake.core.neurons import ReceptiveFields
    from gest_drake.figures import neuron_figure

    fields = ReceptiveFields(160, 120)
    responses = np.zeros((3, 12, fields.count))
    responses[2, 3] = 1.0
    png = tmp_path / "one.png"
    neuron_figure(responses, fields, png)
    image = matplotlib.image.imread(png)[..., :3].mean(axis=2)
    neuron_figure(np.zeros_like(responses), fields, tmp_path / "none.png")
    blank = matplotlib.image.imread(tmp_path / "none.png")[..., :3].mean(axis=2)
    height, width = image.shape
    tiles = slice(int(0.1 * height), int(0.9 * height))  # the captions above and below differ too
    changed = np.argwhere(np.abs(image[tiles] - blank[tiles]) > 0.5) + [tiles.start, 0]
    assert len(changed) > 100
    row, col = changed.mean(axis=0)
    assert abs(col - width / 2) < 0.03 * width       # straight above the centre...
    assert row < 0.25 * height                       # ...on the outer ring


def test_neuron_maps_show_the_hand_region():
    """The figure's maps show the hand's box grown twice about its centre, kept inside the frame and
    at least 24 x 32 px; without a hand, the box of the responses; without either, the whole frame."""
    from gest_drake.figures import hand_region

    maps = np.zeros((3, 12, 120, 160))
    hand = np.zeros((120, 160), bool)
    hand[40:60, 70:90] = True                       # 20 x 20 px
    assert hand_region(hand, maps) == (slice(30, 70), slice(60, 100))
    corner = np.zeros_like(hand)
    corner[0:4, 150:160] = True                     # small, at the border: the minimum size, clipped
    rows, cols = hand_region(corner, maps)
    assert (rows.start, cols.stop) == (0, 160) and rows.stop == 14 and cols.start == 139
    maps[1, 5, 100:110, 10:20] = 1.0
    assert hand_region(None, maps) == (slice(93, 117), slice(0, 31))
    assert hand_region(None, np.zeros_like(maps)) == (slice(0, 120), slice(0, 160))
