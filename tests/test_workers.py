"""clipft.workers: spawned workers report progress, see the parent's stop, and failures are named."""

import os
import time

import pytest

from clipft import workers
from clipft.interrupt import StopRequest
from clipft.workers import available_cpus, call_in_process, resolve_workers, run_workers, stop_event


class Counts:
    def __init__(self):
        self.total = 0

    def update(self, count):
        self.total += count


def _report_share(share, worker, stop, report, scale):
    for item in share:
        report(item * scale + (1000 if stop else 0))


def _fail_in_worker_one(share, worker, stop, report):
    if worker == 1:
        raise SystemExit(3)
    report(len(share))


def _message_then_wait_for_stop(share, worker, stop, report):
    report("shard done")
    for _ in range(300):  # 30 s at most: the parent's failed on_message must stop us sooner
        if stop:
            break
        time.sleep(0.1)
    report(1 if stop else 0)


def _affinity():
    return sorted(os.sched_getaffinity(0))


def test_workers_report_their_counts_and_finish_runs_once():
    counts, finished = Counts(), []
    with StopRequest(stop_event()) as stop:
        run_workers(
            _report_share,
            [[1, 2], [], [3]],
            stop,
            counts,
            args=(10,),
            finish=lambda: finished.append(1),
            name="t",
            kept="",
        )
    assert counts.total == 60 and finished == [1]  # the empty share started no process


def test_a_worker_sees_the_parents_stop_and_a_failed_worker_is_named_after_finish():
    counts = Counts()
    with StopRequest(stop_event()) as stop:
        stop.event.set()
        run_workers(_report_share, [[1]], stop, counts, args=(1,), name="t", kept="")
    assert counts.total == 1001
    finished = []
    with StopRequest(stop_event()) as stop, pytest.raises(RuntimeError) as failure:
        run_workers(
            _fail_in_worker_one,
            [[1, 2], [3]],
            stop,
            Counts(),
            finish=lambda: finished.append(1),
            name="collection",
            kept="their rollouts were kept in X",
        )
    assert str(failure.value) == "1 collection worker(s) failed (exit codes [3]); their rollouts were kept in X"
    assert finished == [1]


def test_other_reports_go_to_on_message_and_its_failure_stops_the_workers():
    counts, messages, finished = Counts(), [], []

    def on_message(message):
        messages.append(message)
        raise ValueError("merge failed")

    with StopRequest(stop_event()) as stop, pytest.raises(ValueError, match="merge failed"):
        run_workers(
            _message_then_wait_for_stop,
            [[1]],
            stop,
            counts,
            finish=lambda: finished.append(1),
            on_message=on_message,
            name="t",
            kept="",
        )
    assert messages == ["shard done"] and finished == [1]
    assert counts.total == 1  # the worker saw the stop that the failure set, and its count still arrived


def test_call_in_process_returns_the_childs_answer_pinned_to_the_cpus():
    assert call_in_process(_affinity, cpus={0}) == [0]
    assert call_in_process(sorted, [3, 1, 2]) == [1, 2, 3]


def test_auto_workers_are_the_cores_up_to_the_units_of_work(monkeypatch):
    monkeypatch.setattr(workers, "available_cpus", available_cpus)  # conftest pins auto to one core
    monkeypatch.setattr(os, "cpu_count", lambda: 64)
    monkeypatch.setattr(os, "sched_getaffinity", lambda pid: {0, 2, 5}, raising=False)  # the mask wins
    assert [resolve_workers(0, units) for units in (0, 1, 2, 3, 50)] == [1, 1, 2, 3, 3]
    assert resolve_workers(2, 1) == 2 and resolve_workers(5, 50) == 5  # an explicit count is kept
    monkeypatch.delattr(os, "sched_getaffinity", raising=False)  # e.g. macOS
    assert resolve_workers(0, 100) == 64 and resolve_workers(0, 50) == 50 and resolve_workers(0, 1) == 1
    monkeypatch.setattr(os, "cpu_count", lambda: None)
    assert resolve_workers(0, 50) == 1
