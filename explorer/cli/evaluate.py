"""`lunar-ascent evaluate`: full report (Tables 5-7 style) of one design."""
from __future__ import annotations

from model.design import DESIGN_SPACE, Design
from model.evaluate import evaluate_design
from model.jsonio import dumps
from model.presets import get_preset, preset_names

from ..report_spec import TABLES, paper_values, text_table
from .propellant_arg import add_propellant_argument

def add_parser(sub):
    p = sub.add_parser("evaluate", help="evaluate one design: motor, trajectory, payload ratio and cost")
    g = p.add_mutually_exclusive_group(required=True)
    g.add_argument("--preset", help=f"named design: {', '.join(preset_names())}")
    g.add_argument("--design", metavar="FILE", help="design JSON (a report or result.json also works)")
    add_propellant_argument(p, default=None, help="propellant, if the design file does not name it: a registered "
                                                  "name ({names}) or the path of a propellant .toml file")
    p.add_argument("--json", action="store_true",
                   help="print one JSON object (SI units; non-finite numbers as null; docs/cli.md)")
    p.set_defaults(run=run)


def load(args) -> Design:
    if args.preset:
        return get_preset(args.preset)
    return Design.load(args.design, args.propellant)


def format_report(rep: dict, design: Design, paper: dict | None) -> str:
    m = "  "
    lines = [f"Design ({design.propellant})"]
    for v in DESIGN_SPACE.variables:
        lines.append(f"{m}{v.name:<16}{rep['design'][v.name]:>10.5g} {v.unit}")
    verdict = "FEASIBLE" if rep["feasible"] else "NOT FEASIBLE"
    lines += ["", f"Result: {verdict} - {rep['reason_text']}",
              f"{m}lambda = {rep['lambda']:.4f}   m_0 = {rep['m_0']:.1f} kg   m_f = {rep['m_f']:.1f} kg"
              f"   cost = {rep['cost']:.6g}" + (f"   (paper lambda {paper['lambda']:.4f})" if paper else ""),
              "", "Terminal errors (tolerance)",
              f"{m}dh     = {rep['dh']:10.2f} m     (50 m)",
              f"{m}dv     = {rep['dv']:10.3f} m/s   (10 m/s)",
              f"{m}dtheta = {rep['dtheta_deg']:10.4f} deg   (0.8 deg)",
              f"{m}di     = {rep['di_deg']:10.5f} deg   (0.01 deg)",
              f"{m}a_x max = {rep['a_x_max_g']:.3f} g (limit 5 g)   TVC max = {rep['tvc_max_deg']:.1f} deg",
              f"{m}orbit: periapsis {rep['periapsis_alt'] / 1e3:.2f} km, apoapsis {rep['apoapsis_alt'] / 1e3:.2f} km,"
              f" inclination {rep['inclination_deg']:.4f} deg",
              ]
    for table in TABLES.values():
        lines += [""] + text_table(table, rep, paper, indent=m)
    return "\n".join(lines)


def run(args) -> int:
    design = load(args)
    ev = evaluate_design(design, record=False)
    rep = ev.report(0)
    if args.json:
        print(dumps(rep))  # non-finite numbers as null (docs/cli.md)
    else:
        paper = paper_values(design.propellant) if (args.preset or "").startswith("paper-") else None
        print(format_report(rep, design, paper))
    return 0
