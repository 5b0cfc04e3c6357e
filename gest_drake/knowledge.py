"""The knowledge database of seed 001 (Kubota et al.), sections 2.3 and 3: per SOM node, the best imitation
trajectory found so far, reused to seed SSGA-2 (its Eq. 3) and improved trial after trial (its Fig. 8).

One SQLite file (standard library ``sqlite3``) in WAL journal mode, so readers never block the writer.
Every update is one ``BEGIN IMMEDIATE`` transaction, so concurrent writers (several processes planning at
once) serialise, and a busy timeout makes a second writer wait instead of failing. Arrays are stored as
raw little-endian bytes with their shape in their own columns, never pickled.

Schema (``PRAGMA user_version = 1``, ``PRAGMA application_id`` marks the file as ours)::

    best_trajectory(node INTEGER PRIMARY KEY, gesture INTEGER, cost REAL, frames INTEGER, joints INTEGER,
                    trajectory BLOB, trial INTEGER, updated REAL)
    trial(id INTEGER PRIMARY KEY AUTOINCREMENT, node INTEGER, gesture INTEGER, trial INTEGER,
          evaluations BLOB, best_cost BLOB, final_cost REAL, seeded INTEGER, created REAL)

``cost`` is the SSGA-2 fitness f_p + mu f_d of seed 001's Eq. 4; lower is better ("this trajectory planning
problem can result in a minimization problem"). ``best_trajectory.trial`` counts the trajectories offered
for the node (accepted or not); ``trial.trial`` numbers a node's recorded SSGA-2 runs 1, 2, 3, ...
Timestamps (``updated``, ``created``) are informative only: no result depends on them.
"""

from __future__ import annotations

import numbers
import sqlite3
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np

from gest_drake.errors import GestDrakeError, InvalidArgument

SCHEMA_VERSION = 1
# Marks a gest-drake knowledge database (PRAGMA application_id, a signed 32-bit integer): "GDKB" in ASCII.
APPLICATION_ID = int.from_bytes(b"GDKB", "big")
# How long a writer waits for another process's transaction before giving up, seconds.
DEFAULT_BUSY_TIMEOUT = 60.0

_FLOAT = np.dtype("<f8")
_INT = np.dtype("<i8")

_SCHEMA = """
CREATE TABLE best_trajectory (
    node INTEGER PRIMARY KEY,
    gesture INTEGER NOT NULL,
    cost REAL NOT NULL,
    frames INTEGER NOT NULL,
    joints INTEGER NOT NULL,
    trajectory BLOB NOT NULL,
    trial INTEGER NOT NULL,
    updated REAL NOT NULL
);
CREATE TABLE trial (
    id INTEGER PRIMARY KEY AUTOINCREMENT,
    node INTEGER NOT NULL,
    gesture INTEGER NOT NULL,
    trial INTEGER NOT NULL,
    evaluations BLOB NOT NULL,
    best_cost BLOB NOT NULL,
    final_cost REAL NOT NULL,
    seeded INTEGER NOT NULL,
    created REAL NOT NULL
);
CREATE INDEX trial_by_node ON trial (node, trial);
"""
_TABLES = {"best_trajectory", "trial"}


@dataclass(frozen=True)
class StoredTrajectory:
    """The best trajectory stored for one SOM node.

    Attributes:
        node: the SOM node.
        gesture: the gesture label it was stored with.
        cost: its SSGA-2 fitness f_p + mu f_d (seed 001, Eq. 4); lower is better.
        trajectory: (T, joints) float64 joint angles, bit for bit as offered.
        trial: how many trajectories have been offered for this node so far (accepted or not).
    """

    node: int
    gesture: int
    cost: float
    trajectory: np.ndarray
    trial: int


@dataclass(frozen=True)
class TrialRecord:
    """One SSGA-2 run: its best cost against the number of fitness evaluations (seed 001, Fig. 8).

    Attributes:
        id: row id, increasing in the order the runs were recorded.
        node: the SOM node planned for.
        gesture: the gesture label.
        trial: this run's number among the node's runs (1, 2, ...).
        evaluations: (n,) int64 evaluation counts.
        best_cost: (n,) float64 best cost after that many evaluations.
        final_cost: the run's final best cost.
        seeded: whether SSGA-2 started from a stored trajectory of the node.
        created: when it was recorded (the clock's value; informative only).
    """

    id: int
    node: int
    gesture: int
    trial: int
    evaluations: np.ndarray
    best_cost: np.ndarray
    final_cost: float
    seeded: bool
    created: float


def _check_int(value, name: str, minimum: int | None = None) -> int:
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Integral):
        raise InvalidArgument(name, f"must be an integer, not {value!r}")
    if minimum is not None and value < minimum:
        raise InvalidArgument(name, f"must be at least {minimum}, not {value!r}")
    return int(value)


def _check_cost(value, name: str) -> float:
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real) or not np.isfinite(value):
        raise InvalidArgument(name, f"must be a finite number, not {value!r}")
    return float(value)


def _check_curve(array, name: str) -> np.ndarray:
    array = np.asarray(array)
    if array.ndim != 1 or array.size == 0 or array.dtype.kind not in "iuf":
        raise InvalidArgument(name, f"must be a non-empty 1-D numeric array, not {array.dtype} {array.shape}")
    if not np.all(np.isfinite(array)):
        raise InvalidArgument(name, "must be finite (it has NaN or infinite values)")
    return array


class KnowledgeBase:
    """The knowledge database in one SQLite file; created (schema version 1) if missing or empty.

    Usable as a context manager (closes on exit). One object per process or thread; several processes may
    open the same file at once.

    Args:
        path: the SQLite file.
        clock: returns the timestamp written to ``updated`` / ``created``; called only when a row is
            written (pass a constant function for fully reproducible files).
        busy_timeout: seconds a writer waits for another process's transaction.

    Raises:
        InvalidArgument: (``path``) the file is not a gest-drake knowledge database, has a newer schema
            version, or its folder does not exist.
    """

    def __init__(
        self,
        path: str | Path,
        clock: Callable[[], float] = time.time,
        busy_timeout: float = DEFAULT_BUSY_TIMEOUT,
    ):
        self.path = Path(path)
        self._clock = clock
        if not self.path.parent.is_dir():
            raise InvalidArgument("path", f"{self.path}: its folder does not exist")
        if self.path.is_dir():
            raise InvalidArgument("path", f"{self.path} is a folder, not a knowledge database file")
        # Autocommit mode (isolation_level=None): transactions are opened explicitly with BEGIN IMMEDIATE.
        self._connection = sqlite3.connect(str(self.path), timeout=busy_timeout, isolation_level=None)
        self._busy_timeout = float(busy_timeout)
        try:
            self._open()
        except sqlite3.OperationalError as error:  # read-only folder or file, full disk, ...: not the file's fault
            self._connection.close()
            raise GestDrakeError(f"{self.path} (the knowledge database) cannot be opened for writing: {error}") from None
        except sqlite3.DatabaseError as error:
            self._connection.close()
            raise InvalidArgument("path", f"{self.path} is not a gest-drake knowledge database ({error})") from None
        except BaseException:
            self._connection.close()
            raise

    def _open(self) -> None:
        db = self._connection
        # Fails with DatabaseError on a file that is not SQLite. Switching to WAL needs a moment with no
        # other connection active, and SQLite's busy handler does not wait for it: retry until the timeout.
        deadline = time.monotonic() + self._busy_timeout
        while True:
            try:
                db.execute("PRAGMA journal_mode = WAL")
                break
            except sqlite3.OperationalError as error:
                if "locked" not in str(error) or time.monotonic() > deadline:
                    raise
                time.sleep(0.01)
        db.execute("PRAGMA synchronous = NORMAL")  # durable at checkpoints; WAL keeps the file consistent
        db.execute("BEGIN IMMEDIATE")  # two processes creating the file at once: the second waits, then checks
        try:
            application_id = db.execute("PRAGMA application_id").fetchone()[0]
            version = db.execute("PRAGMA user_version").fetchone()[0]
            tables = {row[0] for row in db.execute("SELECT name FROM sqlite_master WHERE type = 'table'")}
            tables.discard("sqlite_sequence")
            if application_id == 0 and version == 0 and not tables:
                for statement in _SCHEMA.split(";"):
                    if statement.strip():
                        db.execute(statement)
                db.execute(f"PRAGMA application_id = {APPLICATION_ID}")
                db.execute(f"PRAGMA user_version = {SCHEMA_VERSION}")
            elif application_id != APPLICATION_ID:
                raise InvalidArgument("path", f"{self.path} is not a gest-drake knowledge database")
            elif version > SCHEMA_VERSION:
                raise InvalidArgument(
                    "path",
                    f"{self.path} has knowledge database version {version}, newer than this gest-drake "
                    f"reads ({SCHEMA_VERSION}); upgrade gest-drake",
                )
            elif version < 1 or not _TABLES <= tables:
                raise InvalidArgument("path", f"{self.path} is a damaged gest-drake knowledge database")
            db.execute("COMMIT")
        except BaseException:
            db.execute("ROLLBACK")
            raise

    def close(self) -> None:
        """Closes the file (idempotent)."""
        self._connection.close()

    def __enter__(self) -> "KnowledgeBase":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def best(self, node: int) -> StoredTrajectory | None:
        """The best trajectory stored for ``node``, or None if there is none."""
        node = _check_int(node, "node")
        row = self._connection.execute(
            "SELECT gesture, cost, frames, joints, trajectory, trial FROM best_trajectory WHERE node = ?", (node,)
        ).fetchone()
        if row is None:
            return None
        gesture, cost, frames, joints, blob, trial = row
        trajectory = np.frombuffer(blob, dtype=_FLOAT).reshape(frames, joints).astype(np.float64)
        return StoredTrajectory(node, gesture, cost, trajectory, trial)

    def offer(self, node: int, gesture: int, trajectory: np.ndarray, cost: float) -> bool:
        """Stores ``trajectory`` for ``node`` if the node has none or ``cost`` is lower than the stored one.

        Read, compare and write are one transaction, so concurrent offers never lose the better one. The
        node's trial counter grows by one either way.

        Args:
            node: the SOM node (>= 0).
            gesture: the gesture label (an integer).
            trajectory: (T, joints) finite joint angles, T, joints >= 1.
            cost: its SSGA-2 fitness f_p + mu f_d, finite; lower is better.

        Returns:
            True if it was stored.
        """
        node = _check_int(node, "node", 0)
        gesture = _check_int(gesture, "gesture")
        cost = _check_cost(cost, "cost")
        trajectory = np.asarray(trajectory)
        if trajectory.ndim != 2 or trajectory.shape[0] < 1 or trajectory.shape[1] < 1:
            raise InvalidArgument("trajectory", f"must be a 2-D (T, joints) array, not shape {trajectory.shape}")
        if trajectory.dtype.kind not in "iuf" or not np.all(np.isfinite(trajectory)):
            raise InvalidArgument("trajectory", "must be finite numbers (it has NaN, infinite or non-numeric values)")
        blob = np.ascontiguousarray(trajectory, dtype=_FLOAT).tobytes()
        frames, joints = trajectory.shape
        with self._transaction() as db:
            row = db.execute("SELECT cost FROM best_trajectory WHERE node = ?", (node,)).fetchone()
            if row is None:
                db.execute(
                    "INSERT INTO best_trajectory VALUES (?, ?, ?, ?, ?, ?, 1, ?)",
                    (node, gesture, cost, frames, joints, blob, float(self._clock())),
                )
                return True
            if cost < row[0]:
                db.execute(
                    "UPDATE best_trajectory SET gesture = ?, cost = ?, frames = ?, joints = ?, trajectory = ?, "
                    "trial = trial + 1, updated = ? WHERE node = ?",
                    (gesture, cost, frames, joints, blob, float(self._clock()), node),
                )
                return True
            db.execute("UPDATE best_trajectory SET trial = trial + 1 WHERE node = ?", (node,))
            return False

    def record_trial(
        self,
        node: int,
        gesture: int,
        evaluations: np.ndarray,
        best_cost: np.ndarray,
        final_cost: float,
        seeded: bool,
    ) -> int:
        """Records one SSGA-2 run's best cost against evaluations (for seed 001's Fig. 8).

        Args:
            node: the SOM node (>= 0).
            gesture: the gesture label.
            evaluations: (n,) non-decreasing, non-negative integer evaluation counts, n >= 1.
            best_cost: (n,) finite best cost after that many evaluations.
            final_cost: the run's final best cost, finite.
            seeded: whether the run started from the node's stored trajectory.

        Returns:
            The run's number among the node's runs: 1 for the first, then 2, 3, ...
        """
        node = _check_int(node, "node", 0)
        gesture = _check_int(gesture, "gesture")
        final_cost = _check_cost(final_cost, "final_cost")
        evaluations = _check_curve(evaluations, "evaluations")
        best_cost = _check_curve(best_cost, "best_cost")
        if best_cost.shape != evaluations.shape:
            raise InvalidArgument("best_cost", f"must have the shape of evaluations {evaluations.shape}, not {best_cost.shape}")
        if np.any(evaluations < 0) or np.any(evaluations != np.round(evaluations)) or np.any(np.diff(evaluations) < 0):
            raise InvalidArgument("evaluations", "must be non-negative whole counts in non-decreasing order")
        if not isinstance(seeded, (bool, np.bool_)):
            raise InvalidArgument("seeded", f"must be True or False, not {seeded!r}")
        with self._transaction() as db:
            previous = db.execute("SELECT MAX(trial) FROM trial WHERE node = ?", (node,)).fetchone()[0]
            number = 1 if previous is None else previous + 1
            db.execute(
                "INSERT INTO trial (node, gesture, trial, evaluations, best_cost, final_cost, seeded, created) "
                "VALUES (?, ?, ?, ?, ?, ?, ?, ?)",
                (
                    node,
                    gesture,
                    number,
                    evaluations.astype(_INT).tobytes(),
                    best_cost.astype(_FLOAT).tobytes(),
                    final_cost,
                    int(bool(seeded)),
                    float(self._clock()),
                ),
            )
        return number

    def trials(self, node: int | None = None) -> list[TrialRecord]:
        """The recorded SSGA-2 runs, of one node or of all, in the order they were recorded."""
        query = "SELECT id, node, gesture, trial, evaluations, best_cost, final_cost, seeded, created FROM trial"
        if node is None:
            rows = self._connection.execute(query + " ORDER BY id").fetchall()
        else:
            rows = self._connection.execute(query + " WHERE node = ? ORDER BY id", (_check_int(node, "node"),))
        return [
            TrialRecord(
                id=row[0],
                node=row[1],
                gesture=row[2],
                trial=row[3],
                evaluations=np.frombuffer(row[4], dtype=_INT).astype(np.int64),
                best_cost=np.frombuffer(row[5], dtype=_FLOAT).astype(np.float64),
                final_cost=row[6],
                seeded=bool(row[7]),
                created=row[8],
            )
            for row in rows
        ]

    def nodes(self) -> list[int]:
        """The SOM nodes that have a stored trajectory, ascending."""
        return [row[0] for row in self._connection.execute("SELECT node FROM best_trajectory ORDER BY node")]

    def _transaction(self):
        return _Transaction(self._connection)


class _Transaction:
    """``BEGIN IMMEDIATE`` ... ``COMMIT`` (``ROLLBACK`` on an exception): one serialised write."""

    def __init__(self, connection: sqlite3.Connection):
        self._connection = connection

    def __enter__(self) -> sqlite3.Connection:
        self._connection.execute("BEGIN IMMEDIATE")
        return self._connection

    def __exit__(self, exc_type, exc, traceback) -> None:
        self._connection.execute("ROLLBACK" if exc_type is not None else "COMMIT")
