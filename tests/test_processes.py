"""Serving commands leave nothing behind (issue 14): SIGTERM (and SIGHUP, and SIGKILL) to
``lunar-ascent replay`` and ``lunar-ascent explore`` stop their rerun server child and
free every port they held.

Each test starts the real command in a child process, reads the address it prints,
finds its child processes in /proc and the ports they listen on, terminates the command
and checks that the children are gone and the ports free.
"""
from __future__ import annotations

import os
import re
import shutil
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytestmark = [pytest.mark.slow, pytest.mark.skipif(not Path("/proc").is_dir(), reason="needs Linux /proc")]


def _children(pid: int) -> list[int]:
    """Every descendant of ``pid`` (from /proc/*/stat)."""
    parent_of = {}
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                stat = (d / "stat").read_text()
            except OSError:
                continue
            parent_of[int(d.name)] = int(stat.rsplit(")", 1)[1].split()[1])
    out, todo = [], [pid]
    while todo:
        p = todo.pop()
        kids = [c for c, pp in parent_of.items() if pp == p]
        out += kids
        todo += kids
    return out


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


def _cmd_ports(pid: int) -> list[int]:
    """The --port / --web-viewer-port values on a rerun child's command line."""
    args = Path(f"/proc/{pid}/cmdline").read_bytes().split(b"\0")
    return [int(args[i + 1]) for i, a in enumerate(args[:-1]) if a in (b"--port", b"--web-viewer-port")]


def _port_free(port: int) -> bool:
    with socket.socket() as s:
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            s.bind(("127.0.0.1", port))
        except OSError:
            return False
    return True


def _start(args, tmp_path, pattern: str, timeout: float = 300.0):  # a limit on a loaded machine, not a result
    env = dict(os.environ, CI="1", LUNAR_ASCENT_SESSIONS=str(tmp_path), LUNAR_ASCENT_OUT=str(tmp_path / "out"),
               PYTHONUNBUFFERED="1")
    p = subprocess.Popen([sys.executable, "-m", "explorer.cli", *args], stdout=subprocess.PIPE,
                         stderr=subprocess.STDOUT, text=True, env=env, cwd=tmp_path)
    t_end, lines = time.monotonic() + timeout, []
    while time.monotonic() < t_end:
        line = p.stdout.readline()
        if not line:
            if p.poll() is not None:
                break
            continue
        lines.append(line)
        m = re.search(pattern, line)
        if m:
            return p, m, lines
    p.kill()
    raise AssertionError("the command did not print its address:\n" + "".join(lines))


def _stop_and_check(p, ports: list[int], sig: int, timeout: float = 30.0):
    kids = _children(p.pid)
    assert kids, "the command has no child server"
    for port in ports:
        assert not _port_free(port), f"port {port} should be in use while serving"
    p.send_signal(sig)
    try:
        p.wait(timeout)
    except subprocess.TimeoutExpired:
        p.kill()
        raise AssertionError(f"the command did not exit on signal {sig}")
    t_end = time.monotonic() + timeout
    while time.monotonic() < t_end and (any(_alive(k) for k in kids) or not all(_port_free(q) for q in ports)):
        time.sleep(0.1)
    assert not [k for k in kids if _alive(k)], "child processes left behind"
    assert all(_port_free(q) for q in ports), [q for q in ports if not _port_free(q)]


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGHUP, signal.SIGKILL])
def test_replay_leaves_no_child_or_port(tmp_path, sig):
    p, m, _ = _start(["replay", "example_lox-wax"], tmp_path,
                     r"open http://127\.0\.0\.1:(\d+)/\?url=rerun%2Bhttp%3A%2F%2F127\.0\.0\.1%3A(\d+)")
    ports = [int(m.group(1)), int(m.group(2))]
    try:
        _stop_and_check(p, ports, sig)
    finally:
        if p.poll() is None:
            p.kill()


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGKILL])
def test_explore_leaves_no_child_or_port(tmp_path, sig):
    p, m, _ = _start(["explore", "--port", "0"], tmp_path, r"explorer: open http://127\.0\.0\.1:(\d+)")
    try:
        kids = _children(p.pid)
        rerun = [k for k in kids if b"rerun" in Path(f"/proc/{k}/cmdline").read_bytes()]
        assert rerun, "the explorer's rerun viewer is not running"
        ports = [int(m.group(1))] + [q for k in rerun for q in _cmd_ports(k)]
        assert len(ports) >= 3  # the explorer, rerun's gRPC and web-viewer ports
        _stop_and_check(p, ports, sig)
    finally:
        if p.poll() is None:
            p.kill()


def test_replay_opens_several_sessions_in_one_viewer(tmp_path):
    """`replay A B` serves both recordings from one rerun server (one viewer to compare
    runs), and SIGTERM still leaves nothing behind."""
    from explorer.paths import example_sessions_dir

    src = example_sessions_dir() / "example_lox-wax.rrd"
    for name in ("run_a", "run_b"):
        shutil.copyfile(src, tmp_path / f"{name}.rrd")
    p, m, lines = _start(["replay", "run_a", "run_b"], tmp_path,
                         r"replaying (.*): open http://127\.0\.0\.1:(\d+)/\?url=rerun%2Bhttp%3A%2F%2F127\.0\.0\.1%3A(\d+)")
    try:
        assert m.group(1) == "run_a.rrd, run_b.rrd"
        rerun = [k for k in _children(p.pid) if b"rerun" in Path(f"/proc/{k}/cmdline").read_bytes()]
        assert len(rerun) == 1  # one server for both
        args = Path(f"/proc/{rerun[0]}/cmdline").read_bytes().split(b"\0")
        assert [Path(a.decode()).name for a in args if a.endswith(b".rrd")] == ["run_a.rrd", "run_b.rrd"]
        _stop_and_check(p, [int(m.group(2)), int(m.group(3))], signal.SIGTERM)
    finally:
        if p.poll() is None:
            p.kill()
