"""Generate the NASA-CEA propellant tables c*(p_c, O/F) and gamma(p_c, O/F) (Eqs. 6-7).

Run ``python -m model.cea_tables [--out DIR] [--propellant NAME]``. For every pair in
:data:`model.propellants.PROPELLANTS` this writes ``assets/cea_<name>.npz`` in the
format :class:`model.propellants.CEATable` loads:

``p_c_Pa`` (n_p,), ``of`` (n_of,), ``cstar_m_s`` (n_p, n_of), ``gamma`` (n_p, n_of)
and ``meta`` (a JSON string: cea version, reactants with enthalpies and sources,
the physics configuration, the grid). Two further arrays, ``alt_cstar_frozen_m_s``
and ``alt_gamma_s_eq``, hold the other readings of Sec. 2.3 (c* of a composition
frozen at the chamber; equilibrium isentropic exponent gamma_s) so the trials of
docs/propellants.md can be repeated from the shipped files; CEATable ignores them.

Physics (one configuration for both pairs, see docs/propellants.md):

* chamber: adiabatic equilibrium at p_c (infinite-area combustor, ``iac=True``) from
  the reactants' enthalpy at their stated temperatures;
* c*: CEA's characteristic velocity of that rocket solution (:data:`CSTAR_MODE`);
* gamma: the frozen ratio of specific heats cp_fr/cv_fr of the chamber mixture
  (:data:`GAMMA_MODE`), i.e. the exponent of an expansion frozen at the chamber
  composition, used in C_F of Eq. 8.

This module needs the ``cea`` package (NASA Glenn, PyPI) only when generating; the
model itself reads the shipped .npz files.
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

from . import ASSETS_DIR
from .propellants import PROPELLANTS, get_propellant

#: Which c* goes into ``cstar_m_s``: "equilibrium" (CEA rocket problem, equilibrium
#: throat) or "frozen_chamber" (CEA with n_frz=1).
CSTAR_MODE = "equilibrium"
#: Which gamma goes into ``gamma``: "frozen_chamber" (cp_fr/cv_fr at the chamber) or
#: "equilibrium_gamma_s" (CEA's isentropic exponent gamma_s at the chamber).
GAMMA_MODE = "frozen_chamber"


#: Default grids (see docs/propellants.md for why). Pressure log-spaced [Pa].
DEFAULT_GRID = {
    "lox-wax": {"p_min_Pa": 0.2e5, "p_max_Pa": 100e5, "n_p": 40, "of_min": 0.3, "of_max": 40.0, "n_of": 200},
    "h2o2-hdpe": {"p_min_Pa": 0.2e5, "p_max_Pa": 100e5, "n_p": 40, "of_min": 0.3, "of_max": 140.0, "n_of": 230},
}


def of_grid(of_min: float, of_max: float, n_of: int) -> np.ndarray:
    """O/F samples, geometric (uniform in ln O/F): the fuel-rich end, where c* and
    gamma vary fastest, gets the finest spacing."""
    return np.geomspace(of_min, of_max, n_of)


def _reactant(cea, spec: dict):
    """A ``cea`` reactant from one entry of ``Propellant.cea``: a library name, or a
    custom :class:`cea.Reactant` when the entry carries a formula and enthalpy."""
    if "formula" in spec:
        return cea.Reactant(
            name=spec["name"],
            formula=dict(spec["formula"]),
            enthalpy=float(spec["enthalpy"]),
            enthalpy_units=spec["enthalpy_units"],
            temperature=float(spec["temperature"]),
        )
    return spec["name"]


class _Problem:
    """One propellant's CEA rocket problem, reused over the whole grid."""

    def __init__(self, config: dict):
        import cea

        self.cea = cea
        fuel, ox = config["fuel"], config["oxidizer"]
        species = [_reactant(cea, s) for s in fuel + ox]
        self.reac = cea.Mixture(species)
        self.prod = cea.Mixture(species, products_from_reactants=True)
        self.solver = cea.RocketSolver(self.prod, reactants=self.reac)
        self.sol = cea.RocketSolution(self.solver)
        self.fuel_w = np.array([s["mass_fraction"] for s in fuel] + [0.0] * len(ox))
        self.ox_w = np.array([0.0] * len(fuel) + [s["mass_fraction"] for s in ox])
        self.T = np.array([s["temperature"] for s in fuel + ox], float)

    def enthalpies(self) -> list[float]:
        """Enthalpy of each reactant at its temperature [J/kg], as CEA uses it."""
        out = []
        n = len(self.T)
        for k in range(n):
            w = np.zeros(n)
            w[k] = 1.0
            out.append(float(self.reac.calc_property(self.cea.ENTHALPY, w, self.T)))
        return out

    def point(self, p_c_Pa: float, of: float, eps: float | None = None):
        """CEA at one state: dict of equilibrium and frozen-at-chamber results.

        Without ``eps`` CEA solves only the chamber and the throat, which is all c*
        and gamma need; an exit station at very fuel-rich states (O/F < 0.45, chamber
        below 900 K with condensed carbon) fails to converge and would spoil the flag.

        Keys: cstar_eq, cstar_frz [m/s]; gamma_fr (cp_fr/cv_fr at chamber), gamma_s_eq;
        T_c [K]; isp_vac_eq, isp_vac_frz [m/s] at ``eps``; ok_eq, ok_frz (that solve
        converged to finite values).
        """
        cea = self.cea
        w = self.reac.of_ratio_to_weights(self.ox_w, self.fuel_w, float(of))
        hc = self.reac.calc_property(cea.ENTHALPY, w, self.T) / cea.R
        pc_bar = p_c_Pa / 1e5  # CEA takes bar
        s = self.sol
        kw = {} if eps is None else {"supar": [float(eps)]}
        self.solver.solve(s, w, pc_bar, iac=True, hc=hc, **kw)
        r = {
            "cstar_eq": float(s.c_star[0]),
            "gamma_fr": float(s.cp_fr[0] / s.cv_fr[0]),
            "gamma_s_eq": float(s.gamma_s[0]),
            "T_c": float(s.T[0]),
            "isp_vac_eq": float(s.Isp_vacuum[-1]) if eps is not None else np.nan,
        }
        r["ok_eq"] = bool(s.converged) and all(
            np.isfinite(r[k]) for k in ("cstar_eq", "gamma_fr", "gamma_s_eq", "T_c")
        )
        self.solver.solve(s, w, pc_bar, iac=True, hc=hc, n_frz=1, **kw)
        r["cstar_frz"] = float(s.c_star[0])
        r["isp_vac_frz"] = float(s.Isp_vacuum[-1]) if eps is not None else np.nan
        r["ok_frz"] = bool(s.converged) and bool(np.isfinite(r["cstar_frz"]))
        return r


def _select(r: dict) -> tuple[float, float]:
    cstar = r["cstar_eq"] if CSTAR_MODE == "equilibrium" else r["cstar_frz"]
    gamma = r["gamma_fr"] if GAMMA_MODE == "frozen_chamber" else r["gamma_s_eq"]
    return cstar, gamma


def generate(name: str, grid: dict | None = None, out_dir=None, quiet: bool = False) -> Path:
    """Run CEA over the grid of propellant ``name`` and write ``cea_<name>.npz``.

    Raises RuntimeError listing the states where CEA did not converge (the grid must
    then be narrowed; docs/propellants.md gives the fuel-rich limit).
    """
    import cea

    prop = get_propellant(name)
    if not prop.cea:
        raise ValueError(f"propellant = {name!r} has no CEA configuration (Propellant.cea is empty)")
    grid = dict(DEFAULT_GRID[prop.name] if grid is None else grid)
    p = np.geomspace(grid["p_min_Pa"], grid["p_max_Pa"], int(grid["n_p"]))
    of = of_grid(grid["of_min"], grid["of_max"], int(grid["n_of"]))
    prob = _Problem(prop.cea)
    shape = (p.size, of.size)
    cstar, gamma = np.empty(shape), np.empty(shape)
    cstar_frz, gamma_s = np.empty(shape), np.empty(shape)
    failed = []
    t0 = time.perf_counter()
    for i, pc in enumerate(p):
        for j, x in enumerate(of):
            r = prob.point(pc, x)
            # The chosen configuration needs the equilibrium solve (chamber state and
            # c*); the frozen solve only feeds the alternative c* array.
            needed_ok = r["ok_eq"] and (CSTAR_MODE == "equilibrium" or r["ok_frz"])
            if not needed_ok:
                failed.append((pc, x))
            cstar[i, j], gamma[i, j] = _select(r)
            cstar_frz[i, j] = r["cstar_frz"] if r["ok_frz"] else np.nan
            gamma_s[i, j] = r["gamma_s_eq"]
    if failed:
        head = ", ".join(f"(p_c={a / 1e5:.3g} bar, O/F={b:.3g})" for a, b in failed[:8])
        raise RuntimeError(f"CEA did not converge at {len(failed)} grid states for {name}: {head} ...")
    h = prob.enthalpies()
    reactants = []
    for k, spec in enumerate(prop.cea["fuel"] + prop.cea["oxidizer"]):
        entry = {key: v for key, v in spec.items()}
        entry["role"] = "fuel" if k < len(prop.cea["fuel"]) else "oxidizer"
        entry["h_at_T_J_per_kg"] = h[k]
        reactants.append(entry)
    meta = {
        "propellant": prop.name,
        "cea_version": cea.__version__,
        "reactants": reactants,
        "chamber": "adiabatic equilibrium, infinite-area combustor (iac=True), hc from reactant enthalpies",
        "cstar": CSTAR_MODE,
        "cstar_note": "equilibrium: CEA rocket c* (equilibrium throat); frozen_chamber: CEA n_frz=1",
        "gamma": GAMMA_MODE,
        "gamma_note": "frozen_chamber: cp_fr/cv_fr of the chamber mixture; alt_gamma_s_eq: CEA gamma_s at chamber",
        "frozen_point": "chamber (n_frz=1) for alt_cstar_frozen_m_s; gamma frozen at chamber composition",
        "alt_cstar_frozen_nan": int(np.isnan(cstar_frz).sum()),
        "alt_note": "alt_cstar_frozen_m_s is NaN where CEA's frozen solve fails (fuel-rich, condensed carbon)",
        "grid": {**{k: float(v) for k, v in grid.items()}, "p_spacing": "geometric", "of_spacing": "geometric"},
        "generation_s": round(time.perf_counter() - t0, 2),
    }
    out_dir = Path(ASSETS_DIR if out_dir is None else out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    path = out_dir / f"cea_{prop.name}.npz"
    np.savez_compressed(
        path,
        p_c_Pa=p,
        of=of,
        cstar_m_s=cstar,
        gamma=gamma,
        alt_cstar_frozen_m_s=cstar_frz,
        alt_gamma_s_eq=gamma_s,
        meta=np.array(json.dumps(meta)),
    )
    if not quiet:
        print(f"{path}: {p.size} x {of.size} states in {meta['generation_s']} s "
              f"(p_c {p[0] / 1e5:.3g}-{p[-1] / 1e5:.3g} bar, O/F {of[0]:.3g}-{of[-1]:.3g})")
    return path


# -- trials of Sec. 2.3's peak Isp (docs/propellants.md) -----------------------------

#: Readings of "c* with frozen flow, gamma at the chamber" compared in the trials:
#: label -> (c* key, gamma key) of :meth:`_Problem.point`.
TRIAL_ROWS = {
    "eq c*, frozen chamber gamma (shipped)": ("cstar_eq", "gamma_fr"),
    "eq c*, eq gamma_s": ("cstar_eq", "gamma_s_eq"),
    "frozen c* (n_frz=1), chamber gamma": ("cstar_frz", "gamma_fr"),
    "CEA Isp_vac, frozen at chamber": ("isp_vac_frz", None),
    "CEA Isp_vac, equilibrium": ("isp_vac_eq", None),
}


def trial_peak_isp(config: dict, of_lo: float, of_hi: float, p_c_Pa: float = 5e5,
                   eps: float = 30.0, d_of: float = 0.01) -> dict:
    """Peak vacuum Isp [s] and its O/F for every reading in :data:`TRIAL_ROWS`, straight
    from CEA (no table) at ``p_c_Pa`` and ``eps``, scanning O/F in steps of ``d_of``.

    Isp = c* C_F(gamma, eps)/g0 with C_F from Eq. 8 (``model.nozzle``), or CEA's own
    vacuum Isp for the last two rows. Returns {label: (isp_peak_s, of_at_peak)}.
    """
    from .constants import G0
    from .nozzle import thrust_coefficient

    prob = _Problem(config)
    of = np.arange(of_lo, of_hi + 0.5 * d_of, d_of)
    rows = [prob.point(p_c_Pa, x, eps=eps) for x in of]
    out = {}
    for label, (ck, gk) in TRIAL_ROWS.items():
        if gk is None:
            isp = np.array([r[ck] for r in rows]) / G0
        else:
            isp = np.array([r[ck] * thrust_coefficient(eps, r[gk]) / G0 for r in rows])
        k = int(np.nanargmax(isp))
        out[label] = (float(isp[k]), float(of[k]))
    return out


def _variant(base: dict, **changes) -> dict:
    cfg = json.loads(json.dumps(base))
    for role, entries in changes.items():
        cfg[role] = entries
    return cfg


def trial_configs() -> dict:
    """The reactant variants of the trials: label -> (config, of_lo, of_hi)."""
    lox = get_propellant("lox-wax").cea
    pero = get_propellant("h2o2-hdpe").cea
    lib_paraffin = [{"name": "Paraffin", "temperature": 298.15, "mass_fraction": 1.0}]

    def peroxide(w, h2o2="H2O2(L)", water="H2O(L)"):
        return [{"name": h2o2, "temperature": 298.15, "mass_fraction": w},
                {"name": water, "temperature": 298.15, "mass_fraction": 1.0 - w}]

    ethylene = [{"name": "C2H4", "temperature": 298.15, "mass_fraction": 1.0}]
    return {
        "LOX / C32H66 (-224.2 kcal/mol) [shipped]": (lox, 1.5, 3.2),
        "LOX / CEA Paraffin (C73H124)": (_variant(lox, fuel=lib_paraffin), 1.5, 3.2),
        "90% H2O2 / (CH2)x(cr) [shipped]": (pero, 4.5, 9.5),
        "95% H2O2 / (CH2)x(cr)": (_variant(pero, oxidizer=peroxide(0.95)), 4.5, 9.5),
        "98% H2O2 / (CH2)x(cr)": (_variant(pero, oxidizer=peroxide(0.98)), 4.5, 9.5),
        "100% H2O2 / (CH2)x(cr)": (_variant(pero, oxidizer=peroxide(1.0 - 1e-9)), 4.5, 9.5),
        "90% H2O2 / C2H4 gas enthalpy (+52.5 kJ/mol)": (_variant(pero, fuel=ethylene), 4.5, 9.5),
        "90% H2O2(g) + 10% H2O(L) / (CH2)x(cr)": (_variant(pero, oxidizer=peroxide(0.9, "H2O2")), 4.5, 9.5),
        "90% H2O2(g) + 10% H2O(g) / (CH2)x(cr)": (_variant(pero, oxidizer=peroxide(0.9, "H2O2", "H2O")), 4.5, 9.5),
    }


def print_trials(p_c_Pa: float = 5e5, eps: float = 30.0) -> None:
    """Print the trials table (Markdown) of docs/propellants.md."""
    labels = list(TRIAL_ROWS)
    print("| reactants | " + " | ".join(labels) + " |")
    print("|---" * (len(labels) + 1) + "|")
    for name, (cfg, lo, hi) in trial_configs().items():
        res = trial_peak_isp(cfg, lo, hi, p_c_Pa, eps)
        print(f"| {name} | " + " | ".join(f"{res[k][0]:.1f} s @ {res[k][1]:.2f}" for k in labels) + " |")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m model.cea_tables", description=__doc__.split("\n")[0])
    ap.add_argument("--out", default=None, help="output folder (default: assets/)")
    ap.add_argument("--propellant", default=None, choices=sorted(PROPELLANTS), help="only this pair")
    ap.add_argument("--trials", action="store_true",
                    help="print the peak-Isp trials table at 5 bar, eps 30 instead of writing tables")
    args = ap.parse_args(argv)
    if args.trials:
        print_trials()
        return 0
    names = [args.propellant] if args.propellant else list(PROPELLANTS)
    for name in names:
        generate(name, out_dir=args.out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
