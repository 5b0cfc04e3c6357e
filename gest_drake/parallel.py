"""Work spread over worker processes, with results in submission order (so never dependent on timing).

Workers are started with "spawn" (pydrake and the rendering back ends are not fork-safe once threads
run) and ignore Ctrl-C, which the parent handles: it drops the work not started and lets the running
items finish, whose results it still hands on (the parent writes the files, atomically). The same
interface on a Dask cluster: gest_drake.cluster. Workers die with their parent, however it ends (SIGKILL
included): on Linux the kernel kills them (PR_SET_PDEATHSIG), elsewhere a watchdog thread in each worker
exits it within half a second of seeing its parent gone.
"""

from __future__ import annotations

import concurrent.futures
import ctypes
import multiprocessing
import os
import signal
import sys
import threading
import time
from typing import Callable, Sequence

_PR_SET_PDEATHSIG = 1  # linux/prctl.h
PARENT_POLL_S = 0.5
# How many times one map replaces a pool broken by a dead worker before giving up.
MAX_POOL_RESTARTS = 3


def available_memory_bytes() -> int | None:
    """Memory available to new work (Linux: /proc/meminfo MemAvailable), or None where unknown."""
    try:
        with open("/proc/meminfo", encoding="ascii") as info:
            for line in info:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    return None


def ignore_interrupts() -> None:
    """Ctrl-C reaches the whole process group; only the parent should act on it."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def die_with_parent(parent_pid: int) -> None:
    """Makes this process exit when ``parent_pid`` (its parent) ends, even by SIGKILL.

    Linux: the kernel sends SIGKILL when the parent dies (prctl PR_SET_PDEATHSIG, through ctypes). Every
    system: a daemon thread polls the parent pid (a process whose parent dies is re-parented) and exits
    at once; it also covers a parent that died before this ran.
    """
    if sys.platform.startswith("linux"):
        try:
            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(_PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0)
        except (OSError, AttributeError):
            pass  # the watchdog below still works
    if os.getppid() != parent_pid:
        os._exit(1)

    def watch() -> None:
        while True:
            time.sleep(PARENT_POLL_S)
            if os.getppid() != parent_pid:
                os._exit(1)

    threading.Thread(target=watch, name="gest-drake-parent-watch", daemon=True).start()


def _init_worker(parent_pid: int) -> None:
    ignore_interrupts()
    die_with_parent(parent_pid)


class ProcessPool:
    """``jobs`` worker processes, or direct calls in this process when ``jobs`` is 1.

    Use as a context manager; :meth:`map` may be called several times (the workers are reused). The
    workers share this machine's file system (``remote`` is False: tasks may carry paths). A worker that
    dies (killed, out of memory) breaks the pool: a new pool takes over the unfinished tasks, up to
    :data:`MAX_POOL_RESTARTS` times per map (the tasks are pure, so the results are the same).
    """

    remote = False

    def __init__(self, jobs: int):
        self.jobs = jobs
        self._executor = self._new_executor() if jobs > 1 else None

    @property
    def workers(self) -> int:
        return self.jobs

    def _new_executor(self):
        context = multiprocessing.get_context("spawn")
        return concurrent.futures.ProcessPoolExecutor(max_workers=self.jobs, mp_context=context,
                                                      initializer=_init_worker, initargs=(os.getpid(),))

    def map(self, function: Callable, argument_lists: Sequence[tuple], progress: bool = False, desc: str = "",
            unit: str = "it", shared: dict | None = None, on_result: Callable | None = None) -> list:
        """``[function(*arguments, **shared) for arguments in argument_lists]``, in parallel, with a progress
        bar on stderr; the first exception of a task is raised here (the tasks not started are dropped).

        Args:
            shared: keyword arguments given to every call (sent to the workers with each task).
            on_result: ``on_result(index, result)`` is called here as each result arrives (in completion
                order); what it returns stands in the returned list for that result.
        """
        from gest_drake.progress import progress_bar

        shared = shared or {}
        bar = progress_bar(total=len(argument_lists), desc=desc, unit=unit, disable=not progress)
        results: list = [None] * len(argument_lists)
        reported: set[int] = set()

        def done(index: int, value) -> None:
            results[index] = on_result(index, value) if on_result is not None else value
            reported.add(index)
            bar.update()

        try:
            if self._executor is None:
                for index, arguments in enumerate(argument_lists):
                    done(index, function(*arguments, **shared))
                return results
            for attempt in range(MAX_POOL_RESTARTS + 1):
                todo = [i for i in range(len(argument_lists)) if i not in reported]
                futures = {self._executor.submit(function, *argument_lists[i], **shared): i for i in todo}
                try:
                    for future in concurrent.futures.as_completed(futures):
                        done(futures[future], future.result())
                    return results
                except concurrent.futures.process.BrokenProcessPool:
                    if attempt == MAX_POOL_RESTARTS:
                        raise
                except KeyboardInterrupt:
                    # Ctrl-C: the tasks not started are dropped, the running ones finish and are reported
                    # (their results written by on_result), then the interrupt goes on.
                    for future in futures:
                        future.cancel()
                    for future, index in futures.items():
                        if index not in reported and not future.cancelled() and future.exception() is None:
                            done(index, future.result())
                    raise
                # A worker died, and every unfinished task of the pool with it: keep what finished, and
                # hand the rest to a new pool.
                for future, index in futures.items():
                    if index not in reported and future.done() and not future.cancelled() \
                            and future.exception() is None:
                        done(index, future.result())
                self._executor.shutdown(wait=False, cancel_futures=True)
                self._executor = self._new_executor()
            return results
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
                     desc: str = "", unit: str = "it", shared: dict | None = None,
                     on_result: Callable | None = None) -> list:
    """One :meth:`ProcessPool.map` over at most ``min(jobs, len(argument_lists))`` workers."""
    with ProcessPool(max(1, min(jobs, len(argument_lists)))) as pool:
        return pool.map(function, argument_lists, progress, desc, unit, shared, on_result)
