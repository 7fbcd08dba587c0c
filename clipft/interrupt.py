"""Graceful stops: the first Ctrl-C/SIGTERM asks long-running work to end at a safe point."""

from __future__ import annotations

import multiprocessing
import signal
import threading


class StopRequest:
    """Turns the first SIGINT/SIGTERM into a flag checked between steps; a second SIGINT aborts.

    Collection stops at the next step, discards the rollout in progress, and finalizes.
    ``event`` may be a multiprocessing Event shared with worker processes; a worker passes
    ``watch_parent=True`` so that it also stops (at the same safe points) when its parent was
    killed, instead of running on as an orphan beside the run that resumes it.
    """

    def __init__(self, event=None, watch_parent: bool = False):
        self.event = event if event is not None else threading.Event()
        self._parent = multiprocessing.parent_process() if watch_parent else None
        self._previous: dict[int, object] = {}

    def __bool__(self) -> bool:
        if self._parent is not None and not self._parent.is_alive():
            self.event.set()
        return self.event.is_set()

    def _handle(self, signum, frame) -> None:
        if self.event.is_set() and signum == signal.SIGINT:
            raise KeyboardInterrupt
        self.event.set()

    def __enter__(self) -> StopRequest:
        if threading.current_thread() is threading.main_thread():
            for signum in (signal.SIGINT, signal.SIGTERM):
                self._previous[signum] = signal.signal(signum, self._handle)
        return self

    def __exit__(self, *exc) -> None:
        for signum, handler in self._previous.items():
            signal.signal(signum, handler)
        self._previous.clear()
