"""Bounds and checks before any work: sizes, rates, counts and memory; every numeric option named; a
dataset's manifest trusted only inside its folder; JSON Lines, plain progress lines and honest --help."""

from __future__ import annotations

import io
import json
import re
import shutil
from pathlib import Path

import numpy as np
import pytest

from gest_drake import cli
from gest_drake.demonstrator import dataset
from gest_drake.errors import GestDrakeError
from gest_drake.progress import PlainProgress, progress_bar
from gest_drake.video import read_video, write_video


def _only_error_line(capsys) -> str:
    """The single line a refusal before any work prints: no banner, no progress bar, nothing on stdout."""
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("gest-drake: error: ") and not captured.out, captured
    return lines[0]


@pytest.mark.parametrize("arguments, named, allowed", [
    (["--size", "100000x100000"], "--size 100000x100000", "64x48 to 1920x1080"),
    (["--size", "8x8"], "--size 8x8", "64x48 to 1920x1080"),
    (["--fps", "1e6"], "--fps 1e6", "from 10 to 120"),
    (["--fps", "0.01"], "--fps 0.01", "from 10 to 120"),
    (["--fps", "nan"], "--fps nan", "from 10 to 120"),
    (["--per-gesture", "100000"], "--per-gesture 100000", "from 1 to 1000"),
    (["--jobs", "0"], "--jobs 0", "from 1 to 64"),
])
def test_dataset_bounds_are_refused_before_anything_is_created(tmp_path, capsys, arguments, named, allowed):
    out = tmp_path / "ds"
    assert cli.main(["dataset", str(out), *arguments]) == 2
    line = _only_error_line(capsys)
    assert named in line and allowed in line, line
    assert not out.exists()


def test_a_dataset_that_would_not_fit_in_memory_is_refused_with_an_estimate(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(dataset, "available_memory_bytes", lambda: 2**30)
    out = tmp_path / "ds"
    assert cli.main(["dataset", str(out), "--size", "1920x1080", "--jobs", "2"]) == 2
    line = _only_error_line(capsys)
    assert "--size 1920x1080" in line and "GiB" in line and "1.0 GiB are available" in line
    assert not out.exists()
    # The estimate: the two longest takes' frames at the measured bytes per pixel.
    takes = dataset.plan_dataset(size=(1920, 1080))
    longest = sorted(spec.num_frames for spec in takes)[-2:]
    expected = sum(longest) * 1920 * 1080 * dataset.RENDER_BYTES_PER_PIXEL
    assert f"{expected / 2**30:.1f} GiB" in line


def test_the_python_api_checks_the_same_bounds(tmp_path):
    for settings in (dict(size=(8, 8)), dict(fps=1e6), dict(fps=0.01), dict(per_gesture=10**6)):
        with pytest.raises(GestDrakeError):
            dataset.write_dataset(tmp_path / "ds", progress=False, **settings)
    assert not (tmp_path / "ds").exists()


def _commands(tmp_path: Path) -> dict:
    video, model, data = str(tmp_path / "v.avi"), str(tmp_path / "m"), str(tmp_path / "d")
    return {
        "dataset": ["dataset", data],
        "train": ["train", data, "--out", model],
        "imitate": ["imitate", video, "--model", model],
        "observe": ["observe", video],
        "evaluate": ["evaluate", data, "--model", model, "--out", str(tmp_path / "r")],
        "demo": ["demo", "--out", str(tmp_path / "demo")],
        "figure": ["figure", "neurons", video, "--frame", "0", "--out", str(tmp_path / "f.png")],
    }


@pytest.mark.parametrize("command", ["dataset", "train", "imitate", "observe", "evaluate", "demo", "figure"])
def test_a_negative_seed_is_named_on_every_command(tmp_path, capsys, command):
    assert cli.main(_commands(tmp_path)[command] + ["--seed", "-1"]) == 2
    line = _only_error_line(capsys)
    assert "--seed -1: must be a whole number from 0 to" in line, line
    assert list(tmp_path.iterdir()) == []


def test_demo_refuses_a_bad_seed_before_creating_its_folder(tmp_path, capsys):
    assert cli.main(["demo", "--out", str(tmp_path / "d"), "--seed", "-3"]) == 2
    assert "--seed -3" in _only_error_line(capsys)
    assert not (tmp_path / "d").exists()


@pytest.mark.parametrize("option, value", [("--frame", "-1"), ("--jobs", "0"), ("--ssga-budget", "0")])
def test_other_numeric_options_are_named(tmp_path, capsys, option, value):
    command = "figure" if option == "--frame" else "evaluate"
    arguments = _commands(tmp_path)[command]
    if option == "--frame":
        arguments = [a for a in arguments if a not in ("--frame", "0")]
    assert cli.main(arguments + [option, value]) == 2
    assert f"{option} {value}:" in _only_error_line(capsys)


@pytest.mark.parametrize("command", ["observe", "imitate", "figure"])
def test_a_folder_given_as_video_says_it_is_a_folder(tmp_path, capsys, command):
    folder = tmp_path / "v.avi"
    folder.mkdir()
    assert cli.main(_commands(tmp_path)[command]) == 2
    line = _only_error_line(capsys)
    assert str(folder) in line and "is a folder" in line


def test_a_truncated_dataset_video_names_its_take(tiny_dataset_copy, tmp_path, capsys):
    video = tiny_dataset_copy / "videos" / "g2_000.avi"
    frames = read_video(video)
    write_video(video, frames[: len(frames) // 3], 30.0)
    assert cli.main(["train", str(tiny_dataset_copy), "--out", str(tmp_path / "model"), "--quiet"]) == 2
    line = _only_error_line(capsys)
    assert "take g2_000" in line and "videos/g2_000.avi" in line and "truncated" in line
    assert not (tmp_path / "model").exists()


# --------------------------------------------------------------------------- manifests stay in their folder

def _manifest_with(dataset_dir: Path, field: str, value: str) -> None:
    path = dataset_dir / "manifest.json"
    manifest = json.loads(path.read_text())
    manifest["takes"][0][field] = value
    path.write_text(json.dumps(manifest))


@pytest.mark.parametrize("field, value", [("video", "../../../etc/hostname"), ("truth", "/etc/hostname"),
                                          ("video", "videos/../../outside.avi")])
def test_a_manifest_path_leaving_the_dataset_is_refused(tiny_dataset_copy, tmp_path, capsys, field, value):
    _manifest_with(tiny_dataset_copy, field, value)
    assert cli.main(["train", str(tiny_dataset_copy), "--out", str(tmp_path / "model")]) == 2
    line = _only_error_line(capsys)
    assert "take g1_000" in line and repr(value) in line and "leaves the dataset folder" in line
    with pytest.raises(GestDrakeError, match="leaves the dataset folder"):
        dataset.read_manifest(tiny_dataset_copy)


def test_a_symlink_escaping_the_dataset_is_refused(tiny_dataset_copy, tmp_path, capsys):
    outside = tmp_path / "elsewhere.avi"
    video = tiny_dataset_copy / "videos" / "g1_000.avi"
    shutil.move(video, outside)
    video.symlink_to(outside)
    assert cli.main(["train", str(tiny_dataset_copy), "--out", str(tmp_path / "model")]) == 2
    assert "leaves the dataset folder" in _only_error_line(capsys)


def test_a_symlink_inside_the_dataset_is_fine(tiny_dataset_copy):
    video = tiny_dataset_copy / "videos" / "g1_000.avi"
    (tiny_dataset_copy / "videos" / "kept.avi").write_bytes(video.read_bytes())
    video.unlink()
    video.symlink_to("kept.avi")
    assert dataset.read_manifest(tiny_dataset_copy)["takes"][0]["id"] == "g1_000"


# ----------------------------------------------------------------------------- output for people and logs

def test_observe_json_is_one_object_per_frame(tmp_path, capsys):
    from gest_drake.cli import main

    video = tmp_path / "room.avi"
    room = np.full((7, 48, 64, 3), (70, 150, 90), np.uint8)
    room[:, 10:20, 10:30] = (120, 120, 120)
    for k in range(7):  # a moving patch of skin: observe refuses a clip with no hand in it
        room[k, 28:36, 20 + 2 * k:26 + 2 * k] = (224, 172, 140)
    write_video(video, room, 20.0)
    assert main(["observe", str(video), "--json"]) == 0
    captured = capsys.readouterr()
    lines = captured.out.strip().splitlines()
    assert len(lines) == 7 and not captured.err
    records = [json.loads(line) for line in lines]
    assert [r["frame"] for r in records] == list(range(7))
    assert [r["time_s"] for r in records] == pytest.approx(np.arange(7) / 20.0)
    assert all(len(r["theta"]) == 6 and len(r["histogram"]) == 36 and isinstance(r["found"], bool) for r in records)


def test_a_bar_off_a_terminal_writes_a_few_plain_lines():
    log = io.StringIO()
    bar = progress_bar(total=929, desc="observing", unit="frame", file=log)
    assert isinstance(bar, PlainProgress)
    for _ in range(929):
        bar.update()
    bar.close()
    lines = log.getvalue().splitlines()
    assert len(lines) == 10 and "\r" not in log.getvalue()  # 10%, ..., 90% and the closing line
    assert lines[0].startswith("observing: 10% (93/929 frame") and lines[-1].startswith("observing: done (929/929")
    transient = io.StringIO()
    for _ in progress_bar(range(50), desc="SSGA-2", leave=False, file=transient):
        pass
    assert transient.getvalue() == ""


def test_a_bar_on_a_terminal_is_tqdm():
    from tqdm import tqdm

    class Terminal(io.StringIO):
        def isatty(self):
            return True

    bar = progress_bar(total=3, file=Terminal())
    assert isinstance(bar, tqdm)
    bar.close()


@pytest.mark.parametrize("command", ["dataset", "train", "imitate", "observe", "evaluate", "demo", "figure",
                                     "bench"])
def test_help_shows_no_meaningless_or_duplicate_defaults(capsys, command):
    arguments = [command, "--help"] if command != "figure" else ["figure", "--help"]
    assert cli.main(arguments) == 0
    text = " ".join(capsys.readouterr().out.split())
    assert "(default: None)" not in text and "(default: False)" not in text
    assert not re.search(r"\(default: [^)]*\) \(default:", text), text  # never "(default: X) (default: Y)"


def test_a_video_larger_than_4k_is_refused_before_any_work(tmp_path, capsys, monkeypatch):
    from gest_drake import video as video_module

    path = tmp_path / "big.avi"
    write_video(path, np.full((3, 48, 64, 3), (70, 150, 90), np.uint8), 20.0)
    monkeypatch.setattr(video_module, "MAX_VIDEO_SIZE", (32, 32))
    assert cli.main(["observe", str(path), "--out", str(tmp_path / "x.npz")]) == 2
    line = _only_error_line(capsys)
    assert "big.avi has 64x48 frames; at most 32x32" in line
    assert sorted(p.name for p in tmp_path.iterdir()) == ["big.avi"]
