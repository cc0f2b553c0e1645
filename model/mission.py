"""Mission settings: the one object that holds every mission number (Sec. 3.3, Eq. 36).

Nothing else in the model hard-codes a mission value; functions take a
:class:`Mission` (default :data:`DEFAULT_MISSION`).
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field

from .constants import G0, MOON_SIDEREAL_DAY_S, MU_MOON, R_MOON


@dataclass(frozen=True)
class CostWeights:
    """Weights of Eqs. 34-36 (units: c_h per m, c_v per m/s, c_theta per rad)."""

    c_u: float = 100.0
    c_h0: float = 0.01
    c_h1: float = 50.0
    c_v0: float = 2.0
    c_v1: float = 0.2
    c_theta0: float = 500.0
    c_theta1: float = 80.0


@dataclass(frozen=True)
class Mission:
    """Lunar ascent to a circular equatorial orbit (paper defaults)."""

    mu: float = MU_MOON  #: [m^3/s^2]
    R_moon: float = R_MOON  #: [m]
    omega_moon: float = 2.0 * math.pi / MOON_SIDEREAL_DAY_S  #: rotation rate [rad/s]
    g0: float = G0  #: [m/s^2]
    launch_latitude_deg: float = 0.0  #: launch site on the equator
    launch_azimuth_deg: float = 90.0  #: psi_T = 90 deg: eastward (Eq. 28)
    h_target: float = 100e3  #: target circular orbit altitude [m]
    inclination_target_deg: float = 0.0  #: equatorial orbit
    payload: float = 500.0  #: m_u [kg]
    tol_h: float = 50.0  #: delta_h [m]
    tol_v: float = 10.0  #: delta_v [m/s]
    tol_theta_deg: float = 0.8  #: delta_theta [deg]
    tol_i_deg: float = 0.01  #: delta_i [deg]
    a_x_limit_g: float = 5.0  #: axial acceleration limit [g] (checked a posteriori)
    k_blt: float = 100.0  #: BLT constant k of Eq. 31
    weights: CostWeights = field(default_factory=CostWeights)
    #: cost given to designs that cannot be evaluated (finite, worse than any flyable design)
    infeasible_cost: float = 1.0e6

    @property
    def r_target(self) -> float:
        return self.R_moon + self.h_target

    @property
    def v_target(self) -> float:
        """Circular speed at the target radius [m/s]."""
        return math.sqrt(self.mu / self.r_target)

    @property
    def tol_theta(self) -> float:
        return math.radians(self.tol_theta_deg)

    @property
    def tol_i(self) -> float:
        return math.radians(self.tol_i_deg)

    def ideal_dv(self) -> float:
        """Impulsive Hohmann-like bound from the launch site to the target orbit [m/s].

        Periapsis speed of the surface-to-target ellipse, minus the launch site's
        rotation speed, plus the circularisation at apoapsis (SPEC-NOTES: 1721.6 m/s).
        """
        r1, r2 = self.R_moon, self.r_target
        a = 0.5 * (r1 + r2)
        v_peri = math.sqrt(self.mu * (2.0 / r1 - 1.0 / a))
        v_apo = math.sqrt(self.mu * (2.0 / r2 - 1.0 / a))
        v_rot = self.omega_moon * r1 * math.cos(math.radians(self.launch_latitude_deg))
        return (v_peri - v_rot) + (self.v_target - v_apo)

    def to_dict(self) -> dict:
        return asdict(self)


DEFAULT_MISSION = Mission()
