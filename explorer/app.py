"""The design explorer (`lunar-ascent explore`): a viser web app around the coupled model.

Every browser tab gets its own :class:`ExplorerSession` (its own design, GUI and scene,
built in ``server.on_client_connect`` on ``client.gui`` / ``client.scene``), so two users
on one server never move each other's sliders.

Responsiveness: GUI callbacks only record the wanted design and wake the session's
worker thread; the worker evaluates the *latest* wanted design (a single slot, so stale
work is never queued: a drag that outruns the model skips intermediate values), builds
the meshes and plot arrays, then pushes them to the browser in one ``atomic`` block.

Scenes (z up in both):
- rocket and compare views: metres, nozzle exit at z = 0 (:mod:`explorer.mesh`);
- Moon view: 1 scene unit = :data:`MOON_UNIT_M` = 10 km, Moon centre at the origin, the
  equatorial (orbit) plane is z = 0 and the launch site is on +x (the trajectory's
  Moon-centred inertial frame, :func:`model.trajectory.fly`). 10 km units keep the whole
  Moon inside viser's default camera far plane (1000 units).

Extension points for the optimiser panel (issue 6): :meth:`ExplorerApp.add_optimise_hook`
(called with each session while its "Optimise" folder is the active GUI container),
:meth:`ExplorerSession.show_design` and :meth:`ExplorerSession.set_best_design` (both
callable from any thread), :meth:`ExplorerApp.broadcast_best`.
"""
from __future__ import annotations

import json
import logging
import math
import threading
import time
from collections import deque
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

from model.design import DESIGN_SPACE, Design
from model.evaluate import Evaluation, Reason, evaluate_design, reason_text
from model.mission import DEFAULT_MISSION, Mission
from model.presets import get_preset, preset_names
from model.propellants import PROPELLANTS

from .paths import example_sessions_dir, outputs_dir, sessions_dir

log = logging.getLogger("lunar_ascent.explorer")

#: metres per scene unit in the Moon view (see module docstring)
MOON_UNIT_M = 1.0e4

VIEWS = ("Rocket", "Compare propellants", "Moon & ascent")

#: trajectory phases (``flight.history["phase"]``) and their arc colours (RGB 0-255)
PHASE_NAMES = ("vertical rise", "pitch-over", "BLT guidance", "coast", "insertion burn")
PHASE_COLORS = ((230, 60, 60), (250, 160, 40), (80, 200, 90), (120, 160, 255), (220, 90, 220))

#: Table 6 (mass budget, kg except the last three) and Table 7 (operating conditions) rows:
#: (report key, label, unit, SI -> display factor)
TABLE6_ROWS = [("m_ox", "oxidizer", "kg", 1), ("m_fu", "fuel", "kg", 1), ("m_c", "chamber", "kg", 1),
               ("m_tk", "tank", "kg", 1), ("m_noz", "nozzle", "kg", 1), ("m_feed", "feed (pressurant)", "kg", 1),
               ("m_cont", "contingency", "kg", 1), ("m_bed", "catalytic bed", "kg", 1), ("m_sh", "shrouds", "kg", 1),
               ("m_anc", "ancillaries", "kg", 1), ("L_tot", "L_tot", "m", 1), ("D_tot", "D_tot", "m", 1),
               ("k_s", "k_s", "-", 1)]
TABLE7_ROWS = [("F_max", "F_max", "kN", 1e-3), ("OF_avg", "O/F avg", "-", 1), ("p_c_avg", "p_c avg", "bar", 1e-5),
               ("r_dot_avg", "r_dot avg", "mm/s", 1e3), ("Isp_avg", "Isp avg", "s", 1), ("I_tot", "I_tot", "kN s", 1e-3),
               ("m_0", "m_0", "kg", 1), ("m_f", "m_f", "kg", 1)]
TABLE5_ROWS = [("v_i", "v_i (launch site)", "m/s"), ("v_f", "v_f (final)", "m/s"), ("dv_grav", "dv_grav", "m/s"),
               ("dv_mis", "dv_mis", "m/s"), ("dv_prop", "dv_prop", "m/s")]

#: slider resolution: (upper - lower) / SLIDER_STEPS
SLIDER_STEPS = 1000

#: undo: consecutive changes of one variable within this many seconds are one undo step (a drag)
UNDO_MERGE_S = 1.5


# --------------------------------------------------------------------------- designs


def default_design(propellant: str) -> tuple[Design, str]:
    """The design the explorer opens on: our shipped optimum (``ours-<propellant>``) when
    present, else the paper's Table 4 vector (which misses the orbit in our model)."""
    if propellant not in PROPELLANTS:
        raise ValueError(f"propellant = {propellant!r} is not known; allowed: {', '.join(PROPELLANTS)}")
    names = preset_names()
    for name in (f"ours-{propellant}", f"paper-{propellant}"):
        if name in names:
            return get_preset(name), name
    raise ValueError(f"no preset for propellant = {propellant!r}")  # pragma: no cover


def saved_session_designs(root: Path | str = "sessions", limit: int = 20) -> dict[str, Design]:
    """Best designs of saved optimisation sessions under ``root``: ``<root>/<name>.json``
    (what the optimiser's session recorder writes, issue 6) and ``<root>/<run>/result.json``
    or ``best.json`` (what ``lunar-ascent optimize`` writes), whenever
    :meth:`model.design.Design.load` reads them (a design, or an object with a ``"design"``
    key). Unreadable files and sessions without a design yet are skipped; the ``limit`` most
    recent are kept. Keys: ``"session <name>"``."""
    root = Path(root)
    if not root.is_dir():
        return {}
    files = []
    for p in root.iterdir():
        if p.is_file() and p.suffix == ".json":
            files.append((p.stem, p))
        elif p.is_dir():
            for fname in ("best.json", "result.json"):
                if (p / fname).is_file():
                    files.append((p.name, p / fname))
                    break
    files.sort(key=lambda nf: nf[1].stat().st_mtime)
    out: dict[str, Design] = {}
    for name, f in files[-limit:]:
        try:
            out[f"session {name}"] = Design.load(f)
        except (ValueError, OSError, TypeError):
            continue
    return out


def clip_to_bounds(design: Design) -> Design:
    """``design`` with every variable clipped into its bounds (non-finite -> mid-range)."""
    lo, hi = DESIGN_SPACE.bounds(design.propellant)
    x = design.to_array()
    x = np.where(np.isfinite(x), np.clip(x, lo, hi), 0.5 * (lo + hi))
    return Design.from_array(x, design.propellant)


def switch_propellant(design: Design, propellant: str) -> Design:
    """Same design for another propellant: every variable kept except ``a``, which keeps its
    relative position in the propellant's range (the two `a` ranges barely overlap)."""
    if propellant not in PROPELLANTS:
        raise ValueError(f"propellant = {propellant!r} is not known; allowed: {', '.join(PROPELLANTS)}")
    lo0, hi0 = PROPELLANTS[design.propellant].a_bounds
    lo1, hi1 = PROPELLANTS[propellant].a_bounds
    u = min(max((design.a - lo0) / (hi0 - lo0), 0.0), 1.0)
    d = design.to_dict()
    d.update(propellant=propellant, a=lo1 + u * (hi1 - lo1))
    return clip_to_bounds(Design.from_dict(d))


def parse_value(name: str, text: str, propellant: str) -> float:
    """Exact-entry parser: ``text`` as a number for variable ``name``, within its bounds.

    Raises ValueError naming the variable, the value and the allowed range."""
    i = DESIGN_SPACE.index(name)
    lo, hi = DESIGN_SPACE.bounds(propellant)
    unit = DESIGN_SPACE.variables[i].unit
    try:
        v = float(str(text).strip())
    except ValueError:
        raise ValueError(f"{name} = {text!r} is not a number; allowed: [{lo[i]:g}, {hi[i]:g}] {unit}") from None
    if not math.isfinite(v) or v < lo[i] or v > hi[i]:
        raise ValueError(f"{name} = {text.strip()} {unit} is outside its bounds [{lo[i]:g}, {hi[i]:g}]"
                         + (f" for propellant {propellant}" if name == "a" else ""))
    return v


# --------------------------------------------------------------------------- computed view


@dataclass
class ViewData:
    """Everything one design needs on screen, computed off the GUI thread."""

    design: Design
    evaluation: Evaluation
    report: dict
    reason: int
    motor_ok: bool
    geometry: object | None  #: model.geometry.RocketGeometry, or None if it could not be built
    meshes: dict = field(default_factory=dict)  #: component name -> trimesh.Trimesh
    mesh_error: str | None = None
    history: dict | None = None  #: flight history (None when the motor cannot work)
    plots: dict = field(default_factory=dict)  #: plot name -> tuple of 1-D arrays
    compute_s: float = 0.0


def _f(rep: dict, key: str) -> float:
    v = rep.get(key, float("nan"))
    try:
        return float(v)
    except (TypeError, ValueError):
        return float("nan")


def burn_series(ev: Evaluation) -> dict[str, np.ndarray]:
    """Motor histories of both burns on one burn-time axis [s] (burn 2 shifted by t_1)."""
    b1, b2 = ev.motor.ballistics.burn1, ev.motor.ballistics.burn2
    t1 = float(np.asarray(b1.duration).reshape(-1)[0])
    out = {"t": np.concatenate([b1.t[0], b2.t[0] + t1])}
    for k in ("thrust", "mdot_ox", "mdot_fu", "p_c", "D_t", "cstar", "of"):
        out[k] = np.concatenate([getattr(b1, k)[0], getattr(b2, k)[0]])
    return out


def flown_history(history: dict | None) -> dict | None:
    """The history up to where the vehicle meets the surface (the record of a crashing
    design carries on below it), so the arc, marker and plots end where the flight does."""
    if history is None:
        return None
    alt = np.asarray(history["altitude"], float)
    below = np.nonzero(alt[1:] < 0.0)[0]
    if below.size == 0:
        return history
    n = int(below[0]) + 2  # keep the first sample below the surface: the arc touches it
    return {k: (v[:n] if isinstance(v, np.ndarray) and v.shape[:1] == alt.shape else v) for k, v in history.items()}


def plot_arrays(ev: Evaluation, history: dict | None) -> dict[str, tuple[np.ndarray, ...]]:
    """uPlot data (x first) for the five plots, in display units."""
    plots: dict[str, tuple[np.ndarray, ...]] = {}
    if history is not None:
        t = np.asarray(history["t"], float)
        plots["altitude"] = (t, np.asarray(history["altitude"]) / 1e3)
        plots["angles"] = (t, np.asarray(history["thrust_elevation_deg"], float), np.asarray(history["fpa_deg"], float))
    else:
        z = np.zeros(2)
        plots["altitude"] = (np.array([0.0, 1.0]), z)
        plots["angles"] = (np.array([0.0, 1.0]), z, z)
    b = burn_series(ev)
    clean = {k: np.nan_to_num(np.asarray(v, float), nan=0.0, posinf=0.0, neginf=0.0) for k, v in b.items()}
    plots["thrust"] = (clean["t"], clean["thrust"] / 1e3, clean["mdot_ox"] + clean["mdot_fu"], clean["mdot_ox"])
    plots["pressure"] = (clean["t"], clean["p_c"] / 1e5, clean["D_t"] * 1e3)
    plots["cstar"] = (clean["t"], clean["cstar"], clean["of"])
    return plots


def compute_view(design: Design, mission: Mission = DEFAULT_MISSION, sections: int = 48,
                 cutaway: bool = True, meshes: bool = True) -> ViewData:
    """Evaluate ``design`` and prepare meshes and plot data. Never raises for a design that
    passes :meth:`Design.validate`; motor/flight failures come back as ``reason``."""
    from explorer.mesh import rocket_meshes  # trimesh import kept out of module import time

    t0 = time.perf_counter()
    ev = evaluate_design(design, mission=mission, record=True)
    rep = ev.report(0)
    reason = int(ev.reason[0])
    motor_ok = int(ev.motor.reason[0]) == 0
    geom, mesh_d, mesh_err = None, {}, None
    try:
        geom = ev.motor.geometry(0)
        if meshes:
            mesh_d = rocket_meshes(geom, sections=sections, cutaway=cutaway)
    except (ValueError, ArithmeticError) as e:  # e.g. a motor too degenerate to draw
        geom, mesh_d, mesh_err = None, {}, str(e)
    history = flown_history(ev.flight.history) if motor_ok else None
    vd = ViewData(design=design, evaluation=ev, report=rep, reason=reason, motor_ok=motor_ok, geometry=geom,
                  meshes=mesh_d, mesh_error=mesh_err, history=history, plots=plot_arrays(ev, history))
    vd.compute_s = time.perf_counter() - t0
    return vd


# --------------------------------------------------------------------------- text readouts


def _fmt(v: float, spec: str = ".4g") -> str:
    return "n/a" if not np.isfinite(v) else format(v, spec)


def headline_markdown(vd: ViewData) -> str:
    r = vd.report
    ok = vd.reason == Reason.FEASIBLE
    status = "**FEASIBLE**: " if ok else f"**NOT FEASIBLE** ({Reason(vd.reason).name}): "
    return (f"{status}{reason_text(vd.reason)}\n\n"
            f"| λ = m_u/m_0 | m_0 [kg] | m_f [kg] | cost |\n|---|---|---|---|\n"
            f"| λ = {_fmt(_f(r, 'lambda'), '.4f')} | {_fmt(_f(r, 'm_0'), '.2f')} | {_fmt(_f(r, 'm_f'), '.2f')} "
            f"| {_fmt(_f(r, 'cost'), '.5g')} |")


def constraint_rows(vd: ViewData, mission: Mission = DEFAULT_MISSION) -> list[tuple[str, float, float, str, bool | None]]:
    """(name, value, tolerance, unit, passes) for the constraint panel; ``passes`` is None
    where there is no limit (TVC angle) or the flight could not be evaluated."""
    r = vd.report
    flew = vd.motor_ok and vd.reason not in range(11, 19)
    rows = [("dh", _f(r, "dh"), mission.tol_h, "m"), ("dv", _f(r, "dv"), mission.tol_v, "m/s"),
            ("dθ", _f(r, "dtheta_deg"), mission.tol_theta_deg, "deg"),
            ("max a_x", _f(r, "a_x_max_g"), mission.a_x_limit_g, "g")]
    out = []
    for n, v, tol, u in rows:
        if not vd.motor_ok or not np.isfinite(v):
            ok = None  # the motor cannot work: nothing flew
        elif not flew and n != "max a_x":
            ok = False  # the flight ended early: the orbit is not reached
        else:
            ok = bool(v <= tol)
        out.append((n, v, tol, u, ok))
    out.append(("max TVC angle", _f(r, "tvc_max_deg"), float("nan"), "deg", None))
    return out


def constraints_markdown(vd: ViewData, mission: Mission = DEFAULT_MISSION) -> str:
    lines = ["| constraint | value | limit | |", "|---|---|---|---|"]
    for n, v, tol, u, ok in constraint_rows(vd, mission):
        mark = "n/a" if ok is None else ("**PASS**" if ok else "**FAIL**")
        lim = "—" if not np.isfinite(tol) else f"≤ {tol:g} {u}"
        if not vd.motor_ok:
            v = float("nan")
        lines.append(f"| {n} | {_fmt(v, '.4g')} {u} | {lim} | {mark} |")
    return "\n".join(lines)


def tables_markdown(vd: ViewData) -> dict[str, str]:
    """Markdown of Table 5 (delta-v budget), Table 6 (mass budget), Table 7 (operating conditions)."""
    r = vd.report
    t5 = ["| term | m/s |", "|---|---|"] + [f"| {lab} | {_fmt(_f(r, k), '.1f')} |" for k, lab, _ in TABLE5_ROWS]
    if not vd.motor_ok:
        t5.append("| | *(motor cannot work: no flight)* |")
    t6 = ["| item | value |", "|---|---|"] + [f"| {lab} | {_fmt(_f(r, k) * f, '.4g')} {u} |" for k, lab, u, f in TABLE6_ROWS]
    t7 = ["| quantity | value |", "|---|---|"] + [f"| {lab} | {_fmt(_f(r, k) * f, '.4g')} {u} |" for k, lab, u, f in TABLE7_ROWS]
    return {"table5": "\n".join(t5), "table6": "\n".join(t6), "table7": "\n".join(t7)}


def flight_state_at(history: dict | None, t: float) -> dict | None:
    """Interpolated position [m], altitude [m], speed [m/s] and phase at mission time ``t`` [s]."""
    if history is None or len(history["t"]) < 2:
        return None
    ts = np.asarray(history["t"], float)
    t = float(min(max(t, ts[0]), ts[-1]))
    r = np.column_stack([np.interp(t, ts, history["r"][:, k]) for k in range(3)])[0]
    i = int(min(np.searchsorted(ts, t, side="right"), len(ts) - 1))
    return {"t": t, "r": r, "altitude": float(np.interp(t, ts, history["altitude"])),
            "speed": float(np.interp(t, ts, history["speed"])), "phase": int(history["phase"][i])}


# --------------------------------------------------------------------------- session


class ExplorerSession:
    """One browser tab (or, in tests, the server-wide GUI): its design, widgets, scene, worker.

    Parameters
    ----------
    app : :class:`ExplorerApp`
    gui, scene : viser GUI / scene API (``client.gui``/``client.scene`` per tab).
    client : viser ClientHandle or None (None: downloads go to every client, camera untouched).
    design : starting design.
    """

    def __init__(self, app: "ExplorerApp", gui, scene, client=None, design: Design | None = None,
                 design_label: str = ""):
        self.app = app
        self.gui = gui
        self.scene = scene
        self.client = client
        self.mission = app.mission
        d0, label0 = (design, design_label) if design is not None else default_design(app.propellant)
        self.design: Design = clip_to_bounds(d0)
        self.design_label = label0
        self.start_design = self.design
        self.designs_by_prop: dict[str, Design] = {self.design.propellant: self.design}
        self.undo_stack: deque[tuple[Design, str | None, float]] = deque(maxlen=200)
        self.best_design: Design | None = None
        self.view: ViewData | None = None
        self.latencies: deque[float] = deque(maxlen=1000)  #: seconds, request -> pushed to the browser
        self.errors: list[str] = []  #: internal errors caught in the worker (should stay empty)
        self._lock = threading.RLock()
        self._syncing = False  # True while code (not the user) sets widget values
        self._pending: tuple[Design, float] | None = None
        self._wake = threading.Event()
        self._idle = threading.Event()
        self._idle.set()
        self._closed = False
        self._play_stop = threading.Event()
        self._play_thread: threading.Thread | None = None
        self._scene_handles: dict[str, object] = {}
        self._compare_names: set[str] = set()
        self._build_gui()
        self._build_static_scene()
        self._worker = threading.Thread(target=self._work, name="explorer-worker", daemon=True)
        self._worker.start()
        self.request()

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
        with tabs.add_tab("Budgets"):
            with gui.add_folder("Delta-v budget (Table 5)"):
                self.w_t5 = gui.add_markdown("")
            with gui.add_folder("Mass budget (Table 6)"):
                self.w_t6 = gui.add_markdown("")
            with gui.add_folder("Operating conditions (Table 7)"):
                self.w_t7 = gui.add_markdown("")
        with tabs.add_tab("Plots"):
            self._build_plots()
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
            self.w_legend = gui.add_markdown(" · ".join(
                f"<span style='color:rgb{c}'>■</span> {n}" for n, c in zip(PHASE_NAMES, PHASE_COLORS)))
        with tabs.add_tab("Optimise"):
            # Filled by the optimiser panel (issue 6) through ExplorerApp.add_optimise_hook.
            self.optimise_folder = gui.add_folder("Optimise")
            with self.optimise_folder:
                self.w_best = gui.add_markdown("*No optimiser attached. Run `lunar-ascent optimize` panel hooks here.*")
                self.w_load_best = gui.add_button("Show best design", visible=False)
                self.w_load_best.on_click(lambda _: self.best_design is not None and self.show_design(self.best_design))
        for hook in list(self.app.optimise_hooks):
            self.run_optimise_hook(hook)

    def run_optimise_hook(self, hook: Callable[["ExplorerSession"], None]) -> None:
        """Call ``hook(self)`` with this session's "Optimise" folder as the GUI container."""
        with self.optimise_folder:
            try:
                hook(self)
            except Exception as e:  # a broken plug-in must not break the explorer
                log.exception("optimise hook failed")
                self.errors.append(f"optimise hook: {e}")

    def _build_plots(self):
        gui = self.gui
        x = {"time": False}
        z = (np.array([0.0, 1.0]), np.zeros(2))
        ax_t = {"label": "t [s]"}
        ax_b = {"label": "burn time [s]"}
        self.w_plots = {
            "altitude": gui.add_uplot(z, ({"label": "t [s]"}, {"label": "altitude [km]", "stroke": "#4a90d9", "width": 2}),
                                      title="Altitude (Fig. 9)", scales={"x": x}, axes=(ax_t, {"label": "km"}),
                                      aspect=1.6),
            "angles": gui.add_uplot(z + (np.zeros(2),), ({"label": "t [s]"},
                                    {"label": "thrust elevation [deg]", "stroke": "#e0503c", "width": 2},
                                    {"label": "flight-path angle [deg]", "stroke": "#3cb371", "width": 2}),
                                    title="Thrust elevation and flight-path angle (Figs. 11-12)", scales={"x": x},
                                    axes=(ax_t, {"label": "deg"}), aspect=1.6),
            "thrust": gui.add_uplot(z + (np.zeros(2), np.zeros(2)), ({"label": "burn t [s]"},
                                    {"label": "thrust [kN]", "stroke": "#e0503c", "width": 2, "scale": "F"},
                                    {"label": "total mdot [kg/s]", "stroke": "#4a90d9", "width": 2, "scale": "m"},
                                    {"label": "mdot_ox [kg/s]", "stroke": "#7fb3ea", "width": 1, "scale": "m"}),
                                    title="Thrust and mass flow", scales={"x": x, "F": {"auto": True}, "m": {"auto": True}},
                                    axes=(ax_b, {"label": "kN", "scale": "F"}, {"label": "kg/s", "scale": "m", "side": 1}),
                                    aspect=1.6),
            "pressure": gui.add_uplot(z + (np.zeros(2),), ({"label": "burn t [s]"},
                                      {"label": "p_c [bar]", "stroke": "#d98c1a", "width": 2, "scale": "p"},
                                      {"label": "D_t [mm]", "stroke": "#7a4fd1", "width": 2, "scale": "d"}),
                                      title="Chamber pressure and throat diameter (Figs. 13-14)",
                                      scales={"x": x, "p": {"auto": True}, "d": {"auto": True}},
                                      axes=(ax_b, {"label": "bar", "scale": "p"}, {"label": "mm", "scale": "d", "side": 1}),
                                      aspect=1.6),
            "cstar": gui.add_uplot(z + (np.zeros(2),), ({"label": "burn t [s]"},
                                   {"label": "c* [m/s]", "stroke": "#2a9d8f", "width": 2, "scale": "c"},
                                   {"label": "O/F", "stroke": "#e76f51", "width": 2, "scale": "o"}),
                                   title="c* and O/F (Fig. 15)", scales={"x": x, "c": {"auto": True}, "o": {"auto": True}},
                                   axes=(ax_b, {"label": "m/s", "scale": "c"}, {"label": "O/F", "scale": "o", "side": 1}),
                                   aspect=1.6),
        }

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
        """Push ``self.design`` to the widgets without firing their callbacks' effects."""
        with self._lock:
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

    # ------------------------------------------------------------------ design changes
    def _push_undo(self, name: str | None):
        now = time.monotonic()
        if name is not None and self.undo_stack:
            _, last_name, last_t = self.undo_stack[-1]
            if last_name == name and now - last_t < UNDO_MERGE_S:
                self.undo_stack[-1] = (self.undo_stack[-1][0], name, now)  # one drag = one undo step
                return
        self.undo_stack.append((self.design, name, now))

    def set_variable(self, name: str, value: float, from_widget: bool = False) -> None:
        """Change one variable (clipped into its bounds; a non-finite value is refused)."""
        i = DESIGN_SPACE.index(name)
        lo, hi = DESIGN_SPACE.bounds(self.design.propellant)
        if not math.isfinite(value):
            self._message(f"{name} = {value} is not finite; allowed: [{lo[i]:g}, {hi[i]:g}]")
            self._sync_widgets()
            return
        v = float(min(max(value, lo[i]), hi[i]))
        with self._lock:
            if v == getattr(self.design, name):
                return
            self._push_undo(name)
            self.design = self.design.replace(**{name: v})
            self.designs_by_prop[self.design.propellant] = self.design
            self.design_label = "edited"
        if v != value or not from_widget:
            if v != value:
                self._message(f"{name} = {value:g} is outside [{lo[i]:g}, {hi[i]:g}]; clipped to {v:g}")
            self._sync_widgets()
        self.request()

    def set_design(self, design: Design, label: str = "", undoable: bool = True) -> None:
        """Replace the whole design (any thread). Out-of-bounds values are clipped."""
        design = clip_to_bounds(design)
        with self._lock:
            if undoable:
                self._push_undo(None)
            self.design = design
            self.designs_by_prop[design.propellant] = design
            self.design_label = label
        self._sync_widgets()
        self.request()

    def show_design(self, design: Design, label: str = "optimiser") -> None:
        """Thread-safe: show ``design`` in this tab (for the optimiser panel)."""
        self.set_design(design, label=label)

    def set_best_design(self, design: Design, label: str = "optimiser best", info: str = "") -> None:
        """Thread-safe: record the optimiser's best design (offered as a preset and a button)."""
        with self._lock:
            self.best_design = clip_to_bounds(design)
        self.w_best.content = f"**{label}** ({design.propellant}) {info}".strip()
        self.w_load_best.visible = True
        opts = self._preset_options()
        self.w_preset.options = opts

    def undo(self) -> None:
        with self._lock:
            if not self.undo_stack:
                self._message("nothing to undo")
                return
            prev, _, _ = self.undo_stack.pop()
            self.design = prev
            self.designs_by_prop[prev.propellant] = prev
            self.design_label = "undo"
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

    def _message(self, text: str):
        self.w_exact_msg.content = f"**note:** {text}"

    # ------------------------------------------------------------------ worker
    def request(self) -> None:
        """Ask the worker to redraw the current design (latest request wins)."""
        with self._lock:
            self._pending = (self.design, time.perf_counter())
            self._idle.clear()
        self._wake.set()

    def wait_idle(self, timeout: float = 10.0) -> bool:
        """Block until every requested redraw is on screen (tests, benchmarks)."""
        return self._idle.wait(timeout)

    def _work(self):
        while not self._closed:
            self._wake.wait()
            if self._closed:
                break
            if self.app.debounce_s > 0:
                time.sleep(self.app.debounce_s)  # let a burst of drag events collapse into one
            with self._lock:
                self._wake.clear()
                job, self._pending = self._pending, None
            if job is None:
                continue
            design, t_req = job
            try:
                self._render(design)
                self.latencies.append(time.perf_counter() - t_req)
            except Exception as e:  # never let the page die; say what happened
                log.exception("explorer redraw failed")
                self.errors.append(repr(e))
                try:
                    self.w_status.content = f"**internal error**  while drawing this design: {e}"
                except Exception:  # pragma: no cover - session already torn down
                    pass
            with self._lock:
                if self._pending is None:
                    self._idle.set()

    def _render(self, design: Design):
        vd = compute_view(design, self.mission, sections=self.app.sections, cutaway=self.w_cutaway.value)
        if self._closed:
            return
        compare = None
        if self.w_view.value == VIEWS[1]:
            compare = self._compare_views(vd)
        first = self.view is None
        with self.app.server.atomic():
            self.view = vd
            label = self.design_label or ""
            if label.startswith("paper-") and vd.reason != Reason.FEASIBLE:
                note = (" — the paper's Table 4 vector is rounded and does not reach the orbit in our model; "
                        "move the sliders or load an `ours-*` preset")
            else:
                note = ""
            self.w_status.content = (f"**{PROPELLANTS[design.propellant].label}** · design: *{label or 'custom'}*{note}")
            self.w_headline.content = headline_markdown(vd)
            self.w_constraints.content = constraints_markdown(vd, self.mission)
            t = tables_markdown(vd)
            self.w_t5.content, self.w_t6.content, self.w_t7.content = t["table5"], t["table6"], t["table7"]
            for k, data in vd.plots.items():
                self.w_plots[k].data = data
            self._draw_rocket(vd)
            self._draw_moon(vd)
            if compare is not None:
                self._draw_compare(compare)
            self._update_time_slider(vd)
            if first:
                self._set_camera(self.w_view.value, vd)
        self.app.server.flush()

    # ------------------------------------------------------------------ scene
    def _build_static_scene(self):
        sc = self.scene
        R = self.mission.R_moon / MOON_UNIT_M
        self.h_rocket = sc.add_frame("/rocket", show_axes=False)
        self.h_compare = sc.add_frame("/compare", show_axes=False, visible=False)
        self.h_moon = sc.add_frame("/moon", show_axes=False, visible=False)
        sc.add_icosphere("/moon/surface", radius=R, color=(150, 150, 150), subdivisions=4,
                         cast_shadow=False, receive_shadow=False)
        ang = np.linspace(0.0, 2.0 * np.pi, 257)
        ro = self.mission.r_target / MOON_UNIT_M
        ring = np.column_stack([ro * np.cos(ang), ro * np.sin(ang), np.zeros_like(ang)])
        sc.add_line_segments("/moon/target_orbit", points=np.stack([ring[:-1], ring[1:]], axis=1),
                             colors=(255, 255, 255), thickness=1.5, thickness_units="screen")
        sc.add_label("/moon/target_orbit/label", f"target orbit {self.mission.h_target / 1e3:g} km",
                     position=(0.0, -ro, 0.0))
        self.h_marker = sc.add_icosphere("/moon/marker", radius=2.0, color=(255, 255, 0), position=(R, 0.0, 0.0),
                                         cast_shadow=False, receive_shadow=False)
        self.h_marker_label = sc.add_label("/moon/marker/label", "t = 0 s", position=(0.0, 0.0, 3.0))
        if self.client is not None:
            self._set_camera(VIEWS[0])

    def _set_camera(self, view: str, vd: ViewData | None = None):
        if self.client is None:
            return
        cam = self.client.camera
        if view == VIEWS[2]:
            R = self.mission.R_moon / MOON_UNIT_M
            # nearly top-down on the orbit plane, so the whole arc and the target ring show
            cam.position, cam.look_at, cam.up_direction = (0.0, -0.6 * R, 3.0 * R), (0.0, 0.0, 0.0), (0.0, 0.0, 1.0)
        else:
            L = 4.0
            g = (vd or self.view).geometry if (vd or self.view) is not None else None
            if g is not None:
                L = float(g.L_tot)
            x0 = 0.0 if view == VIEWS[0] else 0.5 * self._compare_spacing()
            # looking into the cut-away quadrant (x > 0, y < 0, azimuth 315 deg) from slightly above
            span = L if view == VIEWS[0] else max(L, 1.2 * self._compare_spacing())
            cam.position = (x0 + 1.05 * span, -1.05 * span, 0.75 * span)
            cam.look_at = (x0, 0.0, 0.5 * L)
            cam.up_direction = (0.0, 0.0, 1.0)

    def _compare_spacing(self) -> float:
        return 1.5

    def _on_view(self):
        v = self.w_view.value
        self.h_rocket.visible = v == VIEWS[0]
        self.h_compare.visible = v == VIEWS[1]
        self.h_moon.visible = v == VIEWS[2]
        self._set_camera(v)
        self.request()

    def _mesh_opacity(self, name: str) -> float | None:
        from explorer.mesh import component_group
        if self.w_transparent.value and component_group(name) in ("case", "tank", "shroud"):
            return 0.35
        return None

    def _put_mesh(self, path: str, mesh, name: str, position=(0.0, 0.0, 0.0)):
        from explorer.mesh import component_color
        h = self.scene.add_mesh_simple(path, vertices=np.asarray(mesh.vertices, np.float32),
                                       faces=np.asarray(mesh.faces, np.uint32), color=component_color(name),
                                       opacity=self._mesh_opacity(name), side="double", position=position,
                                       flat_shading=False, cast_shadow=False, receive_shadow=False)
        self._scene_handles[path] = h

    def _remove_missing(self, prefix: str, keep: set[str]):
        for path in [p for p in self._scene_handles if p.startswith(prefix) and p not in keep]:
            try:
                self._scene_handles.pop(path).remove()
            except Exception:  # already gone with its parent
                pass

    def _draw_rocket(self, vd: ViewData):
        from explorer.mesh import dimension_labels, dimension_lines
        # trajectory variables leave the motor alone: skip re-sending identical meshes
        key = (vd.geometry, vd.mesh_error, self.w_cutaway.value, self.w_transparent.value, self.w_labels.value)
        if key == getattr(self, "_rocket_key", None) and vd.geometry is not None:
            return
        self._rocket_key = key
        keep = set()
        for name, mesh in vd.meshes.items():
            path = f"/rocket/{name}"
            self._put_mesh(path, mesh, name)
            keep.add(path)
        if vd.geometry is not None and self.w_labels.value:
            pts = np.array([[p0, p1] for _, p0, p1 in dimension_lines(vd.geometry)], dtype=np.float32)
            self._scene_handles["/rocket/dimensions"] = self.scene.add_line_segments(
                "/rocket/dimensions", points=pts, colors=(20, 20, 20), thickness=2.0, thickness_units="screen")
            keep.add("/rocket/dimensions")
            for k, (text, pos) in enumerate(dimension_labels(vd.geometry)):
                p = f"/rocket/dimensions_label_{k}"
                self._scene_handles[p] = self.scene.add_label(p, text, position=pos, anchor="center-left")
                keep.add(p)
        if vd.mesh_error:
            p = "/rocket/error"
            self._scene_handles[p] = self.scene.add_label(p, f"cannot draw this motor: {vd.mesh_error}", position=(0, 0, 1))
            keep.add(p)
        self._remove_missing("/rocket/", keep)

    def _compare_views(self, vd: ViewData) -> list[ViewData]:
        """Both propellants side by side (Fig. 16): this tab's design for its propellant,
        and for the other one the last design this tab used for it (else its default)."""
        out = []
        for p in PROPELLANTS:
            if p == vd.design.propellant:
                out.append(vd)
            else:
                d = self.designs_by_prop.get(p) or default_design(p)[0]
                out.append(compute_view(d, self.mission, sections=self.app.sections, cutaway=self.w_cutaway.value))
        return out

    def _draw_compare(self, views: list[ViewData]):
        keep = set()
        spacing = self._compare_spacing()
        for k, v in enumerate(views):
            x = k * spacing
            p = v.design.propellant
            for name, mesh in v.meshes.items():
                path = f"/compare/{p}/{name}"
                self._put_mesh(path, mesh, name, position=(x, 0.0, 0.0))
                keep.add(path)
            g = v.geometry
            txt = PROPELLANTS[p].label + (f"\nL_tot = {g.L_tot:.3f} m, D_tot = {g.D_tot:.3f} m" if g is not None else "")
            lp = f"/compare/{p}/label"
            top = (g.L_tot + 0.8) if g is not None else 1.0
            self._scene_handles[lp] = self.scene.add_label(lp, txt, position=(x, 0.0, top), anchor="bottom-center")
            keep.add(lp)
        self._remove_missing("/compare/", keep)

    def _draw_moon(self, vd: ViewData):
        h = vd.history
        path = "/moon/arc"
        if h is None or len(h["t"]) < 2:
            if path in self._scene_handles:
                self._scene_handles[path].visible = False
            self.h_marker.visible = False
            return
        r = np.asarray(h["r"], float) / MOON_UNIT_M
        seg = np.stack([r[:-1], r[1:]], axis=1).astype(np.float32)
        ph = np.clip(np.asarray(h["phase"][1:], int), 0, len(PHASE_COLORS) - 1)
        cols = np.asarray(PHASE_COLORS, np.uint8)[ph]
        cols = np.repeat(cols[:, None, :], 2, axis=1)
        self._scene_handles[path] = self.scene.add_line_segments(path, points=seg, colors=cols, thickness=3.0,
                                                                 thickness_units="screen")
        self.h_marker.visible = True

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
        pos = st["r"] / MOON_UNIT_M
        self.h_marker.position = tuple(float(v) for v in pos)
        txt = (f"t = {st['t']:.0f} s · h = {st['altitude'] / 1e3:.2f} km · v = {st['speed']:.1f} m/s · "
               f"{PHASE_NAMES[min(st['phase'], 4)]}")
        self.h_marker_label.text = txt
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
                dt = max(t_end / 200.0, 1.0)
                while not self._play_stop.is_set() and not self._closed:
                    nv = min(float(self.w_time.value) + dt, t_end)
                    self.w_time.value = nv
                    if nv >= t_end:
                        break
                    time.sleep(0.05)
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
            return stem + ".json", (json.dumps(d.to_dict(), indent=2) + "\n").encode()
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
        self._wake.set()
        panel = getattr(self, "optimise_panel", None)  # a closed tab stops its run and live viewer
        if panel is not None:
            panel.close()


# --------------------------------------------------------------------------- app


class ExplorerApp:
    """The viser server with one :class:`ExplorerSession` per connected tab.

    Parameters
    ----------
    propellant : initial propellant of new tabs.
    design : initial design (default: :func:`default_design`).
    host, port : where to serve (port 0 = a free port).
    sessions_dirs : folders of saved optimisation sessions (``<dir>/<run>/result.json``) offered as presets
        (default: the user's sessions and outputs folders and the shipped examples, :mod:`explorer.paths`).
    debounce_s : the worker waits this long after a change before evaluating [s].
    """

    def __init__(self, propellant: str = "lox-wax", design: Design | None = None, design_label: str = "",
                 host: str = "127.0.0.1", port: int = 8080, mission: Mission = DEFAULT_MISSION,
                 sessions_dirs=None, sections: int = 48, debounce_s: float = 0.005):
        import viser

        if propellant not in PROPELLANTS:
            raise ValueError(f"propellant = {propellant!r} is not known; allowed: {', '.join(PROPELLANTS)}")
        if design is not None:
            design.validate()
            propellant = design.propellant
        self.propellant = propellant
        self.design = design
        self.design_label = design_label
        self.mission = mission
        if sessions_dirs is None:
            sessions_dirs = (sessions_dir(), outputs_dir(), example_sessions_dir())
        self.sessions_dirs = [Path(sessions_dirs)] if isinstance(sessions_dirs, (str, Path)) else [Path(d) for d in sessions_dirs]
        self.sections = int(sections)
        self.debounce_s = float(debounce_s)
        self.optimise_hooks: list[Callable[[ExplorerSession], None]] = []
        self.sessions: dict[int, ExplorerSession] = {}
        self._lock = threading.Lock()
        self.server = viser.ViserServer(host=host, port=port, label="lunar-ascent explorer", verbose=False)
        self.host = host
        self.server.scene.set_up_direction("+z")
        self.server.initial_camera.position = (4.5, -5.5, 3.0)
        self.server.initial_camera.look_at = (0.0, 0.0, 1.6)
        self.server.gui.configure_theme(control_width="large")
        self.server.on_client_connect(self._on_connect)
        self.server.on_client_disconnect(self._on_disconnect)

    @property
    def port(self) -> int:
        return self.server.get_port()

    @property
    def url(self) -> str:
        host = "127.0.0.1" if self.host in ("0.0.0.0", "") else self.host
        return f"http://{host}:{self.port}"

    def session_designs(self) -> dict[str, Design]:
        out: dict[str, Design] = {}
        for d in self.sessions_dirs:
            out.update(saved_session_designs(d))
        return out

    def create_session(self, gui=None, scene=None, client=None) -> ExplorerSession:
        """A session on ``gui``/``scene`` (default: the server-wide ones, for tests)."""
        s = ExplorerSession(self, gui if gui is not None else self.server.gui,
                            scene if scene is not None else self.server.scene, client=client,
                            design=self.design, design_label=self.design_label)
        return s

    def _on_connect(self, client):
        s = self.create_session(client.gui, client.scene, client)
        with self._lock:
            self.sessions[client.client_id] = s

    def _on_disconnect(self, client):
        with self._lock:
            s = self.sessions.pop(client.client_id, None)
        if s is not None:
            s.close()

    def add_optimise_hook(self, hook: Callable[[ExplorerSession], None]) -> None:
        """Register ``hook(session)``, called for every current and future tab inside its
        "Optimise" folder (add GUI elements there with ``session.gui``)."""
        self.optimise_hooks.append(hook)
        with self._lock:
            sessions = list(self.sessions.values())
        for s in sessions:
            s.run_optimise_hook(hook)

    def broadcast_best(self, design: Design, label: str = "optimiser best", info: str = "") -> None:
        """Thread-safe: offer ``design`` to every open tab (:meth:`ExplorerSession.set_best_design`)."""
        with self._lock:
            sessions = list(self.sessions.values())
        for s in sessions:
            s.set_best_design(design, label=label, info=info)

    def stop(self) -> None:
        with self._lock:
            sessions = list(self.sessions.values())
            self.sessions.clear()
        for s in sessions:
            s.close()
        self.server.stop()


def serve(app: ExplorerApp, print_fn=print) -> None:
    """Print the URL and serve until interrupted."""
    print_fn(f"lunar-ascent explorer: open {app.url}  (Ctrl+C to stop)")
    try:
        while True:
            time.sleep(1.0)
    finally:
        app.stop()
