"""0-D quasi-steady internal ballistics of the hybrid motor, both burns (Eqs. 1-10).

State per design: port diameter D_p, throat diameter D_t and oxidizer mass burned.
At every instant the operating point (p_c, p_h, mdot_ox, mdot_fu, c*, gamma) is the
solution of the implicit system

    mdot_ox = sqrt((p_tk - p_h) / Z)                       (Eq. 2)
    r_dot   = a G_ox^n,  G_ox = mdot_ox / A_p               (Eq. 3, mm/s)
    mdot_fu = rho_fu r_dot L_g pi D_p                       (Eq. 4)
    p_c     = (mdot_ox + mdot_fu) c* / A_t                  (Eq. 5)
    c*      = eta_c* c*_CEA(p_c, O/F),  gamma = gamma_CEA   (Eqs. 6-7)
    p_h     = p_c (1 + 0.5 Gamma^2 J^2),  J = A_t / A_p     (Eq. 1)

solved by a secant iteration on mdot_ox, warm-started from the previous stage. Thrust
from Eqs. 8-9 with the exit pressure of the current expansion ratio (the exit area is
fixed, the throat erodes by Eq. 10). States are advanced with classical RK4 on a
uniform grid per burn, N designs at once.

Ignition (burn 1): mdot_ox,0 is a design input, so p_c follows from Eq. 5 alone; the
tank pressure is p_tk = f p_h,0 (f = 2.5 LOX, 3.5 H2O2) and Z = (p_tk - p_h,0)/mdot_ox,0^2.
Re-ignition (burn 2, **inferred**, docs/motor.md): Z is kept and p_tk is re-set so that
Eq. 2 gives mdot_ox,2 at re-ignition with the port and throat of the end of burn 1.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .constants import BAR, G0, MM
from .nozzle import vandenkerckhove
from .propellants import CEATable, Propellant


@dataclass(frozen=True)
class BallisticsSettings:
    """Efficiencies (Sec. 2.1) and the discretisation of the burns."""

    eta_cstar: float = 0.98  #: c* efficiency (Eq. 6)
    eta_cf: float = 0.98  #: nozzle efficiency (Eq. 8)
    steps_burn1: int = 16  #: RK4 steps over the first burn (accuracy: docs/motor.md)
    steps_burn2: int = 4  #: RK4 steps over the second burn
    secant_iterations: int = 2  #: per stage, warm-started from the previous stage
    ignition_iterations: int = 12  #: cold start at each ignition
    mach_iterations: int = 2  #: Newton steps for the exit Mach, warm-started


# Reason bits of the ballistics (combined by the motor model into reason codes).
OUTSIDE_TABLE = 1  #: p_c or O/F left the CEA table
NO_FLOW = 2  #: tank pressure below head pressure (Eq. 2 has no real root)
NONFINITE = 4  #: a non-finite number appeared


@dataclass
class BurnHistory:
    """Time histories of one burn on its uniform grid, (N, K+1) arrays, SI units."""

    t: np.ndarray  #: time since this burn's ignition [s]
    thrust: np.ndarray  #: vacuum thrust [N]
    mdot_ox: np.ndarray  #: [kg/s]
    mdot_fu: np.ndarray  #: [kg/s]
    of: np.ndarray  #: mixture ratio [-]
    p_c: np.ndarray  #: chamber pressure [Pa]
    p_h: np.ndarray  #: head-end pressure [Pa]
    D_t: np.ndarray  #: throat diameter [m]
    D_p: np.ndarray  #: port diameter [m]
    eps: np.ndarray  #: expansion ratio [-]
    cstar: np.ndarray  #: delivered c* (eta included) [m/s]
    gamma: np.ndarray  #: [-]
    isp: np.ndarray  #: vacuum specific impulse [s]
    r_dot: np.ndarray  #: regression rate [m/s]
    m_ox: np.ndarray  #: oxidizer burned since this ignition [kg]
    p_tk: np.ndarray  #: (N,) tank pressure during this burn [Pa]

    @property
    def mdot(self) -> np.ndarray:
        return self.mdot_ox + self.mdot_fu

    @property
    def duration(self) -> np.ndarray:
        return self.t[:, -1]


@dataclass
class BallisticsResult:
    burn1: BurnHistory
    burn2: BurnHistory
    Z: np.ndarray  #: hydraulic resistance [Pa s^2/kg^2]
    J0: np.ndarray  #: throat-to-port area ratio at first ignition
    flags: np.ndarray  #: OR of the reason bits above, (N,)
    p_c_range: tuple[np.ndarray, np.ndarray] = field(default=None)  #: min, max over both burns
    of_range: tuple[np.ndarray, np.ndarray] = field(default=None)


class _Motor:
    """Per-design constants and the implicit operating point, vectorised over N."""

    def __init__(self, prop: Propellant, table: CEATable, s: BallisticsSettings, L_g, a, D_e):
        self.prop, self.table, self.s = prop, table, s
        self.n = prop.n
        # mdot_fu = k_fu * D_p * G^n with r_dot in mm/s -> m/s (Eqs. 3-4)
        self.k_fu = prop.rho_fu * L_g * np.pi * a * MM
        self.a_m = a * MM
        self.A_e = 0.25 * np.pi * D_e**2
        self.eps_s0 = prop.s_dot0_mm_s / 1.0e-4  # Eq. 10 prefactor (s_dot0 in mm/s)

    def flows(self, m_ox, D_p):
        A_p = 0.25 * np.pi * D_p * D_p
        G = m_ox / A_p
        Gn = G**self.n
        m_fu = self.k_fu * D_p * Gn
        return m_fu, Gn

    def pressures(self, m_ox, D_p, A_t, J2, p_c_guess):
        """One update: given mdot_ox and a p_c guess -> (mdot_fu, O/F, c*, gamma, p_c, p_h)."""
        m_fu, Gn = self.flows(m_ox, D_p)
        of = m_ox / m_fu
        cs, gam = self.table.lookup(p_c_guess, of)
        cs = self.s.eta_cstar * cs
        p_c = (m_ox + m_fu) * cs / A_t
        Gam = vandenkerckhove(gam)
        p_h = p_c * (1.0 + 0.5 * Gam * Gam * J2)
        return m_fu, of, cs, gam, p_c, p_h, Gn

    def solve_given_mdot(self, m_ox, D_p, D_t, p_c_guess, iterations):
        """Operating point when mdot_ox is imposed (at ignition): only c*(p_c) is implicit."""
        A_t = 0.25 * np.pi * D_t * D_t
        J2 = (D_t / D_p) ** 4
        p_c = p_c_guess
        for _ in range(iterations):
            m_fu, of, cs, gam, p_c, p_h, Gn = self.pressures(m_ox, D_p, A_t, J2, p_c)
        return self.pressures(m_ox, D_p, A_t, J2, p_c)

    def solve(self, D_p, D_t, p_tk, Z, m_guess, p_c_guess, iterations):
        """Operating point for a given tank pressure: secant iteration on mdot_ox."""
        A_t = 0.25 * np.pi * D_t * D_t
        J2 = (D_t / D_p) ** 4

        def g(m, pc):
            out = self.pressures(m, D_p, A_t, J2, pc)
            dp = np.maximum(p_tk - out[5], 0.0)
            return np.sqrt(dp / Z), out[4]

        m0 = m_guess
        g0, pc = g(m0, p_c_guess)
        r0 = g0 - m0
        m1 = g0
        for _ in range(iterations):
            g1, pc = g(m1, pc)
            r1 = g1 - m1
            den = r1 - r0
            safe = np.abs(den) > 1e-300
            step = np.where(safe, r1 * (m1 - m0) / np.where(safe, den, 1.0), 0.0)
            m0, r0 = m1, r1
            m1 = m1 - step
        m1 = np.maximum(m1, 1e-9)
        out = self.pressures(m1, D_p, A_t, J2, pc)
        return (m1,) + out, p_tk - out[5] < 0.0

    def exit_state(self, D_t, gam, mach_guess):
        """Exit Mach for the current expansion ratio (Newton, warm start) and p_e/p_c."""
        eps = self.A_e / (0.25 * np.pi * D_t * D_t)
        gm1 = gam - 1.0
        expo = (gam + 1.0) / (2.0 * gm1)
        log_eps = np.log(eps)
        m = mach_guess
        for _ in range(self.s.mach_iterations):
            m2 = m * m
            base = 1.0 + 0.5 * gm1 * m2
            f = -np.log(m) + expo * np.log(2.0 / (gam + 1.0) * base) - log_eps
            m = np.maximum(m * np.exp(-f * base / (m2 - 1.0)), 1.0 + 1e-6)
        pe_pc = (1.0 + 0.5 * gm1 * m * m) ** (-gam / gm1)
        return eps, m, pe_pc

    def thrust_coefficient(self, gam, eps, pe_pc):
        Gam = vandenkerckhove(gam)
        return self.s.eta_cf * (
            Gam * np.sqrt(2.0 * gam / (gam - 1.0) * (1.0 - pe_pc ** ((gam - 1.0) / gam))) + eps * pe_pc
        )

    def erosion_rate(self, D_t, of, p_c):
        """Throat erosion rate, Eq. 10 [m/s] (correlation in mm/s with p_c in bar)."""
        phi = of / self.prop.of_st
        pb = p_c / BAR
        bracket = (
            6.4392e-5
            * phi**-1.991
            * np.exp(-3.1082 / phi + 1.84)
            * pb ** (0.0535 * phi * phi - 0.2641 * phi + 1.0365)
        )
        return self.eps_s0 * (0.025 / D_t) ** 0.2 * bracket * MM


def _run_burn(motor: _Motor, D_p0, D_t0, duration, p_tk, Z, m_guess, pc_guess, mach_guess, steps):
    """Integrate one burn with RK4; returns the BurnHistory and end-state guesses."""
    s = motor.s
    N = D_p0.shape[0]
    K = steps
    h = duration / K
    shape = (N, K + 1)
    H = {k: np.empty(shape) for k in (
        "thrust", "mdot_ox", "mdot_fu", "of", "p_c", "p_h", "D_t", "D_p", "eps", "cstar", "gamma", "isp", "r_dot", "m_ox")}
    flags = np.zeros(N, dtype=np.int64)
    pc_min = np.full(N, np.inf)
    pc_max = np.full(N, -np.inf)
    of_min = np.full(N, np.inf)
    of_max = np.full(N, -np.inf)
    guess = {"m": m_guess, "pc": pc_guess, "mach": mach_guess}
    table = motor.table

    def rhs(D_p, D_t, record=None, iterations=s.secant_iterations):
        nonlocal flags, pc_min, pc_max, of_min, of_max
        (m_ox, m_fu, of, cs, gam, p_c, p_h, Gn), noflow = motor.solve(
            D_p, D_t, p_tk, Z, guess["m"], guess["pc"], iterations)
        guess["m"], guess["pc"] = m_ox, p_c
        r_dot = motor.a_m * Gn
        s_dot = motor.erosion_rate(D_t, of, p_c)
        flags |= np.where(noflow, NO_FLOW, 0)
        pc_min = np.minimum(pc_min, p_c)
        pc_max = np.maximum(pc_max, p_c)
        of_min = np.minimum(of_min, of)
        of_max = np.maximum(of_max, of)
        if record is not None:
            eps, mach, pe_pc = motor.exit_state(D_t, gam, guess["mach"])
            guess["mach"] = mach
            cf = motor.thrust_coefficient(gam, eps, pe_pc)
            mdot = m_ox + m_fu
            F = mdot * cs * cf
            k = record
            H["thrust"][:, k] = F
            H["mdot_ox"][:, k] = m_ox
            H["mdot_fu"][:, k] = m_fu
            H["of"][:, k] = of
            H["p_c"][:, k] = p_c
            H["p_h"][:, k] = p_h
            H["D_t"][:, k] = D_t
            H["D_p"][:, k] = D_p
            H["eps"][:, k] = eps
            H["cstar"][:, k] = cs
            H["gamma"][:, k] = gam
            H["isp"][:, k] = F / (mdot * G0)
            H["r_dot"][:, k] = r_dot
        return 2.0 * r_dot, 2.0 * s_dot, m_ox

    # Integrate w = D_p^(2n+1) instead of D_p: with constant mdot_ox, Eq. 3 gives
    # w(t) linear in t exactly, so RK4 only sees the slow drift of mdot_ox.
    q = 2.0 * motor.n + 1.0
    inv_q = 1.0 / q
    w_p = D_p0**q
    D_p, D_t = D_p0.copy(), D_t0.copy()
    m_burned = np.zeros(N)
    first_iters = s.ignition_iterations

    def dw(D_p, k):
        return q * D_p ** (q - 1.0) * k[0]

    for k in range(K):
        H["m_ox"][:, k] = m_burned
        k1 = rhs(D_p, D_t, record=k, iterations=first_iters)
        first_iters = s.secant_iterations
        w1 = dw(D_p, k1)
        D2 = (w_p + 0.5 * h * w1) ** inv_q
        k2 = rhs(D2, D_t + 0.5 * h * k1[1])
        w2 = dw(D2, k2)
        D3 = (w_p + 0.5 * h * w2) ** inv_q
        k3 = rhs(D3, D_t + 0.5 * h * k2[1])
        w3 = dw(D3, k3)
        D4 = (w_p + h * w3) ** inv_q
        k4 = rhs(D4, D_t + h * k3[1])
        w4 = dw(D4, k4)
        c = h / 6.0
        w_p = w_p + c * (w1 + 2.0 * w2 + 2.0 * w3 + w4)
        D_p = w_p**inv_q
        D_t = D_t + c * (k1[1] + 2.0 * k2[1] + 2.0 * k3[1] + k4[1])
        m_burned = m_burned + c * (k1[2] + 2.0 * k2[2] + 2.0 * k3[2] + k4[2])
    H["m_ox"][:, K] = m_burned
    rhs(D_p, D_t, record=K)
    t = h[:, None] * np.arange(K + 1)[None, :]
    lo, hi = (pc_min, pc_max), (of_min, of_max)
    outside = ~(table.inside(pc_min, of_min) & table.inside(pc_max, of_max))
    flags |= np.where(outside, OUTSIDE_TABLE, 0)
    hist = BurnHistory(t=t, p_tk=p_tk, **H)
    return hist, flags, lo, hi, guess


def simulate(prop: Propellant, table: CEATable, x: dict, settings: BallisticsSettings = BallisticsSettings()) -> BallisticsResult:
    """Both burns for N designs.

    Parameters
    ----------
    x : mapping of (N,) arrays with keys L_g, D_p0, D_t0, eps_0, mdot_ox0, mdot_ox2, a,
        t_b, t_1 (SI; `a` in mm/s (m^2 s/kg)^n).
    """
    L_g, D_p0, D_t0 = x["L_g"], x["D_p0"], x["D_t0"]
    D_e = D_t0 * np.sqrt(x["eps_0"])
    motor = _Motor(prop, table, settings, L_g, x["a"], D_e)
    N = D_p0.shape[0]
    # -- first ignition: mdot_ox,0 imposed; c*(p_c) the only implicit dependence (Eq. 5)
    pc_guess = np.full(N, 5.0 * BAR)
    m0 = x["mdot_ox0"]
    _, of0, cs0, gam0, p_c0, p_h0, _ = motor.solve_given_mdot(m0, D_p0, D_t0, pc_guess, settings.ignition_iterations)
    p_tk1 = prop.tank_pressure_factor * p_h0
    Z = (p_tk1 - p_h0) / (m0 * m0)
    J0 = (D_t0 / D_p0) ** 2
    mach0 = np.full(N, 4.0)
    from .nozzle import exit_mach

    mach0 = exit_mach(x["eps_0"], gam0)
    b1, f1, pc1, of1, g1 = _run_burn(motor, D_p0, D_t0, x["t_1"], p_tk1, Z, m0, p_c0, mach0, settings.steps_burn1)
    # -- second ignition: same Z, tank pressure re-set for mdot_ox,2 (inferred)
    D_p1, D_t1 = b1.D_p[:, -1], b1.D_t[:, -1]
    m2 = x["mdot_ox2"]
    _, _, _, _, p_c2, p_h2, _ = motor.solve_given_mdot(m2, D_p1, D_t1, b1.p_c[:, -1], settings.ignition_iterations)
    p_tk2 = p_h2 + Z * m2 * m2
    t2 = np.maximum(x["t_b"] - x["t_1"], 1e-6)  # t_1 >= t_b is flagged by the motor model
    b2, f2, pc2, of2, _ = _run_burn(motor, D_p1, D_t1, t2, p_tk2, Z, m2, p_c2, g1["mach"], settings.steps_burn2)
    flags = f1 | f2
    finite = np.ones(N, bool)
    for b in (b1, b2):
        for arr in (b.thrust, b.mdot_ox, b.mdot_fu, b.p_c, b.D_p, b.D_t):
            finite &= np.isfinite(arr).all(axis=1)
    flags |= np.where(finite & np.isfinite(Z), 0, NONFINITE)
    return BallisticsResult(
        burn1=b1, burn2=b2, Z=Z, J0=J0, flags=flags,
        p_c_range=(np.minimum(pc1[0], pc2[0]), np.maximum(pc1[1], pc2[1])),
        of_range=(np.minimum(of1[0], of2[0]), np.maximum(of1[1], of2[1])),
    )
