"""lunar-ascent numerical model (no UI imports).

Data flows one way: design -> motor (propellants, ballistics, structures) ->
trajectory -> cost -> the generic optimiser layer (:mod:`model.optim`) -> the study
runner (:mod:`model.study`). Everything is SI inside; the paper's bar and mm/s appear
only inside the correlations that demand them (regression Eq. 3, erosion Eq. 10).
docs/architecture.md maps the modules.
"""
from __future__ import annotations

import os
from pathlib import Path

#: Environment variable that points the program at another assets folder (e.g. on a
#: Dask worker whose installation lacks them, docs/cluster.md).
ASSETS_ENV = "LUNAR_ASCENT_ASSETS"


def _find_assets_dir() -> Path:
    """``$LUNAR_ASCENT_ASSETS``; else the installed package data (a wheel installs the
    repository's ``assets/`` as ``model/assets/``, see pyproject.toml); else the
    source checkout's ``assets/`` beside the ``model`` folder (also an editable install)."""
    env = os.environ.get(ASSETS_ENV)
    if env:
        return Path(env)
    here = Path(__file__).resolve().parent
    installed = here / "assets"
    if installed.is_dir():
        return installed
    return here.parent / "assets"


#: Folder with the data the program ships (CEA tables, propellant data, shipped optima),
#: resolved once at import. Read files through :func:`asset_path`.
ASSETS_DIR = _find_assets_dir()


def asset_path(*parts: str) -> Path:
    """Path of a shipped data file, e.g. ``asset_path("cea_lox-wax.npz")`` or
    ``asset_path("propellants", "lox-wax.toml")`` (inside :data:`ASSETS_DIR`)."""
    return ASSETS_DIR.joinpath(*parts)


def set_threads(n):
    """Threads the compiled batch kernels use from now on (1 .. all cores; ``None``:
    the default, ``LUNAR_ASCENT_THREADS`` or every core). ``model.threads.threads(n)`` is
    the context-manager form; see :mod:`model.threads`."""
    from .threads import set_threads as _set

    _set(n)
