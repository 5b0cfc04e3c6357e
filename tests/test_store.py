"""Atomic writes and pickle-free array files (gest_drake.store)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from gest_drake.errors import GestDrakeError
from gest_drake.store import atomic_path, is_temp_path, load_npz, save_npz_atomic, write_json_atomic


def test_atomic_path_renames_on_success_and_keeps_extension(tmp_path):
    final = tmp_path / "clip.avi"
    with atomic_path(final) as temp:
        assert temp.parent == tmp_path and temp.suffix == ".avi" and is_temp_path(temp)
        assert not final.exists()
        temp.write_bytes(b"data")
    assert final.read_bytes() == b"data"
    assert list(tmp_path.iterdir()) == [final]


def test_atomic_path_leaves_old_file_and_no_temp_on_failure(tmp_path):
    final = tmp_path / "model.json"
    final.write_text("old")
    with pytest.raises(KeyboardInterrupt):
        with atomic_path(final) as temp:
            temp.write_text("half")
            raise KeyboardInterrupt
    assert final.read_text() == "old"
    assert list(tmp_path.iterdir()) == [final]


def test_write_json_atomic(tmp_path):
    write_json_atomic(tmp_path / "a.json", {"x": [1, 2], "y": "z"})
    assert json.loads((tmp_path / "a.json").read_text()) == {"x": [1, 2], "y": "z"}


def test_npz_round_trip_is_reproducible_and_pickle_free(tmp_path):
    arrays = dict(a=np.arange(6.0).reshape(2, 3), mask=np.eye(3, dtype=bool), fps=np.float64(30.0))
    save_npz_atomic(tmp_path / "one.npz", **arrays)
    save_npz_atomic(tmp_path / "two.npz", **arrays)
    assert (tmp_path / "one.npz").read_bytes() == (tmp_path / "two.npz").read_bytes()
    with np.load(tmp_path / "one.npz", allow_pickle=False) as loaded:
        assert sorted(loaded.files) == ["a", "fps", "mask"]
    loaded = load_npz(tmp_path / "one.npz")
    for name, value in arrays.items():
        assert np.array_equal(loaded[name], value) and loaded[name].dtype == np.asarray(value).dtype
    some = load_npz(tmp_path / "one.npz", names=("fps", "a", "absent"))
    assert list(some) == ["a", "fps"] and np.array_equal(some["a"], arrays["a"])


def test_object_arrays_are_refused(tmp_path):
    with pytest.raises(ValueError, match="'bad'"):
        save_npz_atomic(tmp_path / "x.npz", bad=np.array([{"a": 1}], dtype=object))
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("damage", ["truncate", "garbage", "missing"])
def test_load_npz_names_a_damaged_file(tmp_path, damage):
    path = tmp_path / "truth.npz"
    save_npz_atomic(path, a=np.random.default_rng(0).normal(size=(50, 50)))
    if damage == "truncate":
        path.write_bytes(path.read_bytes()[: path.stat().st_size // 2])
    elif damage == "garbage":
        path.write_bytes(b"not a zip file at all")
    else:
        path.unlink()
    with pytest.raises(GestDrakeError, match="truth.npz"):
        load_npz(path)


def test_atomic_directory_replaces_a_folder_whole_or_not_at_all(tmp_path):
    from gest_drake.store import atomic_directory

    final = tmp_path / "model"
    manifest = '{"format": "gest-drake-model"}'
    with atomic_directory(final, kind="model") as temp:
        (temp / "manifest.json").write_text(manifest)
        (temp / "a.npz").write_text("one")
    assert (final / "a.npz").read_text() == "one"
    with pytest.raises(RuntimeError):
        with atomic_directory(final, kind="model") as temp:
            (temp / "a.npz").write_text("two")
            raise RuntimeError("crash in the middle")
    assert (final / "a.npz").read_text() == "one" and sorted(p.name for p in tmp_path.iterdir()) == ["model"]
    with atomic_directory(final, kind="model") as temp:
        (temp / "manifest.json").write_text(manifest)
        (temp / "b.npz").write_text("three")
    assert sorted(p.name for p in final.iterdir()) == ["b.npz", "manifest.json"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["model"]
    # Neither a folder of another kind nor one holding a stranger's file is ever replaced.
    (final / "thesis.txt").write_text("mine")
    for kind in ("model", "report", None):
        with pytest.raises(GestDrakeError, match="thesis.txt"):
            with atomic_directory(final, kind=kind) as temp:
                (temp / "manifest.json").write_text(manifest)
    assert (final / "thesis.txt").read_text() == "mine"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["model"]
