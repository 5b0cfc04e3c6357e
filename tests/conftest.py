"""Shared fixtures: one tiny rendered dataset per test session (rendering is the slow part), and where
the real clips are; and what makes the suite safe and quick on several pytest-xdist workers (README, Tests:
`pytest -q -n 2 --dist loadgroup`):

- The rendered datasets (``tiny_dataset``, ``small_dataset``) are rendered once per run, not once per worker:
  the first worker to need one renders it under a lock in the run's own temporary folder (shared by its
  workers, new for every run) and the others wait for it and read it (it is read-only for tests).
- A test that uses a module-scoped fixture (a Dask cluster, a dataset rendered for one file, a trained
  model) is put in its module's xdist group, so that the fixture is built once, in one worker
  (``--dist loadgroup``; with another ``--dist`` the tests still pass, building such fixtures per worker).

Every test is independent of which worker runs it and of the order: each worker is its own process (its
own OpenCV thread setting, environment, current folder), temporary files are under ``tmp_path``, servers
listen on free ports of 127.0.0.1 (Dask) or find a free one (Meshcat), process pools are the test's own."""

from __future__ import annotations

import contextlib
import importlib.util
import os
import shutil
from pathlib import Path
from typing import Callable, Iterator

import numpy as np
import pytest

# Set by pytest-xdist in its worker processes ("gw0", "gw1", ...); absent in a plain `pytest` run.
XDIST_WORKER_ENV = "PYTEST_XDIST_WORKER"


def pytest_collection_modifyitems(config, items):
    """On an xdist worker: every test that uses a module-, class- or package-scoped fixture goes into its
    module's group (``--dist loadgroup`` runs a group's tests in one worker, so the fixture is built once)."""
    if not os.environ.get(XDIST_WORKER_ENV):
        return
    for item in items:
        info = getattr(item, "_fixtureinfo", None)
        if info is None:
            continue
        scopes = {definition.scope for name in info.names_closure for definition in info.name2fixturedefs.get(name, ())}
        if scopes & {"module", "class", "package"}:
            item.add_marker(pytest.mark.xdist_group(item.nodeid.split("::", 1)[0]))


@contextlib.contextmanager
def _run_lock(path: Path):
    """An exclusive lock on ``path`` (a lock file) between this run's worker processes."""
    import fcntl

    with open(path, "a") as handle:
        fcntl.flock(handle, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(handle, fcntl.LOCK_UN)


def built_once_per_run(tmp_path_factory, name: str, build: Callable[[Path], None]) -> Path:
    """A folder that ``build(folder)`` fills, made once per pytest run: in a plain run, a new temporary folder;
    on xdist workers, ``<the run's base temporary folder>/name``, built by the first worker that asks (under a
    lock) and reused by the others. A build that failed or was cut short is started again from scratch.
    The folder is shared: tests must not change it."""
    if not os.environ.get(XDIST_WORKER_ENV):
        folder = tmp_path_factory.mktemp(name)
        build(folder)
        return folder
    root = tmp_path_factory.getbasetemp().parent  # the run's base folder: each worker's basetemp is under it
    folder, complete = root / name, root / f"{name}.complete"
    with _run_lock(root / f"{name}.lock"):
        if not complete.exists():
            shutil.rmtree(folder, ignore_errors=True)
            folder.mkdir()
            build(folder)
            complete.touch()
    return folder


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


def _folder_state(folder: Path) -> dict:
    """Every path under ``folder``: a file's size and modification time (ns), a folder's None."""
    return {str(path.relative_to(folder)): (path.stat().st_size, path.stat().st_mtime_ns) if path.is_file() else None
            for path in sorted(folder.rglob("*"))}


def _kept_unchanged(folder: Path, instead: str):
    """Yields ``folder`` for a session fixture's tests, then fails the run if any of them changed it (files
    added, removed or written): the folder is shared by every test and, on xdist, by every worker."""
    before = _folder_state(folder)
    yield folder
    assert _folder_state(folder) == before, f"a test changed the shared folder {folder} (use {instead})"


@pytest.fixture(scope="session")
def tiny_dataset(tmp_path_factory) -> Iterator[Path]:
    """A complete tiny dataset, rendered once; tests must not modify it (use ``tiny_dataset_copy``)."""
    if not renderer_available():
        pytest.skip("gest_drake.demonstrator.scene (the renderer) does not exist yet")
    from gest_drake.demonstrator.dataset import write_dataset

    folder = built_once_per_run(tmp_path_factory, "tiny", lambda folder: write_dataset(
        folder / "dataset", progress=False, **TINY)) / "dataset"
    yield from _kept_unchanged(folder, "tiny_dataset_copy")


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
def small_dataset(tmp_path_factory) -> Iterator[Path]:
    """A complete small dataset at 160 x 120; tests must not modify it."""
    from gest_drake.demonstrator.dataset import write_dataset

    folder = built_once_per_run(tmp_path_factory, "small", lambda folder: write_dataset(
        folder / "dataset", progress=False, **SMALL)) / "dataset"
    yield from _kept_unchanged(folder, "a copy")


@pytest.fixture(scope="session")
def small_model(small_dataset, tmp_path_factory):
    """A default-preset model trained on ``small_dataset``, saved in its own folder (read-only for tests).
    Trained in each xdist worker that needs it (a few seconds: the rendering is what ``small_dataset`` shares),
    so that every worker's is the trained object itself, not one loaded from a folder."""
    from gest_drake.training import train_model

    folder = tmp_path_factory.mktemp("model") / "model"
    model, _ = train_model(small_dataset, folder, preset="default", progress=False)
    for _ in _kept_unchanged(folder, "a copy of model.folder"):
        yield model


def circling_hand(frames: int, fps: float, radius_x: float, radius_y: float, area: float) -> np.ndarray:
    """(frames, 4) hand_state rows of a hand circling the image centre once a second, counterclockwise
    (found, x = radius_x cos, y = radius_y sin, area): a synthetic gesture to feed a classifier system."""
    t = np.arange(frames) / fps
    return np.column_stack([np.ones(frames), radius_x * np.cos(2 * np.pi * t), radius_y * np.sin(2 * np.pi * t),
                            np.full(frames, float(area))])


def feed_classifier(system, context, fps: float, hand: np.ndarray, v1_mt: np.ndarray, histogram: np.ndarray,
                    body: np.ndarray | None = None) -> list[np.ndarray]:
    """Plays per-frame inputs into a gest_drake.systems.recognition.GestureClassifier (``hand_state``,
    ``v1_mt``, ``histogram`` and, when given, ``body``; frame k fixed, then the simulation advanced to
    (k + 0.5) / fps); returns the ``pulses`` output after each frame."""
    from pydrake.common.value import AbstractValue
    from pydrake.systems.analysis import Simulator

    simulator = Simulator(system, context)
    pulses = []
    for k in range(len(hand)):
        system.GetInputPort("hand_state").FixValue(context, hand[k])
        system.GetInputPort("v1_mt").FixValue(context, AbstractValue.Make(v1_mt[k]))
        system.GetInputPort("histogram").FixValue(context, histogram[k])
        if body is not None:
            system.GetInputPort("body").FixValue(context, body[k])
        simulator.AdvanceTo((k + 0.5) / fps)
        pulses.append(system.GetOutputPort("pulses").Eval(context).copy())
    return pulses
