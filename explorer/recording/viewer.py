"""A rerun server in a child process (the bundled web viewer or the native one) bound to
127.0.0.1: the live view of a streamed run and the replay of a saved session."""
from __future__ import annotations

import atexit
import contextlib
import ctypes
import os
import shutil
import signal
import socket
import subprocess
import threading
import time
import urllib.parse
from pathlib import Path
from typing import Sequence

__all__ = ["LiveViewer", "free_port", "rerun_binary", "stop_on_signals", "viewer_url"]

#: signals after which a serving command stops (and stops its child servers)
STOP_SIGNALS = tuple(s for s in (getattr(signal, "SIGTERM", None), getattr(signal, "SIGHUP", None)) if s is not None)


@contextlib.contextmanager
def stop_on_signals(signals=STOP_SIGNALS):
    """Inside the block, SIGTERM and SIGHUP raise KeyboardInterrupt in the main thread,
    so a serving command unwinds as on Ctrl-C: its ``finally`` blocks stop the child
    servers. (Python's default for SIGTERM is to die at once, leaving them behind.)
    Outside the main thread the block changes nothing."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def handler(signum, frame):
        raise KeyboardInterrupt(f"signal {signum}")

    old = {s: signal.signal(s, handler) for s in signals}
    try:
        yield
    finally:
        for s, h in old.items():
            signal.signal(s, h)


def _die_with_parent() -> None:  # pragma: no cover - runs in the child between fork and exec
    """In the child: ask Linux to SIGKILL it when the thread that started it ends (a
    killed parent included). rerun ignores SIGTERM while serving, so SIGKILL."""
    try:
        libc = ctypes.CDLL("libc.so.6", use_errno=True)
        libc.prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        pass


def free_port(host: str = "127.0.0.1") -> int:
    """A TCP port that was free on ``host`` a moment ago."""
    with socket.socket() as s:
        s.bind((host, 0))
        return int(s.getsockname()[1])


def rerun_binary() -> str:
    """Path of the ``rerun`` executable shipped in the rerun-sdk wheel (rerun_cli package).

    The ``rerun`` console script is a Python wrapper that runs the binary as a *child*:
    terminating the wrapper would orphan the server, so we start the binary directly.
    """
    env = os.environ.get("RERUN_CLI_PATH")
    if env:
        return env
    try:
        import rerun_cli

        p = Path(rerun_cli.__file__).parent / "rerun"
        if p.exists():
            return str(p)
    except ImportError:  # pragma: no cover - wheel without the CLI
        pass
    found = shutil.which("rerun")
    if not found:
        raise ValueError("the rerun executable was not found; install rerun-sdk>=0.41,<0.42")
    return found


def viewer_url(web_port: int, grpc_url: str, host: str = "127.0.0.1") -> str:
    """URL of the bundled web viewer on ``web_port`` connected to ``grpc_url``."""
    return f"http://{host}:{web_port}/?url={urllib.parse.quote(grpc_url, safe='')}"


def _wait_port(host: str, port: int, timeout: float, proc: subprocess.Popen | None = None) -> None:
    t_end = time.monotonic() + timeout
    while time.monotonic() < t_end:
        if proc is not None and proc.poll() is not None:
            raise RuntimeError(f"the rerun server exited early with code {proc.returncode}")
        try:
            with socket.create_connection((host, port), timeout=0.2):
                return
        except OSError:
            time.sleep(0.05)
    raise RuntimeError(f"the rerun server did not listen on {host}:{port} within {timeout:g} s")


class LiveViewer:
    """A rerun server in a child process, bound to 127.0.0.1, that a stream connects to.

    ``mode="web"``: ``rerun --serve-web`` hosts a gRPC proxy (``grpc_url``) and the web
    viewer bundled in the wheel (``url``, open it in a browser). ``mode="native"``: the
    native viewer window, listening on ``grpc_url``. ``paths`` (replay) are .rrd files
    the server loads instead of waiting for a live stream. :meth:`stop` ends the child
    (SIGINT, then SIGKILL) — call it, or use the object as a context manager.
    """

    def __init__(self, mode: str = "web", grpc_port: int | None = None, web_port: int | None = None,
                 paths: Sequence[str | os.PathLike] = (), host: str = "127.0.0.1",
                 server_memory_limit: str = "1GiB", startup_timeout: float = 20.0, quiet: bool = True):
        if mode not in ("web", "native"):
            raise ValueError(f"mode = {mode!r} is not allowed; allowed: web, native")
        self.mode, self.host = mode, host
        self.grpc_port = int(grpc_port) if grpc_port else free_port(host)
        self.web_port = (int(web_port) if web_port else free_port(host)) if mode == "web" else None
        cmd = [rerun_binary(), *[str(p) for p in paths], "--bind", host, "--port", str(self.grpc_port)]
        if mode == "web":
            cmd += ["--serve-web", "--web-viewer-port", str(self.web_port),
                    "--server-memory-limit", server_memory_limit]
        env = dict(os.environ)
        env.setdefault("CI", "1")  # rerun's analytics pipeline is off when CI is set (re_analytics)
        out = subprocess.DEVNULL if quiet else None
        self.cmd = cmd
        # on Linux the child dies with the thread that starts it (even after a SIGKILL of
        # this process), so start viewers from a long-lived thread (the main thread)
        pre = _die_with_parent if os.name == "posix" and os.uname().sysname == "Linux" else None
        self.proc = subprocess.Popen(cmd, stdout=out, stderr=out, stdin=subprocess.DEVNULL, env=env, preexec_fn=pre)
        atexit.register(self.stop)  # never leave a server behind when the process exits
        try:
            _wait_port(host, self.grpc_port, startup_timeout, self.proc)
            if self.web_port:
                _wait_port(host, self.web_port, startup_timeout, self.proc)
        except BaseException:
            self.stop()
            raise

    @property
    def grpc_url(self) -> str:
        return f"rerun+http://{self.host}:{self.grpc_port}/proxy"

    @property
    def url(self) -> str | None:
        """Web-viewer URL (None for the native viewer)."""
        return viewer_url(self.web_port, self.grpc_url, self.host) if self.web_port else None

    @property
    def running(self) -> bool:
        return self.proc.poll() is None

    def stop(self, timeout: float = 5.0) -> None:
        if self.proc.poll() is not None:
            return
        import signal

        self.proc.send_signal(signal.SIGINT)  # rerun shuts down cleanly on SIGINT (not on SIGTERM)
        try:
            self.proc.wait(timeout)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait(timeout)

    def __enter__(self) -> "LiveViewer":
        return self

    def __exit__(self, *exc) -> None:
        self.stop()
