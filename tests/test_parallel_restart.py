"""The local process pool (gest_drake.parallel.ProcessPool) survives a worker that dies mid-task: a new
pool runs the unfinished tasks, and the results are the same, in order."""

from __future__ import annotations

import os
import signal
from pathlib import Path

import pytest

from gest_drake.parallel import MAX_POOL_RESTARTS, ProcessPool


def _square_or_die(value: int, marker: str, victim: int) -> int:
    """value ** 2; task ``victim`` SIGKILLs its own worker the first time it runs (``marker`` records it)."""
    if value == victim and not Path(marker).exists():
        Path(marker).write_text("died once\n")
        os.kill(os.getpid(), signal.SIGKILL)
    return value * value


def _always_die(value: int) -> int:
    os.kill(os.getpid(), signal.SIGKILL)
    return value


def test_a_killed_worker_is_replaced_and_its_task_runs_again(tmp_path):
    marker = tmp_path / "died"
    arrived = []
    with ProcessPool(2) as pool:
        results = pool.map(_square_or_die, [(value,) for value in range(8)], shared=dict(marker=str(marker), victim=3),
                           on_result=lambda index, value: arrived.append(index) or value)
    assert marker.exists()  # the worker did die
    assert results == [value * value for value in range(8)]
    assert sorted(arrived) == list(range(8))  # every result reported once


def test_a_task_that_always_kills_its_worker_fails_the_map():
    from concurrent.futures.process import BrokenProcessPool

    assert MAX_POOL_RESTARTS >= 1
    with ProcessPool(2) as pool:
        with pytest.raises(BrokenProcessPool):
            pool.map(_always_die, [(1,), (2,)])
