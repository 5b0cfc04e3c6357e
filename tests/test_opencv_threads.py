"""gest_drake.core.opencv_threads: the per-frame cores run OpenCV on one thread and leave the caller's
setting as it was."""

from __future__ import annotations

import cv2
import pytest

from gest_drake.core.opencv_threads import single_threaded


@single_threaded
def _threads_inside() -> int:
    return cv2.getNumThreads()


@single_threaded
def _fails() -> None:
    raise RuntimeError("inside")


@pytest.fixture
def two_threads():
    previous = cv2.getNumThreads()
    cv2.setNumThreads(2)
    yield
    cv2.setNumThreads(previous)


def test_one_thread_inside_and_the_setting_restored(two_threads) -> None:
    assert cv2.getNumThreads() == 2
    assert _threads_inside() == 1
    assert cv2.getNumThreads() == 2


def test_restored_when_the_function_raises(two_threads) -> None:
    with pytest.raises(RuntimeError, match="inside"):
        _fails()
    assert cv2.getNumThreads() == 2


def test_the_cores_use_it() -> None:
    from gest_drake.core.flow import affine_flow_status
    from gest_drake.core.hand import HandTracker

    assert HandTracker.step.__wrapped__ is not None
    assert affine_flow_status.__wrapped__ is not None
