"""`lunar-ascent motor`: mass budget, dimensions and operating conditions of one motor."""
from __future__ import annotations

import json

from model.design import Design
from model.motor import MOTOR_REASON_TEXT, MotorReason, evaluate_motor_design
from model.presets import PAPER_RESULTS, get_preset
from model.propellants import PROPELLANTS

#: Report keys of Table 6 and Table 7 with their display unit and SI -> display factor.
TABLE6 = [("m_ox", "kg", 1), ("m_fu", "kg", 1), ("m_c", "kg", 1), ("m_tk", "kg", 1), ("m_noz", "kg", 1),
          ("m_feed", "kg", 1), ("m_cont", "kg", 1), ("m_bed", "kg", 1), ("m_sh", "kg", 1), ("m_anc", "kg", 1),
          ("L_tot", "m", 1), ("D_tot", "m", 1), ("k_s", "-", 1)]
TABLE7 = [("F_max", "kN", 1e-3, "F_max_kN"), ("OF_avg", "-", 1, "OF_avg"), ("p_c_avg", "bar", 1e-5, "p_c_avg_bar"),
          ("r_dot_avg", "mm/s", 1e3, "r_dot_avg_mm_s"), ("Isp_avg", "s", 1, "Isp_avg"),
          ("I_tot", "kN s", 1e-3, "I_tot_kNs"), ("m_0", "kg", 1, "m_0"), ("m_f", "kg", 1, "m_f")]


def add_parser(sub):
    p = sub.add_parser("motor", help="motor mass budget, dimensions and operating conditions (Tables 6-7)")
    p.add_argument("--propellant", required=True, choices=list(PROPELLANTS))
    g = p.add_mutually_exclusive_group(required=True)
    g.add_argument("--preset", choices=["paper"], help="the paper's Table 4 x_HRM (with its t_1)")
    g.add_argument("--design", metavar="FILE", help="design JSON (the format `evaluate --design` reads)")
    p.add_argument("--t1", type=float, default=None, help="first-burn duration t_1 [s] (overrides the design's)")
    p.add_argument("--json", action="store_true", help="print one JSON object (SI units; docs/cli.md)")
    p.set_defaults(run=run)


def load_design(args) -> Design:
    if getattr(args, "preset", None) == "paper":
        d = get_preset(f"paper-{args.propellant}")
    else:
        d = Design.load(args.design, args.propellant)
    if getattr(args, "t1", None) is not None:
        d = d.replace(t_1=float(args.t1))
    return d


def motor_report(design: Design) -> dict:
    r = evaluate_motor_design(design)
    rep = r.report(0)
    code = MotorReason(int(r.reason[0]))
    rep["motor_feasible"] = code == MotorReason.OK
    rep["motor_reason_text"] = MOTOR_REASON_TEXT[code]
    return rep, r


def format_motor(rep: dict, propellant: str, paper: bool) -> str:
    ref = PAPER_RESULTS[propellant] if paper else None
    lines = [f"Motor: {PROPELLANTS[propellant].label}   ({rep['motor_reason_text']})", "",
             f"{'Table 6':<10}{'ours':>12}" + (f"{'paper':>12}{'diff':>9}" if ref else "")]
    for k, unit, f in TABLE6:
        v = rep[k] * f
        row = f"{k + ' [' + unit + ']':<14}{v:>8.4g}"
        if ref:
            pv = ref[k]
            row += f"{pv:>12.4g}" + (f"{(v / pv - 1) * 100:>8.1f}%" if pv else f"{'':>9}")
        lines.append(row)
    lines += ["", f"{'Table 7':<10}"]
    for k, unit, f, pk in TABLE7:
        v = rep[k] * f
        row = f"{k + ' [' + unit + ']':<18}{v:>8.4g}"
        if ref:
            pv = ref[pk]
            row += f"{pv:>12.4g}{(v / pv - 1) * 100:>8.1f}%"
        lines.append(row)
    return "\n".join(lines)


def run(args) -> int:
    design = load_design(args)
    rep, _ = motor_report(design)
    if args.json:
        out = dict(rep)
        out["design"] = design.to_dict()
        print(json.dumps(out, indent=2))
    else:
        print(format_motor(rep, design.propellant, paper=args.preset == "paper"))
    return 0
