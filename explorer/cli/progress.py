"""The progress line of a run on stderr and a Ctrl-C that stops it cleanly (shared by
``optimize`` and ``sensitivity``); no dependency."""
from __future__ import annotations

import math
import signal
import sys
import threading
import time
from contextlib import contextmanager

__all__ = ["Progress", "sigint_stops"]


def _fmt_time(s: float) -> str:
    if not math.isfinite(s) or s < 0:
        return "--:--"
    s = int(round(s))
    h, rem = divmod(s, 3600)
    m, sec = divmod(rem, 60)
    return f"{h}:{m:02d}:{sec:02d}" if h else f"{m:02d}:{sec:02d}"


class Progress:
    """One-line progress on a terminal (redrawn at most every ``interval`` s); on a file or
    pipe, one line every ``log_interval`` s so logs stay readable."""

    def __init__(self, total: int, label: str = "", stream=None, interval: float = 0.25,
                 log_interval: float = 10.0):
        self.total = max(int(total), 0)
        self.label = label
        self.stream = stream if stream is not None else sys.stderr
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.interval = interval if self.tty else log_interval
        self.t_start = time.perf_counter()
        self.t_last = -math.inf
        self.first = None  # (iteration, evaluations, time) of the first state seen
        self.width = 0

    def line(self, st) -> str:
        now = time.perf_counter()
        if self.first is None:
            self.first = (st.iteration, st.evaluations, now)
        it0, ev0, t0 = self.first
        dt = now - t0
        rate = (st.evaluations - ev0) / dt if dt > 0 else float("nan")
        per_it = dt / (st.iteration - it0) if st.iteration > it0 else float("nan")
        eta = per_it * (self.total - st.iteration)
        bi = st.best_info
        lam = bi.get("lambda")
        lam_s = f"{lam:.4f}" if isinstance(lam, float) else "-"
        feas = "yes" if bi.get("feasible") else "no"
        share = f"{100 * st.feasible_share:4.1f}%" if st.feasible_share is not None else "-"
        frac = st.iteration / self.total if self.total else 1.0
        n = 20
        bar = "#" * int(n * min(frac, 1.0)) + "." * (n - int(n * min(frac, 1.0)))
        rate_s = f"{rate / 1e3:.1f}k" if math.isfinite(rate) else "-"
        return (f"{self.label}[{bar}] {st.iteration}/{self.total}  best lambda {lam_s} feasible {feas}"
                f" (batch {share})  cost {st.best_cost:.4g}  {rate_s} evals/s  "
                f"elapsed {_fmt_time(now - self.t_start)} ETA {_fmt_time(eta)}")

    def __call__(self, st):
        now = time.perf_counter()
        last = st.iteration >= self.total
        if now - self.t_last < self.interval and not last and st.iteration > 0:
            return None
        self.t_last = now
        s = self.line(st)
        if self.tty:
            pad = max(0, self.width - len(s))
            self.stream.write("\r" + s + " " * pad)
            self.width = len(s)
        else:
            self.stream.write(s + "\n")
        self.stream.flush()
        return None

    def close(self):
        if self.tty and self.width:
            self.stream.write("\n")
            self.stream.flush()


@contextmanager
def sigint_stops(stop: threading.Event, stream=None):
    """First Ctrl-C sets ``stop`` (the run ends after the current iteration and writes its
    result); a second one raises KeyboardInterrupt as usual."""
    stream = stream if stream is not None else sys.stderr
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def handler(signum, frame):
        if stop.is_set():
            raise KeyboardInterrupt
        stop.set()
        stream.write("\nstopping after this iteration (Ctrl-C again to abort without a result)\n")
        stream.flush()

    old = signal.signal(signal.SIGINT, handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, old)
