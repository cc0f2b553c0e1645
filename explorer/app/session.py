"""One browser tab of the explorer: its widgets, wired to the parts that do the work.

* :mod:`explorer.app.state` - the design, its undo history, bounds and parsing;
* :mod:`explorer.app.worker` - the latest-wins redraw thread;
* :mod:`explorer.app.view` - evaluating a design for the screen (off the GUI thread);
* :mod:`explorer.app.scene` - the 3-D scene; :mod:`explorer.app.readouts` - the text
  panels; :mod:`explorer.app.charts` - the table of charts.

Responsiveness: GUI callbacks only record the wanted design and submit it to the worker;
the worker evaluates the *latest* wanted design, builds the meshes and chart arrays, then
pushes them to the browser in one ``atomic`` block.

Extension points for the optimiser panel (issue 6): the app's ``add_optimise_hook``
(called with each session while its "Optimise" folder is the active GUI container),
:meth:`ExplorerSession.show_design` and :meth:`ExplorerSession.set_best_design` (both
callable from any thread).
"""
from __future__ import annotations

import logging
import math
import threading
import time
from typing import Callable

from model.design import DESIGN_SPACE, Design
from model.evaluate import Reason
from model.jsonio import dumps
from model.presets import get_preset, preset_names
from model.propellants import PROPELLANTS

from . import readouts
from .charts import add_charts
from .mission_panel import MissionPanel
from .scene import COMPARE, VIEWS, SceneView
from .state import DesignState, clip_to_bounds, default_design, parse_value, switch_propellant
from .view import ViewData, compute_view, flight_state_at
from .worker import LatestWorker

log = logging.getLogger("lunar_ascent.explorer")

__all__ = ["ExplorerSession", "SLIDER_STEPS"]

#: slider resolution: (upper - lower) / SLIDER_STEPS
SLIDER_STEPS = 1000
#: the Play button moves the time slider through the flight in this many steps
PLAY_STEPS = 200
PLAY_FRAME_S = 0.05


class ExplorerSession:
    """One browser tab (or, in tests, the server-wide GUI): its design, widgets, scene, worker.

    Parameters
    ----------
    app : :class:`explorer.app.server.ExplorerApp`
    gui, scene : viser GUI / scene API (``client.gui``/``client.scene`` per tab).
    client : viser ClientHandle or None (None: downloads go to every client, camera untouched).
    design : starting design.
    """

    def __init__(self, app, gui, scene, client=None, design: Design | None = None, design_label: str = ""):
        self.app = app
        self.gui = gui
        self.client = client
        self.mission = app.mission
        d0, label0 = (design, design_label) if design is not None else default_design(app.propellant)
        self.state = DesignState(d0, label0)
        self.best_design: Design | None = None
        self.view: ViewData | None = None
        self.errors: list[str] = []  #: internal errors caught in the worker (should stay empty)
        self._syncing = False  # True while code (not the user) sets widget values
        self._closed = False
        self._play_stop = threading.Event()
        self._play_thread: threading.Thread | None = None
        self._build_gui()
        self.scene_view = SceneView(scene, self.mission, client)
        self.worker = LatestWorker(self._render, self._on_render_error, debounce_s=app.debounce_s)
        self.request()

    # ------------------------------------------------------------------ state
    @property
    def design(self) -> Design:
        return self.state.design

    @property
    def design_label(self) -> str:
        return self.state.label

    @property
    def start_design(self) -> Design:
        return self.state.start

    @property
    def latencies(self):
        """Seconds from a request to its redraw pushed to the browser."""
        return self.worker.latencies

    # ------------------------------------------------------------------ GUI
    def _build_gui(self):
        gui = self.gui
        self.w_status = gui.add_markdown("*evaluating ...*")
        self.w_headline = gui.add_markdown("")
        with gui.add_folder("Constraints", expand_by_default=True):
            self.w_constraints = gui.add_markdown("")
        self.w_view = gui.add_dropdown("View", VIEWS, initial_value=VIEWS[0])
        self.w_view.on_update(lambda _: self._on_view())
        tabs = gui.add_tab_group()
        with tabs.add_tab("Design"):
            self._build_design_tab()
        with tabs.add_tab("Budgets"):
            with gui.add_folder("Delta-v budget (Table 5)"):
                self.w_t5 = gui.add_markdown("")
            with gui.add_folder("Mass budget (Table 6)"):
                self.w_t6 = gui.add_markdown("")
            with gui.add_folder("Operating conditions (Table 7)"):
                self.w_t7 = gui.add_markdown("")
        with tabs.add_tab("Plots"):
            self.w_plots = add_charts(gui)
        with tabs.add_tab("Scene"):
            self.w_cutaway = gui.add_checkbox("Cut-away case and tank", initial_value=True)
            self.w_cutaway.on_update(lambda _: self.request())
            self.w_transparent = gui.add_checkbox("Transparent case and tank", initial_value=False)
            self.w_transparent.on_update(lambda _: self.request())
            self.w_labels = gui.add_checkbox("Dimension labels", initial_value=True)
            self.w_labels.on_update(lambda _: self.request())
            self.w_time = gui.add_slider("Flight time [s]", min=0.0, max=1.0, step=1.0, initial_value=0.0)
            self.w_time.on_update(lambda _: self._on_time())
            self.w_play = gui.add_button("Play")
            self.w_play.on_click(lambda _: self.toggle_play())
            self.w_time_readout = gui.add_markdown("")
            self.w_legend = gui.add_markdown(readouts.phase_legend_markdown())
        with tabs.add_tab("Mission"):
            self.mission_panel = MissionPanel(gui, self)  # payload, orbit, site, limits (issue 12)
        with tabs.add_tab("Optimise"):
            # Filled by the optimiser panel (issue 6) through ExplorerApp.add_optimise_hook.
            self.optimise_folder = gui.add_folder("Optimise")
            with self.optimise_folder:
                self.w_best = gui.add_markdown("*No optimiser attached. Run `lunar-ascent optimize` panel hooks here.*")
                self.w_load_best = gui.add_button("Show best design", visible=False)
                self.w_load_best.on_click(lambda _: self.best_design is not None and self.show_design(self.best_design))
        for hook in list(self.app.optimise_hooks):
            self.run_optimise_hook(hook)

    def _build_design_tab(self):
        gui = self.gui
        self.w_prop = gui.add_dropdown("Propellant", tuple(PROPELLANTS), initial_value=self.design.propellant)
        self.w_prop.on_update(lambda _: self._on_propellant())
        self.w_preset = gui.add_dropdown("Preset", self._preset_options(), initial_value=self._preset_options()[0])
        b = gui.add_button("Load preset")
        b.on_click(lambda _: self._on_load_preset())
        self.w_sliders = {}
        lo, hi = DESIGN_SPACE.bounds(self.design.propellant)
        for group, title in (("motor", "Motor (x_HRM)"), ("trajectory", "Trajectory (x_flight)")):
            with gui.add_folder(title):
                for i, var in enumerate(DESIGN_SPACE.variables):
                    if var.group != group:
                        continue
                    val = float(getattr(self.design, var.name))
                    s = gui.add_slider(f"{var.symbol} [{var.unit}]" if var.unit != "-" else var.symbol,
                                       min=float(lo[i]), max=float(hi[i]), step=self._step(lo[i], hi[i]),
                                       initial_value=val, hint=f"{var.description} ({var.name})")
                    s.on_update(self._slider_cb(var.name))
                    self.w_sliders[var.name] = s
        with gui.add_folder("Exact value", expand_by_default=False):
            self.w_exact_var = gui.add_dropdown("Variable", DESIGN_SPACE.names, initial_value=DESIGN_SPACE.names[0])
            self.w_exact_text = gui.add_text("Value", initial_value="")
            self.w_exact_var.on_update(lambda _: self._sync_exact_text())
            be = gui.add_button("Set value")
            be.on_click(lambda _: self.apply_exact())
            self.w_exact_msg = gui.add_markdown("")
            self._sync_exact_text()
        with gui.add_folder("Edit"):
            bu = gui.add_button("Undo")
            bu.on_click(lambda _: self.undo())
            br = gui.add_button("Reset")
            br.on_click(lambda _: self.reset())
        with gui.add_folder("Export", expand_by_default=False):
            for label, kind in (("Download design (JSON)", "json"), ("Download rocket (GLB)", "glb"),
                                ("Download rocket (STL)", "stl")):
                bx = gui.add_button(label)
                bx.on_click(lambda _, k=kind: self.download(k))

    def run_optimise_hook(self, hook: Callable[["ExplorerSession"], None]) -> None:
        """Call ``hook(self)`` with this session's "Optimise" folder as the GUI container."""
        with self.optimise_folder:
            try:
                hook(self)
            except Exception as e:  # a broken plug-in must not break the explorer
                log.exception("optimise hook failed")
                self.errors.append(f"optimise hook: {e}")

    @staticmethod
    def _step(lo: float, hi: float) -> float:
        raw = (hi - lo) / SLIDER_STEPS
        return float(10.0 ** math.floor(math.log10(raw)))  # a round step: 0.001, 0.01, ...

    def _preset_options(self) -> tuple[str, ...]:
        names = list(preset_names()) + list(self.app.session_designs())
        if self.best_design is not None:
            names.append("optimiser best")
        return tuple(names)

    def _slider_cb(self, name: str):
        def cb(event):
            if self._syncing:
                return
            self.set_variable(name, float(event.target.value), from_widget=True)
        return cb

    def _sync_widgets(self):
        """Push the design to the widgets without firing their callbacks' effects."""
        with self.state.lock:
            self._syncing = True
            try:
                d = self.design
                lo, hi = DESIGN_SPACE.bounds(d.propellant)
                if self.w_prop.value != d.propellant:
                    self.w_prop.value = d.propellant
                for i, n in enumerate(DESIGN_SPACE.names):
                    s = self.w_sliders[n]
                    if s.min != lo[i] or s.max != hi[i]:
                        s.min, s.max, s.step = float(lo[i]), float(hi[i]), self._step(lo[i], hi[i])
                    v = float(getattr(d, n))
                    if s.value != v:
                        s.value = v
                self._sync_exact_text()
            finally:
                self._syncing = False

    def _sync_exact_text(self):
        n = self.w_exact_var.value
        self.w_exact_text.value = repr(float(getattr(self.design, n)))

    def _message(self, text: str):
        self.w_exact_msg.content = f"**note:** {text}"

    # ------------------------------------------------------------------ design changes
    def set_variable(self, name: str, value: float, from_widget: bool = False) -> None:
        """Change one variable (clipped into its bounds; a non-finite value is refused)."""
        i = DESIGN_SPACE.index(name)
        lo, hi = DESIGN_SPACE.bounds(self.design.propellant, self.mission)
        if not math.isfinite(value):
            self._message(f"{name} = {value} is not finite; allowed: [{lo[i]:g}, {hi[i]:g}]")
            self._sync_widgets()
            return
        v = float(min(max(value, lo[i]), hi[i]))
        if not self.state.set_variable(name, v):
            return
        if v != value or not from_widget:
            if v != value:
                self._message(f"{name} = {value:g} is outside [{lo[i]:g}, {hi[i]:g}]; clipped to {v:g}")
            self._sync_widgets()
        self.request()

    def set_design(self, design: Design, label: str = "", undoable: bool = True) -> None:
        """Replace the whole design (any thread). Out-of-bounds values are clipped."""
        self.state.set_design(design, label, undoable)
        self._sync_widgets()
        self.request()

    def show_design(self, design: Design, label: str = "optimiser") -> None:
        """Thread-safe: show ``design`` in this tab (for the optimiser panel)."""
        self.set_design(design, label=label)

    def set_best_design(self, design: Design, label: str = "optimiser best", info: str = "") -> None:
        """Thread-safe: record the optimiser's best design (offered as a preset and a button)."""
        with self.state.lock:
            self.best_design = clip_to_bounds(design)
        self.w_best.content = f"**{label}** ({design.propellant}) {info}".strip()
        self.w_load_best.visible = True
        self.w_preset.options = self._preset_options()

    def undo(self) -> None:
        if not self.state.undo():
            self._message("nothing to undo")
            return
        self._sync_widgets()
        self.request()

    def reset(self) -> None:
        self.set_design(self.start_design, label="reset")

    def _on_propellant(self):
        if self._syncing:
            return
        p = self.w_prop.value
        if p == self.design.propellant:
            return
        self.set_design(switch_propellant(self.design, p), label=f"switched to {p}")

    def _on_load_preset(self):
        name = self.w_preset.value
        try:
            if name == "optimiser best" and self.best_design is not None:
                d = self.best_design
            elif name.startswith("session "):
                d = self.app.session_designs()[name]
            else:
                d = get_preset(name)
        except (ValueError, KeyError) as e:
            self._message(str(e))
            return
        self.set_design(d, label=name)

    def apply_exact(self) -> None:
        """The "Set value" button: parse the exact-entry text and apply it (errors shown, not raised)."""
        name = self.w_exact_var.value
        try:
            v = parse_value(name, self.w_exact_text.value, self.design.propellant)
        except ValueError as e:
            self.w_exact_msg.content = f"**error:** {e}"
            return
        self.w_exact_msg.content = f"set {name} = {v:g}"
        self.set_variable(name, v)

    # ------------------------------------------------------------------ redraw
    def request(self) -> None:
        """Ask the worker to redraw the current design (latest request wins)."""
        self.worker.submit(self.design)

    def wait_idle(self, timeout: float = 10.0) -> bool:
        """Block until every requested redraw is on screen (tests, benchmarks)."""
        return self.worker.wait_idle(timeout)

    def _on_render_error(self, e: Exception) -> None:
        log.exception("explorer redraw failed", exc_info=e)
        self.errors.append(repr(e))
        try:
            self.w_status.content = f"**internal error**  while drawing this design: {e}"
        except Exception:  # pragma: no cover - session already torn down
            pass

    def _render(self, design: Design):
        vd = compute_view(design, self.mission, sections=self.app.sections, cutaway=self.w_cutaway.value)
        if self._closed:
            return
        compare = self._compare_views(vd) if self.w_view.value == COMPARE else None
        first = self.view is None
        sv = self.scene_view
        with self.app.server.atomic():
            self.view = vd
            label = self.design_label or ""
            if label.startswith("paper-") and vd.reason != Reason.FEASIBLE:
                note = (" — the paper's Table 4 vector is rounded and does not reach the orbit in our model; "
                        "move the sliders or load an `ours-*` preset")
            else:
                note = ""
            self.w_status.content = f"**{PROPELLANTS[design.propellant].label}** · design: *{label or 'custom'}*{note}"
            self.w_headline.content = readouts.headline_markdown(vd)
            self.w_constraints.content = readouts.constraints_markdown(vd, self.mission)
            t = readouts.tables_markdown(vd)
            self.w_t5.content, self.w_t6.content, self.w_t7.content = t["table5"], t["table6"], t["table7"]
            for k, data in vd.charts.items():
                self.w_plots[k].data = data
            sv.draw_rocket(vd, self.w_cutaway.value, self.w_transparent.value, self.w_labels.value)
            sv.draw_moon(vd)
            if compare is not None:
                sv.draw_compare(compare, {p: PROPELLANTS[p].label for p in PROPELLANTS}, self.w_transparent.value)
            self._update_time_slider(vd)
            if first:
                sv.set_camera(self.w_view.value, vd)
        self.app.server.flush()

    def _compare_views(self, vd: ViewData) -> list[ViewData]:
        """Both propellants side by side (Fig. 16): this tab's design for its propellant,
        and for the other one the last design this tab used for it (else its default)."""
        out = []
        for p in PROPELLANTS:
            if p == vd.design.propellant:
                out.append(vd)
            else:
                out.append(compute_view(self.state.design_for(p), self.mission, sections=self.app.sections,
                                        cutaway=self.w_cutaway.value))
        return out

    def _on_view(self):
        self.scene_view.show(self.w_view.value)
        self.scene_view.set_camera(self.w_view.value, current=self.view)
        self.request()

    # ------------------------------------------------------------------ flight time
    def _update_time_slider(self, vd: ViewData):
        h = vd.history
        t_end = float(h["t"][-1]) if h is not None and len(h["t"]) > 1 else 1.0
        self._syncing = True
        try:
            self.w_time.max = max(t_end, 1.0)
            if self.w_time.value > t_end:
                self.w_time.value = t_end
        finally:
            self._syncing = False
        self._on_time()

    def _on_time(self):
        vd = self.view
        st = flight_state_at(vd.history if vd is not None else None, float(self.w_time.value))
        if st is None:
            self.w_time_readout.content = "*no trajectory: the motor cannot work*"
            return
        txt = readouts.time_readout(st)
        self.scene_view.place_marker(st, txt)
        self.w_time_readout.content = txt

    def toggle_play(self):
        """Play/pause: moves the time slider through the flight in about 10 s."""
        if self._play_thread is not None and self._play_thread.is_alive():
            self._play_stop.set()
            return
        self._play_stop.clear()
        self.w_play.label = "Pause"

        def run():
            try:
                t_end = float(self.w_time.max)
                if self.w_time.value >= t_end:
                    self.w_time.value = 0.0
                dt = max(t_end / PLAY_STEPS, 1.0)
                while not self._play_stop.is_set() and not self._closed:
                    nv = min(float(self.w_time.value) + dt, t_end)
                    self.w_time.value = nv
                    if nv >= t_end:
                        break
                    time.sleep(PLAY_FRAME_S)
            finally:
                try:
                    self.w_play.label = "Play"
                except Exception:  # pragma: no cover
                    pass

        self._play_thread = threading.Thread(target=run, name="explorer-play", daemon=True)
        self._play_thread.start()

    # ------------------------------------------------------------------ export
    def export_bytes(self, kind: str) -> tuple[str, bytes]:
        """(filename, content) of the current design: ``json``, ``glb`` or ``stl``."""
        from explorer.mesh import glb_bytes, stl_bytes

        d = self.design
        stem = f"design_{d.propellant}"
        if kind == "json":
            return stem + ".json", (dumps(d.to_dict()) + "\n").encode()
        if kind not in ("glb", "stl"):
            raise ValueError(f"kind = {kind!r}; allowed: json, glb, stl")
        vd = self.view if self.view is not None and self.view.design == d else compute_view(d, self.mission, meshes=False)
        if vd.geometry is None:
            raise ValueError(f"this design has no drawable geometry ({vd.mesh_error})")
        cut = bool(self.w_cutaway.value)
        data = glb_bytes(vd.geometry, cutaway=cut) if kind == "glb" else stl_bytes(vd.geometry, cutaway=cut)
        return f"rocket_{d.propellant}.{kind}", data

    def download(self, kind: str) -> None:
        try:
            name, data = self.export_bytes(kind)
        except ValueError as e:
            self._message(str(e))
            return
        target = self.client if self.client is not None else self.app.server
        target.send_file_download(name, data, save_immediately=True)

    # ------------------------------------------------------------------ teardown
    def close(self):
        self._closed = True
        self._play_stop.set()
        self.worker.close()
        panel = getattr(self, "optimise_panel", None)  # a closed tab stops its run and live viewer
        if panel is not None:
            panel.close()
