"""Ideal nozzle relations: Vandenkerckhove function, area-Mach inversion and the
vacuum thrust coefficient of Eq. 8. Vectorised over any array shape."""
from __future__ import annotations

import numpy as np


def vandenkerckhove(gamma):
    """Gamma(gamma) = sqrt(gamma (2/(gamma+1))^((gamma+1)/(gamma-1))), as in Eqs. 1 and 8."""
    gamma = np.asarray(gamma, float)
    return np.sqrt(gamma * (2.0 / (gamma + 1.0)) ** ((gamma + 1.0) / (gamma - 1.0)))


def exit_mach(eps, gamma, iterations: int = 8):
    """Supersonic exit Mach number for area ratio ``eps`` (> 1) and ``gamma``.

    Newton's method on ln(A/A*) as a function of ln M, which is monotone on the
    supersonic branch; 8 iterations from the asymptotic guess reach machine precision
    for eps in [1.5, 200] and gamma in [1.1, 1.4].
    """
    eps = np.asarray(eps, float)
    gamma = np.asarray(gamma, float)
    gm1 = gamma - 1.0
    gp1 = gamma + 1.0
    expo = gp1 / (2.0 * gm1)
    # Asymptotic A/A* ~ (2/(g+1))^expo ((g-1)/2)^expo M^(2 expo - 1) for large M.
    c = (2.0 / gp1 * 0.5 * gm1) ** expo
    m = np.maximum((eps / c) ** (1.0 / (2.0 * expo - 1.0)), 1.5)
    log_eps = np.log(eps)
    for _ in range(iterations):
        m2 = m * m
        base = 1.0 + 0.5 * gm1 * m2
        f = -np.log(m) + expo * np.log(2.0 / gp1 * base) - log_eps
        df = (m2 - 1.0) / base  # d ln(A/A*) / d ln M
        m = m * np.exp(-f / df)
        m = np.maximum(m, 1.0 + 1e-6)
    return m


def exit_pressure_ratio(eps, gamma):
    """p_e / p_c for a frozen isentropic expansion to area ratio ``eps``."""
    gamma = np.asarray(gamma, float)
    m = exit_mach(eps, gamma)
    return (1.0 + 0.5 * (gamma - 1.0) * m * m) ** (-gamma / (gamma - 1.0))


def thrust_coefficient(eps, gamma, eta_cf: float = 1.0, pe_pc=None):
    """Vacuum thrust coefficient, Eq. 8 (ambient pressure zero on the Moon).

    C_F = eta_CF [ Gamma sqrt(2 gamma/(gamma-1) (1 - (p_e/p_c)^((gamma-1)/gamma))) + eps p_e/p_c ]
    """
    eps = np.asarray(eps, float)
    gamma = np.asarray(gamma, float)
    if pe_pc is None:
        pe_pc = exit_pressure_ratio(eps, gamma)
    ideal = vandenkerckhove(gamma) * np.sqrt(
        2.0 * gamma / (gamma - 1.0) * (1.0 - pe_pc ** ((gamma - 1.0) / gamma))
    ) + eps * pe_pc
    return eta_cf * ideal
