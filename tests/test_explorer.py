"""Explorer app logic without a browser: GUI handles driven from Python (setting
``handle.value`` runs the callbacks synchronously), results checked against the model."""
from __future__ import annotations

import argparse
import json
import re
import threading

import numpy as np
import pytest

from explorer.app import ExplorerApp
from explorer.app import charts, readouts, scene, state, view
from explorer.mesh import load_glb
from model.design import DESIGN_SPACE, Design
from model.evaluate import Reason, evaluate_design, reason_text
from model.mission import DEFAULT_MISSION
from model.presets import get_preset
from model.propellants import PROPELLANTS


@pytest.fixture(scope="module")
def app(tmp_path_factory):
    a = ExplorerApp(port=0, sessions_dirs=[tmp_path_factory.mktemp("sessions")], debounce_s=0.0)
    yield a
    a.stop()


@pytest.fixture
def session(app):
    s = app.create_session()
    assert s.wait_idle(60)
    yield s
    s.close()


def shown_lambda(s) -> float:
    return float(re.search(r"λ = ([0-9.]+)\b", s.w_headline.content).group(1))


def test_opens_on_default_design_with_model_readouts(session):
    d, name = state.default_design("lox-wax")
    assert session.design == state.clip_to_bounds(d) and session.design_label == name
    ev = evaluate_design(session.design)
    assert shown_lambda(session) == pytest.approx(float(ev.lam[0]), abs=5e-5)
    assert reason_text(ev.reason[0]) in session.w_headline.content
    if not name.startswith("ours-"):  # the paper's rounded vector misses: the page says so
        assert ev.reason[0] != Reason.FEASIBLE and "does not reach the orbit" in session.w_status.content
    assert session.errors == []


def test_slider_change_updates_readouts_and_constraints(session):
    s = session.w_sliders["mdot_ox0"]
    s.value = float(s.value) + 0.05
    assert session.wait_idle(30)
    assert session.design.mdot_ox0 == pytest.approx(s.value)
    ev = evaluate_design(session.design)
    rep = ev.report(0)
    assert shown_lambda(session) == pytest.approx(rep["lambda"], abs=5e-5)
    rows = {r[0]: r for r in readouts.constraint_rows(session.view)}
    assert rows["dh"][1] == pytest.approx(rep["dh"]) and rows["dv"][1] == pytest.approx(rep["dv"])
    assert rows["max a_x"][1] == pytest.approx(rep["a_x_max_g"])
    flew = ev.reason[0] not in range(1, 19)
    for key, rk, tol in (("dh", "dh", DEFAULT_MISSION.tol_h), ("dv", "dv", DEFAULT_MISSION.tol_v),
                         ("dθ", "dtheta_deg", DEFAULT_MISSION.tol_theta_deg)):
        assert rows[key][4] == ((rep[rk] <= tol) if flew else False)
    assert rows["max a_x"][4] == (rep["a_x_max_g"] <= DEFAULT_MISSION.a_x_limit_g)
    assert session.w_constraints.content.count("**PASS**") == sum(r[4] is True for r in rows.values())
    assert f"{rep['dv']:.4g} m/s" in session.w_constraints.content
    # Table 6 readout shows the model's masses
    assert f"{rep['m_ox']:.4g} kg" in session.w_t6.content


def test_out_of_range_and_nonfinite_values_are_clipped_or_refused(session):
    hi = DESIGN_SPACE.bounds("lox-wax")[1][DESIGN_SPACE.index("L_g")]
    session.w_sliders["L_g"].value = 99.0  # as if typed into the slider's number box
    assert session.wait_idle(30)
    assert session.design.L_g == hi and session.w_sliders["L_g"].value == hi
    assert "outside" in session.w_exact_msg.content and "L_g" in session.w_exact_msg.content
    before = session.design
    session.w_sliders["t_co"].value = float("nan")
    assert session.wait_idle(30) and session.design == before and "not finite" in session.w_exact_msg.content
    assert session.errors == []


def test_exact_entry(session):
    session.w_exact_var.value = "t_co"
    session.w_exact_text.value = "abc"
    session.apply_exact()
    assert "t_co" in session.w_exact_msg.content and "not a number" in session.w_exact_msg.content
    session.w_exact_text.value = "5000"
    session.apply_exact()
    assert "outside its bounds [0, 4000]" in session.w_exact_msg.content
    session.w_exact_text.value = "2912.345678"
    session.apply_exact()
    assert session.wait_idle(30)
    assert session.design.t_co == 2912.345678  # exact, not rounded to the slider step


def test_parse_value_errors_name_the_variable():
    with pytest.raises(ValueError, match=r"a = 0\.2 .* for propellant h2o2-hdpe"):
        state.parse_value("a", "0.2", "h2o2-hdpe")
    assert state.parse_value("a", " 0.05 ", "h2o2-hdpe") == 0.05


def test_propellant_switch_rescales_a_and_bounds(session):
    lo0, hi0 = PROPELLANTS["lox-wax"].a_bounds
    lo1, hi1 = PROPELLANTS["h2o2-hdpe"].a_bounds
    u = (session.design.a - lo0) / (hi0 - lo0)
    session.w_prop.value = "h2o2-hdpe"
    assert session.wait_idle(30)
    assert session.design.propellant == "h2o2-hdpe"
    assert session.design.a == pytest.approx(lo1 + u * (hi1 - lo1))
    sa = session.w_sliders["a"]
    assert (sa.min, sa.max) == (lo1, hi1) and sa.value == pytest.approx(session.design.a)
    assert "/rocket/feed/catalytic_bed" in session.scene_view.handles  # H2O2 stack has a catalyst pack
    session.undo()
    assert session.wait_idle(30) and session.design.propellant == "lox-wax"
    assert "/rocket/feed/catalytic_bed" not in session.scene_view.handles
    assert session.w_sliders["a"].min == lo0


def test_undo_merges_a_drag_and_reset(session):
    start = session.design
    s = session.w_sliders["theta_PO_deg"]
    for v in (20.0, 21.0, 22.0):  # one drag
        s.value = v
    session.w_sliders["t_PO"].value = 7.0
    assert session.wait_idle(30)
    session.undo()
    assert session.design == start.replace(theta_PO_deg=22.0)
    session.undo()
    assert session.design == start
    session.w_sliders["h_LO"].value = 200.0
    session.reset()
    assert session.wait_idle(30) and session.design == session.start_design


def test_infeasible_motor_shows_reason_not_traceback(session):
    session.set_design(get_preset("paper-h2o2-hdpe"), label="paper-h2o2-hdpe")
    assert session.wait_idle(30)
    ev = evaluate_design(get_preset("paper-h2o2-hdpe"))
    assert int(ev.reason[0]) == Reason.EXIT_WIDER_THAN_CASE
    assert reason_text(ev.reason[0]) in session.w_headline.content
    assert "no trajectory" in session.w_time_readout.content
    assert all(r[4] is None for r in readouts.constraint_rows(session.view))  # nothing flew: n/a, not FAIL
    assert session.errors == []


def test_rapid_changes_latest_wins(session):
    n0 = len(session.latencies)
    s = session.w_sliders["t_co"]
    values = np.linspace(2000.0, 3500.0, 60)
    for v in values:
        s.value = float(v)
    assert session.wait_idle(60)
    assert session.design.t_co == values[-1] and session.view.design == session.design
    assert len(session.latencies) - n0 < len(values)  # stale values were skipped
    assert session.errors == []


def test_concurrent_callbacks_from_threads(session):
    s = session.w_sliders["theta_orb_deg"]
    ts = [threading.Thread(target=lambda v=v: setattr(s, "value", v)) for v in np.linspace(-5, 5, 16)]
    for t in ts:
        t.start()
    for t in ts:
        t.join()
    assert session.wait_idle(60)
    assert session.view.design == session.design and session.errors == []


def test_scene_tree_views_and_time_marker(session):
    names = set(session.scene_view.handles)
    assert {"/rocket/chamber/grain", "/rocket/chamber/case", "/rocket/nozzle/divergent",
            "/rocket/tank/cylinder", "/rocket/payload/body", "/rocket/dimensions"} <= names
    session.w_view.value = scene.VIEWS[1]
    assert session.wait_idle(60)
    assert {"/compare/lox-wax/chamber/grain", "/compare/h2o2-hdpe/chamber/grain"} <= set(session.scene_view.handles)
    assert session.scene_view.h_compare.visible and not session.scene_view.h_rocket.visible
    session.w_view.value = scene.VIEWS[2]
    assert session.wait_idle(60) and session.scene_view.h_moon.visible
    h = session.view.history
    t_mid = float(h["t"][len(h["t"]) // 2])
    session.w_time.value = t_mid
    st = view.flight_state_at(h, t_mid)
    np.testing.assert_allclose(session.scene_view.h_marker.position, st["r"] / scene.MOON_UNIT_M, rtol=1e-6)
    assert f"h = {st['altitude'] / 1e3:.2f} km" in session.w_time_readout.content
    assert session.w_time.max == pytest.approx(float(h["t"][-1]))
    session.w_view.value = scene.VIEWS[0]


def test_flight_state_interpolates_history():
    ev = evaluate_design(get_preset("paper-lox-wax"))
    h = ev.flight.history
    i = 5
    t = 0.5 * (h["t"][i] + h["t"][i + 1])
    st = view.flight_state_at(h, t)
    assert st["altitude"] == pytest.approx(0.5 * (h["altitude"][i] + h["altitude"][i + 1]))
    np.testing.assert_allclose(st["r"], 0.5 * (h["r"][i] + h["r"][i + 1]))
    assert view.flight_state_at(h, 1e9)["t"] == h["t"][-1] and view.flight_state_at(None, 0.0) is None


def test_exports_round_trip(session):
    name, data = session.export_bytes("json")
    assert name.endswith(".json") and Design.from_dict(json.loads(data)) == session.design
    _, glb = session.export_bytes("glb")
    scene = load_glb(glb)
    assert "chamber/grain" in scene.geometry
    _, stl = session.export_bytes("stl")
    assert len(stl) == 84 + 50 * int.from_bytes(stl[80:84], "little")  # binary STL layout
    with pytest.raises(ValueError, match="kind"):
        session.export_bytes("obj")
    session.download("json")  # no client: broadcast download, must not raise


def test_plots_hold_model_histories(session):
    ev = session.view.evaluation
    b = charts.burn_series(ev)
    t, F, mdot, mdot_ox = session.w_plots["thrust"].data
    np.testing.assert_allclose(F, b["thrust"] / 1e3)
    np.testing.assert_allclose(mdot, b["mdot_ox"] + b["mdot_fu"])
    t1 = session.design.t_1
    assert t[0] == 0.0 and t[-1] == pytest.approx(session.design.t_b) and np.all(np.diff(t) >= 0)
    assert np.any(np.isclose(t, t1))
    tp, pc, dt = session.w_plots["pressure"].data
    np.testing.assert_allclose(pc, b["p_c"] / 1e5)
    ta, alt = session.w_plots["altitude"].data
    np.testing.assert_allclose(alt, view.flown_history(ev.flight.history)["altitude"] / 1e3)


def test_two_sessions_are_independent(app):
    a, b = app.create_session(), app.create_session()
    assert a.wait_idle(60) and b.wait_idle(60)
    a.w_sliders["h_LO"].value = 300.0
    assert a.wait_idle(30) and b.wait_idle(30)
    assert a.design.h_LO == 300.0 and b.design.h_LO != 300.0
    a.close()
    b.close()


def test_optimiser_api_from_background_thread(app):
    seen = []
    app.add_optimise_hook(lambda s: seen.append(s))
    s = app.create_session()
    assert s in seen  # hook ran while the session was built
    d = get_preset("paper-lox-wax").replace(t_co=2500.0)
    th = threading.Thread(target=lambda: (s.set_best_design(d, info="cost 1.0"), s.show_design(d)))
    th.start()
    th.join()
    assert s.wait_idle(30) and s.design == d and s.view.design == d
    assert "optimiser best" in s.w_preset.options and s.w_load_best.visible
    app.optimise_hooks.clear()
    s.close()


def test_saved_session_designs(tmp_path):
    (tmp_path / "run1").mkdir()
    d = get_preset("paper-lox-wax")
    (tmp_path / "run1" / "best.json").write_text(json.dumps({"design": d.to_dict(), "cost": 1.0}))
    (tmp_path / "broken").mkdir()
    (tmp_path / "broken" / "best.json").write_text("{not json")
    e = d.replace(t_co=2000.0)
    (tmp_path / "20251213_lox-wax_s1.json").write_text(json.dumps({"status": "running", "design": e.to_dict()}))
    (tmp_path / "20251213_lox-wax_s2.json").write_text(json.dumps({"status": "running", "design": None}))
    assert state.saved_session_designs(tmp_path) == {"session run1": d, "session 20251213_lox-wax_s1": e}
    assert state.saved_session_designs(tmp_path / "missing") == {}


def test_switch_propellant_keeps_relative_a():
    d = get_preset("paper-lox-wax")
    e = state.switch_propellant(d, "h2o2-hdpe")
    lo0, hi0 = PROPELLANTS["lox-wax"].a_bounds
    lo1, hi1 = PROPELLANTS["h2o2-hdpe"].a_bounds
    assert (e.a - lo1) / (hi1 - lo1) == pytest.approx((d.a - lo0) / (hi0 - lo0))
    assert e.replace(a=d.a, propellant="lox-wax") == d
    with pytest.raises(ValueError, match="propellant"):
        state.switch_propellant(d, "kerosene")


def test_cli_parser_and_opening_design(tmp_path):
    from explorer.cli import explore as cmd_explore

    parser = argparse.ArgumentParser()
    cmd_explore.add_parser(parser.add_subparsers(dest="command"))
    args = parser.parse_args(["explore"])
    assert (args.host, args.port, args.run) == ("127.0.0.1", 8080, cmd_explore.run)
    assert cmd_explore.opening_design(args) == (None, "", "lox-wax")
    args = parser.parse_args(["explore", "--preset", "paper-h2o2-hdpe"])
    assert cmd_explore.opening_design(args)[0] == get_preset("paper-h2o2-hdpe")
    f = tmp_path / "d.json"
    f.write_text(json.dumps(get_preset("paper-lox-wax").to_dict()))
    args = parser.parse_args(["explore", "--design", str(f), "--port", "0"])
    d, label, prop = cmd_explore.opening_design(args)
    assert d == get_preset("paper-lox-wax") and prop == "lox-wax"
    with pytest.raises(ValueError, match="not --propellant"):
        cmd_explore.opening_design(parser.parse_args(["explore", "--preset", "paper-lox-wax",
                                                      "--propellant", "h2o2-hdpe"]))
    with pytest.raises(ValueError, match="--port"):
        cmd_explore.run(parser.parse_args(["explore", "--port", "70000"]))


def test_flown_history_stops_at_the_surface():
    ev = evaluate_design(get_preset("paper-lox-wax"))  # its coast arc dips below the surface
    h = view.flown_history(ev.flight.history)
    alt = h["altitude"]
    assert np.all(alt[1:-1] >= 0.0) and alt[-1] < 0.0 and len(alt) < len(ev.flight.history["altitude"])
    assert all(len(h[k]) == len(alt) for k in ("t", "r", "phase", "speed"))


# ------------------------------------------------------------------ the Mission panel (issue 12)
def test_mission_panel_payload_and_orbit_change_the_evaluation(session):
    """The Mission panel's widgets make a mission through the CLI's keys and defaults; the
    design is evaluated for it, the ring and the t_co bound follow, a refused value is shown
    and changes nothing."""
    from model.mission_file import mission_from_keys

    panel = session.mission_panel
    lam0 = shown_lambda(session)
    m0 = session.view.report["m_0"]
    panel.w_payload.value = 300.0
    assert session.wait_idle(30)
    assert session.mission == mission_from_keys({"payload-kg": 300.0})
    rep = evaluate_design(session.design, session.mission).report(0)
    assert shown_lambda(session) == pytest.approx(rep["lambda"], abs=5e-5) and shown_lambda(session) != lam0
    assert session.view.report["m_0"] == pytest.approx(rep["m_0"]) and rep["m_0"] < m0
    assert rep["lambda"] == pytest.approx(300.0 / rep["m_0"], rel=1e-12)
    # a high ellipse: the t_co slider's bound follows the mission, the ring is the ellipse
    panel.w_apo.value = 1630.0
    panel.w_insertion.value = "apoapsis"
    assert session.wait_idle(30)
    m = session.mission
    assert (m.h_apoapsis_target, m.insertion_apsis, m.payload) == (1630e3, "apoapsis", 300.0)
    it = DESIGN_SPACE.index("t_co")
    assert session.w_sliders["t_co"].max == pytest.approx(DESIGN_SPACE.bounds("lox-wax", m)[1][it])
    assert session.w_sliders["t_co"].max > 4000.0
    ring = np.linalg.norm(scene.target_orbit_ring(m, scene.RING_POINTS), axis=1) - m.R_moon
    assert ring.max() == pytest.approx(1630e3) and ring.min() == pytest.approx(100e3)
    assert session.scene_view.mission == m
    # the site: the inclination follows |latitude|; a limit shows in the constraints
    panel.w_lat.value = 20.0
    panel.w_clear.value = 2000.0
    assert session.wait_idle(30)
    assert session.mission.inclination_target_deg == 20.0 and session.mission.min_altitude == 2000.0
    assert "min altitude" in session.w_constraints.content
    # refused: the mission stays
    before = session.mission
    panel.w_inc.value = 5.0
    assert session.mission == before and "unreachable" in panel.w_msg.content
    panel.w_inc.value = 20.0
    assert session.wait_idle(30)
    # a shipped file
    panel.w_file.value = "orbit-50km"
    assert session.wait_idle(30)
    assert session.mission == mission_from_keys({"orbit-km": 50})
    assert session.errors == []
