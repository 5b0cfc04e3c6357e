"""Where the parallel work of ``dataset``, ``train`` and ``evaluate`` runs: this process, a local pool of
worker processes, or the workers of a Dask cluster (dask.distributed), behind one interface.

:func:`open_executor` picks from the command line's ``--jobs N`` and ``--scheduler ADDRESS`` (or
$GEST_DRAKE_SCHEDULER):

- no scheduler, ``jobs`` 1: every task in this process;
- no scheduler, ``jobs`` N: N local worker processes (gest_drake.parallel.ProcessPool). A local Dask
  cluster of N workers gives the same results; it is not the default because it was measured slower on
  small runs (README, "Scaling out": it starts in seconds more, and every task's data goes through its
  scheduler);
- a scheduler: :class:`DaskExecutor`, the workers of an existing cluster, on this machine or others.

Every executor has the same :meth:`map`: results in submission order whatever ran them, an optional
``on_result`` called in this process as each result arrives, keyword arguments ``shared`` by every task
(a Dask cluster receives them once). The tasks are plain functions of plain data that return results and
write nothing; the client alone writes files (atomically, gest_drake.store). Dask workers may not share
the client's file system (``remote`` is True): tasks carry the bytes of the files they read
(:func:`file_payload`, :func:`folder_payload`) instead of paths. Since every task is pure and seeded on its
own, the results are bit for bit those of one process.

Faults: a Dask worker that dies in the middle of a task (killed, out of memory, its machine gone) has its
tasks run again on the others (the scheduler's own rescheduling; a task that kills
``distributed.scheduler.allowed-failures`` + 1 workers in turn fails the run), and the local pool replaces
itself (ProcessPool). Ctrl-C in the client cancels the cluster's tasks; what was written is complete.
"""

from __future__ import annotations

import contextlib
import hashlib
import logging
import os
import socket
import sys
import tempfile
import uuid
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Iterator, Sequence

from gest_drake.errors import GestDrakeError, InvalidArgument

SCHEDULER_ENV = "GEST_DRAKE_SCHEDULER"
# Seconds to reach the scheduler, and to wait for its first worker.
CONNECT_TIMEOUT_S = 10.0
WORKER_WAIT_S = 60.0
# Tasks in flight per worker thread: enough to keep every worker busy between two results, few enough
# that the client holds the data of a handful of tasks at a time (videos' bytes, say), however many.
TASKS_PER_THREAD = 2
# What must match between the client and every worker for the same bits (distributions' versions).
_SAME_VERSIONS = ("gest-drake", "numpy", "scipy", "opencv-python-headless", "drake")


class DaskExecutor:
    """The workers of a Dask cluster, through a ``distributed.Client`` connected to its scheduler.

    Args:
        address: the scheduler's address (``tcp://HOST:PORT``; ``HOST:PORT`` means tcp).
        announce: print the cluster's dashboard address (when it has one) on stderr, one line.

    Raises:
        InvalidArgument: (``scheduler``) nothing answers at ``address``, it is no address, or the cluster
            has no worker after :data:`WORKER_WAIT_S` seconds.
        GestDrakeError: a worker cannot import gest-drake or runs other versions than this process
            (the same bits need the same versions).
    """

    remote = True

    def __init__(self, address: str, announce: bool = True):
        from distributed import Client

        self.address = check_scheduler_address(address)
        try:
            self.client = Client(self.address, timeout=CONNECT_TIMEOUT_S, set_as_default=False)
        except (OSError, ValueError, TimeoutError) as error:
            raise InvalidArgument("scheduler", f"{address}: no Dask scheduler answers there ({error})") from None
        try:
            self._wait_for_workers()
            self._check_workers()
        except BaseException:
            self.client.close()
            raise
        if announce:
            dashboard = self.dashboard
            if dashboard:
                print(f"gest-drake: Dask dashboard at {dashboard}", file=sys.stderr, flush=True)

    @property
    def dashboard(self) -> str | None:
        """The scheduler's dashboard address, or None when it runs none (--no-dashboard, or no bokeh there)."""
        if "dashboard" not in self.client.scheduler_info().get("services", {}):
            return None

        def has_bokeh() -> bool:  # sent by value: the scheduler need not have gest-drake
            import importlib.util

            return importlib.util.find_spec("bokeh") is not None

        try:
            if not self.client.run_on_scheduler(has_bokeh):
                return None
        except Exception:  # a scheduler that refuses to run functions: show the link anyway
            pass
        return self.client.dashboard_link

    @property
    def workers(self) -> int:
        """Worker threads of the cluster now (it may grow or shrink while it works)."""
        return max(1, sum(self.client.nthreads().values()))

    def _wait_for_workers(self) -> None:
        try:
            self.client.wait_for_workers(1, timeout=WORKER_WAIT_S)
        except TimeoutError:
            raise InvalidArgument("scheduler", f"{self.address}: the scheduler has no worker after "
                                               f"{WORKER_WAIT_S:g} s; start some with `dask worker {self.address}`"
                                  ) from None

    def _check_workers(self) -> None:
        try:
            seen = self.client.run(worker_versions)
        except (ImportError, AttributeError) as error:
            raise GestDrakeError(f"a worker of {self.address} cannot run gest-drake ({error}); install gest-drake "
                                 "on every worker") from None
        mine = worker_versions()
        for worker, versions in sorted(seen.items()):
            different = [f"{name} {versions.get(name)} there, {mine[name]} here" for name in mine
                         if versions.get(name) != mine[name]]
            if different:
                raise GestDrakeError(f"worker {worker} of {self.address} runs other versions ({', '.join(different)}); "
                                     "the same results need the same versions on every worker")

    def map(self, function: Callable, argument_lists: Sequence[tuple], progress: bool = False, desc: str = "",
            unit: str = "it", shared: dict | None = None, on_result: Callable | None = None) -> list:
        """See gest_drake.parallel.ProcessPool.map. ``shared`` is sent to the workers once (scattered to
        all); tasks are submitted a few per worker thread at a time, so the client holds the data of those
        only; on any exception or Ctrl-C the cluster's tasks of this map are cancelled."""
        from distributed import as_completed

        from gest_drake.progress import progress_bar

        client = self.client
        count = len(argument_lists)
        results: list = [None] * count
        token = uuid.uuid4().hex[:12]
        name = getattr(function, "__name__", "task").strip("_")
        bar = progress_bar(total=count, desc=desc, unit=unit, disable=not progress)
        # In a list: scatter would send a dict's values one by one.
        shared_futures = {key: client.scatter([value], broadcast=True, hash=False)[0]
                          for key, value in (shared or {}).items()}
        running: dict = {}
        submitted = 0

        def submit():
            nonlocal submitted
            future = client.submit(_in_worker, function, *argument_lists[submitted],
                                   key=f"{name}-{token}-{submitted}", pure=False, **shared_futures)
            running[future.key] = (submitted, future)
            submitted += 1
            return future

        try:
            window = max(2, TASKS_PER_THREAD * self.workers)
            queue = as_completed([submit() for _ in range(min(window, count))], loop=client.loop)
            for future in queue:
                index, _ = running.pop(future.key)
                value = self._result(future, desc or name)
                future.release()
                results[index] = on_result(index, value) if on_result is not None else value
                bar.update()
                if submitted < count:
                    queue.add(submit())
            return results
        except BaseException:
            client.cancel([future for _, future in running.values()], force=True)
            raise
        finally:
            bar.close()
            for future in shared_futures.values():
                future.release()

    def _result(self, future, what: str):
        """The future's result; the cluster's own failures (not the task's) as one-line errors."""
        import concurrent.futures

        from distributed import KilledWorker

        try:
            return future.result()
        except KilledWorker as error:
            raise GestDrakeError(f"{what}: the workers running one task died one after the other ({error}); out "
                                 "of memory? what was written so far is complete") from None
        except concurrent.futures.CancelledError:
            raise GestDrakeError(f"{what}: the Dask cluster at {self.address} dropped the work (its scheduler "
                                 "gone?); what was written so far is complete: run the command again") from None

    def close(self) -> None:
        self.client.close()

    def __enter__(self) -> "DaskExecutor":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


_WORKER_READY = False
# glibc's mallopt parameters, and the values its dynamic thresholds grow to on 64-bit systems.
_M_TRIM_THRESHOLD, _M_MMAP_THRESHOLD = -1, -3
_MMAP_THRESHOLD_BYTES = 32 * 2**20


def _in_worker(function: Callable, *arguments, **keywords):
    """Runs a task in a Dask worker, setting the worker process up for gest-drake's tasks first (once).

    Dask's nanny starts workers with MALLOC_TRIM_THRESHOLD_=65536 (distributed.nanny.pre-spawn-environ),
    which also turns off glibc's dynamic mmap threshold: every frame-sized buffer is then mapped and
    unmapped afresh. Measured on 4 takes rendered in one process: 17.2-19.7 s with it, 13.9-15.3 s with
    the thresholds set back to glibc's 64-bit ceilings (below), 16.4-16.7 s without the variable.
    """
    global _WORKER_READY
    if not _WORKER_READY:
        _WORKER_READY = True
        if os.environ.get("MALLOC_TRIM_THRESHOLD_") and sys.platform.startswith("linux"):
            import ctypes

            with contextlib.suppress(OSError, AttributeError):
                libc = ctypes.CDLL(None)
                libc.mallopt(_M_MMAP_THRESHOLD, _MMAP_THRESHOLD_BYTES)
                libc.mallopt(_M_TRIM_THRESHOLD, 2 * _MMAP_THRESHOLD_BYTES)
    return function(*arguments, **keywords)


def worker_versions() -> dict:
    """The versions that decide the bits of a result, where this runs (the client or a worker)."""
    from importlib import metadata

    versions = {"python": ".".join(str(v) for v in sys.version_info[:3])}
    for distribution in _SAME_VERSIONS:
        try:
            versions[distribution] = metadata.version(distribution)
        except metadata.PackageNotFoundError:
            versions[distribution] = None
    return versions


def check_scheduler_address(address: str) -> str:
    """``address`` as Dask spells it (``tcp://`` added when no scheme is given), refused with a one-line
    error naming ``scheduler`` when it is no address, or when nothing listens at a tcp one."""
    from distributed.comm import parse_address
    from distributed.comm.addressing import parse_host_port, unparse_address

    from distributed.comm.registry import backends

    text = str(address).strip()
    try:
        scheme, location = parse_address(text)
        if scheme not in backends:
            raise ValueError(f"unknown scheme {scheme!r}; Dask knows {', '.join(sorted(backends))}")
        host, port = parse_host_port(location) if scheme in ("tcp", "tls") else (None, None)
    except (ValueError, TypeError) as error:
        raise InvalidArgument("scheduler", f"{address!r} is not a Dask scheduler address such as "
                                           f"tcp://127.0.0.1:8786 ({error})") from None
    if scheme == "tcp":  # a quick answer for the common mistakes: a wrong port, a scheduler not started
        try:
            socket.create_connection((host, port), timeout=CONNECT_TIMEOUT_S).close()
        except OSError as error:
            raise InvalidArgument("scheduler", f"{text}: no Dask scheduler answers there ({error.strerror or error})"
                                  ) from None
    return unparse_address(scheme, location)


def open_executor(jobs: int = 1, scheduler: str | None = None, announce: bool = True):
    """The executor for ``jobs`` local workers, or for the cluster of ``scheduler`` when given (``jobs`` is
    then ignored: the cluster has its own workers). Use it as a context manager.

    Raises:
        InvalidArgument: a bad ``jobs`` or ``scheduler`` (see :class:`DaskExecutor`).
    """
    if scheduler:
        return DaskExecutor(scheduler, announce=announce)
    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
        raise InvalidArgument("jobs", f"must be an integer >= 1, not {jobs!r}")
    from gest_drake.parallel import ProcessPool

    return ProcessPool(jobs)  # jobs == 1: every task in this process, one after the other


@contextlib.contextmanager
def executor_for(executor=None, jobs: int = 1, scheduler: str | None = None, announce: bool = True,
                 tasks: int | None = None) -> Iterator:
    """``executor`` when given (left open), else a new one from ``jobs`` and ``scheduler`` (closed on exit);
    a local pool gets at most ``tasks`` workers."""
    if executor is not None:
        yield executor
        return
    if tasks is not None and not scheduler and isinstance(jobs, int) and not isinstance(jobs, bool):
        jobs = max(1, min(jobs, tasks))
    with open_executor(jobs, scheduler, announce) as new:
        yield new


# ------------------------------------------------------------------------------------------- payloads

@dataclass(frozen=True)
class FileData:
    """A file's bytes, sent to a worker in place of its path; ``name`` is the client's path, for messages."""

    name: str
    data: bytes


class _FileOnClient:
    """A path whose file is read only when the task is sent (pickled), so the client holds the bytes of
    the tasks in flight only; it arrives as :class:`FileData`."""

    def __init__(self, path: Path):
        self.path = path

    def __reduce__(self):
        return FileData, (str(self.path), self.path.read_bytes())


def file_payload(path: os.PathLike | str, executor):
    """What a task needs to read the file at ``path``: the path itself for workers on this machine, its
    bytes (read when the task is sent) for a cluster's."""
    return _FileOnClient(Path(path)) if getattr(executor, "remote", False) else str(path)


@contextlib.contextmanager
def local_file(payload) -> Iterator[Path]:
    """The path of a :func:`file_payload` in the worker: the path itself, or the bytes written to a
    temporary file of the worker's own (removed after the block), under the file's own name."""
    if isinstance(payload, _FileOnClient):
        yield payload.path
        return
    if not isinstance(payload, FileData):
        yield Path(payload)
        return
    with tempfile.TemporaryDirectory(prefix="gest-drake-") as folder:
        path = Path(folder) / Path(payload.name).name
        path.write_bytes(payload.data)
        try:
            yield path
        except GestDrakeError as error:  # name the client's file, not the temporary copy
            raise type(error)(*[str(arg).replace(str(path), payload.name) for arg in error.args]) from None


@dataclass(frozen=True)
class FolderData:
    """Files of a folder (name, bytes), sent to a worker in place of the folder's path; ``name`` is the
    client's path, for messages; ``digest`` identifies the content (for a worker's caches)."""

    name: str
    files: tuple  # (file name, bytes) pairs
    digest: str


def folder_payload(folder: os.PathLike | str, names: Sequence[str], executor):
    """What a task needs to read the files ``names`` of ``folder``: the folder's path for workers on this
    machine, the files' bytes for a cluster's."""
    if not getattr(executor, "remote", False):
        return str(folder)
    folder = Path(folder)
    files = tuple((name, (folder / name).read_bytes()) for name in names)
    digest = hashlib.sha256(b"".join(name.encode() + b"\0" + data for name, data in files)).hexdigest()
    return FolderData(str(folder), files, digest)


def payload_key(payload) -> str:
    """What identifies a :func:`folder_payload` (or :func:`file_payload`) for a cache: its path, or the
    digest of its bytes."""
    return f"sha256:{payload.digest}" if isinstance(payload, FolderData) else str(payload)


@contextlib.contextmanager
def local_folder(payload) -> Iterator[Path]:
    """The folder of a :func:`folder_payload` in the worker: the path itself, or the files written to a
    temporary folder of the worker's own (removed after the block)."""
    if not isinstance(payload, FolderData):
        yield Path(payload)
        return
    with tempfile.TemporaryDirectory(prefix="gest-drake-") as folder:
        for name, data in payload.files:
            (Path(folder) / name).write_bytes(data)
        yield Path(folder)


# ------------------------------------------------------------------------------------------- local clusters

def local_cluster(workers: int = 2):
    """A Dask cluster of ``workers`` worker processes (one thread each) on this machine, listening on the
    loopback interface only; its workers end with this process. Close it (a context manager) when done.

    Returns:
        A ``distributed.LocalCluster``; pass its ``scheduler_address`` as ``scheduler``.
    """
    from distributed import Client, LocalCluster

    from gest_drake.dask_worker import LocalWorkerSetup

    import dask.config

    # The scheduler's HTTP server (the dashboard, when bokeh is installed) always runs: on a free port.
    # The workers' statistical profiler (a thread sampling every task's stack every 10 ms) stays off.
    with dask.config.set({"distributed.worker.profile.enabled": False}):
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, host="127.0.0.1",
                               dashboard_address="127.0.0.1:0", silence_logs=logging.ERROR)
    try:
        with Client(cluster, set_as_default=False) as client:
            client.register_plugin(LocalWorkerSetup(os.getpid()), name=LocalWorkerSetup.name)
    except BaseException:
        cluster.close()
        raise
    return cluster
