"""3-DoF lunar ascent trajectory (paper Sec. 3, Eqs. 24-33), vectorised over N designs.

Phases (Sec. 3.2, Fig. 5), each integrated with fixed-step RK4 whose step boundaries
fall exactly on the phase boundaries (per-design step sizes):

0. vertical rise, theta_T = 90 deg, until the altitude h_LO is reached at t_LO
   (t_LO found by Newton iteration, see :func:`_vertical_rise`);
1. pitch-over, Eq. 30: theta_T linear from 90 deg to theta_PO over t_PO (topocentric);
2. bi-linear tangent (BLT) steering, Eqs. 31-32, in the RTN frame, until t_1;
3. coast of t_co: exact Kepler propagation (:mod:`model.kepler`);
4. circularisation burn of t_b - t_1 at constant theta_orb (RTN).

Frames: Moon-centred inertial, z = rotation axis, launch site at longitude 0 and
latitude ``mission.launch_latitude_deg``: r0 = R (cos lat, 0, sin lat), v0 = omega x r0.
The topocentric frame (i up, j east, k north; Eq. 28) is frozen in inertial space at
its t = 0 orientation (the Moon turns by omega t_LO+t_PO ~ 1e-5 rad meanwhile).
RTN (Eq. 29): r_hat radial, n_hat = r x v / |r x v|, t_hat = n_hat x r_hat; psi_R = 0.

See docs/trajectory.md for the choices where the paper is silent and the measured
accuracy against :mod:`model.reference_trajectory`.
"""
from __future__ import annotations

from dataclasses import dataclass, field, fields
from enum import IntEnum

import numpy as np

from . import kepler
from .design import DESIGN_SPACE
from .mission import DEFAULT_MISSION, Mission

# State rows of the (NSTATE, N) RK4 state: position, velocity, mass, and the three
# loss integrals of Table 5 carried as quadratures with the same stages.
_X, _Y, _Z, _VX, _VY, _VZ, _M, _IPROP, _IMIS, _IGRAV = range(10)
_NSTATE = 10


class FlightReason(IntEnum):
    """Why a design did (0) or did not fly the whole profile.

    Rows with a code in :data:`PAD_FILL_REASONS` carry the *pad fill* (the launch
    state: h_f = 0, v_f = |v0|, m_f = m0, zero losses; see docs/trajectory.md).
    Rows that hit the surface carry the numbers of the (unphysical) flight through it.
    """

    FLEW = 0
    INVALID_INPUT = 1  #: non-finite or non-positive m0/durations/profile, t_1 >= t_b
    NO_LIFTOFF = 2  #: thrust/weight <= 1 at ignition, or h_LO never reached while rising
    H_LO_NOT_REACHED = 3  #: t_LO >= t_1: the first burn ends during the vertical rise
    PITCH_OVER_NOT_ENDED = 4  #: t_LO + t_PO >= t_1: the first burn ends during pitch-over
    MASS_DEPLETED = 5  #: m <= 0 at some point (mdot integral exceeds m0)
    HIT_SURFACE_POWERED = 6  #: altitude < 0 at a step node of a powered phase
    HIT_SURFACE_COAST = 7  #: the coast conic passes below the surface within t_co
    NON_FINITE = 8  #: a non-finite number appeared in the integration


PAD_FILL_REASONS = (
    FlightReason.INVALID_INPUT,
    FlightReason.NO_LIFTOFF,
    FlightReason.H_LO_NOT_REACHED,
    FlightReason.PITCH_OVER_NOT_ENDED,
    FlightReason.MASS_DEPLETED,
    FlightReason.NON_FINITE,
)

PHASE_VERTICAL, PHASE_PITCH_OVER, PHASE_BLT, PHASE_COAST, PHASE_INSERTION = range(5)


@dataclass
class BurnProfile:
    """One burn for N designs, sampled by the motor model on a grid uniform in u.

    duration : (N,) [s]; thrust : (N, K+1) vacuum thrust [N] at t_k = t(u_k), u_k = k/K;
    mdot : (N, K+1) total mass flow [kg/s] at the same times.  K >= 3.
    stretch : (N,) geometric grid parameter c >= 0 (None: all 0): t(u) = T ((1+c)^u - 1)/c,
    uniform in time for c = 0 (see :func:`model.ballistics.grid_times`).  Interpolation
    is cubic in u, in which the motor's power-law start transient is smooth.
    """

    duration: np.ndarray
    thrust: np.ndarray
    mdot: np.ndarray
    stretch: np.ndarray | None = None

    def __post_init__(self):
        self._coef = None
        n0 = np.atleast_1d(np.asarray(self.duration)).shape[0]
        self.stretch = np.zeros(n0) if self.stretch is None else np.broadcast_to(
            np.asarray(self.stretch, dtype=float), (n0,)).copy()
        # 1/ln(1+c) (0 marks the uniform grid)
        with np.errstate(divide="ignore"):
            self._inv_log = np.where(self.stretch > 1e-12, 1.0 / np.log1p(np.maximum(self.stretch, 1e-300)), 0.0)
        self.duration = np.atleast_1d(np.asarray(self.duration, dtype=float))
        self.thrust = np.atleast_2d(np.asarray(self.thrust, dtype=float))
        self.mdot = np.atleast_2d(np.asarray(self.mdot, dtype=float))
        n = self.duration.shape[0]
        if self.duration.ndim != 1:
            raise ValueError(f"duration must have shape (N,); got {self.duration.shape}")
        if self.thrust.shape != self.mdot.shape or self.thrust.shape[0] != n:
            raise ValueError(
                f"thrust {self.thrust.shape} and mdot {self.mdot.shape} must both be (N, K+1) "
                f"with N = {n} (duration)"
            )
        if self.thrust.shape[1] < 4:
            raise ValueError(
                f"K = {self.thrust.shape[1] - 1} grid intervals; allowed: K >= 3 "
                "(4-point cubic Lagrange interpolation)"
            )

    @property
    def K(self) -> int:
        return self.thrust.shape[1] - 1

    def _coefficients(self) -> tuple[np.ndarray, ...]:
        """Per-interval cubic coefficients: 8 arrays (K*N,), thrust c0..c3 then mdot c0..c3.

        Interval j = [t_j, t_j+1] uses the 4-point Lagrange stencil j-1..j+2, shifted
        inwards (one-sided) for j = 0 and j = K-1; the polynomial is written in the
        local coordinate q = u - j in [0, 1] (u = K t / duration), so evaluation is a
        gather and a Horner scheme.  Layout (K, N) flattened: designs at the same stage
        mostly sit in the same interval, so the gathers read nearly contiguous memory.
        """
        if self._coef is not None:
            return self._coef
        N, K = self.thrust.shape[0], self.K
        out = []
        # monomial coefficients (in q) of the cubic through nodes at q = -o, 1-o, 2-o, 3-o
        inv = {o: np.linalg.inv(np.vander(np.arange(4.0) - o, 4, increasing=True)) for o in (0, 1, 2)}
        for table in (self.thrust, self.mdot):
            T = np.ascontiguousarray(table.T)  # (K+1, N)
            fm, f0, f1, f2 = T[0:K - 2], T[1:K - 1], T[2:K], T[3:K + 1]  # interior j = 1..K-2
            c = np.empty((4, K, N))
            c[0, 1:K - 1] = f0
            c[1, 1:K - 1] = -fm / 3.0 - 0.5 * f0 + f1 - f2 / 6.0
            c[2, 1:K - 1] = 0.5 * (fm + f1) - f0
            c[3, 1:K - 1] = (f2 - fm) / 6.0 + 0.5 * (f0 - f1)
            c[:, 0] = _stencil(inv[0], T[0:4])  # first interval: stencil 0..3, node 0 at q = 0
            c[:, K - 1] = _stencil(inv[2], T[K - 3:K + 1])  # last: stencil K-3..K, node K-1 at q = 0
            out.extend(c[k].reshape(K * N) for k in range(4))
        self._coef = tuple(out)
        return self._coef

    def sample_t(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Thrust [N] and mass flow [kg/s] at times ``s`` (M, N) since ignition, (M, N) each.

        4-point cubic Lagrange interpolation in u (see :meth:`_coefficients`); times
        outside [0, duration] are clamped.
        """
        K = self.K
        coef = self._coefficients()
        with np.errstate(all="ignore"):
            frac = s / self.duration
            u = np.where(self._inv_log > 0.0, np.log1p(self.stretch * frac) * self._inv_log, frac) * K
            u = np.clip(u, 0.0, float(K))
            u = np.where(np.isfinite(u), u, 0.0)
        j = np.minimum(u.astype(np.intp), K - 1)
        q = u - j
        rows = j * u.shape[-1] + np.arange(u.shape[-1])
        c = [np.take(cc, rows) for cc in coef]
        F = ((c[3] * q + c[2]) * q + c[1]) * q + c[0]
        md = ((c[7] * q + c[6]) * q + c[5]) * q + c[4]
        return F, md

    def sample(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Thrust and mass flow at times ``s`` (N, M) since ignition, (N, M) each."""
        F, md = self.sample_t(np.asarray(s, dtype=float).T)
        return F.T, md.T


def _stencil(A: np.ndarray, T: np.ndarray) -> np.ndarray:
    """A (4, 4) @ T (4, N) as explicit multiply-adds: unlike a BLAS matmul, whose
    blocking (and so rounding) depends on N, each column's result depends on that
    column alone."""
    return np.stack([((A[m, 0] * T[0] + A[m, 1] * T[1]) + A[m, 2] * T[2]) + A[m, 3] * T[3] for m in range(4)])


@dataclass(frozen=True)
class TrajectorySteps:
    """Fixed RK4 step counts per phase and Newton iterations for t_LO.

    Defaults chosen from the accuracy measured against the DOP853 reference
    (docs/trajectory.md).  ``blt_angle_fraction`` of the BLT steps are spaced uniformly
    in the steering angle theta_R, the rest uniformly in time (see :func:`_blt_nodes`).
    """

    vertical: int = 8
    pitch_over: int = 8
    blt: int = 56
    insertion: int = 8
    newton: int = 3
    blt_angle_fraction: float = 0.5

    def __post_init__(self):
        for f in fields(self):
            val = getattr(self, f.name)
            if f.name == "blt_angle_fraction":
                if not (0.0 <= val < 1.0):
                    raise ValueError(f"blt_angle_fraction = {val!r}; allowed: 0 <= value < 1")
            elif not (isinstance(val, (int, np.integer)) and val >= (0 if f.name == "newton" else 1)):
                raise ValueError(f"{f.name} = {val!r}; allowed: an integer >= {0 if f.name == 'newton' else 1}")


@dataclass
class TrajectoryResult:
    """Per-design outputs, all (N,) unless noted.  SI units, angles in rad.

    Terminal errors (Sec. 3.3): ``dh`` = |h_f - h_target| [m], ``dv`` = |v_f - v_circ|
    [m/s], ``dtheta`` = |fpa_f - 0| with fpa_f = asin(r_hat . v_hat) [rad], ``di`` =
    |asin(v_hat . z_hat) - i_target| [rad] (out-of-plane angle of the velocity).
    Losses (Table 5), over the whole flight including the coast:
    v_f - v_i = dv_prop + dv_grav + dv_mis.
    """

    dh: np.ndarray
    dv: np.ndarray
    dtheta: np.ndarray
    di: np.ndarray
    h_f: np.ndarray
    v_f: np.ndarray
    fpa_f: np.ndarray
    m_f: np.ndarray
    r_f: np.ndarray  #: (N, 3) [m]
    v_f_vec: np.ndarray  #: (N, 3) [m/s]
    t_LO: np.ndarray  #: end of the vertical rise [s]
    theta_blt_i: np.ndarray  #: RTN thrust elevation at the end of pitch-over [rad]
    a_x_max_g: np.ndarray  #: max of (g . F_hat + F/m)/g0 over the powered phases [g]
    tvc_max_deg: np.ndarray  #: max thrust-velocity angle, pitch-over..insertion [deg]
    v_i: np.ndarray
    dv_grav: np.ndarray
    dv_mis: np.ndarray
    dv_prop: np.ndarray
    periapsis_alt: np.ndarray  #: [m] of the final osculating orbit
    apoapsis_alt: np.ndarray  #: [m]; inf for an open (e >= 1) final orbit
    inclination: np.ndarray  #: [rad] of the final osculating orbit
    hyperbolic: np.ndarray  #: bool: the coast or final conic is open (e >= 1); flown anyway
    reason: np.ndarray  #: int FlightReason codes
    history: dict | None = field(default=None)

    @property
    def ok(self) -> np.ndarray:
        return self.reason == FlightReason.FLEW


# ----------------------------------------------------------------------------------
# Equations of motion (Eqs. 24-27) with the thrust direction of Eq. 28 or Eq. 29
# ----------------------------------------------------------------------------------

def _deriv_fixed(y, F, mdot, ex, ey, ez, mu, out, diag=True):
    """Right-hand side with an inertially fixed thrust direction (topocentric, Eq. 28).

    Returns (r [m], a_x [m/s^2] = g . F_hat + F/m, cos(alpha) thrust-velocity).
    """
    x, yy, z, vx, vy, vz, m = y[0], y[1], y[2], y[3], y[4], y[5], y[6]
    r2 = x * x + yy * yy + z * z
    r = np.sqrt(r2)
    gm = -mu / (r2 * r)
    aT = F / m
    out[0] = vx
    out[1] = vy
    out[2] = vz
    out[3] = gm * x + aT * ex
    out[4] = gm * yy + aT * ey
    out[5] = gm * z + aT * ez
    out[6] = -mdot
    speed = np.sqrt(vx * vx + vy * vy + vz * vz)
    rv = x * vx + yy * vy + z * vz
    inv_s = 1.0 / np.maximum(speed, 1e-300)
    cosa = np.where(speed > 0.0, (ex * vx + ey * vy + ez * vz) * inv_s, 1.0)
    out[7] = aT
    out[8] = aT * (cosa - 1.0)
    out[9] = gm * rv * inv_s
    if not diag:
        return None
    ax = gm * (x * ex + yy * ey + z * ez) + aT
    return r, ax, cosa


def _deriv_rtn(y, F, mdot, sn, cs, mu, out, diag=True):
    """Right-hand side with thrust at elevation asin(sn) in the RTN frame (Eq. 29, psi_R = 0).

    F_hat = sn r_hat + cs t_hat, t_hat = (r^2 v - (r.v) r)/(r |r x v|), written as
    F_hat = A r + B v so that only scalar products are needed.
    """
    x, yy, z, vx, vy, vz, m = y[0], y[1], y[2], y[3], y[4], y[5], y[6]
    r2 = x * x + yy * yy + z * z
    r = np.sqrt(r2)
    gm = -mu / (r2 * r)
    rv = x * vx + yy * vy + z * vz
    v2 = vx * vx + vy * vy + vz * vz
    hn = np.sqrt(np.maximum(r2 * v2 - rv * rv, 1e-300))
    B = cs * r / hn
    A = sn / r - B * rv / r2
    aT = F / m
    cA = gm + aT * A
    cB = aT * B
    out[0] = vx
    out[1] = vy
    out[2] = vz
    out[3] = cA * x + cB * vx
    out[4] = cA * yy + cB * vy
    out[5] = cA * z + cB * vz
    out[6] = -mdot
    speed = np.sqrt(v2)
    inv_s = 1.0 / np.maximum(speed, 1e-300)
    cosa = (A * rv + B * v2) * inv_s
    out[7] = aT
    out[8] = aT * (cosa - 1.0)
    out[9] = gm * rv * inv_s
    if not diag:
        return None
    ax = gm * (A * r2 + B * rv) + aT
    return r, ax, cosa


class _Tracker:
    """Running maxima/minima over step nodes, and the optional history of design 0."""

    def __init__(self, n, record):
        self.ax_max = np.full(n, -np.inf)
        self.cos_tvc_min = np.ones(n)
        self.r_min = np.full(n, np.inf)
        self.record = record
        self.rows = []  # (t, state copy, a_x, elevation sin, thrust, phase)

    def node(self, t, y, r, ax, cosa, F, sn, phase, tvc, skip_r=False):
        np.maximum(self.ax_max, ax, out=self.ax_max)
        if tvc:
            np.minimum(self.cos_tvc_min, cosa, out=self.cos_tvc_min)
        if not skip_r:
            np.minimum(self.r_min, r, out=self.r_min)
        if self.record:
            self.rows.append((float(t[0]), y[:, 0].copy(), float(ax[0]), float(np.asarray(sn).reshape(-1)[0]),
                              float(F[0]), phase))


def _rk4_phase(y, h_nodes, F_nodes, md_nodes, F_mid, md_mid, dir_nodes, dir_mid, kind, mu,
               tracker, t_abs, phase, tvc, skip_first_r=False):
    """Advance ``y`` (NSTATE, N) over a phase of n steps.

    h_nodes : (n, N) step sizes; F_*, md_* : thrust and mass flow at the nodes (n+1, N)
    and midpoints (n, N); dir_* : tuple of direction arrays at nodes/midpoints (3 rows
    of e for "fixed", (sn, cs) for "rtn"); t_abs : (n+1, N) mission times (history).
    """
    n = h_nodes.shape[0]
    k1 = np.empty_like(y)
    k2 = np.empty_like(y)
    k3 = np.empty_like(y)
    k4 = np.empty_like(y)
    ys = np.empty_like(y)
    deriv = _deriv_fixed if kind == "fixed" else _deriv_rtn
    rec = tracker.record

    for j in range(n):
        h = h_nodes[j]
        dn0 = tuple(a[j] for a in dir_nodes)
        dm = tuple(a[j] for a in dir_mid)
        dn1 = tuple(a[j + 1] for a in dir_nodes)
        r, ax, cosa = deriv(y, F_nodes[j], md_nodes[j], *dn0, mu, k1)
        tracker.node(t_abs[j], y, r, ax, cosa, F_nodes[j], _elev_sin(kind, dn0, y, r) if rec else None,
                     phase, tvc, skip_r=(skip_first_r and j == 0))
        hh = 0.5 * h
        np.multiply(k1, hh, out=ys)
        ys += y
        deriv(ys, F_mid[j], md_mid[j], *dm, mu, k2, False)
        np.multiply(k2, hh, out=ys)
        ys += y
        deriv(ys, F_mid[j], md_mid[j], *dm, mu, k3, False)
        np.multiply(k3, h, out=ys)
        ys += y
        deriv(ys, F_nodes[j + 1], md_nodes[j + 1], *dn1, mu, k4, False)
        k2 += k3
        k2 *= 2.0
        k2 += k1
        k2 += k4
        k2 *= h / 6.0
        y = y + k2
    # final node of the phase (with this phase's thrust law)
    dn = tuple(a[n] for a in dir_nodes)
    r, ax, cosa = deriv(y, F_nodes[n], md_nodes[n], *dn, mu, k1)
    tracker.node(t_abs[n], y, r, ax, cosa, F_nodes[n], _elev_sin(kind, dn, y, r) if rec else None, phase, tvc)
    return y


def _elev_sin(kind, dirs, y, r):
    """sin of the thrust elevation above the local horizontal (for the history)."""
    if kind == "rtn":
        return dirs[0]
    return (y[0] * dirs[0] + y[1] * dirs[1] + y[2] * dirs[2]) / r


def _stage_times(t0, dur, n, tau=None):
    """Node (n+1, N) and midpoint (n, N) times of a phase [t0, t0 + dur].

    Uniform unless ``tau`` (n+1, N), increasing from 0 to 1, gives the nodes.
    """
    if tau is None:
        tau = np.linspace(0.0, 1.0, n + 1)[:, None]
    nodes = t0 + dur * tau
    mids = 0.5 * (nodes[:-1] + nodes[1:])
    return nodes, mids


def _blt_nodes(n, angle_fraction, kxi, tan_i, tan_f):
    """BLT grid (n+1, N) in tau: the union of a uniform-in-tau and a uniform-in-angle grid.

    By Eq. 31, tan(theta_R) = (kxi tan_i + (tan_f - kxi tan_i) tau) / (kxi + (1 - kxi) tau)
    is the polar angle of the point P(tau) = P0 + tau (P1 - P0), P0 = kxi (1, tan_i),
    P1 = (1, tan_f), moving uniformly on a straight line in the right half-plane, so
    theta_R(tau) is monotone and its inverse is closed form.  The steering turns fastest
    where the line passes near the origin: at the start when k^xi << 1, at the end when
    theta_blt,i is near 90 deg.  Merging both grids (sorted per design) keeps every
    local step no longer than the finer of the two.
    """
    n_ang = int(round(n * angle_fraction))
    n_ang = min(max(n_ang, 0), n - 1)
    n_uni = n - n_ang
    N = kxi.shape[0]
    uni = np.broadcast_to(np.linspace(0.0, 1.0, n_uni + 1)[:, None], (n_uni + 1, N))
    if n_ang <= 1:
        return np.sort(np.concatenate([uni, np.broadcast_to(np.linspace(0.0, 1.0, n_ang + 1)[1:-1, None], (max(n_ang - 1, 0), N))]), axis=0)
    th_i, th_f = np.arctan(tan_i), np.arctan(tan_f)
    sig = np.linspace(0.0, 1.0, n_ang + 1)[1:-1, None]
    th = th_i + sig * (th_f - th_i)
    p0x, p0y = kxi, kxi * tan_i
    dx, dy = 1.0 - kxi, tan_f - kxi * tan_i
    with np.errstate(all="ignore"):
        tau = (p0y * np.cos(th) - p0x * np.sin(th)) / (dx * np.sin(th) - dy * np.cos(th))
    degenerate = ~(np.abs(th_f - th_i) > 1e-9)
    tau = np.where(np.isfinite(tau) & ~degenerate, np.clip(tau, 0.0, 1.0), sig)
    return np.sort(np.concatenate([uni, tau]), axis=0)


# ----------------------------------------------------------------------------------
# fly
# ----------------------------------------------------------------------------------

def _launch_frame(mission: Mission):
    lat = np.radians(mission.launch_latitude_deg)
    psi = np.radians(mission.launch_azimuth_deg)
    up = np.array([np.cos(lat), 0.0, np.sin(lat)])
    east = np.array([0.0, 1.0, 0.0])
    north = np.array([-np.sin(lat), 0.0, np.cos(lat)])
    horiz = np.sin(psi) * east + np.cos(psi) * north  # Eq. 28 azimuth direction
    # cos(90 deg) is 6e-17 in floating point: snap such components to 0 so that an
    # equatorial eastward launch stays exactly in the equatorial plane
    up, horiz, north = (np.where(np.abs(a) < 1e-15, 0.0, a) for a in (up, horiz, north))
    r0 = mission.R_moon * up
    v0 = np.cross([0.0, 0.0, mission.omega_moon], r0)
    return up, horiz, r0, v0


def fly(x: np.ndarray, burn1: BurnProfile, burn2: BurnProfile, m0: np.ndarray,
        mission: Mission = DEFAULT_MISSION, record: bool = False,
        steps: TrajectorySteps = TrajectorySteps()) -> TrajectoryResult:
    """Fly N designs through the five phases of Sec. 3.2 and return the terminal state.

    Parameters
    ----------
    x : (N, 16) design array (:data:`model.design.DESIGN_SPACE` order; ``*_deg`` in deg).
    burn1, burn2 : :class:`BurnProfile` of the first burn (duration t_1) and the
        circularisation burn (duration t_b - t_1).  Thrust/mass flow between grid nodes
        by 4-point cubic Lagrange interpolation.
    m0 : (N,) lift-off mass [kg] (motor + payload).
    record : also return the history of design 0 (``result.history``).
    steps : RK4 step counts.

    Never raises for a bad row: such rows get a nonzero ``reason`` and finite values.
    Raises ValueError only for inconsistent array shapes.
    """
    x = np.atleast_2d(np.asarray(x, dtype=float))
    if x.ndim != 2 or x.shape[1] != len(DESIGN_SPACE):
        raise ValueError(f"x has shape {x.shape}; expected (N, {len(DESIGN_SPACE)})")
    N = x.shape[0]
    m0 = np.broadcast_to(np.asarray(m0, dtype=float), (N,)).copy()
    for name, b in (("burn1", burn1), ("burn2", burn2)):
        if b.duration.shape[0] != N:
            raise ValueError(f"{name} holds {b.duration.shape[0]} designs; x holds N = {N}")

    mu, R, g0 = mission.mu, mission.R_moon, mission.g0
    col = lambda name: DESIGN_SPACE.column(x, name).astype(float)  # noqa: E731
    h_LO = col("h_LO")
    th_PO = np.radians(col("theta_PO_deg"))
    t_PO = col("t_PO")
    th_f = np.radians(col("theta_blt_f_deg"))
    xi = col("xi")
    t_1 = col("t_1")
    t_co = col("t_co")
    th_orb = np.radians(col("theta_orb_deg"))
    t_2 = burn2.duration.copy()

    reason = np.zeros(N, dtype=np.int64)

    def flag(mask, code):
        # keep the first reason in flight order
        sel = mask & (reason == 0)
        reason[sel] = int(code)

    # ---- input validity -------------------------------------------------------------
    finite_in = (np.isfinite(x).all(axis=1) & np.isfinite(m0)
                 & np.isfinite(burn1.thrust).all(axis=1) & np.isfinite(burn1.mdot).all(axis=1)
                 & np.isfinite(burn2.thrust).all(axis=1) & np.isfinite(burn2.mdot).all(axis=1)
                 & np.isfinite(burn1.duration) & np.isfinite(t_2))
    with np.errstate(invalid="ignore"):
        bad = (~finite_in | (m0 <= 0.0) | (t_1 <= 0.0) | (t_2 <= 0.0) | (t_PO <= 0.0) | (h_LO <= 0.0)
               | (t_co < 0.0) | (np.abs(burn1.duration - t_1) > 1e-9 * np.maximum(1.0, np.abs(t_1)))
               | (burn1.thrust < 0.0).any(axis=1) | (burn2.thrust < 0.0).any(axis=1))
    flag(bad, FlightReason.INVALID_INPUT)
    # Sanitised copies so that every row can be pushed through the arithmetic; the
    # rows flagged here get the pad fill at the end.
    safe = ~bad
    h_LO = np.where(safe, h_LO, 100.0)
    th_PO = np.where(safe, th_PO, 0.5)
    t_PO = np.where(safe, t_PO, 10.0)
    th_f = np.where(safe, th_f, 0.0)
    xi = np.where(safe, xi, -0.5)
    t_1 = np.where(safe, t_1, 200.0)
    t_co = np.where(safe, t_co, 0.0)
    th_orb = np.where(safe, th_orb, 0.0)
    t_2 = np.where(safe, t_2, 10.0)
    m0s = np.where(safe, m0, 1000.0)
    b1 = BurnProfile(t_1, np.where(safe[:, None], burn1.thrust, 5000.0), np.where(safe[:, None], burn1.mdot, 1.0),
                     np.where(safe, burn1.stretch, 0.0))
    b2 = BurnProfile(t_2, np.where(safe[:, None], burn2.thrust, 5000.0), np.where(safe[:, None], burn2.mdot, 1.0),
                     np.where(safe, burn2.stretch, 0.0))

    up, horiz, r0v, v0v = _launch_frame(mission)
    tracker = _Tracker(N, record)

    with np.errstate(all="ignore"):
        y = np.empty((_NSTATE, N))
        y[0:3] = r0v[:, None]
        y[3:6] = v0v[:, None]
        y[_M] = m0s
        y[7:10] = 0.0
        v_i = np.full(N, np.linalg.norm(v0v))

        # ---- phase 0: vertical rise, Newton on t_LO ------------------------------------
        F_ign, _ = b1.sample(np.zeros((N, 1)))
        a0 = F_ign[:, 0] / m0s - mu / R**2
        flag(~(a0 > 0.0), FlightReason.NO_LIFTOFF)
        t_guess = np.sqrt(2.0 * h_LO / np.where(a0 > 0.0, a0, 1.0))
        t_guess = np.clip(t_guess, 1e-3, t_1)
        nv = steps.vertical
        e_up = tuple(np.broadcast_to(c, (nv + 1, N)) for c in up)
        e_up_m = tuple(np.broadcast_to(c, (nv, N)) for c in up)
        zero = np.zeros(N)
        # quadratic grid: the thrust-velocity angle falls from 90 deg (pad velocity is
        # horizontal) within about a second, so the loss integrands need short first steps
        tn, tm = _stage_times(zero, t_guess, nv, np.linspace(0.0, 1.0, nv + 1)[:, None] ** 2)
        Fn, mdn = b1.sample_t(tn)
        Fm, mdm = b1.sample_t(tm)
        y = _rk4_phase(y, np.diff(tn, axis=0), Fn, mdn, Fm, mdm, e_up, e_up_m, "fixed", mu,
                       tracker, tn, PHASE_VERTICAL, tvc=False, skip_first_r=True)
        t_LO = t_guess.copy()
        e1 = tuple(np.broadcast_to(c, (2, N)) for c in up)
        e1m = tuple(np.broadcast_to(c, (1, N)) for c in up)
        scratch = _Tracker(N, False)
        for _ in range(steps.newton):
            r = np.sqrt(y[0] ** 2 + y[1] ** 2 + y[2] ** 2)
            vr = (y[0] * y[3] + y[1] * y[4] + y[2] * y[5]) / r
            delta = np.where(vr > 0.0, (h_LO - (r - R)) / vr, 0.0)
            t_new = np.clip(t_LO + delta, 1e-3, t_1)
            delta = t_new - t_LO
            tn1 = np.stack([t_LO, t_LO + 0.5 * delta, t_new])
            Fa, mda = b1.sample_t(tn1)
            y = _rk4_phase(y, delta[None, :], Fa[[0, 2]], mda[[0, 2]], Fa[[1]], mda[[1]],
                           e1, e1m, "fixed", mu, scratch, tn1[[0, 2]], PHASE_VERTICAL, tvc=False)
            t_LO = t_new
        np.maximum(tracker.ax_max, scratch.ax_max, out=tracker.ax_max)
        np.minimum(tracker.r_min, scratch.r_min, out=tracker.r_min)
        alt = np.sqrt(y[0] ** 2 + y[1] ** 2 + y[2] ** 2) - R
        converged = np.abs(alt - h_LO) <= 1e-6 * np.maximum(h_LO, 1.0)
        flag(t_LO >= t_1, FlightReason.H_LO_NOT_REACHED)
        flag(~converged, FlightReason.NO_LIFTOFF)
        if record:
            # the Newton corrections may step backwards: keep the history monotone
            tracker.rows = [row for row in tracker.rows if row[0] < t_LO[0]]
            F_LO, md_LO = b1.sample(t_LO[:, None])
            _, ax_LO, _ = _deriv_fixed(y, F_LO[:, 0], md_LO[:, 0], *up, mu, np.empty_like(y))
            tracker.rows.append((float(t_LO[0]), y[:, 0].copy(), float(ax_LO[0]), 1.0,
                                 float(F_LO[0, 0]), PHASE_VERTICAL))

        # ---- phase 1: pitch-over (Eq. 30), topocentric ---------------------------------
        flag(t_LO + t_PO >= t_1, FlightReason.PITCH_OVER_NOT_ENDED)
        t_po_eff = np.where(t_LO + t_PO < t_1, t_PO, 0.5 * (t_1 - t_LO))
        t_po_eff = np.where(t_po_eff > 0.0, t_po_eff, 1e-3)
        npo = steps.pitch_over
        tn, tm = _stage_times(t_LO, t_po_eff, npo)

        def po_dirs(t):
            th = 0.5 * np.pi + (th_PO - 0.5 * np.pi) * (t - t_LO) / t_po_eff  # Eq. 30
            s, c = np.sin(th), np.cos(th)
            return tuple(s * up[i] + c * horiz[i] for i in range(3))

        Fn, mdn = b1.sample_t(tn)
        Fm, mdm = b1.sample_t(tm)
        y = _rk4_phase(y, np.diff(tn, axis=0), Fn, mdn, Fm, mdm, po_dirs(tn), po_dirs(tm), "fixed",
                       mu, tracker, tn, PHASE_PITCH_OVER, tvc=True)
        t_blt_i = tn[-1]
        e_end = po_dirs(t_blt_i)
        r = np.sqrt(y[0] ** 2 + y[1] ** 2 + y[2] ** 2)
        theta_blt_i = np.arcsin(np.clip((y[0] * e_end[0] + y[1] * e_end[1] + y[2] * e_end[2]) / r, -1.0, 1.0))

        # ---- phase 2: BLT (Eqs. 31-32), RTN ---------------------------------------------
        kxi = mission.k_blt ** xi
        d_blt = np.maximum(t_1 - t_blt_i, 1e-3)
        nb = steps.blt
        tan_i = np.tan(theta_blt_i)
        tan_f = np.tan(th_f)
        tn, tm = _stage_times(t_blt_i, d_blt, nb, _blt_nodes(nb, steps.blt_angle_fraction, kxi, tan_i, tan_f))

        def blt_dirs(t):
            tau = np.clip((t - t_blt_i) / d_blt, 0.0, 1.0)  # Eq. 32
            den = kxi + (1.0 - kxi) * tau
            th = np.arctan((kxi * tan_i + (tan_f - kxi * tan_i) * tau) / den)  # Eq. 31
            return np.sin(th), np.cos(th)

        Fn, mdn = b1.sample_t(tn)
        Fm, mdm = b1.sample_t(tm)
        y = _rk4_phase(y, np.diff(tn, axis=0), Fn, mdn, Fm, mdm, blt_dirs(tn), blt_dirs(tm), "rtn",
                       mu, tracker, tn, PHASE_BLT, tvc=True)
        flag(~(tracker.r_min >= R), FlightReason.HIT_SURFACE_POWERED)

        # ---- phase 3: coast (exact Kepler) ----------------------------------------------
        r_c0 = y[0:3].T.copy()
        v_c0 = y[3:6].T.copy()
        coast_conic = kepler.conic(r_c0, v_c0, mu)
        r_c1, v_c1 = kepler.propagate(r_c0, v_c0, t_co, mu)
        rmin_coast = kepler.min_radius_during(r_c0, v_c0, t_co, mu)
        flag(~(rmin_coast >= R), FlightReason.HIT_SURFACE_COAST)
        speed0 = np.sqrt(np.einsum("ij,ij->i", v_c0, v_c0))
        speed1 = np.sqrt(np.einsum("ij,ij->i", v_c1, v_c1))
        y[0:3] = r_c1.T
        y[3:6] = v_c1.T
        y[_IGRAV] += speed1 - speed0  # the coast's gravity loss is its change of speed
        if record:
            ts = np.linspace(0.0, t_co[0], 200)
            rc, vc = kepler.propagate(np.repeat(r_c0[:1], ts.size, 0), np.repeat(v_c0[:1], ts.size, 0), ts, mu)
            for k in range(ts.size):
                st = y[:, 0].copy()
                st[0:3], st[3:6] = rc[k], vc[k]
                tracker.rows.append((float(t_1[0] + ts[k]), st, 0.0, np.nan, 0.0, PHASE_COAST))

        # ---- phase 4: circularisation burn, constant theta_orb (RTN) ---------------------
        t_b2 = t_1 + t_co
        ni = steps.insertion
        sn_ = (np.broadcast_to(np.sin(th_orb), (ni + 1, N)), np.broadcast_to(np.cos(th_orb), (ni + 1, N)))
        sm_ = (np.broadcast_to(np.sin(th_orb), (ni, N)), np.broadcast_to(np.cos(th_orb), (ni, N)))
        sn_nodes, sn_mids = _stage_times(zero, t_2, ni)
        Fn, mdn = b2.sample_t(sn_nodes)
        Fm, mdm = b2.sample_t(sn_mids)
        r_min_before = tracker.r_min.copy()
        tracker.r_min[:] = np.inf
        y = _rk4_phase(y, np.diff(sn_nodes, axis=0), Fn, mdn, Fm, mdm, sn_, sm_, "rtn", mu,
                       tracker, sn_nodes + t_b2, PHASE_INSERTION, tvc=True)
        flag(~(tracker.r_min >= R), FlightReason.HIT_SURFACE_POWERED)
        np.minimum(tracker.r_min, r_min_before, out=tracker.r_min)

        # ---- terminal quantities ----------------------------------------------------------
        r_f = y[0:3].T.copy()
        v_f_vec = y[3:6].T.copy()
        rn = np.sqrt(np.einsum("ij,ij->i", r_f, r_f))
        v_f = np.sqrt(np.einsum("ij,ij->i", v_f_vec, v_f_vec))
        fpa = np.arcsin(np.clip(np.einsum("ij,ij->i", r_f, v_f_vec) / (rn * v_f), -1.0, 1.0))
        out_of_plane = np.arcsin(np.clip(v_f_vec[:, 2] / v_f, -1.0, 1.0))
        el = kepler.conic(r_f, v_f_vec, mu)
        m_f = y[_M].copy()
        flag(~(m_f > 0.0), FlightReason.MASS_DEPLETED)
        hyperbolic = (coast_conic["e"] >= 1.0) | (el["e"] >= 1.0)

        res = dict(
            h_f=rn - R, v_f=v_f, fpa_f=fpa, m_f=m_f, r_f=r_f, v_f_vec=v_f_vec, t_LO=t_LO,
            theta_blt_i=theta_blt_i, a_x_max_g=tracker.ax_max / g0,
            tvc_max_deg=np.degrees(np.arccos(np.clip(tracker.cos_tvc_min, -1.0, 1.0))),
            v_i=v_i, dv_grav=y[_IGRAV].copy(), dv_mis=y[_IMIS].copy(), dv_prop=y[_IPROP].copy(),
            periapsis_alt=el["r_periapsis"] - R, apoapsis_alt=el["r_apoapsis"] - R,
            inclination=el["inclination"], out_of_plane=out_of_plane,
        )
        finite = np.ones(N, dtype=bool)
        for k, a in res.items():
            if k == "apoapsis_alt":
                a = np.where(np.isposinf(a), 0.0, a)
            finite &= np.isfinite(a.reshape(N, -1)).all(axis=1)
        flag(~finite, FlightReason.NON_FINITE)

        # ---- pad fill for rows that could not be flown --------------------------------------
        pad = np.isin(reason, [int(c) for c in PAD_FILL_REASONS])
        if pad.any():
            pad_state = {
                "h_f": 0.0, "v_f": float(np.linalg.norm(v0v)), "fpa_f": 0.0, "t_LO": 0.0,
                "theta_blt_i": 0.0, "a_x_max_g": 0.0, "tvc_max_deg": 0.0, "dv_grav": 0.0, "dv_mis": 0.0,
                "dv_prop": 0.0, "out_of_plane": 0.0,
            }
            for k, val in pad_state.items():
                res[k] = np.where(pad, val, res[k])
            res["m_f"] = np.where(pad, np.where(np.isfinite(m0) & (m0 > 0), m0, 0.0), res["m_f"])
            res["r_f"] = np.where(pad[:, None], r0v[None, :], res["r_f"])
            res["v_f_vec"] = np.where(pad[:, None], v0v[None, :], res["v_f_vec"])
            el_pad = kepler.conic(r0v[None, :], v0v[None, :], mu)
            for k, src in (("periapsis_alt", "r_periapsis"), ("apoapsis_alt", "r_apoapsis"),
                           ("inclination", "inclination")):
                res[k] = np.where(pad, el_pad[src][0] - (R if k != "inclination" else 0.0), res[k])
            hyperbolic = hyperbolic & ~pad

    i_obj = np.radians(mission.inclination_target_deg)
    history = _history(tracker.rows, R, g0) if record else None
    out_of_plane = res.pop("out_of_plane")
    return TrajectoryResult(
        dh=np.abs(res["h_f"] - mission.h_target),
        dv=np.abs(res["v_f"] - mission.v_target),
        dtheta=np.abs(res["fpa_f"] - 0.0),  # theta_obj = 0: circular target (Sec. 3.3)
        di=np.abs(out_of_plane - i_obj),
        hyperbolic=hyperbolic, reason=reason, history=history, **res,
    )


def _history(rows, R, g0) -> dict:
    t = np.array([row[0] for row in rows])
    st = np.array([row[1] for row in rows])
    r = st[:, 0:3]
    v = st[:, 3:6]
    rn = np.linalg.norm(r, axis=1)
    vn = np.linalg.norm(v, axis=1)
    fpa = np.degrees(np.arcsin(np.clip(np.einsum("ij,ij->i", r, v) / (rn * vn), -1.0, 1.0)))
    sn = np.array([row[3] for row in rows])
    thrust = np.array([row[4] for row in rows])
    elev = np.where(np.isfinite(sn), np.degrees(np.arcsin(np.clip(np.nan_to_num(sn), -1.0, 1.0))), 0.0)
    return {
        "t": t, "r": r, "v": v, "altitude": rn - R, "speed": vn, "fpa_deg": fpa,
        "thrust_elevation_deg": elev, "a_x_g": np.array([row[2] for row in rows]) / g0,
        "mass": st[:, _M], "thrust": thrust, "phase": np.array([row[5] for row in rows], dtype=np.int64),
    }
