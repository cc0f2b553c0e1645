"""The redraw worker of a tab: GUI callbacks only submit the wanted design; one thread
renders the *latest* submission (a single slot, so stale work is never queued: a drag
that outruns the model skips intermediate values)."""
from __future__ import annotations

import threading
import time
from collections import deque
from typing import Any, Callable

__all__ = ["LatestWorker"]


class LatestWorker:
    """A daemon thread that calls ``render(item)`` for the newest submitted item.

    ``debounce_s``: wait this long after a wake-up before taking the item (a burst of drag
    events collapses into one). ``on_error(exc)`` is called when ``render`` raises (the
    worker goes on). :attr:`latencies` holds submit -> rendered times [s].
    """

    def __init__(self, render: Callable[[Any], None], on_error: Callable[[Exception], None],
                 debounce_s: float = 0.0, name: str = "explorer-worker"):
        self._render, self._on_error = render, on_error
        self.debounce_s = float(debounce_s)
        self.latencies: deque[float] = deque(maxlen=1000)
        self._lock = threading.Lock()
        self._pending: tuple[Any, float] | None = None
        self._wake = threading.Event()
        self._idle = threading.Event()
        self._idle.set()
        self._closed = False
        self._thread = threading.Thread(target=self._work, name=name, daemon=True)
        self._thread.start()

    @property
    def closed(self) -> bool:
        return self._closed

    def submit(self, item: Any) -> None:
        """Render ``item`` (replacing any submission not started yet)."""
        with self._lock:
            self._pending = (item, time.perf_counter())
            self._idle.clear()
        self._wake.set()

    def wait_idle(self, timeout: float = 10.0) -> bool:
        """Block until every submission is rendered (tests, benchmarks)."""
        return self._idle.wait(timeout)

    def close(self) -> None:
        self._closed = True
        self._wake.set()

    def _work(self) -> None:
        while not self._closed:
            self._wake.wait()
            if self._closed:
                break
            if self.debounce_s > 0:
                time.sleep(self.debounce_s)
            with self._lock:
                self._wake.clear()
                job, self._pending = self._pending, None
            if job is None:
                continue
            item, t_req = job
            try:
                self._render(item)
                self.latencies.append(time.perf_counter() - t_req)
            except Exception as e:  # never let the page die; the session says what happened
                self._on_error(e)
            with self._lock:
                if self._pending is None:
                    self._idle.set()
