"""Shared test set-up."""
import os
import tempfile
from pathlib import Path

# rerun's analytics would try the network; there is none here
os.environ.setdefault("RERUN_TELEMETRY_ENABLED", "false")
# User propellant tables and registrations go to a private cache, never the user's own
# (~/.cache/lunar-ascent); child processes inherit it.
os.environ["LUNAR_ASCENT_CACHE"] = tempfile.mkdtemp(prefix="lunar-ascent-test-cache-")


def pytest_sessionstart(session):
    # The browser tests skip on a developer machine without Chromium, but CI must run
    # them: there a missing browser is an error, not a skip.
    chromium = os.environ.get("LUNAR_ASCENT_CHROMIUM", "/usr/bin/chromium")
    if os.environ.get("CI") == "true" and not Path(chromium).exists():
        raise RuntimeError(f"CI=true but no Chromium at {chromium}: .ci/run must install Debian's chromium")
