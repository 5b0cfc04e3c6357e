"""The SQLite knowledge database (gest_drake.knowledge): bit-exact round trips, keep-the-better semantics,
no lost update between two processes, and clear errors for foreign or newer files."""

from __future__ import annotations

import multiprocessing
import sqlite3

import numpy as np
import pytest

from gest_drake.errors import InvalidArgument
from gest_drake.knowledge import SCHEMA_VERSION, KnowledgeBase

NODES = 5
OFFERS = 100  # per process, each with one record_trial: 200 trial rows from two processes


def fixed_clock() -> float:
    return 1234.5


def offered_costs(seed: int) -> tuple[np.ndarray, np.ndarray]:
    """The (node, cost) pairs that worker ``seed`` offers; the parent recomputes them to check the result."""
    rng = np.random.default_rng(seed)
    return rng.integers(0, NODES, OFFERS), rng.uniform(0.0, 100.0, OFFERS)


def worker(path: str, seed: int, start) -> None:
    nodes, costs = offered_costs(seed)
    with KnowledgeBase(path) as kb:
        start.wait()  # both processes write at the same time
        for k, (node, cost) in enumerate(zip(nodes, costs)):
            kb.offer(int(node), int(seed), np.full((3, 6), float(cost)), float(cost))
            curve = np.array([3.0, 2.0, 1.0]) * cost
            kb.record_trial(int(node), seed, np.arange(1, 4) * 100, curve, float(cost), k % 2 == 0)


def test_round_trip_is_bit_exact(tmp_path):
    rng = np.random.default_rng(7)
    trajectory = rng.normal(size=(17, 6)) * 1e3
    trajectory[0, 0] = np.nextafter(1.0, 2.0)  # a last-bit value
    trajectory[1, 1] = -0.0
    with KnowledgeBase(tmp_path / "kb.sqlite", clock=fixed_clock) as kb:
        assert kb.best(3) is None and kb.nodes() == []
        assert kb.offer(3, 2, trajectory, 0.125)
    with KnowledgeBase(tmp_path / "kb.sqlite", clock=fixed_clock) as kb:  # reopened: it was committed
        stored = kb.best(3)
        assert stored.trajectory.dtype == np.float64 and stored.trajectory.shape == (17, 6)
        assert stored.trajectory.tobytes() == trajectory.tobytes()
        assert (stored.node, stored.gesture, stored.cost, stored.trial) == (3, 2, 0.125, 1)
        assert kb.nodes() == [3]
        evaluations = np.array([0, 200, 400, 400, 1000])
        best_cost = np.array([9.0, 4.5, 1 / 3, 1 / 3, 0.1])
        assert kb.record_trial(3, 2, evaluations, best_cost, 0.1, True) == 1
        assert kb.record_trial(3, 2, evaluations[:2], best_cost[:2], 4.5, False) == 2
        assert kb.record_trial(4, 1, evaluations, best_cost, 0.1, False) == 1
        first = kb.trials(3)[0]
        np.testing.assert_array_equal(first.evaluations, evaluations)
        assert first.best_cost.tobytes() == best_cost.tobytes()
        assert (first.node, first.gesture, first.trial, first.final_cost, first.seeded, first.created) == (
            3, 2, 1, 0.1, True, 1234.5
        )
        assert [r.trial for r in kb.trials(3)] == [1, 2]
        assert [(r.node, r.trial) for r in kb.trials()] == [(3, 1), (3, 2), (4, 1)]
    raw = sqlite3.connect(tmp_path / "kb.sqlite")
    assert raw.execute("PRAGMA journal_mode").fetchone()[0] == "wal"
    assert raw.execute("PRAGMA user_version").fetchone()[0] == SCHEMA_VERSION
    raw.close()


def test_offer_keeps_the_lower_cost_and_counts_every_offer(tmp_path):
    with KnowledgeBase(tmp_path / "kb.sqlite", clock=fixed_clock) as kb:
        good, bad, better = np.zeros((4, 6)), np.ones((4, 6)), np.full((5, 6), 2.0)
        assert kb.offer(0, 1, good, 10.0)
        assert not kb.offer(0, 1, bad, 11.0)  # worse: rejected
        assert not kb.offer(0, 1, bad, 10.0)  # equal: not an improvement
        stored = kb.best(0)
        np.testing.assert_array_equal(stored.trajectory, good)
        assert (stored.cost, stored.trial) == (10.0, 3)
        assert kb.offer(0, 3, better, 2.5)  # lower cost: replaces, other length is fine
        stored = kb.best(0)
        np.testing.assert_array_equal(stored.trajectory, better)
        assert (stored.cost, stored.gesture, stored.trial) == (2.5, 3, 4)
        assert kb.best(1) is None


def test_timestamps_do_not_affect_results(tmp_path):
    def run(path, clock):
        with KnowledgeBase(path, clock=clock) as kb:
            kb.offer(1, 1, np.eye(6), 3.0)
            kb.offer(1, 1, np.eye(6) * 2, 2.0)
            kb.record_trial(1, 1, np.array([1, 2]), np.array([3.0, 2.0]), 2.0, True)
            best = kb.best(1)
            return best.cost, best.trial, best.trajectory.tobytes(), [(r.trial, r.final_cost) for r in kb.trials()]

    ticks = iter(range(100, 0, -1))  # a clock running backwards
    assert run(tmp_path / "a.sqlite", fixed_clock) == run(tmp_path / "b.sqlite", lambda: float(next(ticks)))


def test_two_processes_lose_no_update(tmp_path):
    path = tmp_path / "kb.sqlite"
    KnowledgeBase(path).close()
    context = multiprocessing.get_context("spawn")
    start = context.Barrier(2)
    processes = [context.Process(target=worker, args=(str(path), seed, start)) for seed in (1, 2)]
    for process in processes:
        process.start()
    for process in processes:
        process.join(120)
        assert process.exitcode == 0
    nodes = np.concatenate([offered_costs(seed)[0] for seed in (1, 2)])
    costs = np.concatenate([offered_costs(seed)[1] for seed in (1, 2)])
    with KnowledgeBase(path) as kb:
        assert kb.nodes() == sorted(set(nodes.tolist()))
        for node in kb.nodes():
            stored = kb.best(node)
            assert stored.cost == costs[nodes == node].min()
            assert np.all(stored.trajectory == stored.cost)  # the trajectory that came with that cost
            assert stored.trial == np.count_nonzero(nodes == node)
        records = kb.trials()
        assert len(records) == 2 * OFFERS
        for node in range(NODES):
            numbers = sorted(r.trial for r in records if r.node == node)
            assert numbers == list(range(1, len(numbers) + 1))  # no number given twice


def test_newer_version_is_a_clear_error(tmp_path):
    path = tmp_path / "kb.sqlite"
    KnowledgeBase(path).close()
    raw = sqlite3.connect(path)
    raw.execute(f"PRAGMA user_version = {SCHEMA_VERSION + 1}")
    raw.close()
    with pytest.raises(InvalidArgument, match="newer") as info:
        KnowledgeBase(path)
    assert info.value.argument == "path" and str(path) in str(info.value)


def test_random_file_is_a_clear_error(tmp_path):
    path = tmp_path / "noise.sqlite"
    path.write_bytes(np.random.default_rng(0).bytes(4096))
    with pytest.raises(InvalidArgument, match="not a gest-drake knowledge database") as info:
        KnowledgeBase(path)
    assert str(path) in str(info.value)


def test_foreign_sqlite_database_is_a_clear_error(tmp_path):
    path = tmp_path / "other.sqlite"
    raw = sqlite3.connect(path)
    raw.execute("CREATE TABLE notes (text TEXT)")
    raw.commit()
    raw.close()
    with pytest.raises(InvalidArgument, match="not a gest-drake knowledge database"):
        KnowledgeBase(path)


@pytest.mark.parametrize(
    "call, argument",
    [
        (lambda kb: kb.offer(0, 1, np.zeros(6), 1.0), "trajectory"),
        (lambda kb: kb.offer(0, 1, np.full((2, 6), np.nan), 1.0), "trajectory"),
        (lambda kb: kb.offer(0, 1, np.zeros((2, 6)), float("inf")), "cost"),
        (lambda kb: kb.offer(0, 1, np.zeros((2, 6)), float("nan")), "cost"),
        (lambda kb: kb.offer(-1, 1, np.zeros((2, 6)), 1.0), "node"),
        (lambda kb: kb.record_trial(0, 1, np.array([1, 2]), np.array([1.0]), 1.0, True), "best_cost"),
        (lambda kb: kb.record_trial(0, 1, np.array([2, 1]), np.array([1.0, 1.0]), 1.0, True), "evaluations"),
        (lambda kb: kb.record_trial(0, 1, np.array([1]), np.array([np.nan]), 1.0, True), "best_cost"),
        (lambda kb: kb.record_trial(0, 1, np.array([1]), np.array([1.0]), np.nan, True), "final_cost"),
    ],
)
def test_bad_input_is_invalid_argument_and_writes_nothing(tmp_path, call, argument):
    with KnowledgeBase(tmp_path / "kb.sqlite") as kb:
        with pytest.raises(InvalidArgument) as info:
            call(kb)
        assert info.value.argument == argument
        assert kb.nodes() == [] and kb.trials() == []


def test_missing_folder_is_a_clear_error(tmp_path):
    with pytest.raises(InvalidArgument, match="folder"):
        KnowledgeBase(tmp_path / "absent" / "kb.sqlite")
