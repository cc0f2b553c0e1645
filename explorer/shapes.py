"""Scene geometry drawn by both the viser explorer and the rerun streaming, in metres in
the trajectory's Moon-centred inertial frame (model/trajectory.py): z along the Moon's
spin axis, the launch site on the +x axis at the mission's latitude."""
from __future__ import annotations

import math

import numpy as np

from model.mission import Mission

__all__ = ["launch_site", "target_orbit_ring"]


def target_orbit_ring(mission: Mission, samples: int = 361) -> np.ndarray:
    """(samples, 3) points [m] of the target orbit: a circle of radius ``mission.r_target``
    or the ellipse of the target's apsides, inclined by ``mission.inclination_target_deg``
    about the x axis (the line of nodes through the launch meridian), with the insertion
    apsis half a turn from the launch site (where an ascent with a Hohmann-like coast
    inserts; the argument of periapsis is free). Closed (the last point repeats the first)."""
    th = np.linspace(0.0, 2.0 * np.pi, samples)
    inc = math.radians(mission.inclination_target_deg)
    if mission.circular:
        r = np.full_like(th, mission.r_target)
    else:
        r_p, r_a = mission.R_moon + mission.h_periapsis_target, mission.R_moon + mission.h_apoapsis_target
        a, e = 0.5 * (r_p + r_a), (r_a - r_p) / (r_a + r_p)
        # true anomaly nu = 0 at periapsis; the insertion apsis sits at th = pi
        nu = th - np.pi + (np.pi if mission.insertion_apsis == "apoapsis" else 0.0)
        r = a * (1.0 - e * e) / (1.0 + e * np.cos(nu))
    return np.stack([r * np.cos(th), r * np.sin(th) * math.cos(inc), r * np.sin(th) * math.sin(inc)], axis=1)


def launch_site(mission: Mission) -> np.ndarray:
    """(3,) position [m] of the launch site on the surface."""
    lat = math.radians(mission.launch_latitude_deg)
    return np.array([mission.R_moon * math.cos(lat), 0.0, mission.R_moon * math.sin(lat)])
