"""Work spread over worker processes, with results in submission order (so never dependent on timing).

Workers are started with "spawn" (pydrake and the rendering back ends are not fork-safe once threads
run) and ignore Ctrl-C, which the parent handles: it drops the work not started and lets the running
items finish, each of which writes atomically.
"""

from __future__ import annotations

import concurrent.futures
import multiprocessing
import signal
import sys
from typing import Callable, Sequence


def ignore_interrupts() -> None:
    """Worker initialiser: Ctrl-C reaches the whole process group; only the parent should act on it."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


class ProcessPool:
    """``jobs`` worker processes, or direct calls in this process when ``jobs`` is 1.

    Use as a context manager; :meth:`map` may be called several times (the workers are reused).
    """

    def __init__(self, jobs: int):
        self.jobs = jobs
        self._executor = None
        if jobs > 1:
            context = multiprocessing.get_context("spawn")
            self._executor = concurrent.futures.ProcessPoolExecutor(max_workers=jobs, mp_context=context,
                                                                    initializer=ignore_interrupts)

    def map(self, function: Callable, argument_lists: Sequence[tuple], progress: bool = False, desc: str = "",
            unit: str = "it") -> list:
        """``[function(*arguments) for arguments in argument_lists]``, in parallel, with a progress bar on
        stderr; the first exception of a worker is raised here."""
        from tqdm import tqdm

        bar = tqdm(total=len(argument_lists), desc=desc, unit=unit, disable=not progress, file=sys.stderr)
        try:
            if self._executor is None:
                out = []
                for arguments in argument_lists:
                    out.append(function(*arguments))
                    bar.update()
                return out
            futures = [self._executor.submit(function, *arguments) for arguments in argument_lists]
            for future in concurrent.futures.as_completed(futures):
                future.result()
                bar.update()
            return [future.result() for future in futures]
        finally:
            bar.close()

    def close(self) -> None:
        """Drops the work not started and waits for the running items."""
        if self._executor is not None:
            self._executor.shutdown(wait=True, cancel_futures=True)

    def __enter__(self) -> "ProcessPool":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def map_in_processes(function: Callable, argument_lists: Sequence[tuple], jobs: int, progress: bool = False,
                     desc: str = "", unit: str = "it") -> list:
    """One :meth:`ProcessPool.map` over at most ``min(jobs, len(argument_lists))`` workers."""
    with ProcessPool(max(1, min(jobs, len(argument_lists)))) as pool:
        return pool.map(function, argument_lists, progress, desc, unit)
