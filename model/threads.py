"""How many threads the compiled batch kernels use.

Default: every core numba sees (``numba.config.NUMBA_NUM_THREADS``), or the
``LUNAR_ASCENT_THREADS`` environment variable when it is set. :func:`set_threads`
changes it for the whole process (the CLI's ``--threads``, a Dask worker that should
use its own threads); :func:`threads` is the same as a context manager. A design's
result does not depend on the thread count (tests/test_kernel.py).
"""
from __future__ import annotations

import numbers
import os
from contextlib import contextmanager

import numba as nb

ENV_VAR = "LUNAR_ASCENT_THREADS"

_configured: int | None = None  # set_threads(); None: the default


def max_threads() -> int:
    """The most threads the kernels can use in this process (numba's pool size)."""
    return int(nb.config.NUMBA_NUM_THREADS)


def _check(n, source: str) -> int:
    """``n`` as a thread count, or a ValueError naming ``source``, the value and the range."""
    if isinstance(n, str):
        k = int(n.strip()) if n.strip().isdigit() else None
    elif isinstance(n, numbers.Integral) and not isinstance(n, bool):
        k = int(n)
    else:
        k = None
    if k is None or not (1 <= k <= max_threads()):
        raise ValueError(f"{source} = {n!r} is not allowed; give a whole number of threads from 1 to "
                         f"{max_threads()} (numba's pool in this process, NUMBA_NUM_THREADS)")
    return k


def default_threads() -> int:
    """``LUNAR_ASCENT_THREADS`` if set, else every core."""
    env = os.environ.get(ENV_VAR)
    if env is None or env.strip() == "":
        return max_threads()
    return _check(env.strip(), ENV_VAR)


def get_threads() -> int:
    """Threads the next kernel launch will use."""
    return _configured if _configured is not None else default_threads()


def set_threads(n: int | None) -> None:
    """Use ``n`` threads (1 .. :func:`max_threads`) from now on; ``None`` restores the default."""
    global _configured
    _configured = None if n is None else _check(n, "threads")


@contextmanager
def threads(n: int | None):
    """``with threads(1): ...`` runs the block's evaluations on ``n`` threads."""
    global _configured
    before = _configured
    set_threads(n)
    try:
        yield
    finally:
        _configured = before


def launch(n_designs: int, lanes: int, serial, parallel, *args):
    """Run a batch kernel: the threaded compilation when there are at least two blocks of
    ``lanes`` designs and more than one thread, the serial one otherwise (a parallel
    region costs thread wake-ups that would dominate the explorer's one-design
    evaluations). Both compilations run the same block function, so the results are
    the same bits."""
    k = get_threads()
    if k > 1 and n_designs > lanes:
        nb.set_num_threads(k)  # numba's setting is per calling thread
        # blocks are handed out one at a time: a thread that the (shared) machine
        # deschedules does not hold back the others at the end of the region
        with nb.parallel_chunksize(1):
            return parallel(*args)
    return serial(*args)
