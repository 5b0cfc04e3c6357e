"""The suite on several pytest-xdist workers (tests/conftest.py; README, Tests): a module-scoped fixture is
built once, in one worker (its tests grouped, --dist loadgroup), a dataset fixture once per run for all
workers, and both work as before in a plain run (pytest-xdist off). Checked on a small suite of its own
(the project's conftest.py, fixtures that log every time they are built), run as a subprocess."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("xdist")

SUITE = {
    "test_module_fixture.py": '''
import os
from pathlib import Path

import pytest

LOG = Path(os.environ["XDIST_CHECK_LOG"])


@pytest.fixture(scope="module")
def expensive():
    with open(LOG / "module.log", "a") as log:
        log.write(f"{os.getpid()}\\n")
    return os.getpid()


@pytest.mark.parametrize("k", range(8))
def test_uses_it(expensive, k):
    assert expensive == os.getpid()


@pytest.mark.parametrize("k", range(8))
def test_does_not(k):
    with open(LOG / "workers.log", "a") as log:
        log.write(f"{os.environ.get('PYTEST_XDIST_WORKER_COUNT', 0)}\\n")
''',
    "test_shared_a.py": '''
import pytest


@pytest.mark.parametrize("k", range(6))
def test_reads_it(shared, k):
    assert (shared / "data.txt").read_text() == "built\\n"
''',
    "test_shared_b.py": '''
import pytest


@pytest.mark.parametrize("k", range(6))
def test_reads_it_too(shared, k):
    assert (shared / "data.txt").read_text() == "built\\n"
''',
}

SHARED_FIXTURE = '''

@pytest.fixture(scope="session")
def shared(tmp_path_factory):
    def build(folder):
        with open(Path(os.environ["XDIST_CHECK_LOG"]) / "shared.log", "a") as log:
            log.write(f"{os.getpid()}\\n")
        (folder / "data.txt").write_text("built\\n")

    return built_once_per_run(tmp_path_factory, "shared", build)
'''


def _run(tmp_path: Path, *options: str) -> tuple[subprocess.CompletedProcess, dict[str, list[str]]]:
    suite, log = tmp_path / "suite", tmp_path / "log"
    suite.mkdir()
    log.mkdir()
    conftest = (Path(__file__).parent / "conftest.py").read_text()
    (suite / "conftest.py").write_text(conftest + SHARED_FIXTURE)
    for name, text in SUITE.items():
        (suite / name).write_text(text)
    # Not this run's worker: the inner run is a run of its own.
    env = {key: value for key, value in os.environ.items() if not key.startswith(("PYTEST_", "XDIST_"))}
    env["XDIST_CHECK_LOG"] = str(log)
    done = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", *options], cwd=suite,
                          env=env, capture_output=True, text=True, timeout=300)
    logs = {path.stem: path.read_text().split() for path in log.glob("*.log")}
    return done, logs


def test_on_two_workers_each_fixture_is_built_once(tmp_path):
    done, logs = _run(tmp_path, "-n", "2", "--dist", "loadgroup")
    assert done.returncode == 0, done.stdout + done.stderr
    assert "28 passed" in done.stdout
    assert set(logs["workers"]) == {"2"}
    # Without the groups the module fixture's 8 tests are spread over both workers (built twice), and
    # without the lock each worker renders its own copy of the run-wide fixture.
    assert len(logs["module"]) == 1
    assert len(logs["shared"]) == 1


def test_without_xdist_the_fixtures_are_built_once_as_before(tmp_path):
    done, logs = _run(tmp_path, "-p", "no:xdist")
    assert done.returncode == 0, done.stdout + done.stderr
    assert "28 passed" in done.stdout
    assert len(logs["module"]) == 1 and len(logs["shared"]) == 1 and set(logs["workers"]) == {"0"}
