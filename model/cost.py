"""Cost function of Eqs. 34-36."""
from __future__ import annotations

import numpy as np

from .mission import DEFAULT_MISSION, Mission


def constraint_weight(delta, tol, c0, c1):
    """Eq. 35: c_i = c_i0 if delta > tol, else c_i0 exp(c_i1 (delta - tol))."""
    delta = np.asarray(delta, float)
    return np.where(delta > tol, c0, c0 * np.exp(c1 * (np.minimum(delta, tol) - tol)))


def cost(lam, dh, dv, dtheta, mission: Mission = DEFAULT_MISSION):
    """Eq. 34: f = c_u / lambda + c_h dh + c_v dv + c_theta dtheta.

    Parameters: payload ratio ``lam`` [-], terminal errors ``dh`` [m], ``dv`` [m/s],
    ``dtheta`` [rad] ((N,) arrays). Weights and tolerances from ``mission`` (Eq. 36,
    Sec. 3.3). The inclination error is not in the cost (equatorial launch, Sec. 4.2).
    """
    w = mission.weights
    ch = constraint_weight(dh, mission.tol_h, w.c_h0, w.c_h1)
    cv = constraint_weight(dv, mission.tol_v, w.c_v0, w.c_v1)
    ct = constraint_weight(dtheta, mission.tol_theta, w.c_theta0, w.c_theta1)
    return w.c_u / np.asarray(lam, float) + ch * dh + cv * dv + ct * dtheta
