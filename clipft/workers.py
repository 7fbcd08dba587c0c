"""Worker processes of a long run (``clipft collect --workers``, ``clipft eval --workers``).

Workers are spawned, not forked (EGL contexts and MuJoCo do not survive a fork). The parent keeps
the decision to stop: a worker turns SIGINT/SIGTERM into the shared stop event, and also stops at
its next safe point when its parent died, instead of running on beside the run that resumes it.
Each worker reports progress (counts) on one queue that the parent feeds to its progress bar;
anything else a worker puts there goes to the parent's ``on_message`` (e.g. "my shard is done").
``--workers 0`` (the default) asks for one process per available core, no more than the run has
units of work to split (``resolve_workers``).
"""

from __future__ import annotations

import logging
import multiprocessing
import os
import signal
import time
from collections.abc import Callable

from clipft.interrupt import StopRequest


def available_cpus() -> int:
    """Cores this process may run on (its affinity mask where the OS has one, else all of them)."""
    if hasattr(os, "sched_getaffinity"):
        return max(1, len(os.sched_getaffinity(0)))
    return os.cpu_count() or 1


def resolve_workers(requested: int, units: int) -> int:
    """The worker processes of a run: ``requested`` when given (>= 1), else (0: auto) one per
    available core but no more than the ``units`` of work the run can split, and 1 for one unit."""
    if requested >= 1:
        return requested
    return max(1, min(available_cpus(), units))


def spawn_context():
    """The multiprocessing context of clipft's workers."""
    return multiprocessing.get_context("spawn")


def stop_event():
    """An Event shared with spawned workers, for the parent's ``StopRequest``."""
    return spawn_context().Event()


def _worker_entry(target: Callable, share, worker: int, event, queue, args: tuple) -> None:
    logging.basicConfig(level=logging.WARNING)
    signal.signal(signal.SIGINT, lambda *_: event.set())  # the parent decides when to stop
    signal.signal(signal.SIGTERM, lambda *_: event.set())
    target(share, worker, StopRequest(event, watch_parent=True), queue.put, *args)


def run_workers(
    target: Callable,
    shares: list,
    stop: StopRequest,
    progress,
    *,
    args: tuple = (),
    finish: Callable[[], None] | None = None,
    on_message: Callable[[object], None] | None = None,
    name: str,
    kept: str,
) -> None:
    """Run ``target(share, worker, stop, report, *args)`` in one spawned process per non-empty share
    (worker = the share's index), feeding the counts each passes to ``report`` to ``progress``.

    ``stop`` is the parent's StopRequest on a ``stop_event()``. Reports that are not counts go to
    ``on_message`` in the parent while the workers run; if it raises, the workers are asked to stop.
    The processes are joined however the wait ends, then ``finish()`` runs (e.g. folding the
    workers' results into the run's); a worker that failed raises a RuntimeError naming ``name``
    workers and what was ``kept``.
    """
    context = spawn_context()
    queue = context.Queue()
    processes = []
    for worker, share in enumerate(shares):
        if share:
            process = context.Process(target=_worker_entry, args=(target, share, worker, stop.event, queue, args))
            process.start()
            processes.append(process)
    try:
        supervise(processes, queue, progress, on_message, on_failure=stop.event.set)
    finally:
        if finish is not None:
            finish()
    failed = [process.exitcode for process in processes if process.exitcode != 0]
    if failed:
        raise RuntimeError(f"{len(failed)} {name} worker(s) failed (exit codes {failed}); {kept}")


def _drain(queue, progress, on_message) -> None:
    while True:
        try:
            item = queue.get_nowait()
        except Exception:  # queue.Empty
            return
        if isinstance(item, int) or on_message is None:
            progress.update(item)
        else:
            on_message(item)


def supervise(processes, queue, progress, on_message=None, on_failure=None) -> None:
    """Wait for worker processes, feeding the counts they put on ``queue`` to ``progress`` and
    other reports to ``on_message``; if the wait fails, ``on_failure()`` runs first (asking the
    workers to stop), then the processes are joined and the queue drained however the wait ends."""
    try:
        while any(process.is_alive() for process in processes):
            _drain(queue, progress, on_message)
            time.sleep(0.1)
    except BaseException:
        if on_failure is not None:
            on_failure()
        raise
    finally:
        for process in processes:
            process.join()
        _drain(queue, progress, on_message)


def call_in_process(function: Callable, *args, cpus: set[int] | None = None):
    """``function(*args)`` in one spawned child process (pinned to ``cpus`` if given); its result."""
    initializer, initargs = (os.sched_setaffinity, (0, cpus)) if cpus is not None else (None, ())
    with spawn_context().Pool(1, initializer=initializer, initargs=initargs) as pool:
        return pool.apply(function, args)
