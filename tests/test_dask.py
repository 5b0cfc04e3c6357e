"""Dask clusters (gest_drake.cluster): dataset, train and evaluate on a real 2-worker cluster of processes
give the files of one process, bit for bit, also when a worker is killed in the middle; the command line
against a scheduler and two workers started with `dask scheduler` / `dask worker`; bad addresses.

Everything listens on 127.0.0.1 only. The takes are tiny (64x48 at 10 fps) to keep this file short."""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from conftest import renderer_available

pytestmark = pytest.mark.skipif(not renderer_available(), reason="needs the renderer")

# Eight takes: one training and one validation take of each gesture (evaluate needs both).
SETTINGS = dict(per_gesture=2, train_per_gesture=1, size=(64, 48), fps=10.0)
CLI_SETTINGS = ["--per-gesture", "2", "--train-per-gesture", "1", "--size", "64x48", "--fps", "10"]
BUDGET = 20  # SSGA-2 evaluations per configuration: the least that covers the population at 10 fps


def _files(folder: Path) -> dict[str, bytes]:
    """Every file under ``folder`` (relative name -> bytes)."""
    return {str(path.relative_to(folder)): path.read_bytes() for path in sorted(folder.rglob("*")) if path.is_file()}


def _same_files(expected: Path, actual: Path, skip: tuple = ()) -> None:
    want, got = _files(expected), _files(actual)
    want = {name: data for name, data in want.items() if name not in skip}
    got = {name: data for name, data in got.items() if name not in skip}
    assert sorted(got) == sorted(want)
    different = [name for name in want if want[name] != got[name]]
    assert not different, f"files differ from the one-process run: {different}"


@pytest.fixture(scope="module")
def cluster():
    from gest_drake.cluster import local_cluster

    with local_cluster(2) as running:
        yield running


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """Dataset, model and report made in this process (--jobs 1)."""
    from gest_drake.demonstrator.dataset import write_dataset
    from gest_drake.evaluation import evaluate
    from gest_drake.training import train_model

    root = tmp_path_factory.mktemp("one-process")
    write_dataset(root / "dataset", progress=False, **SETTINGS)
    train_model(root / "dataset", root / "model", progress=False)
    evaluate(root / "dataset", root / "model", root / "report", progress=False, ssga_budget=BUDGET)
    return root


def test_dataset_on_a_cluster_is_the_dataset_of_one_process(cluster, reference, tmp_path):
    from gest_drake.demonstrator.dataset import write_dataset

    summary = write_dataset(tmp_path / "dataset", progress=False, scheduler=cluster.scheduler_address, **SETTINGS)
    assert summary.written == 8
    _same_files(reference / "dataset", tmp_path / "dataset")


def test_train_on_a_cluster_is_the_model_of_one_process(cluster, reference, tmp_path):
    from gest_drake.training import train_model

    train_model(reference / "dataset", tmp_path / "model", progress=False, scheduler=cluster.scheduler_address)
    _same_files(reference / "model", tmp_path / "model")


def _kill_a_busy_worker(address: str, prefix: str, killed: list, stop: threading.Event) -> None:
    """SIGKILLs a worker process while it runs a task whose key starts with ``prefix`` (once)."""
    from distributed import Client

    with Client(address, set_as_default=False) as client:
        pids = client.run(os.getpid)
        while not stop.is_set():
            busy = [worker for worker, keys in client.processing().items()
                    if any(str(key).startswith(prefix) for key in keys)]
            if busy:
                time.sleep(0.5)  # in the middle of the task
                os.kill(pids[busy[0]], signal.SIGKILL)
                killed.append(pids[busy[0]])
                return
            time.sleep(0.05)


def test_evaluate_on_a_cluster_with_a_worker_killed_is_the_report_of_one_process(cluster, reference, tmp_path):
    """The observer's tasks share the models (sent once); a worker dies while rendering an imitation:
    its tasks run again elsewhere and the results are those of one process (the knowledge databases too,
    applied on the client in task order)."""
    from distributed import Client

    from gest_drake.evaluation import evaluate

    killed, stop = [], threading.Event()
    killer = threading.Thread(target=_kill_a_busy_worker,
                              args=(cluster.scheduler_address, "observe_imitation-", killed, stop))
    killer.start()
    try:
        evaluate(reference / "dataset", reference / "model", tmp_path / "report", progress=False, ssga_budget=BUDGET,
                 scheduler=cluster.scheduler_address)
    finally:
        stop.set()
        killer.join()
    assert killed, "no worker was seen rendering an imitation"
    for name in ("results.json", "knowledge_default.sqlite", "knowledge_paper.sqlite"):
        assert (tmp_path / "report" / name).read_bytes() == (reference / "report" / name).read_bytes(), name
    _same_files(reference / "report" / "models", tmp_path / "report" / "models")
    with Client(cluster.scheduler_address, set_as_default=False) as client:
        client.wait_for_workers(2, timeout=60)  # the nanny replaced the dead worker
        assert killed[0] not in client.run(os.getpid).values()


def _free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


def _stop(process: subprocess.Popen) -> None:
    if process.poll() is None:
        process.terminate()
        try:
            process.wait(timeout=20)
        except subprocess.TimeoutExpired:
            process.kill()
            process.wait(timeout=20)


def test_the_command_line_on_a_scheduler_and_two_workers_started_by_dask(reference, tmp_path):
    scheduler_file = tmp_path / "scheduler.json"
    dask = [sys.executable, "-m", "dask"]  # the `dask` command of this Python
    processes = [subprocess.Popen(dask + ["scheduler", "--host", "127.0.0.1", "--port", "0", "--dashboard-address",
                                          "127.0.0.1:0", "--scheduler-file", str(scheduler_file)],
                                  stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)]
    try:
        deadline = time.monotonic() + 60
        while not scheduler_file.exists() or not scheduler_file.read_text().strip():
            assert time.monotonic() < deadline and processes[0].poll() is None, "the scheduler did not start"
            time.sleep(0.2)
        time.sleep(0.2)  # the file is written whole
        address = json.loads(scheduler_file.read_text())["address"]
        assert address.startswith("tcp://127.0.0.1:")
        for _ in range(2):
            processes.append(subprocess.Popen(dask + ["worker", address, "--nworkers", "1", "--nthreads", "1",
                                                      "--host", "127.0.0.1", "--no-dashboard"],
                                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        from distributed import Client

        with Client(address, set_as_default=False, timeout=30) as client:
            client.wait_for_workers(2, timeout=90)
        out = tmp_path / "dataset"
        command = [sys.executable, "-m", "gest_drake", "dataset", str(out), "--scheduler", address] + CLI_SETTINGS
        # Ctrl-C once two takes are written: complete takes only, and the same command finishes the rest.
        first = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        deadline = time.monotonic() + 300
        while len([path for path in (out / "truth").glob("*.npz") if not path.name.startswith(".")]) < 2:
            assert time.monotonic() < deadline and first.poll() is None, "no two takes written"
            time.sleep(0.05)
        first.send_signal(signal.SIGINT)
        assert first.wait(timeout=60) == 130
        stderr = first.stderr.read()
        assert stderr.rstrip().endswith("gest-drake: interrupted") and "Traceback" not in stderr, stderr
        truths = {path.stem for path in (out / "truth").iterdir()}
        videos = {path.stem for path in (out / "videos").iterdir()}
        assert 2 <= len(truths) < 8 and truths <= videos  # a take with a truth file is complete
        assert not [path for path in out.rglob("*") if path.name.startswith(".")]  # no temporaries left
        done = subprocess.run(command, capture_output=True, text=True, timeout=600)
        assert done.returncode == 0, done.stderr
        assert f"{8 - len(truths)} written, {len(truths)} skipped" in done.stdout
        dashboard = [line for line in done.stderr.splitlines() if "dashboard" in line]
        assert len(dashboard) == 1 and dashboard[0].startswith("gest-drake: Dask dashboard at http://127.0.0.1:")
        _same_files(reference / "dataset", out)
    finally:
        for process in reversed(processes):
            _stop(process)


@pytest.mark.parametrize("address", ["no-such-address", "tcp://127.0.0.1:{port}", "ftp://127.0.0.1:1"])
def test_a_bad_scheduler_is_one_line_naming_it(address, tmp_path, capsys):
    from gest_drake.cli import main

    address = address.format(port=_free_port())
    out = tmp_path / "dataset"
    assert main(["dataset", str(out), "--scheduler", address] + CLI_SETTINGS) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("gest-drake: error: --scheduler ") and "Traceback" not in err
    assert not out.exists()  # refused before anything was written


def test_the_scheduler_comes_from_the_environment(tmp_path, capsys, monkeypatch):
    from gest_drake.cli import main
    from gest_drake.cluster import SCHEDULER_ENV

    monkeypatch.setenv(SCHEDULER_ENV, f"tcp://127.0.0.1:{_free_port()}")
    assert main(["train", str(tmp_path / "no-dataset"), "--out", str(tmp_path / "model")]) == 2
    assert capsys.readouterr().err.startswith("gest-drake: error: --scheduler tcp://127.0.0.1:")
