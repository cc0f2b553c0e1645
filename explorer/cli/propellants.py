"""`lunar-ascent propellants`: peak vacuum Isp of both pairs beside the paper's
(Sec. 2.3) and the Fig. 3 plot (Isp and volumetric Isp, Eq. 23, against O/F)."""
from __future__ import annotations

from pathlib import Path

from model.jsonio import dumps


def add_parser(subparsers):
    p = subparsers.add_parser(
        "propellants",
        help="peak vacuum Isp of both propellant pairs vs the paper; Fig. 3 plot with --png",
        description="Theoretical performance of LOX/Wax and H2O2(90%%)/HDPE from the shipped "
        "CEA tables: peak vacuum Isp over O/F at p_c = 5 bar, eps = 30, eta = 1 (Sec. 2.3), "
        "and, with --png PATH, a PNG with Isp and volumetric Isp (Eq. 23) against O/F (Fig. 3).",
    )
    p.add_argument("--json", action="store_true", help="print a JSON object instead of a table")
    p.add_argument("--png", default=None, metavar="PATH",
                   help="also write the Fig. 3 figure to PATH (PNG); without it nothing is written")
    p.set_defaults(run=run)
    return p


def summary(p_c: float = 5e5, eps: float = 30.0) -> dict:
    """{name: {isp_peak_s, of_at_peak, paper_isp_peak_s, rel_diff}} for every pair."""
    from model.performance import peak_isp
    from model.propellants import PROPELLANTS

    out = {}
    for name, prop in PROPELLANTS.items():
        isp, of = peak_isp(name, p_c=p_c, eps=eps)
        out[name] = {
            "isp_peak_s": isp,
            "of_at_peak": of,
            "paper_isp_peak_s": prop.paper_isp_peak_s,
            "rel_diff": isp / prop.paper_isp_peak_s - 1.0,
        }
    return out


def plot(path, p_c: float = 5e5, eps: float = 30.0) -> Path:
    """Write the two-panel Fig. 3 analogue to ``path`` (PNG, Agg backend)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    import numpy as np

    from model.performance import isp_curve, peak_isp
    from model.propellants import PROPELLANTS, load_table

    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4.2), constrained_layout=True)
    for name, prop in PROPELLANTS.items():
        table = load_table(name)
        # One abscissa for both pairs (up to O/F = 16) so the panels compare directly.
        of, isp, ivol = isp_curve(name, p_c=p_c, eps=eps,
                                  of=np.linspace(table.of_min, min(16.0, table.of_max), 800))
        line, = ax1.plot(of, isp, label=prop.label)
        ax2.plot(of, ivol / 1e3, color=line.get_color(), label=prop.label)
        pk, of_pk = peak_isp(name, p_c=p_c, eps=eps)
        ax1.plot([of_pk], [pk], "o", color=line.get_color())
        ax1.axhline(prop.paper_isp_peak_s, color=line.get_color(), ls=":", lw=1)
        ax1.annotate(f"{pk:.1f} s @ {of_pk:.2f} (paper {prop.paper_isp_peak_s:.0f} s, dotted)",
                     (of_pk, pk), textcoords="offset points", xytext=(6, 6), fontsize=8)
    ax1.set(xlabel="O/F [-]", ylabel="vacuum Isp [s]",
            title=f"(a) specific impulse, p_c = {p_c / 1e5:g} bar, eps = {eps:g}")
    ax2.set(xlabel="O/F [-]", ylabel="I_vol [10^3 s kg/m^3]", title="(b) volumetric specific impulse (Eq. 23)")
    for ax in (ax1, ax2):
        ax.grid(alpha=0.3)
        ax.legend(loc="lower right", fontsize=8)
    ax1.set_ylim(200, None)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def run(args) -> int:
    res = summary()
    if args.json:
        print(dumps({k: {kk: v[kk] for kk in ("isp_peak_s", "of_at_peak", "paper_isp_peak_s")}
                     for k, v in res.items()}))
    else:
        print("peak vacuum Isp at p_c = 5 bar, eps = 30, eta_c* = eta_CF = 1 (Sec. 2.3)")
        print(f"{'propellant':<12} {'Isp [s]':>9} {'O/F':>6} {'paper [s]':>10} {'diff':>8}")
        for name, r in res.items():
            print(f"{name:<12} {r['isp_peak_s']:9.1f} {r['of_at_peak']:6.2f} "
                  f"{r['paper_isp_peak_s']:10.0f} {100 * r['rel_diff']:+7.1f}%")
    if args.png:
        path = plot(args.png)
        if not args.json:
            print(f"figure: {path}")
    return 0
