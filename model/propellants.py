"""Propellant pairs (Sec. 2.3, Tables 1-2) and their NASA-CEA tables (Eqs. 6-7).

A :class:`Propellant` holds every number the motor and structure models need for one
pair; :func:`get_propellant` returns it by command-line name (``lox-wax``,
``h2o2-hdpe``). :class:`CEATable` loads the shipped table ``assets/cea_<name>.npz``
(written by ``python -m model.cea_tables``) and interpolates c*(p_c, O/F) and
gamma(p_c, O/F).

Interpolation: the paper uses a shape-preserving piecewise cubic in both axes, i.e.
PCHIP (scipy). Evaluating a 2-D PCHIP for 10^4 states at every integration stage is
slow, so :class:`CEATable` samples the PCHIP surface once on a dense grid and
interpolates that bilinearly (:meth:`CEATable.lookup`); :meth:`CEATable.lookup_pchip`
is the exact PCHIP, kept to measure the fast path's error (docs/propellants.md).
"""
from __future__ import annotations

import functools
import json
from dataclasses import dataclass, field

import numpy as np

from . import ASSETS_DIR

# Atomic masses [g/mol] (IUPAC 2021 conventional values) for stoichiometry.
_M_C, _M_H, _M_O = 12.011, 1.008, 15.999


@dataclass(frozen=True)
class Propellant:
    """Everything pair-specific. SI units unless the name says otherwise."""

    name: str  #: command-line name
    label: str  #: human label
    rho_ox: float  #: oxidizer density [kg/m^3] (Table 2)
    rho_fu: float  #: fuel density [kg/m^3] (Table 2)
    n: float  #: mass-flux exponent of Eq. 3 [-]
    a_bounds: tuple[float, float]  #: range of a [mm/s (m^2 s/kg)^n] (Sec. 2.1)
    s_dot0_mm_s: float  #: reference throat erosion rate of Eq. 10 [mm/s]
    of_st: float  #: stoichiometric O/F [-] (for Phi in Eq. 10)
    tank_pressure_factor: float  #: p_tk / p_h,0 (2.5 LOX, 3.5 H2O2; Sec. 2.1)
    R_gas: float  #: pressurant gas constant [J/(kg K)] (Eq. 20)
    T_tank: float  #: ullage temperature [K] (Eq. 20)
    insulated_tank: bool  #: LOX tank insulation (Eq. 14)
    catalytic_bed: bool  #: H2O2 catalyst bed (Eqs. 18-19)
    paper_isp_peak_s: float  #: Sec. 2.3 / Fig. 3a peak vacuum Isp at 5 bar, eps 30 [s]
    cea: dict = field(default_factory=dict, compare=False)  #: CEA reactant configuration


def _of_st_lox_wax() -> float:
    # C32H66 + 48.5 O2 -> 32 CO2 + 33 H2O
    m_fuel = 32 * _M_C + 66 * _M_H
    return 48.5 * 2 * _M_O / m_fuel


def _of_st_h2o2_hdpe(h2o2_mass_fraction: float = 0.90) -> float:
    # C2H4 + 3 O2 -> 2 CO2 + 2 H2O; 90 % peroxide gives 0.5 O2 per H2O2 on decomposition.
    m_fuel = 2 * _M_C + 4 * _M_H
    o2_needed = 3 * 2 * _M_O / m_fuel  # kg O2 per kg C2H4
    o2_per_kg_ox = h2o2_mass_fraction * (_M_O) / (2 * _M_H + 2 * _M_O)  # 0.5 O2 = 1 O atom mass
    return o2_needed / o2_per_kg_ox


PROPELLANTS: dict[str, Propellant] = {
    "lox-wax": Propellant(
        name="lox-wax",
        label="LOX / paraffin wax",
        rho_ox=1140.0,
        rho_fu=900.0,
        n=0.62,
        a_bounds=(0.13, 0.3),
        s_dot0_mm_s=0.1,
        of_st=_of_st_lox_wax(),
        tank_pressure_factor=2.5,
        R_gas=260.0,
        T_tank=200.0,
        insulated_tank=True,
        catalytic_bed=False,
        paper_isp_peak_s=329.0,
        cea={
            "fuel": [
                {
                    "name": "C32H66",
                    "formula": {"C": 32, "H": 66},
                    "enthalpy": -224.2,
                    "enthalpy_units": "kcal/mol",
                    "temperature": 298.15,
                    "mass_fraction": 1.0,
                    "source": "paraffin wax as n-dotriacontane C32H66(s), h_f = -224.2 kcal/mol "
                    "(the value of RocketCEA's paraffin card; SPEC-NOTES.md)",
                }
            ],
            "oxidizer": [
                {
                    "name": "O2(L)",
                    "temperature": 90.17,
                    "mass_fraction": 1.0,
                    "source": "CEA thermo.lib O2(L) (NASA Glenn, record g 6/96) at the 90.17 K boiling point",
                }
            ],
        },
    ),
    "h2o2-hdpe": Propellant(
        name="h2o2-hdpe",
        label="90% H2O2 / HDPE",
        rho_ox=1400.0,
        rho_fu=970.0,
        n=0.5,
        a_bounds=(0.016, 0.09),
        s_dot0_mm_s=0.07,
        of_st=_of_st_h2o2_hdpe(),
        tank_pressure_factor=3.5,
        R_gas=124.0,
        T_tank=650.0,
        insulated_tank=False,
        catalytic_bed=True,
        paper_isp_peak_s=320.0,
        cea={
            "fuel": [
                {
                    "name": "(CH2)x(cr)",
                    "temperature": 298.15,
                    "mass_fraction": 1.0,
                    "source": "CEA thermo.lib (CH2)x(cr), polyethylene, h_f = -25.6 kJ/mol per CH2 "
                    "(NASA Glenn, record g 6/96); HDPE = (C2H4)n",
                }
            ],
            "oxidizer": [
                {
                    "name": "H2O2(L)",
                    "temperature": 298.15,
                    "mass_fraction": 0.90,
                    "source": "CEA thermo.lib H2O2(L), h_f = -187.8 kJ/mol (Gurvich TPIS 1989)",
                },
                {
                    "name": "H2O(L)",
                    "temperature": 298.15,
                    "mass_fraction": 0.10,
                    "source": "CEA thermo.lib H2O(L), h_f = -285.8 kJ/mol",
                },
            ],
        },
    ),
}


def get_propellant(name: str) -> Propellant:
    """The :class:`Propellant` called ``name``; ValueError listing the allowed names."""
    if isinstance(name, Propellant):
        return name
    try:
        return PROPELLANTS[name]
    except (KeyError, TypeError):
        raise ValueError(f"propellant = {name!r} is not known; allowed: {', '.join(PROPELLANTS)}") from None


def table_path(name: str):
    return ASSETS_DIR / f"cea_{get_propellant(name).name}.npz"


class CEATable:
    """c*(p_c, O/F) [m/s] and gamma(p_c, O/F) [-] from a shipped CEA table.

    The table file holds ``p_c_Pa`` (n_p,), ``of`` (n_of,), ``cstar_m_s`` and
    ``gamma`` (n_p, n_of) and a JSON ``meta`` string. Interpolation is in
    (ln p_c, O/F) for the exact PCHIP; the fast path's dense resampling is uniform in
    (ln p_c, ln O/F) so the fuel-rich end, where c* varies fastest, is sampled finest. States outside the table are reported by :meth:`inside`; lookups
    there are clamped to the edge (callers flag such designs infeasible).
    """

    #: samples per axis of the dense PCHIP resampling used by :meth:`lookup`
    DENSE_P = 241
    DENSE_OF = 1201

    def __init__(self, path):
        with np.load(path, allow_pickle=False) as z:
            self.p_c_Pa = np.array(z["p_c_Pa"], float)
            self.of = np.array(z["of"], float)
            self.cstar = np.array(z["cstar_m_s"], float)
            self.gamma = np.array(z["gamma"], float)
            self.meta = json.loads(str(z["meta"])) if "meta" in z.files else {}
        self.p_min, self.p_max = float(self.p_c_Pa[0]), float(self.p_c_Pa[-1])
        self.of_min, self.of_max = float(self.of[0]), float(self.of[-1])
        self._lnp = np.log(self.p_c_Pa)
        self._build_dense()

    # -- exact PCHIP (Eqs. 6-7) ------------------------------------------------------
    @functools.cached_property
    def _pchip(self):
        from scipy.interpolate import PchipInterpolator

        # PCHIP along O/F for every pressure row; then PCHIP along ln p_c of the result.
        return (
            PchipInterpolator(self.of, self.cstar, axis=1, extrapolate=False),
            PchipInterpolator(self.of, self.gamma, axis=1, extrapolate=False),
        )

    def lookup_pchip(self, p_c, of):
        """Exact 2-D PCHIP (tensor: O/F first, then ln p_c). Slow; reference only."""
        from scipy.interpolate import PchipInterpolator

        p_c, of = np.broadcast_arrays(np.asarray(p_c, float), np.asarray(of, float))
        lnp = np.log(np.clip(p_c, self.p_min, self.p_max)).ravel()
        ofc = np.clip(of, self.of_min, self.of_max).ravel()
        out = []
        for f in self._pchip:
            rows = f(ofc)  # (n_p, M)
            vals = np.empty(ofc.size)
            for j in range(ofc.size):
                vals[j] = PchipInterpolator(self._lnp, rows[:, j])(lnp[j])
            out.append(vals.reshape(p_c.shape))
        return out[0], out[1]

    # -- fast path -------------------------------------------------------------------
    def _build_dense(self):
        from scipy.interpolate import PchipInterpolator

        self._dlnp = np.linspace(self._lnp[0], self._lnp[-1], self.DENSE_P)
        self._dlnof = np.linspace(np.log(self.of_min), np.log(self.of_max), self.DENSE_OF)
        self._dof = np.exp(self._dlnof)
        dense = []
        for tab in (self.cstar, self.gamma):
            along_of = PchipInterpolator(self.of, tab, axis=1)(self._dof)  # (n_p, DENSE_OF)
            dense.append(PchipInterpolator(self._lnp, along_of, axis=0)(self._dlnp))
        # Interleave c* and gamma so one gather serves both.
        self._dense = np.stack(dense, axis=-1)  # (DENSE_P, DENSE_OF, 2)
        self._flat_c = np.ascontiguousarray(self._dense[..., 0]).ravel()
        self._flat_g = np.ascontiguousarray(self._dense[..., 1]).ravel()
        g = self._flat_g
        # Gamma(gamma)^2 of Eqs. 1 and 8 on the same dense grid: the compiled kernel reads it
        # instead of evaluating a power at every stage.
        self._flat_G2 = g * (2.0 / (g + 1.0)) ** ((g + 1.0) / (g - 1.0))
        self._hp = (self._dlnp[-1] - self._dlnp[0]) / (self.DENSE_P - 1)
        self._hof = (self._dlnof[-1] - self._dlnof[0]) / (self.DENSE_OF - 1)

    def kernel_args(self) -> tuple:
        """The dense table as a flat tuple for the compiled ballistics kernel."""
        return (float(self._dlnp[0]), 1.0 / self._hp, float(self._dlnof[0]), 1.0 / self._hof,
                int(self.DENSE_P), int(self.DENSE_OF), self.p_min, self.p_max, self.of_min, self.of_max,
                self._flat_c, self._flat_g, self._flat_G2)

    def inside(self, p_c, of):
        """Boolean mask: state inside the tabulated range."""
        return (p_c >= self.p_min) & (p_c <= self.p_max) & (of >= self.of_min) & (of <= self.of_max)

    def lookup(self, p_c, of):
        """(c*_CEA [m/s], gamma) at chamber pressure ``p_c`` [Pa] and mixture ratio ``of``.

        Bilinear interpolation of the densely sampled PCHIP surface; clamped at the
        table edges.
        """
        u = (np.log(np.clip(p_c, self.p_min, self.p_max)) - self._dlnp[0]) * (1.0 / self._hp)
        v = (np.log(np.clip(of, self.of_min, self.of_max)) - self._dlnof[0]) * (1.0 / self._hof)
        # NaN states (flagged by the caller) read the first cell instead of a wild index
        u = np.where(np.isnan(u), 0.0, u)
        v = np.where(np.isnan(v), 0.0, v)
        i = np.minimum(u.astype(np.intp), self.DENSE_P - 2)
        j = np.minimum(v.astype(np.intp), self.DENSE_OF - 2)
        fu = u - i
        fv = v - j
        k = i * self.DENSE_OF + j
        out = []
        for f in self._flat_c, self._flat_g:  # 1-D gathers are the fast ones
            f00 = f.take(k)
            f01 = f.take(k + 1)
            f10 = f.take(k + self.DENSE_OF)
            f11 = f.take(k + self.DENSE_OF + 1)
            lo = f00 + fv * (f01 - f00)
            out.append(lo + fu * (f10 + fv * (f11 - f10) - lo))
        return out[0], out[1]


@functools.lru_cache(maxsize=None)
def load_table(name: str) -> CEATable:
    """The shipped CEA table of propellant ``name`` (cached)."""
    path = table_path(name)
    if not path.exists():
        raise FileNotFoundError(
            f"CEA table {path} is missing; regenerate it with `python -m model.cea_tables`"
        )
    return CEATable(path)
