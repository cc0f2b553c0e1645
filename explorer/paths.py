"""Where the program reads and writes the user's files (never inside the installation).

* sessions (rerun recordings + JSON): ``$LUNAR_ASCENT_SESSIONS``, else ``./sessions``
  in the current working folder; every command that uses them takes ``--sessions-dir``;
* outputs of ``optimize`` / ``sensitivity`` (result.json, checkpoints, plots):
  ``$LUNAR_ASCENT_OUT``, else ``./out``; ``--out DIR`` chooses the exact folder;
* the example session shipped with the package (read-only): in a wheel it is package
  data (``explorer/example_sessions/``), in a source checkout the repository's
  ``sessions/`` folder (pyproject.toml maps one to the other).

Folders are resolved when asked (not at import), so a changed working folder or
environment applies.
"""
from __future__ import annotations

import os
from pathlib import Path

SESSIONS_ENV = "LUNAR_ASCENT_SESSIONS"
OUTPUTS_ENV = "LUNAR_ASCENT_OUT"

#: file-name prefix of the shipped example sessions
EXAMPLE_PREFIX = "example_"


def sessions_dir() -> Path:
    """The user's sessions folder: ``$LUNAR_ASCENT_SESSIONS`` or ``<cwd>/sessions``."""
    env = os.environ.get(SESSIONS_ENV)
    return Path(env) if env else Path.cwd() / "sessions"


def outputs_dir() -> Path:
    """The parent of the default run folders: ``$LUNAR_ASCENT_OUT`` or ``<cwd>/out``."""
    env = os.environ.get(OUTPUTS_ENV)
    return Path(env) if env else Path.cwd() / "out"


def example_sessions_dir() -> Path:
    """Folder of the shipped example sessions (package data, or the checkout's sessions/)."""
    here = Path(__file__).resolve().parent
    installed = here / "example_sessions"
    if installed.is_dir():
        return installed
    return here.parent / "sessions"
