"""The Dask worker plugin of gest_drake.cluster.local_cluster (its own module: it imports distributed,
which nothing else of gest-drake needs at import time)."""

from __future__ import annotations

import contextlib
import os
import signal

from distributed import WorkerPlugin


class LocalWorkerSetup(WorkerPlugin):
    """For the workers of a local cluster (worker processes of the client's own): Ctrl-C is the client's
    to handle, and each worker dies with the client process however that ends
    (gest_drake.parallel.die_with_parent). Registered once, it also sets up the workers that replace
    dead ones."""

    name = "gest-drake-local-worker"

    def __init__(self, client_pid: int):
        self.client_pid = client_pid

    def setup(self, worker) -> None:
        from gest_drake.parallel import die_with_parent

        with contextlib.suppress(ValueError):  # only the main thread may set signal handlers
            signal.signal(signal.SIGINT, signal.SIG_IGN)
        if os.getppid() == self.client_pid:
            die_with_parent(self.client_pid)
