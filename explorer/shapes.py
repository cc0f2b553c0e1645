"""Scene geometry drawn by both the viser explorer and the rerun streaming, in metres in
the trajectory's Moon-centred inertial frame (model/trajectory.py): z along the Moon's
spin axis, the launch site on the +x axis at the mission's latitude."""
from __future__ import annotations

import math

import numpy as np

from model.mission import Mission

__all__ = ["launch_site", "target_orbit_ring"]


def target_orbit_ring(mission: Mission, samples: int = 361) -> np.ndarray:
    """(samples, 3) points [m] of the circular target orbit: radius ``mission.r_target``,
    inclined by ``mission.inclination_target_deg`` about the x axis (the line of nodes
    through the launch meridian); closed (the last point repeats the first)."""
    th = np.linspace(0.0, 2.0 * np.pi, samples)
    r, inc = mission.r_target, math.radians(mission.inclination_target_deg)
    return np.stack([r * np.cos(th), r * np.sin(th) * math.cos(inc), r * np.sin(th) * math.sin(inc)], axis=1)


def launch_site(mission: Mission) -> np.ndarray:
    """(3,) position [m] of the launch site on the surface."""
    lat = math.radians(mission.launch_latitude_deg)
    return np.array([mission.R_moon * math.cos(lat), 0.0, mission.R_moon * math.sin(lat)])
