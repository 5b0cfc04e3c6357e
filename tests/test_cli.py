"""The gest-drake command line: help, one-line errors with exit status 2, nothing written on bad input."""

from __future__ import annotations

import subprocess
import sys

import pytest

from gest_drake import cli
from gest_drake.demonstrator import dataset
from gest_drake.errors import GestDrakeError


def _single_error_line(capsys) -> str:
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1, captured.err
    assert lines[0].startswith("gest-drake: error: ")
    assert "Traceback" not in captured.err
    return lines[0]


def test_help_describes_the_pipeline_and_lists_dataset(capsys):
    assert cli.main(["--help"]) == 0
    out = capsys.readouterr().out
    assert out.startswith("usage: gest-drake")
    assert "dataset" in out and "imitat" in out


def test_dataset_help_and_version(capsys):
    assert cli.main(["dataset", "--help"]) == 0
    out = capsys.readouterr().out
    for option in ("--per-gesture", "--train-per-gesture", "--random", "--seed", "--size", "--fps", "--jobs",
                   "--glove", "--quiet"):
        assert option in out
    assert cli.main(["--version"]) == 0
    assert capsys.readouterr().out.startswith("gest-drake ")


def test_python_dash_m_runs_the_cli():
    result = subprocess.run([sys.executable, "-m", "gest_drake", "--help"], capture_output=True, text=True)
    assert result.returncode == 0 and "dataset" in result.stdout


def test_no_command_is_a_usage_error(capsys):
    assert cli.main([]) == 2
    assert "COMMAND" in capsys.readouterr().err


@pytest.mark.parametrize("arguments, named", [
    (["--size", "0x0"], "--size"),
    (["--size", "abc"], "--size"),
    (["--per-gesture", "-1"], "--per-gesture"),
    (["--per-gesture", "3", "--train-per-gesture", "4"], "--train-per-gesture"),
    (["--random", "-1"], "--random"),
    (["--fps", "0"], "--fps"),
    (["--jobs", "0"], "--jobs"),
    (["--per-gesture", "many"], "--per-gesture"),
    (["--no-such-option"], "--no-such-option"),
])
def test_bad_arguments_are_one_line_and_write_nothing(tmp_path, capsys, arguments, named):
    out_dir = tmp_path / "out"
    assert cli.main(["dataset", str(out_dir), *arguments]) == 2
    assert named in _single_error_line(capsys)
    assert not out_dir.exists()


def test_output_path_that_is_a_file_or_under_a_file(tmp_path, capsys):
    a_file = tmp_path / "notes.txt"
    a_file.write_text("keep me")
    for out_dir in (a_file, a_file / "sub"):
        assert cli.main(["dataset", str(out_dir)]) == 2
        line = _single_error_line(capsys)
        assert "OUT_DIR" in line and "notes.txt is a file" in line
    assert a_file.read_text() == "keep me"
    assert sorted(tmp_path.iterdir()) == [a_file]


def test_user_errors_and_interrupts_are_one_line(tmp_path, capsys, monkeypatch):
    def conflicting(*args, **kwargs):
        raise GestDrakeError("already holds a dataset with other settings")

    monkeypatch.setattr(dataset, "write_dataset", conflicting)
    assert cli.main(["dataset", str(tmp_path)]) == 2
    assert "other settings" in _single_error_line(capsys)

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(dataset, "write_dataset", interrupted)
    assert cli.main(["dataset", str(tmp_path)]) == 130
    assert capsys.readouterr().err.strip() == "gest-drake: interrupted"


def test_bugs_keep_their_traceback(tmp_path, monkeypatch):
    def buggy(*args, **kwargs):
        raise RuntimeError("a bug")

    monkeypatch.setattr(dataset, "write_dataset", buggy)
    with pytest.raises(RuntimeError, match="a bug"):
        cli.main(["dataset", str(tmp_path)])


def test_dataset_command_on_a_complete_dataset(tiny_dataset_copy, capsys):
    arguments = ["dataset", str(tiny_dataset_copy), "--per-gesture", "1", "--train-per-gesture", "1",
                 "--random", "1", "--size", "64x48"]
    assert cli.main(arguments) == 0
    out = capsys.readouterr().out
    assert "5 takes, 0 written, 5 skipped" in out and str(tiny_dataset_copy) in out
    assert cli.main(arguments + ["--quiet"]) == 0
    assert capsys.readouterr().out == ""
    assert cli.main(arguments + ["--seed", "1"]) == 2
    assert "pick another folder" in _single_error_line(capsys)


def test_observe_writes_per_frame_results(tmp_path):
    from gest_drake.cli import main
    from gest_drake.demonstrator.scene import render_take
    from gest_drake.demonstrator.take import sample_take, take_seed
    from gest_drake.store import load_npz
    from gest_drake.video import write_video

    take = render_take(sample_take("o", 1, "validation", take_seed(0, 1, 30)))
    video = tmp_path / "take.avi"
    write_video(video, take.frames, take.spec.fps)
    out = tmp_path / "observed.npz"
    assert main(["observe", str(video), "--out", str(out), "--json"]) == 0
    result = load_npz(out)
    assert result["theta"].shape == (len(take.frames), 6) and result["histogram"].shape == (len(take.frames), 36)
    assert result["found"].mean() > 0.8
    assert main(["observe", str(tmp_path / "missing.avi")]) == 2
