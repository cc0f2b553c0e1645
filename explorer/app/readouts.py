"""The explorer's text readouts of a :class:`~explorer.app.view.ViewData`: the headline
(feasibility, lambda, masses, cost), the constraint panel, Tables 5-7 (rows from
:mod:`explorer.report_spec`), the phase legend and the flight-time readout."""
from __future__ import annotations

import numpy as np

from model.evaluate import Reason, reason_text
from model.mission import DEFAULT_MISSION, Mission

from ..report_spec import TABLES, markdown_table
from ..style import PHASES, phase_name
from .view import ViewData, report_value

__all__ = ["constraint_rows", "constraints_markdown", "headline_markdown", "phase_legend_markdown",
           "tables_markdown", "time_readout"]

#: Reason codes of a flight that could not be completed (motor fine, flight not): 11-18
_FLIGHT_FAILED = range(11, 19)


def _fmt(v: float, spec: str = ".4g") -> str:
    return "n/a" if not np.isfinite(v) else format(v, spec)


def headline_markdown(vd: ViewData) -> str:
    r = vd.report
    ok = vd.reason == Reason.FEASIBLE
    status = "**FEASIBLE**: " if ok else f"**NOT FEASIBLE** ({Reason(vd.reason).name}): "
    return (f"{status}{reason_text(vd.reason, vd.evaluation.mission)}\n\n"
            f"| λ = m_u/m_0 | m_0 [kg] | m_f [kg] | cost |\n|---|---|---|---|\n"
            f"| λ = {_fmt(report_value(r, 'lambda'), '.4f')} | {_fmt(report_value(r, 'm_0'), '.2f')} "
            f"| {_fmt(report_value(r, 'm_f'), '.2f')} | {_fmt(report_value(r, 'cost'), '.5g')} |")


def constraint_rows(vd: ViewData, mission: Mission = DEFAULT_MISSION) -> list[tuple[str, float, float, str, bool | None]]:
    """(name, value, tolerance, unit, passes) for the constraint panel; ``passes`` is None
    where there is no limit (TVC angle) or the flight could not be evaluated."""
    r = vd.report
    flew = vd.motor_ok and vd.reason not in _FLIGHT_FAILED
    rows = [("dh", report_value(r, "dh"), mission.tol_h, "m"), ("dv", report_value(r, "dv"), mission.tol_v, "m/s"),
            ("dθ", report_value(r, "dtheta_deg"), mission.tol_theta_deg, "deg"),
            ("max a_x", report_value(r, "a_x_max_g"), mission.a_x_limit_g, "g")]
    out = []
    for n, v, tol, u in rows:
        if not vd.motor_ok or not np.isfinite(v):
            ok = None  # the motor cannot work: nothing flew
        elif not flew and n != "max a_x":
            ok = False  # the flight ended early: the orbit is not reached
        else:
            ok = bool(v <= tol)
        out.append((n, v, tol, u, ok))
    # the mission's optional limits (issue 12): the TVC angle (shown without one), the
    # inclination where it is in the cost, the clearance where it is set
    tvc, tvc_lim = report_value(r, "tvc_max_deg"), mission.tvc_limit_deg
    out.append(("max TVC angle", tvc, float("nan") if tvc_lim is None else tvc_lim, "deg",
                None if tvc_lim is None or not flew or not np.isfinite(tvc) else bool(tvc <= tvc_lim)))
    if not mission.planar:
        di = report_value(r, "di_deg")
        out.append(("di", di, mission.tol_i_deg, "deg", None if not flew or not np.isfinite(di) else bool(di <= mission.tol_i_deg)))
    if mission.min_altitude is not None:
        h = report_value(r, "h_min")
        out.append(("min altitude", h, mission.min_altitude, "m",
                    None if not flew or not np.isfinite(h) else bool(h >= mission.min_altitude)))
    return out


def constraints_markdown(vd: ViewData, mission: Mission = DEFAULT_MISSION) -> str:
    lines = ["| constraint | value | limit | |", "|---|---|---|---|"]
    for n, v, tol, u, ok in constraint_rows(vd, mission):
        mark = "n/a" if ok is None else ("**PASS**" if ok else "**FAIL**")
        lim = "—" if not np.isfinite(tol) else f"{'≥' if n == 'min altitude' else '≤'} {tol:g} {u}"
        if not vd.motor_ok:
            v = float("nan")
        lines.append(f"| {n} | {_fmt(v, '.4g')} {u} | {lim} | {mark} |")
    return "\n".join(lines)


def tables_markdown(vd: ViewData) -> dict[str, str]:
    """Markdown of Table 5 (delta-v budget), Table 6 (mass budget), Table 7 (operating
    conditions): keys ``table5``, ``table6``, ``table7``."""
    out = {f"table{n}": markdown_table(t, vd.report) for n, t in TABLES.items()}
    if not vd.motor_ok:
        out["table5"] += "\n| | *(motor cannot work: no flight)* |"
    return out


def phase_legend_markdown() -> str:
    """The arc colours of the flight phases (:mod:`explorer.style`)."""
    return " · ".join(f"<span style='color:{p.css}'>■</span> {p.name}" for p in PHASES)


def time_readout(state: dict) -> str:
    """One line for the flight-time marker (:func:`explorer.app.view.flight_state_at`)."""
    return (f"t = {state['t']:.0f} s · h = {state['altitude'] / 1e3:.2f} km · v = {state['speed']:.1f} m/s · "
            f"{phase_name(state['phase'])}")
