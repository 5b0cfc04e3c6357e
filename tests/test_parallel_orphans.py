"""Workers die with their parent: SIGKILL of `gest-drake dataset --jobs 2` leaves no process behind."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytestmark = pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="needs Linux /proc")


def _parent_of(pid: int) -> int | None:
    try:
        text = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return None
    return int(text.rsplit(")", 1)[1].split()[1])  # the fields after "(comm)": state, ppid, ...


def _alive(pid: int) -> bool:
    """True for a running process (a zombie waiting to be reaped is dead)."""
    try:
        text = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return False
    return text.rsplit(")", 1)[1].split()[0] not in ("Z", "X")


def _descendants(root: int) -> set[int]:
    parents = {}
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            parent = _parent_of(int(entry.name))
            if parent is not None:
                parents[int(entry.name)] = parent
    found, frontier = set(), {root}
    while frontier:
        frontier = {pid for pid, parent in parents.items() if parent in frontier} - found
        found |= frontier
    return found


def _command_line(pid: int) -> str:
    try:
        return Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace")
    except OSError:
        return ""


def test_sigkill_of_a_parallel_dataset_leaves_no_worker(tmp_path):
    command = [sys.executable, "-m", "gest_drake", "dataset", str(tmp_path / "ds"), "--per-gesture", "3",
               "--train-per-gesture", "1", "--size", "64x48", "--jobs", "2", "--quiet"]
    parent = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    seen: set[int] = set()
    try:
        deadline = time.monotonic() + 120
        workers: set[int] = set()
        while time.monotonic() < deadline and len(workers) < 2:
            assert parent.poll() is None, "the dataset command ended before its workers were seen"
            seen |= _descendants(parent.pid)
            workers = {pid for pid in seen if "spawn_main" in _command_line(pid) and _alive(pid)}
            time.sleep(0.2)
        assert len(workers) >= 2, f"no two workers within 120 s (saw {sorted(seen)})"
        time.sleep(1.0)  # let them start rendering
        seen |= _descendants(parent.pid)
        parent.send_signal(signal.SIGKILL)
        parent.wait(timeout=30)
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline and any(_alive(pid) for pid in seen):
            time.sleep(0.2)
        survivors = {pid: _command_line(pid) for pid in seen if _alive(pid)}
        assert not survivors, f"processes left behind: {survivors}"
    finally:
        if parent.poll() is None:
            parent.kill()
            parent.wait()
        for pid in seen:  # never leave our own processes running, even when the test fails
            if _alive(pid) and ("multiprocessing" in _command_line(pid) or "gest_drake" in _command_line(pid)):
                try:
                    os.kill(pid, signal.SIGKILL)
                except OSError:
                    pass
