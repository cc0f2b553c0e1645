"""Optimisation sessions: a rerun recording and a JSON beside it (issue 6, docs/sessions.md).

Every streamed run writes, in the sessions folder (default ``./sessions`` in the working
folder, ``$LUNAR_ASCENT_SESSIONS`` or ``--sessions-dir`` override; :mod:`explorer.paths`)::

    <utc-time>_<propellant>_s<seed>.rrd       the rerun recording (explorer/streaming.py)
    <utc-time>_<propellant>_s<seed>.json      settings, seed, status, best design, report
    <utc-time>_<propellant>_s<seed>.ckpt.npz  the optimiser's checkpoint (resume)

Rules: a session name is reserved by creating its JSON exclusively (``O_EXCL``); a taken
name gets a suffix ``-1``, ``-2``... so nothing is ever overwritten. The JSON is rewritten
atomically (temporary file + ``os.replace``) at the start (status ``running``), after an
iteration when ``json_interval_s`` (2 s) have passed since the last write, and at the end (``finished`` | ``stopped`` | ``failed``). The
recording is flushed after every iteration: a Stop closes it properly (rerun footer
written); a hard crash leaves a footer-less file that rerun still reads (``stream()``,
the viewer) and :func:`repair_recording` can rewrite with a footer; its JSON stays
``running`` with a dead pid, which :func:`list_sessions` reports as ``interrupted``.

A stopped (or interrupted / failed) session is resumed from its checkpoint into a NEW
session (new name, ``resumed_from`` in its JSON) whose recording continues the iteration
numbers and reuses the rerun ``recording_id``: opening both .rrd files together
(``rerun a.rrd b.rrd``) shows one continuous run. The old JSON gains ``resumed_by``.
"""
from __future__ import annotations

import json
import math
import os
import re
import threading
import time
from datetime import datetime, timezone
from pathlib import Path
from typing import Any, Callable, Iterable

import numpy as np

from model.design import Design
from model.propellants import PROPELLANTS
from model.jsonio import write_json_atomic
from model.study import run_optimization

from .paths import EXAMPLE_PREFIX, example_sessions_dir, sessions_dir
from .streaming import RerunStreamer

__all__ = [
    "SESSION_FORMAT",
    "SessionRecorder",
    "default_sessions_dir",
    "list_sessions",
    "load_session",
    "repair_recording",
    "resolve_recording",
    "resume_session",
    "run_session",
]

SESSION_FORMAT = "lunar-ascent-session-1"
STATUSES = ("running", "finished", "stopped", "failed")
_RRD_MAGIC = b"RRF2"
_NAME_RE = re.compile(r"^(?P<utc>\d{8}T\d{6}Z)_(?P<prop>[a-z0-9-]+)_s(?P<seed>\d+)(?P<suffix>-\d+)?$")


def default_sessions_dir() -> Path:
    """The user's sessions folder (:func:`explorer.paths.sessions_dir`)."""
    return sessions_dir()


def _sessions_dir(d) -> Path:
    return Path(d) if d is not None else default_sessions_dir()


def _folders(sessions_dir=None) -> list[tuple[Path, bool]]:
    """(folder, holds the shipped examples) to search: the sessions folder, then the
    shipped example sessions (read-only; skipped when it is the same folder)."""
    folder = _sessions_dir(sessions_dir)
    ex = example_sessions_dir()
    if folder.resolve() == ex.resolve():
        return [(folder, True)]
    return [(folder, False), (ex, True)]


def _is_example(name: str) -> bool:
    return name.startswith(EXAMPLE_PREFIX)


def _locate(session, suffix: str, sessions_dir=None) -> Path:
    """The ``.json`` / ``.rrd`` file of a session given by name, file name or path. A bare
    name is looked up in the sessions folder, then among the shipped examples; a path
    must lie inside one of them. ValueError otherwise (the file itself may not exist)."""
    p = Path(session)
    if p.suffix in (".json", ".rrd"):
        name = p.name[: -len(p.suffix)]
    else:
        name, p = str(session), Path(f"{session}{suffix}")
    target = p.with_name(name + suffix)
    folders = _folders(sessions_dir)
    if not p.is_absolute() and p.parent == Path("."):  # a bare name
        if not (folders[0][0] / target.name).exists() and _is_example(name):
            for folder, _ in folders[1:]:
                if (folder / target.name).exists():
                    return folder / target.name
        return folders[0][0] / target.name
    for k, (folder, _) in enumerate(folders):
        if _inside(target, folder) and (k == 0 or _is_example(name)):
            return target
    raise ValueError(f"session {str(session)!r} is not inside the sessions folder {str(folders[0][0])!r}")


def _utc_stamp(t: float | None = None) -> str:
    return datetime.fromtimestamp(time.time() if t is None else t, timezone.utc).strftime("%Y%m%dT%H%M%SZ")


def _utc_iso(t: float | None = None) -> str:
    return datetime.fromtimestamp(time.time() if t is None else t, timezone.utc).isoformat(timespec="seconds")


def _finite(v):
    if isinstance(v, (float, np.floating)) and not math.isfinite(float(v)):
        return None
    if isinstance(v, np.generic):
        return v.item()
    return v


def _reserve(folder: Path, base: str) -> str:
    """Create ``<base>[-k].json`` exclusively and return the name (never overwrites)."""
    folder.mkdir(parents=True, exist_ok=True)
    for k in range(1000):
        name = base if k == 0 else f"{base}-{k}"
        if (folder / f"{name}.rrd").exists() or (folder / f"{name}.ckpt.npz").exists():
            continue
        try:
            fd = os.open(folder / f"{name}.json", os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
        except FileExistsError:
            continue
        os.close(fd)
        return name
    raise ValueError(f"no free session name for {base!r} in {str(folder)!r}")


def _pid_alive(pid) -> bool:
    if not isinstance(pid, int) or pid <= 0:
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


# --------------------------------------------------------------------------------------
# recorder: the per-iteration callback that owns a streamer and the session JSON
# --------------------------------------------------------------------------------------
class SessionRecorder:
    """Record one run as a session: a :class:`RerunStreamer` to ``<name>.rrd`` (and to a
    live viewer, if given) plus the atomically rewritten ``<name>.json``.

    Use it as the run's callback; pass :attr:`checkpoint_path` as the run's checkpoint;
    call :meth:`finish` with the ``run_optimization`` result, or :meth:`fail` with the
    exception (the context-manager form calls :meth:`fail` on an exception, and marks a
    run left without :meth:`finish` as ``failed``).
    """

    def __init__(self, propellant: str, seed: int, settings: dict | None = None, sessions_dir=None,
                 live=None, own_live: bool = False, recording_id: str | None = None,
                 resumed_from: str | None = None, on_best: Callable | None = None, json_interval_s: float = 2.0,
                 iterations_target: int | None = None, **streamer_kw):
        if propellant not in PROPELLANTS:
            raise ValueError(f"propellant = {propellant!r} is not known; allowed: {', '.join(PROPELLANTS)}")
        if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
            raise ValueError(f"seed = {seed!r} is not allowed; need an integer >= 0")
        self.folder = _sessions_dir(sessions_dir)
        self.name = _reserve(self.folder, f"{_utc_stamp()}_{propellant}_s{int(seed)}")
        self.propellant, self.seed = propellant, int(seed)
        self.settings = dict(settings or {})
        self.live, self.own_live = live, own_live
        self.json_interval_s = float(json_interval_s)
        self._json_t = -math.inf
        self.iterations_target = iterations_target if iterations_target is not None else self.settings.get("iterations")
        self.created = time.time()
        self.status = "running"
        self.iterations_done: int | None = None
        self.error: str | None = None
        self.resumed_from = resumed_from
        self._history: list[dict] = []
        self._final: dict = {}
        try:
            self.streamer = RerunStreamer(propellant, self.rrd_path, grpc_url=live.grpc_url if live else None,
                                          recording_id=recording_id, on_best=on_best,
                                          recording_name=self.name, **streamer_kw)
        except BaseException:
            os.unlink(self.json_path)
            raise
        self._write_json()

    # paths
    @property
    def rrd_path(self) -> Path:
        return self.folder / f"{self.name}.rrd"

    @property
    def json_path(self) -> Path:
        return self.folder / f"{self.name}.json"

    @property
    def checkpoint_path(self) -> Path:
        return self.folder / f"{self.name}.ckpt.npz"

    @property
    def url(self) -> str | None:
        return self.live.url if self.live is not None else None

    # json
    def to_dict(self) -> dict:
        s = self.streamer
        best = s.best_report
        d = dict(
            format=SESSION_FORMAT, name=self.name, status=self.status, propellant=self.propellant, seed=self.seed,
            created_utc=_utc_iso(self.created), updated_utc=_utc_iso(), pid=os.getpid(),
            settings=self.settings, iterations_done=self.iterations_done, iterations_target=self.iterations_target,
            recording=self.rrd_path.name, recording_id=s.recording_id,
            checkpoint=self.checkpoint_path.name,  # written every checkpoint_every iterations and at the end
            resumed_from=self.resumed_from, error=self.error,
            best_iteration=s.best_iteration,
            best_cost=_finite(float(s.best_cost)) if s.best_design is not None else None,
            best_lambda=_finite(best["lambda"]) if best else None,
            best_feasible=bool(best["feasible"]) if best else None,
            design=s.best_design.to_dict() if s.best_design is not None else None,
            report={k: _finite(v) for k, v in best.items()} if best else None,
            history=self._history,
            streaming=dict(log_wall_s=round(s.log_wall_s, 4), iterations_logged=s.iterations_logged),
        )
        d.update(self._final)
        return d

    def _write_json(self) -> None:
        write_json_atomic(self.json_path, self.to_dict())

    # callback
    def __call__(self, st) -> None:
        self.streamer(st)
        self.iterations_done = int(st.iteration)
        bi = st.best_info
        self._history.append(dict(iteration=int(st.iteration), evaluations=int(st.evaluations),
                                  best_cost=_finite(float(st.best_cost)),
                                  best_lambda=_finite(float(bi["lambda"])) if "lambda" in bi else None,
                                  feasible_share=_finite(st.feasible_share), wall_s=round(float(st.wall_s), 4)))
        now = time.monotonic()
        if now - self._json_t >= self.json_interval_s:  # an fsync'd rewrite costs ~10 ms: not every iteration
            self._write_json()
            self._json_t = now
        return None

    # end
    def finish(self, result: dict, keep_live: bool = False) -> dict:
        """Close the session with a ``run_optimization`` result (its status: finished or
        stopped). Returns the final JSON object."""
        self.status = result.get("status", "finished")
        if self.status not in STATUSES:
            self.status = "finished"
        # the result's best is the optimiser's (re-evaluated alone): authoritative
        self._final = dict(
            best_cost=_finite(result.get("best_cost")), best_lambda=_finite(result.get("lambda")),
            best_feasible=result.get("feasible"), design=result.get("design"),
            report={k: _finite(v) for k, v in (result.get("report") or {}).items()},
            iterations_done=result.get("iterations", self.iterations_done),
            wall_s=result.get("wall_s"), evaluations=result.get("evaluations"),
            convergence=result.get("convergence"),
        )
        self.streamer.log_status(self.status, f"{self.iterations_done} iterations")
        return self._close(keep_live)

    def fail(self, exc: BaseException | str, keep_live: bool = False) -> dict:
        self.status = "failed"
        self.error = exc if isinstance(exc, str) else f"{type(exc).__name__}: {exc}"
        self.streamer.log_status("failed", self.error)
        return self._close(keep_live)

    def _close(self, keep_live: bool) -> dict:
        self.streamer.close()
        d = self.to_dict()
        write_json_atomic(self.json_path, d)
        if self.live is not None and self.own_live and not keep_live:
            self.live.stop()
        return d

    def close_live(self) -> None:
        if self.live is not None and self.own_live:
            self.live.stop()

    def __enter__(self) -> "SessionRecorder":
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if self.streamer.closed:
            return
        if exc_type is not None:
            self.fail(exc if exc is not None else exc_type.__name__)
        else:
            self.fail("the run ended without a result")


# --------------------------------------------------------------------------------------
# running, resuming
# --------------------------------------------------------------------------------------
def run_session(propellant: str, particles: int | None = None, iterations: int = 50, seed: int = 0,
                options=None, sessions_dir=None, live=None, stop: threading.Event | None = None,
                on_best: Callable | None = None, callbacks: Iterable[Callable] = (), checkpoint_every: int = 5,
                evaluator=None, keep_live: bool = True, **streamer_kw) -> tuple[dict, SessionRecorder]:
    """Run PSOGA with streaming and write a session. Returns ``(session json, recorder)``.

    ``live`` (a :class:`explorer.streaming.LiveViewer`) is left running (the caller owns
    it). Exceptions are recorded as status ``failed`` and re-raised.
    """
    from model.study import default_options

    if options is None:
        options = default_options(particles if particles is not None else 500)
    settings = dict(propellant=propellant, particles=options.particles, iterations=int(iterations), seed=int(seed),
                    options=options.to_dict(), checkpoint_every=int(checkpoint_every))
    rec = SessionRecorder(propellant, seed, settings, sessions_dir=sessions_dir, live=live, on_best=on_best,
                          iterations_target=int(iterations), **streamer_kw)
    try:
        result = run_optimization(propellant, iterations=iterations, seed=seed, options=options,
                                  callbacks=[rec, *callbacks], stop=stop, checkpoint=rec.checkpoint_path,
                                  checkpoint_every=checkpoint_every, evaluator=evaluator)
    except BaseException as e:
        rec.fail(e, keep_live=keep_live)
        raise
    return rec.finish(result, keep_live=keep_live), rec


def resume_session(session, iterations: int | None = None, sessions_dir=None, live=None,
                   stop: threading.Event | None = None, on_best: Callable | None = None,
                   callbacks: Iterable[Callable] = (), evaluator=None, keep_live: bool = True,
                   **streamer_kw) -> tuple[dict, SessionRecorder]:
    """Continue a stopped (or interrupted / failed) session from its checkpoint, up to
    ``iterations`` in total (default: the session's target), into a new session."""
    folder = _sessions_dir(sessions_dir)
    old = load_session(session, folder)
    status = _effective_status(old)
    if status in ("finished", "running"):
        raise ValueError(f"session {old['name']!r} is {status}; only stopped, interrupted or failed sessions "
                         "can be resumed")
    ckpt = folder / (old.get("checkpoint") or f"{old['name']}.ckpt.npz")
    if not ckpt.exists():
        raise ValueError(f"session {old['name']!r} has no checkpoint to resume from ({str(ckpt)!r} does not exist)")
    st = old.get("settings") or {}
    total = int(iterations if iterations is not None else st.get("iterations", old.get("iterations_target") or 0))
    every = int(st.get("checkpoint_every", 5))
    settings = {**st, "iterations": total, "resumed_from": old["name"]}
    rec = SessionRecorder(old["propellant"], int(old["seed"]), settings, sessions_dir=folder, live=live,
                          recording_id=old.get("recording_id"), resumed_from=old["name"], on_best=on_best,
                          iterations_target=total, **streamer_kw)
    old["resumed_by"] = rec.name
    write_json_atomic(folder / f"{old['name']}.json", old)
    try:
        result = run_optimization(old["propellant"], iterations=total, callbacks=[rec, *callbacks], stop=stop,
                                  checkpoint=rec.checkpoint_path, checkpoint_every=every, resume=ckpt,
                                  evaluator=evaluator)
    except BaseException as e:
        rec.fail(e, keep_live=keep_live)
        raise
    return rec.finish(result, keep_live=keep_live), rec


# --------------------------------------------------------------------------------------
# reading, listing, replay checks
# --------------------------------------------------------------------------------------
def _inside(path: Path, folder: Path) -> bool:
    try:
        path.resolve().relative_to(folder.resolve())
        return True
    except ValueError:
        return False


def load_session(session, sessions_dir=None) -> dict:
    """The JSON of a session given by name, .json or .rrd path (inside the sessions folder,
    or one of the shipped example sessions)."""
    jp = _locate(session, ".json", sessions_dir)
    name = jp.name[: -len(".json")]
    if not jp.exists():
        raise ValueError(f"session JSON {str(jp)!r} does not exist")
    try:
        d = json.loads(jp.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as e:
        raise ValueError(f"session JSON {str(jp)!r} is corrupt: {e}") from None
    if not isinstance(d, dict) or d.get("format") != SESSION_FORMAT:
        raise ValueError(f"session JSON {str(jp)!r} is not a lunar-ascent session (format "
                         f"{d.get('format') if isinstance(d, dict) else None!r}, expected {SESSION_FORMAT!r})")
    d.setdefault("name", name)
    return d


def _effective_status(d: dict) -> str:
    s = d.get("status")
    if s == "running" and not (d.get("pid") == os.getpid() or _pid_alive(d.get("pid"))):
        return "interrupted"
    return s if isinstance(s, str) else "unknown"


def list_sessions(sessions_dir=None, examples: bool = True) -> list[dict]:
    """One dict per session in the folder (newest first): name, status (``interrupted``
    for a ``running`` session whose process is gone, ``corrupt`` / ``no-json`` for broken
    ones), best_lambda, best_feasible, date (UTC ISO), iterations_done, recording (Path or
    None), message, example (a shipped example session), folder. With ``examples``, the
    shipped example sessions are listed too (after a session of the same name in the folder)."""
    found: dict[str, tuple[Path, bool]] = {}
    for folder, examples_here in _folders(sessions_dir)[: None if examples else 1]:
        if not folder.is_dir():
            continue
        names = {p.name[:-5] for p in folder.glob("*.json")} | {p.name[:-4] for p in folder.glob("*.rrd")}
        for name in names:
            if name not in found and (not examples_here or _is_example(name)):
                found[name] = (folder, examples_here and _is_example(name))
    out = []
    for name, (folder, example) in found.items():
        rrd = folder / f"{name}.rrd"
        row = dict(name=name, status="no-json", best_lambda=None, best_feasible=None, date=None,
                   iterations_done=None, propellant=None, seed=None,
                   recording=rrd if rrd.exists() else None, message="", example=example, folder=str(folder))
        m = _NAME_RE.match(name)
        if m:
            row["date"] = datetime.strptime(m["utc"], "%Y%m%dT%H%M%SZ").replace(tzinfo=timezone.utc).isoformat()
        if (folder / f"{name}.json").exists():
            try:
                d = load_session(folder / f"{name}.json", sessions_dir)
            except ValueError as e:
                row.update(status="corrupt", message=str(e))
            else:
                row.update(status=_effective_status(d), best_lambda=d.get("best_lambda"),
                           best_feasible=d.get("best_feasible"), iterations_done=d.get("iterations_done"),
                           propellant=d.get("propellant"), seed=d.get("seed"),
                           date=d.get("created_utc") or row["date"], message=d.get("error") or "")
        out.append(row)
    out.sort(key=lambda r: (r["date"] or "", r["name"]), reverse=True)
    return out


def resolve_recording(path, sessions_dir=None) -> Path:
    """Check a recording offered for replay: it must be an existing ``.rrd`` inside the
    sessions folder that rerun can read. Returns its resolved path; ValueError otherwise."""
    folder = _sessions_dir(sessions_dir)
    p = Path(path)
    if p.suffix and p.suffix != ".rrd":
        raise ValueError(f"recording {str(path)!r} is not an .rrd file")
    if p.exists() and not p.is_absolute() and p.parent == Path("."):
        p = p.resolve()  # a file in the working folder: it must still be inside the sessions folder
    try:
        p = _locate(p if p.suffix else Path(f"{p}.rrd"), ".rrd", sessions_dir)
    except ValueError:
        raise ValueError(f"recording {str(path)!r} is not inside the sessions folder {str(folder)!r}; "
                         "only sessions (and the shipped examples) are offered for replay") from None
    if not p.exists():
        raise ValueError(f"recording {str(p)!r} does not exist")
    with open(p, "rb") as f:
        head = f.read(4)
    if head != _RRD_MAGIC:
        raise ValueError(f"recording {str(p)!r} is corrupt or not a rerun .rrd file (no RRF2 header)")
    try:
        from rerun.chunk import RrdReader
        import warnings

        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # a footer-less (cut) file is read by a whole-file scan
            if not RrdReader(p).recordings():
                raise ValueError("no recording inside")
    except Exception as e:  # rerun raises its own error types
        raise ValueError(f"recording {str(p)!r} is corrupt: rerun cannot read it ({e})") from None
    return p.resolve()


def has_footer(path) -> bool:
    """True when the .rrd was closed properly (rerun wrote its footer / manifest)."""
    import rerun_bindings

    return bool(rerun_bindings.check_for_rrd_footer(str(path)))


def repair_recording(path) -> bool:
    """Rewrite a footer-less recording (cut by a crash) with a footer, atomically.
    Returns False when the file was fine already. The rewritten file holds the recording
    store only (the default blueprint of the cut file is dropped: the viewer lays it out
    itself)."""
    import warnings

    from rerun.chunk import RrdReader

    p = Path(path)
    if has_footer(p):
        return False
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        r = RrdReader(p)
        recs = r.recordings()
        if not recs:
            raise ValueError(f"recording {str(p)!r} holds no recording to repair")
        tmp = p.with_name(p.name + ".repair.tmp")
        try:
            r.stream(store=recs[0]).write_rrd(tmp, application_id=recs[0].application_id,
                                              recording_id=recs[0].recording_id)
            os.replace(tmp, p)
        finally:
            if tmp.exists():
                tmp.unlink()
    return True


def best_design(session, sessions_dir=None) -> Design:
    """The best design of a session (for the explorer's sliders)."""
    d = load_session(session, sessions_dir)
    if not d.get("design"):
        raise ValueError(f"session {d['name']!r} has no best design yet")
    return Design.from_dict(d["design"])
