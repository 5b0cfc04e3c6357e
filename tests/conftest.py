"""Shared fixtures: one tiny rendered dataset per test session (rendering is the slow part), and where
the real clips are."""

from __future__ import annotations

import importlib.util
import shutil
from pathlib import Path

import pytest

# The real labelled clips (folders dynamic-gestures/, more-people/): the folder this variable names, else
# ../shared/data/real beside the checkout. Tests that need them skip, saying where they looked.
REAL_DATA_ENV = "GEST_DRAKE_REAL_DATA"


def real_data_root() -> Path:
    """The folder of the real clips: $GEST_DRAKE_REAL_DATA, or ../shared/data/real beside the checkout."""
    from gest_drake.realclips import real_data_dir  # the one definition, shared with `bench tracker-real`

    return real_data_dir()


def real_data_missing(relative: str) -> str:
    """The skip reason when ``relative`` (e.g. "dynamic-gestures") is not under :func:`real_data_root`."""
    return (f"real clips not found at {real_data_root() / relative} (set {REAL_DATA_ENV} to the folder "
            "holding dynamic-gestures/)")

# Five takes (one per gesture and one random) at a small size: a few seconds to render.
TINY = dict(per_gesture=1, train_per_gesture=1, random=1, size=(64, 48))
TINY_IDS = ["g1_000", "g2_000", "g3_000", "g4_000", "random_000"]


def renderer_available() -> bool:
    """True once gest_drake.demonstrator.scene exists (then its import errors must surface, not skip)."""
    return importlib.util.find_spec("gest_drake.demonstrator.scene") is not None


@pytest.fixture(scope="session")
def tiny_dataset(tmp_path_factory) -> Path:
    """A complete tiny dataset, rendered once; tests must not modify it (use ``tiny_dataset_copy``)."""
    if not renderer_available():
        pytest.skip("gest_drake.demonstrator.scene (the renderer) does not exist yet")
    from gest_drake.demonstrator.dataset import write_dataset

    out_dir = tmp_path_factory.mktemp("tiny") / "dataset"
    write_dataset(out_dir, progress=False, **TINY)
    return out_dir


@pytest.fixture
def tiny_dataset_copy(tiny_dataset, tmp_path) -> Path:
    """A private copy of the tiny dataset (file times preserved) that a test may change."""
    copy = tmp_path / "dataset"
    shutil.copytree(tiny_dataset, copy)
    return copy


# Two takes per gesture at the paper's 160 x 120 (one to train on, one to validate): about 10 s to
# render, enough to train a model that the imitation tests can run.
SMALL = dict(per_gesture=2, train_per_gesture=1, random=0)


@pytest.fixture(scope="session")
def small_dataset(tmp_path_factory) -> Path:
    """A complete small dataset at 160 x 120; tests must not modify it."""
    from gest_drake.demonstrator.dataset import write_dataset

    out_dir = tmp_path_factory.mktemp("small") / "dataset"
    write_dataset(out_dir, progress=False, **SMALL)
    return out_dir


@pytest.fixture(scope="session")
def small_model(small_dataset, tmp_path_factory):
    """A default-preset model trained on ``small_dataset``, saved in its own folder (read-only for tests)."""
    from gest_drake.training import train_model

    folder = tmp_path_factory.mktemp("model") / "model"
    model, _ = train_model(small_dataset, folder, preset="default", progress=False)
    return model
