"""Structural mass and geometry of the hybrid rocket (Sec. 2.2, Eqs. 11-20, Table 6).

Vectorised over N designs. Inputs are what the ballistics produce (propellant burned,
maximum pressures and flows, end-of-burn port). Choices where the paper is silent are
marked **inferred** and documented in docs/motor.md (they reproduce Table 6 columns).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .propellants import Propellant


@dataclass(frozen=True)
class Material:
    """Table 1: density [kg/m^3] and yield strength [Pa]."""

    name: str
    rho: float
    sigma: float


@dataclass(frozen=True)
class StructureSettings:
    chamber: Material = Material("Aluminium alloy 7050", 2800.0, 300e6)  #: Table 1
    tank: Material = Material("Carbon fibre / epoxy", 1600.0, 600e6)  #: Table 1
    bed: Material = Material("INCONEL 718", 8190.0, 900e6)  #: Table 1
    safety_factor: float = 1.5  #: Mariotte thickness, Eq. 12
    injector_thickness: float = 0.025  #: [m] injector plate, Eq. 11
    sliver_fraction: float = 0.03  #: fuel contingency in the case volume (Sec. 2.1)
    oxidizer_contingency: float = 0.03  #: Eq. 13
    #: **inferred** m_cont: 3 % of the propellant burned, carried as dry mass (Table 6)
    contingency_fraction: float = 0.03
    ullage_fraction: float = 0.05  #: of the initial tank volume (Sec. 2.2)
    #: dome depth / tank diameter; 0.25 = 2:1 ellipsoidal domes (**inferred**, fits m_sh of Table 6)
    dome_depth_ratio: float = 0.25
    insulation_kg_m2: float = 1.123  #: Eq. 14 (LOX only)
    shroud_coeff: float = 4.95  #: Eq. 15
    shroud_exp: float = 1.15  #: Eq. 15
    bed_capacity: float = 245.0  #: C_bed [kg/(m^3 s)], Eq. 18
    bed_length_per_flow: float = 0.1  #: L_bed = 0.1 mdot_ox [m per kg/s] (Sec. 2.2)
    ancillary_fraction: float = 0.10  #: of dry mass and of length (Sec. 2.2)
    convergent_half_angle: float = math.pi / 4  #: Eq. 17
    conical_divergent_half_angle: float = math.pi / 12  #: Eq. 17
    bell_length_fraction: float = 0.8  #: Eq. 17


def _spheroid_cap_area(R, h):
    """Surface of a half ellipsoid of revolution (equatorial radius R, depth h <= R)."""
    R = np.asarray(R, float)
    h = np.asarray(h, float)
    e2 = np.clip(1.0 - (h / R) ** 2, 0.0, 1.0)
    e = np.sqrt(e2)
    # oblate spheroid total area /2; the e -> 0 limit is the hemisphere 2 pi R^2
    with np.errstate(divide="ignore", invalid="ignore"):
        oblate = np.pi * R**2 + np.pi * h**2 / (2.0 * e) * np.log((1.0 + e) / (1.0 - e))
    return np.where(e > 1e-6, oblate, 2.0 * np.pi * R**2)


@dataclass
class StructureResult:
    """Mass budget [kg] (Table 6 columns) and dimensions [m] for N designs."""

    m_ox: np.ndarray  #: oxidizer burned (Table 6 m_ox)
    m_fu: np.ndarray  #: fuel burned
    m_c: np.ndarray
    m_tk: np.ndarray  #: tank shell + insulation (LOX)
    m_ins: np.ndarray  #: insulation (inside m_tk)
    m_noz: np.ndarray
    m_feed: np.ndarray  #: pressurant gas, Eq. 20 (**inferred**)
    m_cont: np.ndarray
    m_bed: np.ndarray
    m_sh: np.ndarray
    m_anc: np.ndarray
    m_s: np.ndarray  #: dry mass
    m_prop: np.ndarray  #: propellant burned
    k_s: np.ndarray
    L_tot: np.ndarray
    D_tot: np.ndarray
    dims: dict = field(default_factory=dict)  #: every length/diameter/thickness (N,) arrays


def size(prop: Propellant, *, L_g, D_p0, D_t0, eps_0, D_p_end, m_ox_burned, p_h_max, p_tk_max,
         mdot_ox_max, settings: StructureSettings = StructureSettings()) -> StructureResult:
    """Mass budget and dimensions (Eqs. 11-20) for N designs ((N,) arrays, SI)."""
    s = settings
    m_fu = prop.rho_fu * L_g * 0.25 * np.pi * (D_p_end**2 - D_p0**2)
    m_ox = m_ox_burned
    m_prop = m_ox + m_fu
    # Case (grain outer) diameter: fuel burned plus 3 % sliver (Sec. 2.1)
    D_c = np.sqrt(D_p0**2 + (1.0 + s.sliver_fraction) * (D_p_end**2 - D_p0**2))
    D_e = D_t0 * np.sqrt(eps_0)
    L_c = L_g
    # Eqs. 11-12: case with injector plate, Mariotte thickness at the maximum head pressure
    ch = s.chamber
    delta_c = s.safety_factor * p_h_max * D_c / (2.0 * ch.sigma)
    m_c = s.injector_thickness * ch.rho * np.pi * (0.5 * D_c) ** 2 + ch.rho * np.pi * D_c * L_c * delta_c
    # Tank: oxidizer with 3 % contingency (Eq. 13) plus the pressurant taken from it (Eq. 20).
    # **inferred**: at the end of the burn the pressurant fills the whole tank at p_tk, so
    # V in Eq. 20 is the tank volume, which itself stores the pressurant as liquid:
    # m_gas = k (m_ox_loaded + m_gas), k = p_tk / (rho_ox (1 - ullage) R T), solved exactly.
    m_ox_loaded = (1.0 + s.oxidizer_contingency) * m_ox
    k = p_tk_max / (prop.rho_ox * (1.0 - s.ullage_fraction) * prop.R_gas * prop.T_tank)
    m_gas = m_ox_loaded * k / (1.0 - k)
    V_liquid = (m_ox_loaded + m_gas) / prop.rho_ox
    V_tank = V_liquid / (1.0 - s.ullage_fraction)
    # Tank diameter = stage diameter D_c; a volume too small for the two domes gets a
    # smaller, cylinder-free tank (domes only) instead of a negative cylinder.
    q = s.dome_depth_ratio
    dome_vol_coeff = 2.0 * (2.0 / 3.0) * np.pi * 0.25 * q  # V_domes = coeff * D^3
    D_min_fit = (V_tank / dome_vol_coeff) ** (1.0 / 3.0)
    D_tk = np.minimum(D_c, D_min_fit)
    h_dome = q * D_tk
    L_tk_cyl = np.maximum((V_tank - dome_vol_coeff * D_tk**3) / (0.25 * np.pi * D_tk**2), 0.0)
    tk = s.tank
    delta_tk = s.safety_factor * p_tk_max * D_tk / (2.0 * tk.sigma)
    S_cyl = np.pi * D_tk * L_tk_cyl
    S_domes = 2.0 * _spheroid_cap_area(0.5 * D_tk, h_dome)
    m_shell = tk.rho * (S_cyl + S_domes) * delta_tk
    # Eq. 14: insulation on the lateral (cylindrical) surface (**inferred** S_l, docs/motor.md)
    m_ins = s.insulation_kg_m2 * S_cyl if prop.insulated_tank else np.zeros_like(S_cyl)
    m_tk = m_shell + m_ins
    # Eq. 15: shrouds cover the domes: a cylindrical band of the dome depths (fits Table 6 LOX)
    S_sh = np.pi * D_tk * 2.0 * h_dome
    m_sh = s.shroud_coeff * S_sh**s.shroud_exp
    # Eq. 16 with m_prop including the 3 % contingency (fits Table 6 m_noz)
    m_noz = 125.0 * ((1.0 + s.contingency_fraction) * m_prop / 5400.0) ** (2.0 / 3.0) * (eps_0 / 10.0) ** 0.25
    # Eq. 17
    L_conv = (D_c - D_t0) / (2.0 * math.tan(s.convergent_half_angle))
    L_div = s.bell_length_fraction * (D_e - D_t0) / (2.0 * math.tan(s.conical_divergent_half_angle))
    # Eqs. 18-19: catalytic bed (H2O2), sized for the largest oxidizer flow, at tank pressure
    if prop.catalytic_bed:
        V_bed = mdot_ox_max / s.bed_capacity
        L_bed = s.bed_length_per_flow * mdot_ox_max
        D_bed = np.sqrt(4.0 * V_bed / (np.pi * L_bed))
        delta_bed = s.safety_factor * p_tk_max * D_bed / (2.0 * s.bed.sigma)
        m_bed = s.bed.rho * L_bed * 0.25 * np.pi * ((D_bed + delta_bed) ** 2 - D_bed**2)
    else:
        V_bed = L_bed = D_bed = delta_bed = m_bed = np.zeros_like(D_c)
    m_feed = m_gas
    m_cont = s.contingency_fraction * m_prop
    m_without_anc = m_c + m_tk + m_noz + m_feed + m_cont + m_bed + m_sh
    m_s = m_without_anc / (1.0 - s.ancillary_fraction)  # m_anc = 10 % of m_s itself (inferred)
    m_anc = m_s - m_without_anc
    k_s = m_s / (m_prop + m_s)
    L_rest = L_div + L_conv + L_c + L_bed + L_tk_cyl + 2.0 * h_dome
    L_tot = L_rest / (1.0 - s.ancillary_fraction)
    D_tot = np.maximum(D_c, D_tk)
    dims = dict(
        D_c=D_c, D_e=D_e, D_t0=D_t0, L_c=L_c, L_g=L_g, D_p0=D_p0, D_p_end=D_p_end, delta_c=delta_c,
        L_conv=L_conv, L_div=L_div, L_noz=L_conv + L_div, D_tk=D_tk, h_dome=h_dome, L_tk_cyl=L_tk_cyl,
        delta_tk=delta_tk, V_tank=V_tank, V_ox=V_liquid, V_fu=(1.0 + s.sliver_fraction) * m_fu / prop.rho_fu,
        D_bed=D_bed, L_bed=L_bed, delta_bed=delta_bed, V_bed=V_bed, L_anc=L_tot - L_rest,
        S_sh=S_sh, S_tank=S_cyl + S_domes, m_ox_loaded=m_ox_loaded, p_tk_max=p_tk_max, p_h_max=p_h_max,
    )
    return StructureResult(
        m_ox=m_ox, m_fu=m_fu, m_c=m_c, m_tk=m_tk, m_ins=m_ins, m_noz=m_noz, m_feed=m_feed, m_cont=m_cont,
        m_bed=m_bed, m_sh=m_sh, m_anc=m_anc, m_s=m_s, m_prop=m_prop, k_s=k_s, L_tot=L_tot, D_tot=D_tot,
        dims=dims,
    )
