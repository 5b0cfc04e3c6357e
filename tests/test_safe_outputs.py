"""Outputs never destroy what the user did not ask to replace, and every failure of the operating system
on an output is one line naming the user's path, exit status 2, with no temporary file left.

Each job writes only into a folder that is absent, empty or of its own kind (--force to replace that);
file outputs refuse folders, devices and FIFOs and write through symlinks.
"""

from __future__ import annotations

import contextlib
import errno
import json
import os
import stat
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from gest_drake import cli
from gest_drake.errors import GestDrakeError
from gest_drake.store import is_temp_path, load_npz, save_npz_atomic
from gest_drake.video import write_video

from conftest import TINY


def _error_line(capsys, alone: bool = False) -> str:
    """The one error line on stderr (after progress lines, unless ``alone``: nothing else printed)."""
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    errors = [line for line in lines if line.startswith("gest-drake: error: ")]
    assert len(errors) == 1 and lines[-1] == errors[0] and "Traceback" not in captured.err, captured.err
    if alone:
        assert len(lines) == 1 and not captured.out, captured
    return errors[0]


def _no_temps(folder: Path) -> list[Path]:
    return [path for path in Path(folder).rglob("*") if is_temp_path(path) or ".tmp-" in path.name]


def _room_video(path: Path, frames: int = 8) -> Path:
    """A short colour video of a room with a moving patch of skin (observe refuses a clip with no hand in
    it): quick to observe."""
    rng = np.random.default_rng(3)
    room = np.empty((frames, 64, 80, 3), np.uint8)
    room[:] = (70, 150, 90)
    room[:, 20:30, 20:40] = (120, 120, 120)
    for k in range(frames):
        room[k, 36:46, 30 + 2 * k:38 + 2 * k] = (224, 172, 140)
    write_video(path, np.clip(room.astype(int) + rng.integers(-3, 4, room.shape), 0, 255).astype(np.uint8), 30.0)
    return path


@pytest.fixture
def video(tmp_path) -> Path:
    return _room_video(tmp_path / "room.avi")


def _fake_model(folder: Path, knowledge: bool = True) -> Path:
    folder.mkdir()
    (folder / "manifest.json").write_text(json.dumps({"format": "gest-drake-model", "format_version": 3}))
    (folder / "grnn.npz").write_bytes(b"old")
    if knowledge:
        (folder / "knowledge.sqlite").write_bytes(b"trajectories learnt over many runs")
    return folder


def _fake_report(folder: Path) -> Path:
    """What evaluate writes (the names only): a stranger's file is anything else."""
    folder.mkdir()
    (folder / "report.md").write_text("# old report\n")
    (folder / "results.json").write_text(json.dumps({"presets": {}}))
    for name in ("timings.json", "confusion.png", "paths_greeting.png", "knowledge_default.sqlite"):
        (folder / name).write_bytes(b"old")
    (folder / "models" / "paper").mkdir(parents=True)
    return folder


def _snapshot(folder: Path) -> dict:
    return {str(path.relative_to(folder)): path.read_bytes() for path in sorted(folder.rglob("*")) if path.is_file()}


# ------------------------------------------------------------------------------- folders of other people

def test_a_strangers_folder_survives_train_and_evaluate_even_with_force(tiny_dataset, tmp_path, capsys):
    folder = tmp_path / "f"
    folder.mkdir()
    (folder / "thesis.txt").write_text("three years of work")
    model = _fake_model(tmp_path / "model", knowledge=False)
    commands = [["train", str(tiny_dataset), "--out", str(folder)],
                ["evaluate", str(tiny_dataset), "--model", str(model), "--out", str(folder)]]
    for command in commands:
        for force in ([], ["--force"]):
            assert cli.main(command + force) == 2
            line = _error_line(capsys, alone=True)
            assert str(folder) in line and "thesis.txt" in line, line
    assert _snapshot(folder) == {"thesis.txt": b"three years of work"}
    assert sorted(path.name for path in tmp_path.iterdir()) == ["f", "model"]


def test_train_never_replaces_its_dataset(tiny_dataset_copy, capsys):
    before = _snapshot(tiny_dataset_copy)
    for force in ([], ["--force"]):
        assert cli.main(["train", str(tiny_dataset_copy), "--out", str(tiny_dataset_copy), *force]) == 2
        assert "not a gest-drake model" in _error_line(capsys, alone=True)
    assert _snapshot(tiny_dataset_copy) == before


def test_a_model_holding_a_strangers_file_is_not_replaced_even_with_force(tiny_dataset, tmp_path, capsys):
    model = _fake_model(tmp_path / "model")
    (model / "notes.txt").write_text("mine")
    before = _snapshot(model)
    assert cli.main(["train", str(tiny_dataset), "--out", str(model), "--force"]) == 2
    line = _error_line(capsys, alone=True)
    assert "notes.txt" in line and "would delete" in line
    assert _snapshot(model) == before


def test_replacing_a_model_needs_force_and_says_the_knowledge_database_goes(tiny_dataset, tmp_path, capsys):
    from gest_drake.model import GestureModel

    model = _fake_model(tmp_path / "model")
    before = _snapshot(model)
    assert cli.main(["train", str(tiny_dataset), "--out", str(model)]) == 2
    line = _error_line(capsys, alone=True)
    assert "--force" in line and "knowledge database" in line and "knowledge.sqlite" in line
    assert _snapshot(model) == before
    assert cli.main(["train", str(tiny_dataset), "--out", str(model), "--force", "--quiet"]) == 0
    assert not (model / "knowledge.sqlite").exists() and (model / "grnn.npz").read_bytes() != b"old"
    assert GestureModel.load(model).preset.name == "default"
    assert sorted(path.name for path in tmp_path.iterdir()) == ["model"]  # no temp folder left beside it


def test_replacing_a_report_or_a_demo_needs_force(tiny_dataset, tmp_path, capsys):
    report = _fake_report(tmp_path / "report")
    model = _fake_model(tmp_path / "model", knowledge=False)
    assert cli.main(["evaluate", str(tiny_dataset), "--model", str(model), "--out", str(report)]) == 2
    line = _error_line(capsys, alone=True)
    assert str(report) in line and "--force" in line and "knowledge databases" in line
    demo = tmp_path / "demo"
    demo.mkdir()
    (demo / "dataset").mkdir()
    (demo / "dataset" / "manifest.json").write_text(json.dumps({"format": "gest-drake-dataset"}))
    _fake_model(demo / "model")
    before = _snapshot(demo)
    assert cli.main(["demo", "--out", str(demo)]) == 2
    line = _error_line(capsys, alone=True)  # no banner before the refusal
    assert "--force" in line and "knowledge database" in line and "dataset is kept" in line
    (demo / "model" / "thesis.txt").write_text("mine")
    before = _snapshot(demo)
    assert cli.main(["demo", "--out", str(demo), "--force"]) == 2
    assert "thesis.txt" in _error_line(capsys, alone=True)
    assert _snapshot(demo) == before


def test_dataset_refuses_a_folder_that_is_not_a_dataset(tmp_path, capsys):
    folder = tmp_path / "documents"
    folder.mkdir()
    (folder / "letter.txt").write_text("dear")
    assert cli.main(["dataset", str(folder), "--per-gesture", "1", "--train-per-gesture", "1"]) == 2
    assert "not a gest-drake dataset" in _error_line(capsys, alone=True)
    assert _snapshot(folder) == {"letter.txt": b"dear"}


# -------------------------------------------------------------------- file outputs: devices, links, folders

def _mknod_char_device(path: Path) -> None:
    try:
        os.mknod(path, 0o600 | stat.S_IFCHR, os.makedev(1, 3))  # what /dev/null is
    except (PermissionError, OSError) as error:
        pytest.skip(f"cannot make a device node here ({error})")


@pytest.mark.parametrize("node", ["device", "fifo", "folder"])
def test_observe_refuses_a_destination_that_is_not_a_regular_file(video, tmp_path, capsys, node):
    target = tmp_path / f"out-{node}.npz"
    if node == "device":
        _mknod_char_device(target)
    elif node == "fifo":
        os.mkfifo(target)
    else:
        target.mkdir()
    mode = target.lstat().st_mode
    assert cli.main(["observe", str(video), "--out", str(target)]) == 2
    line = _error_line(capsys, alone=True)
    assert "--out" in line and str(target) in line
    assert {"device": "character device", "fifo": "FIFO", "folder": "a folder"}[node] in line
    assert target.lstat().st_mode == mode  # still the same kind of node
    assert not _no_temps(tmp_path)


@pytest.mark.parametrize("command", ["figure", "imitate"])
def test_figure_and_imitate_refuse_a_folder_as_their_file(video, tmp_path, capsys, command):
    folder = tmp_path / ("x.png" if command == "figure" else "x.html")
    folder.mkdir()
    arguments = (["figure", "neurons", str(video), "--frame", "2", "--out", str(folder)] if command == "figure"
                 else ["imitate", str(video), "--model", str(tmp_path / "model"), "--html", str(folder)])
    assert cli.main(arguments) == 2
    line = _error_line(capsys, alone=True)
    assert str(folder) in line and "is a folder" in line
    assert folder.is_dir() and not any(folder.iterdir())


def test_a_symlink_is_written_through_to_its_target(video, tmp_path):
    target = tmp_path / "data" / "observed.npz"
    target.parent.mkdir()
    target.write_bytes(b"old")
    link = tmp_path / "link.npz"
    link.symlink_to(target)
    assert cli.main(["observe", str(video), "--out", str(link)]) == 0
    assert link.is_symlink() and Path(os.readlink(link)) == target
    assert load_npz(target)["found"].shape == (8,)
    assert not _no_temps(tmp_path)


def test_a_missing_parent_folder_names_the_users_path(video, tmp_path, capsys):
    out = tmp_path / "no" / "such" / "x.npz"
    assert cli.main(["observe", str(video), "--out", str(out)]) == 2
    line = _error_line(capsys, alone=True)
    assert str(out) in line and "does not exist" in line and ".tmp-" not in line


# ------------------------------------------------------------------------ read-only and full file systems

@contextlib.contextmanager
def _tmpfs(mount_point: Path, options: str):
    mount_point.mkdir()
    done = subprocess.run(["mount", "-t", "tmpfs", "-o", options, "tmpfs", str(mount_point)], capture_output=True)
    if done.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here ({done.stderr.decode(errors='replace').strip()})")
    try:
        yield mount_point
    finally:
        subprocess.run(["umount", "-l", str(mount_point)], capture_output=True)


@pytest.fixture
def read_only_folder(tmp_path):
    """An empty folder nobody may write in: a read-only tmpfs as root, else a folder without write bits."""
    if os.geteuid() == 0:
        with _tmpfs(tmp_path / "ro", "ro,size=64k") as folder:
            yield folder
        return
    folder = tmp_path / "ro"
    folder.mkdir()
    folder.chmod(0o555)
    try:
        yield folder
    finally:
        folder.chmod(0o755)


@pytest.fixture
def full_folder(tmp_path):
    """A folder on a small tmpfs filled to the last block (root only)."""
    if os.geteuid() != 0:
        pytest.skip("mounting a tmpfs needs root")
    with _tmpfs(tmp_path / "full", "size=256k") as folder:
        descriptor = os.open(folder / "filler", os.O_WRONLY | os.O_CREAT)
        try:
            with contextlib.suppress(OSError):
                while True:
                    os.write(descriptor, b"\0" * 4096)
        finally:
            os.close(descriptor)
        yield folder


def _commands_writing_into(folder: Path, video: Path, dataset: Path, model: Path) -> dict:
    return {
        "observe": ["observe", str(video), "--out", str(folder / "x.npz")],
        "figure": ["figure", "neurons", str(video), "--frame", "2", "--out", str(folder / "x.png")],
        "imitate": ["imitate", str(video), "--model", str(model), "--html", str(folder / "x.html")],
        "train": ["train", str(dataset), "--out", str(folder / "model")],
        "evaluate": ["evaluate", str(dataset), "--model", str(model), "--out", str(folder / "report")],
        "demo": ["demo", "--out", str(folder / "demo")],
        "dataset": ["dataset", str(folder / "ds"), "--per-gesture", "1", "--train-per-gesture", "1"],
    }


@pytest.mark.parametrize("command", ["observe", "figure", "imitate", "train", "evaluate", "demo", "dataset"])
def test_a_read_only_destination_is_one_line_and_exit_2(read_only_folder, video, tiny_dataset, tmp_path, capsys,
                                                         command):
    model = _fake_model(tmp_path / "model", knowledge=False)
    arguments = _commands_writing_into(read_only_folder, video, tiny_dataset, model)[command]
    assert cli.main(arguments) == 2
    line = _error_line(capsys, alone=True)
    assert str(read_only_folder) in line and ("read-only" in line or "permission" in line), line
    assert ".tmp-" not in line
    assert list(read_only_folder.iterdir()) == []


@pytest.mark.parametrize("command", ["observe", "figure", "dataset", "train"])
def test_a_full_disk_is_one_line_naming_the_users_path(full_folder, video, tiny_dataset, tmp_path, capsys, command):
    arguments = _commands_writing_into(full_folder, video, tiny_dataset, tmp_path / "model")[command]
    assert cli.main(arguments + (["--quiet"] if command in ("dataset", "train") else [])) == 2
    line = _error_line(capsys)
    assert str(full_folder) in line and "No space left on device" in line and ".tmp-" not in line, line
    assert not _no_temps(full_folder)
    assert not (full_folder / "x.npz").exists() and not (full_folder / "x.png").exists()


def test_a_video_on_a_full_disk_is_refused_not_left_truncated(full_folder):
    # OpenCV's writer reports no error when the disk fills up; the frame count read back does.
    (full_folder / "filler").write_bytes(b"\0" * (200 * 1024))  # leave about 50 kB
    frames = np.random.default_rng(0).integers(0, 256, (60, 120, 160, 3), dtype=np.uint8)
    with pytest.raises(GestDrakeError, match="take.avi"):
        write_video(full_folder / "take.avi", frames, 30.0)
    assert sorted(path.name for path in full_folder.iterdir()) == ["filler"]


def test_a_full_disk_in_the_writer_is_one_line_and_leaves_no_temp(video, tmp_path, capsys, monkeypatch):
    # The same without root: a writer that fails as a full disk does.
    def full_disk(*args, **kwargs):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(np.lib.format, "write_array", full_disk)
    out = tmp_path / "x.npz"
    assert cli.main(["observe", str(video), "--out", str(out)]) == 2
    line = _error_line(capsys)
    assert line == f"gest-drake: error: cannot write {out}: No space left on device"
    assert sorted(path.name for path in tmp_path.iterdir()) == ["room.avi"]


# -------------------------------------------------------------------------------------- leftover temps

def test_leftovers_of_an_interrupted_run_are_removed_and_nothing_else(video, tmp_path):
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True)
    dead_pid = int(dead.stdout)
    stale_file = tmp_path / f".x.tmp-{dead_pid}-0badf00d.npz"
    stale_file.write_bytes(b"PK half")
    stale_folder = tmp_path / f".model.tmp-{dead_pid}-0badf00d"
    stale_folder.mkdir()
    (stale_folder / "grnn.npz").write_bytes(b"half")
    live = tmp_path / f".y.tmp-{os.getpid()}-0badf00d.npz"  # a writer at work: ours, alive
    live.write_bytes(b"in progress")
    look_alike = tmp_path / ".notes.tmp-mine"
    look_alike.write_text("a user's file")
    assert cli.main(["observe", str(video), "--out", str(tmp_path / "x.npz")]) == 0
    assert not stale_file.exists() and not stale_folder.exists()
    assert live.exists() and look_alike.read_text() == "a user's file"


def test_save_npz_through_a_dangling_symlink_creates_its_target(tmp_path):
    target = tmp_path / "real.npz"
    link = tmp_path / "link.npz"
    link.symlink_to(target)
    save_npz_atomic(link, a=np.arange(3))
    assert link.is_symlink() and np.array_equal(load_npz(target)["a"], np.arange(3))


def test_a_killed_trains_temporary_folders_are_removed_before_the_next(tmp_path):
    from gest_drake.store import prepare_output_folder

    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True)
    leftovers = [tmp_path / f".model.tmp-{int(dead.stdout)}-0badf00d",
                 tmp_path / f".model.old.tmp-{int(dead.stdout)}-0badf00d"]
    for folder in leftovers:
        folder.mkdir()
        (folder / "grnn.npz").write_bytes(b"half")
    assert prepare_output_folder(tmp_path / "model", "model") == tmp_path / "model"
    assert list(tmp_path.iterdir()) == []  # nothing created yet, the leftovers gone
