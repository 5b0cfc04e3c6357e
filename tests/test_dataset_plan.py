"""Planning and checking a dataset's arguments (no rendering)."""

from __future__ import annotations

import pytest

from gest_drake.demonstrator.dataset import parse_size, plan_dataset, write_dataset
from gest_drake.demonstrator.take import take_seed
from gest_drake.errors import InvalidArgument


def test_plan_follows_the_paper_split():
    takes = plan_dataset()  # the paper: 35 per gesture, 12 for training
    assert len(takes) == 4 * 35
    for gesture in (1, 2, 3, 4):
        mine = [spec for spec in takes if spec.gesture == gesture]
        assert [spec.take_id for spec in mine] == [f"g{gesture}_{i:03d}" for i in range(35)]
        assert [spec.split for spec in mine] == ["train"] * 12 + ["validation"] * 23
        assert [spec.seed for spec in mine] == [take_seed(0, gesture, i) for i in range(35)]
    assert all((spec.width, spec.height, spec.fps) == (160, 120, 30.0) for spec in takes)


def test_plan_random_takes_and_options():
    takes = plan_dataset(per_gesture=2, train_per_gesture=1, random=3, seed=7, size="80x60", fps=15, glove=True)
    assert [spec.take_id for spec in takes][-3:] == ["random_000", "random_001", "random_002"]
    assert all(spec.gesture == "random" and spec.split == "validation" for spec in takes[-3:])
    assert all((spec.width, spec.height, spec.fps, spec.glove) == (80, 60, 15.0, True) for spec in takes)


def test_takes_do_not_depend_on_how_many_there_are():
    assert plan_dataset(per_gesture=2, train_per_gesture=1)[0] == plan_dataset(per_gesture=5, train_per_gesture=1)[0]
    assert plan_dataset(seed=1)[0] != plan_dataset(seed=2)[0]


@pytest.mark.parametrize("size", ["0x0", "abc", "160x", "-1x5", "1.5x2", (160,), (0, 120), (160.0, 120)])
def test_bad_sizes(size):
    with pytest.raises(InvalidArgument) as caught:
        parse_size(size)
    assert caught.value.argument == "size"


@pytest.mark.parametrize("kwargs, argument", [
    (dict(per_gesture=0), "per_gesture"),
    (dict(per_gesture=-1), "per_gesture"),
    (dict(per_gesture=3, train_per_gesture=4), "train_per_gesture"),
    (dict(train_per_gesture=-1), "train_per_gesture"),
    (dict(random=-1), "random"),
    (dict(seed=-1), "seed"),
    (dict(fps=0), "fps"),
    (dict(fps=float("nan")), "fps"),
    (dict(jobs=0), "jobs"),
    (dict(size="0x0"), "size"),
])
def test_bad_arguments_write_nothing(tmp_path, kwargs, argument):
    out_dir = tmp_path / "out"
    with pytest.raises(InvalidArgument) as caught:
        write_dataset(out_dir, progress=False, **kwargs)
    assert caught.value.argument == argument
    assert not out_dir.exists()


def test_output_that_is_or_is_under_a_file(tmp_path):
    a_file = tmp_path / "file.txt"
    a_file.write_text("x")
    for out_dir in (a_file, a_file / "sub", a_file / "sub" / "deeper"):
        with pytest.raises(InvalidArgument, match="file.txt is a file"):
            write_dataset(out_dir, progress=False)
    assert a_file.read_text() == "x"
