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

solved by a secant iteration on mdot_ox, warm-started from the previous RK4 stage.
Thrust from Eqs. 8-9 with the exit pressure of the current expansion ratio (the exit
area is fixed while the throat erodes by Eq. 10). Each burn is advanced with
classical RK4 on a uniform grid; the port is integrated as w = D_p^(2n+1), which
grows exactly linearly in time at constant mdot_ox (Eq. 3), so RK4 only sees the slow
drift of mdot_ox.

Ignition (burn 1): mdot_ox,0 is a design input, so p_c follows from Eq. 5 alone; the
tank pressure is p_tk = f p_h,0 (f = 2.5 LOX, 3.5 H2O2) and Z = (p_tk - p_h,0)/mdot_ox,0^2.
Re-ignition (burn 2, **inferred**, docs/motor.md): Z is kept and p_tk is re-set so that
Eq. 2 gives mdot_ox,2 at re-ignition with the port and throat of the end of burn 1.

Implementation: the per-design arithmetic is a numba-compiled scalar kernel run over
the N designs in parallel (``prange``). It is the only implementation; N = 1 (the
explorer) and N = 10^4 (the optimiser) run the same code. numba pays here because
the implicit solve at every stage is many small operations: docs/benchmarks.md has
the before/after figures against the earlier pure-numpy version.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numba as nb
import numpy as np

from .constants import BAR, G0, MM
from .propellants import CEATable, Propellant


@dataclass(frozen=True)
class BallisticsSettings:
    """Efficiencies (Sec. 2.1) and the discretisation of the burns."""

    eta_cstar: float = 0.98  #: c* efficiency (Eq. 6)
    eta_cf: float = 0.98  #: nozzle efficiency (Eq. 8)
    steps_burn1: int = 32  #: RK4 steps over the first burn (accuracy vs reference: docs/validation.md)
    steps_burn2: int = 4  #: RK4 steps over the second burn
    secant_iterations: int = 2  #: per stage, warm-started from the previous stage
    ignition_iterations: int = 12  #: cold start at each ignition
    mach_iterations: int = 2  #: Newton steps for the exit Mach, warm-started
    #: cap of the geometric grid parameter c (:func:`grid_stretch`); 0 = uniform grids
    grid_stretch_max: float = 20.0


# Reason bits of the ballistics (combined by the motor model into reason codes).
OUTSIDE_TABLE = 1  #: p_c or O/F left the CEA table
NO_FLOW = 2  #: tank pressure below head pressure (Eq. 2 has no real root)
NONFINITE = 4  #: a non-finite number appeared

# Row order of the history block written by the kernel.
_FIELDS = ("thrust", "mdot_ox", "mdot_fu", "of", "p_c", "p_h", "D_t", "D_p", "eps", "cstar", "gamma", "isp",
           "r_dot", "m_ox")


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
    stretch: np.ndarray  #: (N,) grid parameter c of :func:`grid_times` (0 = uniform)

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
    p_c_range: tuple = field(default=None)  #: (min, max) over both burns [Pa]
    of_range: tuple = field(default=None)  #: (min, max) over both burns


# ----------------------------------------------------------------------------------------
# Scalar physics, compiled. ``tab`` is CEATable.kernel_args(); ``c`` the motor constants
# (k_fu, a_m, n, A_e, eta_c*, eta_CF, s_dot0 factor, O/F_st) of one design.
# ----------------------------------------------------------------------------------------
@nb.njit(error_model="numpy", cache=True, inline="always")
def _lookup(p, of, tab):
    """(c*_CEA, gamma, Gamma^2): bilinear on the PCHIP-resampled table (CEATable.lookup)."""
    lnp0, ihp, lnof0, ihof, nP, nOF, pmin, pmax, ofmin, ofmax, fc, fg, fG2 = tab
    u = (math.log(min(max(p, pmin), pmax)) - lnp0) * ihp
    v = (math.log(min(max(of, ofmin), ofmax)) - lnof0) * ihof
    if not (u == u):  # NaN: read the first cell; the caller flags the design
        u = 0.0
    if not (v == v):
        v = 0.0
    i = min(int(u), nP - 2)
    j = min(int(v), nOF - 2)
    fu = u - i
    fv = v - j
    k = i * nOF + j
    lo = fc[k] + fv * (fc[k + 1] - fc[k])
    cs = lo + fu * (fc[k + nOF] + fv * (fc[k + nOF + 1] - fc[k + nOF]) - lo)
    lo = fg[k] + fv * (fg[k + 1] - fg[k])
    g = lo + fu * (fg[k + nOF] + fv * (fg[k + nOF + 1] - fg[k + nOF]) - lo)
    lo = fG2[k] + fv * (fG2[k + 1] - fG2[k])
    G2 = lo + fu * (fG2[k + nOF] + fv * (fG2[k + nOF + 1] - fG2[k + nOF]) - lo)
    return cs, g, G2


@nb.njit(error_model="numpy", cache=True, inline="always")
def _gamma_fn2(g):
    """Gamma(gamma)^2 of Eqs. 1 and 8."""
    return g * (2.0 / (g + 1.0)) ** ((g + 1.0) / (g - 1.0))


@nb.njit(error_model="numpy", cache=True)
def _pressures(m_ox, D_p, A_t, J2, pc_guess, k_fu, n, eta_c, tab):
    """Given mdot_ox and a p_c guess: (mdot_fu, O/F, c*, gamma, p_c, p_h, G^n).

    Written with logarithms (G^n = exp(n ln G)) because the transcendental calls are
    what this kernel spends its time on.
    """
    lnG = math.log(m_ox / (0.25 * math.pi * D_p * D_p))
    Gn = math.exp(n * lnG)
    m_fu = k_fu * D_p * Gn
    of = m_ox / m_fu
    cs, gam, G2 = _lookup(pc_guess, of, tab)
    cs = eta_c * cs
    p_c = (m_ox + m_fu) * cs / A_t
    p_h = p_c * (1.0 + 0.5 * G2 * J2)
    return m_fu, of, cs, gam, p_c, p_h, Gn


@nb.njit(error_model="numpy", cache=True)
def _solve_given_mdot(m_ox, D_p, D_t, pc_guess, iters, k_fu, n, eta_c, tab):
    """Operating point with mdot_ox imposed (ignition): only c*(p_c) is implicit."""
    A_t = 0.25 * math.pi * D_t * D_t
    J2 = (D_t / D_p) ** 4
    p_c = pc_guess
    for _ in range(iters):
        p_c = _pressures(m_ox, D_p, A_t, J2, p_c, k_fu, n, eta_c, tab)[4]
    return _pressures(m_ox, D_p, A_t, J2, p_c, k_fu, n, eta_c, tab)


@nb.njit(error_model="numpy", cache=True)
def _solve(D_p, D_t, p_tk, Z, m_guess, pc_guess, iters, k_fu, n, eta_c, tab):
    """Operating point for a tank pressure: secant iteration on mdot_ox (Eq. 2)."""
    A_t = 0.25 * math.pi * D_t * D_t
    J2 = (D_t / D_p) ** 4
    m0 = m_guess
    out = _pressures(m0, D_p, A_t, J2, pc_guess, k_fu, n, eta_c, tab)
    pc = out[4]
    g0 = math.sqrt(max(p_tk - out[5], 0.0) / Z)
    r0 = g0 - m0
    m1 = g0
    for _ in range(iters):
        out = _pressures(m1, D_p, A_t, J2, pc, k_fu, n, eta_c, tab)
        pc = out[4]
        r1 = math.sqrt(max(p_tk - out[5], 0.0) / Z) - m1
        den = r1 - r0
        step = r1 * (m1 - m0) / den if abs(den) > 1e-300 else 0.0
        m0, r0 = m1, r1
        m1 = m1 - step
    m1 = max(m1, 1e-9)
    out = _pressures(m1, D_p, A_t, J2, pc, k_fu, n, eta_c, tab)
    return m1, out, p_tk - out[5] < 0.0


@nb.njit(error_model="numpy", cache=True)
def _exit_state(D_t, gam, mach, A_e, iters):
    """Exit Mach for the current expansion ratio (Newton on ln(A/A*), warm start), p_e/p_c."""
    eps = A_e / (0.25 * math.pi * D_t * D_t)
    gm1 = gam - 1.0
    expo = (gam + 1.0) / (2.0 * gm1)
    log_eps = math.log(eps)
    for _ in range(iters):
        m2 = mach * mach
        base = 1.0 + 0.5 * gm1 * m2
        f = -math.log(mach) + expo * math.log(2.0 / (gam + 1.0) * base) - log_eps
        mach = max(mach * math.exp(-f * base / (m2 - 1.0)), 1.0 + 1e-6)
    pe_pc = (1.0 + 0.5 * gm1 * mach * mach) ** (-gam / gm1)
    return eps, mach, pe_pc


@nb.njit(error_model="numpy", cache=True, inline="always")
def _thrust_coefficient(gam, eps, pe_pc, eta_cf):
    """Eq. 8 (vacuum)."""
    return eta_cf * (math.sqrt(_gamma_fn2(gam)) * math.sqrt(
        2.0 * gam / (gam - 1.0) * (1.0 - pe_pc ** ((gam - 1.0) / gam))) + eps * pe_pc)


@nb.njit(error_model="numpy", cache=True, inline="always")
def _erosion_rate(D_t, of, p_c, of_st, s_fac):
    """Throat erosion rate, Eq. 10 [m/s] (the correlation is in mm/s with p_c in bar)."""
    phi = of / of_st
    pb = p_c / 1.0e5
    bracket = (6.4392e-5 * phi ** -1.991 * math.exp(-3.1082 / phi + 1.84)
               * pb ** (0.0535 * phi * phi - 0.2641 * phi + 1.0365))
    return s_fac * (0.025 / D_t) ** 0.2 * bracket * 1.0e-3


@nb.njit(error_model="numpy", cache=True, inline="always")
def _grid_time(T, c, u):
    """t(u) = T ((1+c)^u - 1) / c: geometric in (t + T/c), uniform for c -> 0."""
    if c < 1e-12:
        return T * u
    return T * math.expm1(u * math.log1p(c)) / c


def _burn_kernel_py(D_p0, D_t0, duration, stretch, p_tk, Z, m_guess, pc_guess, mach_guess, K, k_fu, a_m, A_e,
                    n, eta_c, eta_cf, of_st, s_fac, iters, iters0, mach_iters, tab, H, T_nodes, flags, ranges, end):
    """One burn for N designs: RK4 on (w = D_p^(2n+1), D_t, m_ox) over the nodes of
    :func:`grid_times`; fills H[field, i, k] and the node times T_nodes[i, k]."""
    N = D_p0.shape[0]
    q = 2.0 * n + 1.0
    inv_q = 1.0 / q
    for i in nb.prange(N):
        T = duration[i]
        c_i = stretch[i]
        for k in range(K + 1):
            T_nodes[i, k] = _grid_time(T, c_i, k / K)
        kf, am, ae, ptk, z = k_fu[i], a_m[i], A_e[i], p_tk[i], Z[i]
        mg, pcg, mach = m_guess[i], pc_guess[i], mach_guess[i]
        fl = 0
        pcmin, pcmax, ofmin, ofmax = np.inf, -np.inf, np.inf, -np.inf
        D_p, D_t = D_p0[i], D_t0[i]
        w = D_p**q
        m_burn = 0.0
        dw = np.empty(4)
        dt = np.empty(4)
        dm = np.empty(4)
        for k in range(K + 1):
            h = T_nodes[i, k + 1] - T_nodes[i, k] if k < K else 0.0
            for st in range(4 if k < K else 1):
                if st == 0:
                    Dp_s, Dt_s = D_p, D_t
                elif st == 3:
                    Dp_s, Dt_s = (w + h * dw[2]) ** inv_q, D_t + h * dt[2]
                else:
                    Dp_s, Dt_s = (w + 0.5 * h * dw[st - 1]) ** inv_q, D_t + 0.5 * h * dt[st - 1]
                m_ox, out, noflow = _solve(Dp_s, Dt_s, ptk, z, mg, pcg, iters0 if k == 0 and st == 0 else iters,
                                           kf, n, eta_c, tab)
                m_fu, of, cs, gam, p_c, p_h, Gn = out
                mg, pcg = m_ox, p_c
                if noflow:
                    fl |= 2
                pcmin = min(pcmin, p_c)
                pcmax = max(pcmax, p_c)
                ofmin = min(ofmin, of)
                ofmax = max(ofmax, of)
                r_dot = am * Gn
                dDp = 2.0 * r_dot
                dw[st] = q * Dp_s ** (q - 1.0) * dDp
                dt[st] = 2.0 * _erosion_rate(Dt_s, of, p_c, of_st, s_fac)
                dm[st] = m_ox
                if st == 0:  # node value: record the history
                    eps, mach, pe_pc = _exit_state(Dt_s, gam, mach, ae, mach_iters)
                    cf = _thrust_coefficient(gam, eps, pe_pc, eta_cf)
                    mdot = m_ox + m_fu
                    F = mdot * cs * cf
                    H[0, i, k] = F
                    H[1, i, k] = m_ox
                    H[2, i, k] = m_fu
                    H[3, i, k] = of
                    H[4, i, k] = p_c
                    H[5, i, k] = p_h
                    H[6, i, k] = Dt_s
                    H[7, i, k] = Dp_s
                    H[8, i, k] = eps
                    H[9, i, k] = cs
                    H[10, i, k] = gam
                    H[11, i, k] = F / (mdot * 9.80665)
                    H[12, i, k] = r_dot
                    H[13, i, k] = m_burn
            if k < K:
                h = T_nodes[i, k + 1] - T_nodes[i, k]
                c = h / 6.0
                w = w + c * (dw[0] + 2.0 * dw[1] + 2.0 * dw[2] + dw[3])
                D_p = w**inv_q
                D_t = D_t + c * (dt[0] + 2.0 * dt[1] + 2.0 * dt[2] + dt[3])
                m_burn = m_burn + c * (dm[0] + 2.0 * dm[1] + 2.0 * dm[2] + dm[3])
        flags[i] = fl
        ranges[0, i] = pcmin
        ranges[1, i] = pcmax
        ranges[2, i] = ofmin
        ranges[3, i] = ofmax
        end[0, i] = mg
        end[1, i] = pcg
        end[2, i] = mach


def _ignite_kernel_py(m_ox, D_p, D_t, pc_guess, iters, k_fu, n, eta_c, tab, out):
    """Operating point at an ignition with imposed mdot_ox, N designs: out rows (p_c, p_h, gamma)."""
    for i in nb.prange(D_p.shape[0]):
        r = _solve_given_mdot(m_ox[i], D_p[i], D_t[i], pc_guess[i], iters, k_fu[i], n, eta_c, tab)
        out[0, i] = r[4]
        out[1, i] = r[5]
        out[2, i] = r[3]


@nb.njit(error_model="numpy", cache=True)
def _exit_mach_cold(eps, gam):
    """Supersonic exit Mach from scratch (ignition), 30 Newton steps from M = 3."""
    mach = 3.0
    gm1 = gam - 1.0
    expo = (gam + 1.0) / (2.0 * gm1)
    log_eps = math.log(max(eps, 1.0 + 1e-9))
    for _ in range(30):
        m2 = mach * mach
        base = 1.0 + 0.5 * gm1 * m2
        f = -math.log(mach) + expo * math.log(2.0 / (gam + 1.0) * base) - log_eps
        mach = max(mach * math.exp(-f * base / (m2 - 1.0)), 1.0 + 1e-6)
    return mach


def _compiled(py_func):
    """Two compilations of one kernel: threaded over designs for large batches, serial
    for small ones (a parallel region costs ~0.1-10 ms of thread wake-up, which would
    dominate the explorer's one-design evaluations)."""
    par = nb.njit(error_model="numpy", cache=True, parallel=True)(py_func)
    ser = nb.njit(error_model="numpy", cache=True)(py_func)

    def run(n, *args):
        return (par if n >= PARALLEL_MIN_DESIGNS else ser)(*args)

    return run


#: batches smaller than this run the serial compilation of the kernels
PARALLEL_MIN_DESIGNS = 64
_burn_kernel = _compiled(_burn_kernel_py)
_ignite_kernel = _compiled(_ignite_kernel_py)


class MotorConstants:
    """Per-design constants of Eqs. 3-10, (N,) arrays, shared by the kernels and the
    reference integrator."""

    def __init__(self, prop: Propellant, table: CEATable, s: BallisticsSettings, L_g, a, D_e):
        self.prop, self.table, self.s = prop, table, s
        self.n = float(prop.n)
        self.k_fu = np.ascontiguousarray(prop.rho_fu * L_g * np.pi * a * MM, dtype=float)  # mdot_fu = k_fu D_p G^n
        self.a_m = np.ascontiguousarray(a * MM, dtype=float)  # r_dot [m/s] = a_m G^n
        self.A_e = np.ascontiguousarray(0.25 * np.pi * D_e**2, dtype=float)
        self.s_fac = prop.s_dot0_mm_s / 1.0e-4  # Eq. 10 prefactor (s_dot0 in mm/s)
        self.of_st = float(prop.of_st)
        self.tab = table.kernel_args()

    def fuel_flow(self, m_ox, D_p):
        """Eqs. 3-4: mdot_fu [kg/s] for arrays of mdot_ox [kg/s] and D_p [m]."""
        return self.k_fu * D_p * (m_ox / (0.25 * np.pi * D_p**2)) ** self.n

    def ignite(self, m_ox, D_p, D_t, pc_guess, iters):
        out = np.empty((3, D_p.shape[0]))
        _ignite_kernel(D_p.shape[0], np.ascontiguousarray(m_ox, dtype=float), np.ascontiguousarray(D_p, dtype=float),
                       np.ascontiguousarray(D_t, dtype=float), np.ascontiguousarray(pc_guess, dtype=float),
                       iters, self.k_fu, self.n, self.s.eta_cstar, self.tab, out)
        return out[0], out[1], out[2]

    def operating_point(self, i, D_p, D_t, p_tk, Z, m_guess, pc_guess, iters):
        """Scalar operating point of design ``i`` (reference integrator)."""
        m_ox, out, noflow = _solve(D_p, D_t, p_tk, Z, m_guess, pc_guess, iters, self.k_fu[i], self.n,
                                   self.s.eta_cstar, self.tab)
        return (m_ox,) + tuple(out) + (noflow,)

    def erosion_rate(self, D_t, of, p_c):
        return _erosion_rate(D_t, of, p_c, self.of_st, self.s_fac)

    def thrust(self, i, D_t, gam, cs, mdot):
        mach = _exit_mach_cold(self.A_e[i] / (0.25 * np.pi * D_t * D_t), gam)
        eps, mach, pe = _exit_state(D_t, gam, mach, self.A_e[i], 5)
        return mdot * cs * _thrust_coefficient(gam, eps, pe, self.s.eta_cf)


def grid_stretch(mc: "MotorConstants", D_p0, mdot_ox, duration, c_max):
    """Grid parameter c = T / t_0 per design, capped at ``c_max``.

    With constant mdot_ox, Eq. 3 gives w = D_p^(2n+1) = w_0 + w' t with
    w' = 2 (2n+1) a (4 mdot_ox / pi)^n, i.e. D_p ~ (t + t_0)^(1/(2n+1)), t_0 = w_0 / w'.
    A grid geometric in (t + t_0) resolves that power law equally well everywhere; a
    uniform one under-resolves the start when t_0 << T (a small port with a large flow).
    """
    q = 2.0 * mc.n + 1.0
    w_dot = 2.0 * q * mc.a_m * (4.0 * mdot_ox / np.pi) ** mc.n
    with np.errstate(all="ignore"):
        c = duration * w_dot / D_p0**q
    return np.where(np.isfinite(c), np.clip(c, 0.0, c_max), 0.0)


def grid_times(duration, stretch, K):
    """(N, K+1) node times of the burn grid: t_k = T ((1+c)^(k/K) - 1) / c."""
    u = np.arange(K + 1) / K
    T = np.asarray(duration, float)[:, None]
    c = np.asarray(stretch, float)[:, None]
    with np.errstate(all="ignore"):
        geo = T * np.expm1(u[None, :] * np.log1p(c)) / np.where(c > 1e-12, c, 1.0)
    return np.where(c > 1e-12, geo, T * u[None, :])


def _run_burn(mc: MotorConstants, D_p0, D_t0, duration, p_tk, Z, m_guess, pc_guess, mach_guess, steps):
    N = D_p0.shape[0]
    K = int(steps)
    stretch = grid_stretch(mc, D_p0, m_guess, duration, mc.s.grid_stretch_max)
    H = np.empty((len(_FIELDS), N, K + 1))
    T_nodes = np.empty((N, K + 1))
    flags = np.zeros(N, dtype=np.int64)
    ranges = np.empty((4, N))
    end = np.empty((3, N))
    f = lambda a: np.ascontiguousarray(a, dtype=float)  # noqa: E731
    s = mc.s
    _burn_kernel(N, f(D_p0), f(D_t0), f(duration), f(stretch), f(p_tk), f(Z), f(m_guess), f(pc_guess),
                 f(mach_guess), K, mc.k_fu, mc.a_m, mc.A_e, mc.n, s.eta_cstar, s.eta_cf, mc.of_st, mc.s_fac,
                 s.secant_iterations, s.ignition_iterations, s.mach_iterations, mc.tab, H, T_nodes, flags, ranges,
                 end)
    hist = BurnHistory(t=T_nodes, p_tk=p_tk, stretch=stretch, **{name: H[j] for j, name in enumerate(_FIELDS)})
    return hist, flags, ranges, end


def simulate(prop: Propellant, table: CEATable, x: dict, settings: BallisticsSettings = BallisticsSettings()) -> BallisticsResult:
    """Both burns for N designs.

    Parameters
    ----------
    x : mapping of (N,) arrays with keys L_g, D_p0, D_t0, eps_0, mdot_ox0, mdot_ox2, a,
        t_b, t_1 (SI; `a` in mm/s (m^2 s/kg)^n).
    """
    D_p0 = np.ascontiguousarray(x["D_p0"], dtype=float)
    D_t0 = np.ascontiguousarray(x["D_t0"], dtype=float)
    D_e = D_t0 * np.sqrt(x["eps_0"])
    mc = MotorConstants(prop, table, settings, x["L_g"], x["a"], D_e)
    N = D_p0.shape[0]
    # -- first ignition: mdot_ox,0 imposed; c*(p_c) the only implicit dependence (Eq. 5)
    m0 = np.ascontiguousarray(x["mdot_ox0"], dtype=float)
    p_c0, p_h0, gam0 = mc.ignite(m0, D_p0, D_t0, np.full(N, 5.0 * BAR), settings.ignition_iterations)
    p_tk1 = prop.tank_pressure_factor * p_h0
    Z = (p_tk1 - p_h0) / (m0 * m0)
    J0 = (D_t0 / D_p0) ** 2
    mach0 = _exit_mach_vec(np.asarray(x["eps_0"], float), gam0)
    b1, f1, r1, e1 = _run_burn(mc, D_p0, D_t0, x["t_1"], p_tk1, Z, m0, p_c0, mach0, settings.steps_burn1)
    # -- second ignition: same Z, tank pressure re-set for mdot_ox,2 (inferred)
    D_p1, D_t1 = b1.D_p[:, -1], b1.D_t[:, -1]
    m2 = np.ascontiguousarray(x["mdot_ox2"], dtype=float)
    p_c2, p_h2, _ = mc.ignite(m2, D_p1, D_t1, b1.p_c[:, -1], settings.ignition_iterations)
    p_tk2 = p_h2 + Z * m2 * m2
    t2 = np.maximum(x["t_b"] - x["t_1"], 1e-6)  # t_1 >= t_b is flagged by the motor model
    b2, f2, r2, _ = _run_burn(mc, D_p1, D_t1, t2, p_tk2, Z, m2, p_c2, e1[2], settings.steps_burn2)
    flags = f1 | f2
    pc_lo, pc_hi = np.minimum(r1[0], r2[0]), np.maximum(r1[1], r2[1])
    of_lo, of_hi = np.minimum(r1[2], r2[2]), np.maximum(r1[3], r2[3])
    outside = ~(table.inside(pc_lo, of_lo) & table.inside(pc_hi, of_hi))
    flags |= np.where(outside, OUTSIDE_TABLE, 0)
    finite = np.isfinite(Z)
    for b in (b1, b2):
        for arr in (b.thrust, b.mdot_ox, b.mdot_fu, b.p_c, b.D_p, b.D_t):
            finite &= np.isfinite(arr).all(axis=1)
    flags |= np.where(finite, 0, NONFINITE)
    return BallisticsResult(burn1=b1, burn2=b2, Z=Z, J0=J0, flags=flags, p_c_range=(pc_lo, pc_hi),
                            of_range=(of_lo, of_hi))


def _exit_mach_vec_kernel_py(eps, gam, out):
    for i in nb.prange(eps.shape[0]):
        out[i] = _exit_mach_cold(eps[i], gam[i])


_exit_mach_vec_kernel = _compiled(_exit_mach_vec_kernel_py)


def _exit_mach_vec(eps, gam):
    out = np.empty(eps.shape[0])
    _exit_mach_vec_kernel(eps.shape[0], np.ascontiguousarray(eps), np.ascontiguousarray(gam), out)
    return out
