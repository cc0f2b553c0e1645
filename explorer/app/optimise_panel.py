"""The explorer's "Optimise" panel (issue 6): start / stop a PSOGA run from the browser,
watch it in rerun's web viewer, see the best rocket in the explorer's scene.

Wiring (explorer/app/server.py): ``install_optimise_panel(app)`` registers
:func:`optimise_hook` with :meth:`ExplorerApp.add_optimise_hook`, so every tab gets its
own panel inside its "Optimise" folder. The run goes to a background thread (the GUI
and scene stay responsive); each improvement calls ``session_api.show_design`` (the
sliders and scene follow the best design) and ``session_api.set_best_design``. The live
stream is served by a :class:`explorer.recording.viewer.LiveViewer` on 127.0.0.1 (the
panel shows its link) and saved as a session in the sessions folder
(:mod:`explorer.recording.sessions`).
"""
from __future__ import annotations

import html
import logging
import threading
import time

from model.propellants import PROPELLANTS
from model.study import default_options

from ..recording.sessions import run_session
from ..recording.store import best_design, list_sessions
from ..recording.viewer import LiveViewer

log = logging.getLogger("lunar_ascent.optimise_panel")

__all__ = ["OptimisePanel", "add_optimise_panel", "install_optimise_panel", "optimise_hook"]


class OptimisePanel:
    """Widgets and the background run of one panel (see :func:`add_optimise_panel`)."""

    def __init__(self, gui, session_api, sessions_dir=None, live_viewer: bool = True,
                 default_particles: int = 200, default_iterations: int = 30, follow_best: bool = True):
        self.gui, self.api = gui, session_api
        self.sessions_dir = sessions_dir
        self.live_viewer = live_viewer
        self.follow_best = follow_best
        self.live: LiveViewer | None = None
        self.thread: threading.Thread | None = None
        self.stop_event = threading.Event()
        self.result: dict | None = None
        self.recorder = None
        self.error: str | None = None
        self.iteration = 0
        self._lock = threading.Lock()
        prop0 = getattr(getattr(session_api, "design", None), "propellant", None) or next(iter(PROPELLANTS))
        with gui.add_folder("Run PSOGA", expand_by_default=True):
            self.w_prop = gui.add_dropdown("Propellant", tuple(PROPELLANTS), initial_value=prop0)
            self.w_particles = gui.add_number("Particles", default_particles, min=4, max=100_000, step=1)
            self.w_iterations = gui.add_number("Iterations", default_iterations, min=0, max=100_000, step=1)
            self.w_seed = gui.add_number("Seed", 0, min=0, max=2**31 - 1, step=1)
            self.w_start = gui.add_button("Start", color="green")
            self.w_stop = gui.add_button("Stop", color="red", disabled=True)
            self.w_progress = gui.add_progress_bar(0.0, animated=False)
            self.w_status = gui.add_markdown("*idle*")
            self.w_link = gui.add_html("")
        with gui.add_folder("Saved sessions", expand_by_default=False):
            self.w_sessions = gui.add_dropdown("Session", self._session_names() or ("(none)",))
            self.w_refresh = gui.add_button("Refresh list")
            self.w_load = gui.add_button("Load best design")
            self.w_sess_msg = gui.add_markdown("")
        self.w_start.on_click(lambda _: self.start())
        self.w_stop.on_click(lambda _: self.stop())
        self.w_refresh.on_click(lambda _: self.refresh_sessions())
        self.w_load.on_click(lambda _: self.load_selected())

    # ------------------------------------------------------------------ sessions list
    def _session_names(self) -> tuple[str, ...]:
        return tuple(r["name"] for r in list_sessions(self.sessions_dir) if r["status"] not in ("corrupt", "no-json"))

    def refresh_sessions(self) -> None:
        names = self._session_names() or ("(none)",)
        self.w_sessions.options = names
        self.w_sessions.value = names[0]

    def load_selected(self) -> None:
        name = self.w_sessions.value
        try:
            d = best_design(name, self.sessions_dir)
        except ValueError as e:
            self.w_sess_msg.content = f"**cannot load:** {html.escape(str(e))}"
            return
        self.api.show_design(d, label=f"session {name}")
        self.w_sess_msg.content = f"loaded the best design of `{name}`"

    # ------------------------------------------------------------------ run
    @property
    def running(self) -> bool:
        return self.thread is not None and self.thread.is_alive()

    def start(self) -> None:
        with self._lock:
            if self.running:
                return
            try:
                particles, iterations, seed = int(self.w_particles.value), int(self.w_iterations.value), int(self.w_seed.value)
                options = default_options(particles)
            except (ValueError, TypeError) as e:
                self.w_status.content = f"**error:** {html.escape(str(e))}"
                return
            prop = self.w_prop.value
            self.stop_event = threading.Event()
            self.result, self.error, self.iteration = None, None, 0
            self.w_progress.value = 0.0
            self.w_start.disabled, self.w_stop.disabled = True, False
            self.w_status.content = f"starting {prop}, N = {particles}, {iterations} iterations, seed {seed} ..."
            self.thread = threading.Thread(target=self._run, args=(prop, options, iterations, seed),
                                           name="optimise-panel", daemon=True)
            self.thread.start()

    def stop(self) -> None:
        self.stop_event.set()
        self.w_status.content = "stopping after this iteration ..."

    def wait(self, timeout: float | None = None) -> bool:
        t = self.thread
        if t is not None:
            t.join(timeout)
        return not self.running

    def _ensure_live(self) -> LiveViewer | None:
        if not self.live_viewer:
            return None
        if self.live is not None and self.live.running:
            self.live.stop()  # one live server per run: the next run is a new recording
        self.live = LiveViewer("web")
        return self.live

    def _progress(self, iterations: int):
        t0 = time.perf_counter()

        def cb(st):
            self.iteration = int(st.iteration)
            frac = 1.0 if iterations == 0 else min(1.0, st.iteration / iterations)
            self.w_progress.value = 100.0 * frac
            lam = st.best_info.get("lambda")
            lam_s = f"{lam:.4f}" if isinstance(lam, float) else "-"
            feas = "feasible" if st.best_info.get("feasible") else "not feasible"
            self.w_status.content = (f"iteration **{st.iteration}/{iterations}**, best lambda **{lam_s}** ({feas}), "
                                     f"cost {st.best_cost:.4g}, {time.perf_counter() - t0:.1f} s")
            return None
        return cb

    def _on_best(self, design, ev, st) -> None:
        lam = float(ev.lam[0])
        info = f"lambda {lam:.4f} at iteration {st.iteration}"
        try:
            self.api.set_best_design(design, label="optimiser best", info=info)
            if self.follow_best:
                self.api.show_design(design, label=f"optimiser best (it. {st.iteration})")
        except Exception:  # the explorer tab may have closed: the run goes on
            log.exception("showing the best design failed")

    def _run(self, prop, options, iterations, seed) -> None:
        try:
            live = self._ensure_live()
            if live is not None:
                self.w_link.content = (f'<a href="{html.escape(live.url)}" target="_blank" rel="noopener">'
                                       f'open the live rerun viewer</a>')
            # the tab's mission (its Mission panel): the run, its session and its rerun ring
            mission = getattr(self.api, "mission", None)
            d, rec = run_session(prop, iterations=iterations, seed=seed, options=options,
                                 **({"mission": mission} if mission is not None else {}),
                                 sessions_dir=self.sessions_dir, live=live, stop=self.stop_event,
                                 on_best=self._on_best, callbacks=[self._progress(iterations)])
            self.result, self.recorder = d, rec
            lam = d.get("best_lambda")
            self.w_status.content = (f"**{d['status']}** after {d['iterations_done']} iterations: best lambda "
                                     f"{lam:.4f} ({'feasible' if d.get('best_feasible') else 'not feasible'}); "
                                     f"session `{rec.name}`")
            if d["status"] == "finished":
                self.w_progress.value = 100.0
        except Exception as e:
            log.exception("optimisation failed")
            self.error = f"{type(e).__name__}: {e}"
            self.w_status.content = f"**failed:** {html.escape(self.error)}"
        finally:
            self.w_start.disabled, self.w_stop.disabled = False, True
            try:
                self.refresh_sessions()
            except Exception:
                log.exception("refreshing the sessions list failed")

    def close(self) -> None:
        """Stop the run and the live server (call when the tab or the app closes)."""
        self.stop_event.set()
        self.wait(60.0)
        if self.live is not None:
            self.live.stop()


def add_optimise_panel(gui_or_client, session_api, **kw) -> OptimisePanel:
    """Build the panel in ``gui_or_client`` (a viser GUI API, or a client/session with a
    ``.gui``) inside the current GUI container. ``session_api`` needs
    ``show_design(design, label=...)`` and ``set_best_design(design, label=..., info=...)``
    (thread-safe; :class:`explorer.app.session.ExplorerSession` has both)."""
    gui = getattr(gui_or_client, "gui", gui_or_client)
    return OptimisePanel(gui, session_api, **kw)


def optimise_hook(session, **kw) -> OptimisePanel:
    """``ExplorerApp.add_optimise_hook`` entry: one panel per explorer tab."""
    panel = add_optimise_panel(session.gui, session, **kw)
    session.optimise_panel = panel
    return panel


def install_optimise_panel(app, **kw) -> None:
    """Give every (current and future) tab of an :class:`explorer.app.server.ExplorerApp` a panel."""
    app.add_optimise_hook(lambda s: optimise_hook(s, **kw))
