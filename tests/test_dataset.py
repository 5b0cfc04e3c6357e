"""Rendering, writing, resuming and reading datasets (needs the renderer, gest_drake.demonstrator.scene)."""

from __future__ import annotations

import json
import subprocess
import sys

import cv2
import numpy as np
import pytest

from conftest import TINY, TINY_IDS, renderer_available

if not renderer_available():
    pytest.skip("gest_drake.demonstrator.scene (the renderer) does not exist yet", allow_module_level=True)

from gest_drake.demonstrator import scene  # noqa: E402
from gest_drake.demonstrator.dataset import load_take, plan_dataset, read_manifest, write_dataset  # noqa: E402
from gest_drake.demonstrator.take import TakeSpec  # noqa: E402
from gest_drake.errors import GestDrakeError  # noqa: E402

WIDTH, HEIGHT = TINY["size"]


def _files(dataset_dir):
    return sorted(p for p in dataset_dir.rglob("*") if p.is_file())


def _mtimes(dataset_dir):
    return {p.relative_to(dataset_dir): p.stat().st_mtime_ns for p in _files(dataset_dir)}


def _count_renders(monkeypatch):
    """Wraps the renderer so a test sees which takes a (single-process) run renders."""
    rendered = []
    real_render = scene.render_take

    def counting_render(spec):
        rendered.append(spec.take_id)
        return real_render(spec)

    monkeypatch.setattr(scene, "render_take", counting_render)
    return rendered


def _assert_same_dataset(one, other):
    for take_id in TINY_IDS:
        frames_one, truth_one = load_take(one, take_id)
        frames_other, truth_other = load_take(other, take_id)
        assert np.array_equal(frames_one, frames_other), take_id
        assert truth_one.keys() == truth_other.keys()
        for name in truth_one:
            assert truth_one[name].dtype == truth_other[name].dtype, (take_id, name)
            assert np.array_equal(truth_one[name], truth_other[name], equal_nan=truth_one[name].dtype.kind == "f")
        assert (one / "truth" / f"{take_id}.npz").read_bytes() == (other / "truth" / f"{take_id}.npz").read_bytes()


def test_manifest_format(tiny_dataset):
    manifest = json.loads((tiny_dataset / "manifest.json").read_text())
    assert manifest["format"] == "gest-drake-dataset" and manifest["version"] == 1 and manifest["complete"]
    assert manifest["settings"] == dict(per_gesture=1, train_per_gesture=1, random=1, seed=0, width=WIDTH,
                                        height=HEIGHT, fps=30.0, glove=False, codec="MJPG")
    takes = manifest["takes"]
    assert [t["id"] for t in takes] == TINY_IDS
    assert [t["gesture"] for t in takes] == [1, 2, 3, 4, "random"]
    assert [t["split"] for t in takes] == ["train"] * 4 + ["validation"]
    planned = plan_dataset(**TINY)
    for entry, spec in zip(takes, planned):
        assert set(entry) == {"id", "gesture", "split", "video", "truth", "frames", "demonstrator"}
        assert entry["video"] == f"videos/{entry['id']}.avi" and entry["truth"] == f"truth/{entry['id']}.npz"
        assert entry["frames"] == spec.num_frames
        assert TakeSpec.from_json(entry["demonstrator"]) == spec
    assert read_manifest(tiny_dataset) == manifest
    assert sorted(p.relative_to(tiny_dataset).as_posix() for p in _files(tiny_dataset)) == sorted(
        ["manifest.json", "preview.png"] + [t["video"] for t in takes] + [t["truth"] for t in takes])


def test_every_take_has_a_video_and_its_truth(tiny_dataset):
    for entry in read_manifest(tiny_dataset)["takes"]:
        frames, truth = load_take(tiny_dataset, entry["id"])
        T = entry["frames"]
        assert frames.shape == (T, HEIGHT, WIDTH, 3) and frames.dtype == np.uint8
        capture = cv2.VideoCapture(str(tiny_dataset / entry["video"]))
        assert (capture.get(cv2.CAP_PROP_FRAME_WIDTH), capture.get(cv2.CAP_PROP_FRAME_HEIGHT)) == (WIDTH, HEIGHT)
        assert capture.get(cv2.CAP_PROP_FPS) == pytest.approx(30.0)
        capture.release()
        with np.load(tiny_dataset / entry["truth"], allow_pickle=False) as raw:
            assert set(raw.files) == set(truth)
        assert truth["joint_angles"].shape == (T, 6)
        assert truth["hand_px"].shape == (T, 2)
        assert truth["hand_area_px"].shape == (T,)
        assert truth["hand_cam"].shape == (T, 3)
        assert truth["hand_mask"].shape == (T, HEIGHT, WIDTH) and truth["hand_mask"].dtype == bool
        assert float(truth["fps"]) == 30.0
        assert np.array_equal(truth["hand_area_px"], truth["hand_mask"].sum(axis=(1, 2)))


def test_video_holds_the_rendered_frames_up_to_jpeg_loss(tiny_dataset):
    entry = read_manifest(tiny_dataset)["takes"][0]
    rendered = scene.render_take(TakeSpec.from_json(entry["demonstrator"]))
    frames, truth = load_take(tiny_dataset, entry["id"])
    # Channel order matters: a BGR/RGB mix-up would give errors of tens of grey levels.
    assert np.abs(frames.astype(int) - rendered.frames).mean() < 6.0
    assert np.array_equal(truth["joint_angles"], rendered.truth["joint_angles"])


def test_rerun_skips_every_complete_take(tiny_dataset_copy, monkeypatch):
    before = _mtimes(tiny_dataset_copy)
    rendered = _count_renders(monkeypatch)
    summary = write_dataset(tiny_dataset_copy, progress=False, **TINY)
    assert (summary.planned, summary.written, summary.skipped) == (5, 0, 5)
    assert rendered == []
    assert _mtimes(tiny_dataset_copy) == before


def test_a_missing_truth_file_rerenders_exactly_that_take(tiny_dataset, tiny_dataset_copy, monkeypatch):
    (tiny_dataset_copy / "truth" / "g2_000.npz").unlink()
    rendered = _count_renders(monkeypatch)
    summary = write_dataset(tiny_dataset_copy, progress=False, **TINY)
    assert rendered == ["g2_000"] and (summary.written, summary.skipped) == (1, 4)
    _assert_same_dataset(tiny_dataset, tiny_dataset_copy)


def test_leftover_temp_files_do_not_make_a_take_complete(tiny_dataset, tiny_dataset_copy, monkeypatch):
    # An "interrupted" take: its truth never got its final name, only a half-written temporary file
    # of a process that is gone.
    (tiny_dataset_copy / "truth" / "g3_000.npz").unlink()
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True)
    dead_pid = int(dead.stdout)
    leftover_truth = tiny_dataset_copy / "truth" / f".g3_000.tmp-{dead_pid}-0badf00d.npz"
    leftover_truth.write_bytes(b"PK\x03\x04 half a zip")
    leftover_video = tiny_dataset_copy / "videos" / f".g3_000.tmp-{dead_pid}-0badf00d.avi"
    leftover_video.write_bytes(b"RIFF")
    rendered = _count_renders(monkeypatch)
    summary = write_dataset(tiny_dataset_copy, progress=False, **TINY)
    assert rendered == ["g3_000"] and summary.written == 1
    assert not leftover_truth.exists() and not leftover_video.exists()
    _assert_same_dataset(tiny_dataset, tiny_dataset_copy)


def test_an_interrupted_run_resumes(tiny_dataset, tiny_dataset_copy, monkeypatch):
    for take_id in ("g1_000", "g4_000"):
        (tiny_dataset_copy / "truth" / f"{take_id}.npz").unlink()
    real_render = scene.render_take

    def render_then_interrupt(spec):
        if spec.take_id == "g4_000":
            raise KeyboardInterrupt
        return real_render(spec)

    monkeypatch.setattr(scene, "render_take", render_then_interrupt)
    with pytest.raises(KeyboardInterrupt):
        write_dataset(tiny_dataset_copy, progress=False, **TINY)
    assert not read_manifest(tiny_dataset_copy)["complete"]
    assert (tiny_dataset_copy / "truth" / "g1_000.npz").exists()
    assert not (tiny_dataset_copy / "truth" / "g4_000.npz").exists()
    assert not [p for p in _files(tiny_dataset_copy) if ".tmp-" in p.name]
    monkeypatch.setattr(scene, "render_take", real_render)
    assert write_dataset(tiny_dataset_copy, progress=False, **TINY).written == 1
    assert read_manifest(tiny_dataset_copy)["complete"]
    _assert_same_dataset(tiny_dataset, tiny_dataset_copy)


def test_parallel_jobs_give_the_same_dataset(tiny_dataset, tmp_path):
    summary = write_dataset(tmp_path / "parallel", jobs=2, progress=False, **TINY)
    assert summary.written == 5
    _assert_same_dataset(tiny_dataset, tmp_path / "parallel")
    assert (tiny_dataset / "manifest.json").read_bytes() == (tmp_path / "parallel" / "manifest.json").read_bytes()


def test_same_seed_same_dataset_other_seed_other_dataset(tiny_dataset, tmp_path):
    write_dataset(tmp_path / "again", progress=False, **TINY)
    _assert_same_dataset(tiny_dataset, tmp_path / "again")

    write_dataset(tmp_path / "other", progress=False, **dict(TINY, random=0, seed=1))
    for take_id in TINY_IDS[:4]:
        frames_zero, truth_zero = load_take(tiny_dataset, take_id)
        frames_one, truth_one = load_take(tmp_path / "other", take_id)
        assert not np.array_equal(truth_zero["joint_angles"][:10], truth_one["joint_angles"][:10])
        assert not np.array_equal(frames_zero[:10], frames_one[:10])


def test_other_settings_in_the_same_folder_is_an_error(tiny_dataset_copy):
    before = _mtimes(tiny_dataset_copy)
    with pytest.raises(GestDrakeError, match=r"other settings \(seed 0 there, 5 now\).*another folder"):
        write_dataset(tiny_dataset_copy, progress=False, **dict(TINY, seed=5))
    with pytest.raises(GestDrakeError, match="per_gesture 1 there, 2 now"):
        write_dataset(tiny_dataset_copy, progress=False, **dict(TINY, per_gesture=2))
    assert _mtimes(tiny_dataset_copy) == before


def test_damaged_or_missing_files_are_clear_errors(tiny_dataset_copy):
    with pytest.raises(GestDrakeError, match="no take 'g9_000'"):
        load_take(tiny_dataset_copy, "g9_000")
    truth = tiny_dataset_copy / "truth" / "g1_000.npz"
    truth.write_bytes(truth.read_bytes()[:100])
    with pytest.raises(GestDrakeError, match="g1_000.npz is truncated or corrupt"):
        load_take(tiny_dataset_copy, "g1_000")
    (tiny_dataset_copy / "truth" / "g2_000.npz").unlink()
    with pytest.raises(GestDrakeError, match="not complete"):
        load_take(tiny_dataset_copy, "g2_000")
    video = tiny_dataset_copy / "videos" / "g3_000.avi"
    video.write_bytes(video.read_bytes()[: video.stat().st_size // 2])
    with pytest.raises(GestDrakeError, match="g3_000.avi has"):
        load_take(tiny_dataset_copy, "g3_000")
    (tiny_dataset_copy / "videos" / "g4_000.avi").unlink()
    with pytest.raises(GestDrakeError, match="g4_000.avi does not exist"):
        load_take(tiny_dataset_copy, "g4_000")


def test_manifest_errors(tmp_path, tiny_dataset_copy):
    with pytest.raises(GestDrakeError, match="not a gest-drake dataset"):
        read_manifest(tmp_path / "nowhere")
    manifest_path = tiny_dataset_copy / "manifest.json"
    manifest = json.loads(manifest_path.read_text())
    manifest_path.write_text(json.dumps(dict(manifest, version=99)))
    with pytest.raises(GestDrakeError, match="upgrade gest-drake"):
        read_manifest(tiny_dataset_copy)
    manifest_path.write_text("{ half")
    with pytest.raises(GestDrakeError, match="corrupt"):
        read_manifest(tiny_dataset_copy)


def test_a_preview_shows_each_gesture(tiny_dataset):
    preview = cv2.imread(str(tiny_dataset / "preview.png"))
    assert preview is not None
    rows = len({entry["gesture"] for entry in read_manifest(tiny_dataset)["takes"]})
    # One row per gesture (and random motion), each two-times-upscaled frames plus a 2-px separator.
    assert preview.shape[0] == rows * (2 * HEIGHT + 2)
    assert preview.shape[1] == 4 * 2 * WIDTH
