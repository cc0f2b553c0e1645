"""One place for how the model's numerics are compiled (numba).

Every compiled function of the model uses :func:`njit`: strict IEEE arithmetic (no
``fastmath``, so no re-association and no fused multiply-adds: a design's result is the
same bits whatever the batch, the chunking or the thread count), NumPy's error model
(a division by zero gives inf/NaN, which the callers flag, instead of an exception) and
numba's on-disk cache (the first run compiles, later runs load machine code).

Numba invalidates a cached function only when *its own* source file changes, not when a
function it calls from another file does. The kernel inlines physics from several
modules (:data:`PHYSICS_MODULES`), so an edit to, say, the erosion law in
ballistics.py would leave the cached kernel in kernel.py stale. :func:`_drop_stale_cache`
guards against that: it hashes the physics sources and, when the hash differs from the
one stamped in the cache folder, deletes the model's cached machine code before
anything is loaded.
"""
from __future__ import annotations

import hashlib
import math
from pathlib import Path

import numba as nb

#: compile options of every model kernel (see the module docstring)
JIT_OPTIONS = {"error_model": "numpy", "cache": True}

#: designs per block of the batch kernels: a block's designs advance in lock step so the
#: processor overlaps their independent arithmetic (docs/benchmarks.md, "Profile")
LANES = 32

#: source files whose compiled code is inlined into the batch kernel
PHYSICS_MODULES = ("jit.py", "nozzle.py", "ballistics.py", "structures.py", "kepler.py", "trajectory.py",
                   "kernel.py")


def njit(fn=None, **options):
    """``numba.njit`` with :data:`JIT_OPTIONS` (``options`` add to or override them)."""
    opts = {**JIT_OPTIONS, **options}
    if fn is None:
        return nb.njit(**opts)
    return nb.njit(**opts)(fn)


# NaN-propagating scalar helpers (Python's min/max would drop a NaN; np.minimum,
# np.maximum and np.clip keep it, and the kernels rely on NaN reaching their checks).
@njit
def clip_nan(x, lo, hi):
    """min(max(x, lo), hi) that passes NaN through (as np.clip does)."""
    if x < lo:
        return lo
    if x > hi:
        return hi
    return x


@njit
def min_nan(a, b):
    """np.minimum for scalars: NaN if either argument is NaN."""
    if a != a or b != b:
        return math.nan
    return a if a < b else b


@njit
def max_nan(a, b):
    """np.maximum for scalars: NaN if either argument is NaN."""
    if a != a or b != b:
        return math.nan
    return a if a > b else b



def _source_hash() -> str:
    here = Path(__file__).resolve().parent
    h = hashlib.sha256(nb.__version__.encode())
    for name in PHYSICS_MODULES:
        path = here / name
        h.update(name.encode())
        h.update(path.read_bytes() if path.exists() else b"")
    return h.hexdigest()[:16]


def _cache_folder() -> Path | None:
    """The folder numba caches this package's functions in (numba's own locator)."""

    def probe():
        return 0

    try:
        return Path(nb.njit(cache=True)(probe)._cache._cache_path)
    except Exception:  # a numba without this (private) attribute: no guard, no harm
        return None


def _drop_stale_cache() -> None:
    folder = _cache_folder()
    if folder is None:
        return
    stamp = folder / "lunar_ascent_physics.stamp"
    digest = _source_hash()
    try:
        if stamp.exists() and stamp.read_text().strip() == digest:
            return
        modules = tuple(name[:-3] + "." for name in PHYSICS_MODULES)
        for f in folder.iterdir():
            if f.suffix in (".nbi", ".nbc") and f.name.startswith(modules):
                f.unlink(missing_ok=True)
        folder.mkdir(parents=True, exist_ok=True)
        stamp.write_text(digest + "\n")
    except OSError:  # read-only install: numba falls back to its user-wide cache folder
        return


_drop_stale_cache()
