"""Print the validation tables of docs/validation.md: the paper's Table 4 vectors
evaluated as printed, beside Tables 5-7 (ours, paper, relative difference).

    python benchmarks/validation.py            # markdown
    python benchmarks/validation.py --preset ours   # our optimum instead
    python benchmarks/validation.py --propellants lox-wax-paper,h2o2-hdpe-paper  # the paper's CEA reading
"""
from __future__ import annotations

import argparse

import numpy as np

from model.evaluate import evaluate_design
from model.presets import PAPER_RESULTS, get_preset

ROWS6 = [("m_ox", "m_ox [kg]", 1), ("m_fu", "m_fu [kg]", 1), ("m_c", "m_c [kg]", 1), ("m_tk", "m_tk [kg]", 1),
         ("m_noz", "m_noz [kg]", 1), ("m_feed", "m_feed [kg]", 1), ("m_cont", "m_cont [kg]", 1),
         ("m_bed", "m_bed [kg]", 1), ("m_sh", "m_sh [kg]", 1), ("m_anc", "m_anc [kg]", 1),
         ("L_tot", "L_tot [m]", 1), ("D_tot", "D_tot [m]", 1), ("k_s", "k_s [-]", 1)]
ROWS7 = [("F_max", "F_max [kN]", 1e-3, "F_max_kN"), ("OF_avg", "O/F [-]", 1, "OF_avg"),
         ("p_c_avg", "p_c [bar]", 1e-5, "p_c_avg_bar"), ("r_dot_avg", "r_dot [mm/s]", 1e3, "r_dot_avg_mm_s"),
         ("Isp_avg", "Isp [s]", 1, "Isp_avg"), ("I_tot", "I_tot [kN s]", 1e-3, "I_tot_kNs"),
         ("m_0", "m_0 [kg]", 1, "m_0"), ("m_f", "m_f [kg]", 1, "m_f"), ("lambda", "lambda [-]", 1, "lambda")]
ROWS5 = [("v_i", "v_i [m/s]"), ("v_f", "v_f [m/s]"), ("dv_grav", "dv_grav [m/s]"), ("dv_mis", "dv_mis [m/s]"),
         ("dv_prop", "dv_prop [m/s]")]


def fmt(v):
    return f"{v:.4g}" if abs(v) < 1e4 else f"{v:.0f}"


def rel(a, b):
    return f"{(a / b - 1) * 100:+.1f} %" if b else "–"


def table(title, rows, reps, kind):
    out = [f"### {title}", "", "| quantity | " + " | ".join(f"{p} ours | {p} paper | diff" for p in reps) + " |",
           "|---|" + "---:|---:|---:|" * len(reps)]
    for row in rows:
        key, label = row[0], row[1]
        f = row[2] if len(row) > 2 else 1
        pk = row[3] if len(row) > 3 else key
        cells = []
        for p, rep in reps.items():
            v = rep[key] * f
            pv = PAPER_RESULTS[p].get(pk, np.nan)
            cells += [fmt(v), fmt(pv), rel(v, pv)]
        out.append(f"| {label} | " + " | ".join(cells) + " |")
    return "\n".join(out)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--preset", default="paper", choices=["paper", "ours"])
    ap.add_argument("--propellants", default="lox-wax,h2o2-hdpe",
                    help="comma-separated pairs with a paper pair (either CEA reading; docs/propellants.md)")
    a = ap.parse_args()
    reps = {}
    for p in a.propellants.split(","):
        ev = evaluate_design(get_preset(f"{a.preset}-{p}"), record=False)
        reps[p] = ev.report(0)
    print(table("Table 6: mass budget and dimensions", ROWS6, reps, 6))
    print()
    print(table("Table 7: operating conditions (averages over both burns)", ROWS7, reps, 7))
    print()
    print(table("Table 5: delta-v budget", ROWS5, reps, 5))
    print()
    print("| terminal state | " + " | ".join(reps) + " |\n|---|" + "---:|" * len(reps))
    for k, label, f in [("dh", "dh [m]", 1), ("dv", "dv [m/s]", 1), ("dtheta_deg", "dtheta [deg]", 1),
                        ("di_deg", "di [deg]", 1), ("h_f", "final altitude [km]", 1e-3),
                        ("periapsis_alt", "periapsis [km]", 1e-3), ("apoapsis_alt", "apoapsis [km]", 1e-3),
                        ("a_x_max_g", "a_x max [g]", 1), ("tvc_max_deg", "TVC max [deg]", 1)]:
        print(f"| {label} | " + " | ".join(fmt(reps[p][k] * f) for p in reps) + " |")
    print("| reason | " + " | ".join(reps[p]["reason"] for p in reps) + " |")


if __name__ == "__main__":
    main()
