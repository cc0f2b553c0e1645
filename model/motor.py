"""The hybrid rocket motor model: ballistics (Eqs. 1-10) + structures (Eqs. 11-20).

:func:`evaluate_motor` maps an (N, 16) design array to the two burns' time histories,
the Table 6 mass budget and dimensions, the Table 7 operating conditions and a reason
code per design (0 = the motor can be built and fired). One implementation serves
N = 1 and N = 10^4.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from enum import IntEnum

import numpy as np

from . import ballistics as bl
from .design import DESIGN_SPACE, Design
from .geometry import RocketGeometry, build_layout
from .propellants import get_propellant, load_table
from .structures import StructureResult, StructureSettings, size


class MotorReason(IntEnum):
    """Why a motor design cannot work (0 = it can). Lower codes take precedence."""

    OK = 0
    OUT_OF_BOUNDS = 1  #: a variable non-finite or outside Table 3
    T1_NOT_BEFORE_TB = 2  #: t_1 >= t_b: no second burn
    NO_FLOW = 3  #: tank pressure below the head pressure (Eq. 2 has no root)
    OUTSIDE_TABLE = 4  #: p_c or O/F outside the CEA table
    J0_TOO_LARGE = 5  #: A_t/A_p at ignition >= 0.5 (Sec. 2.1)
    EXIT_WIDER_THAN_CASE = 6  #: D_e > D_c (Sec. 2.1)
    NONFINITE = 7  #: a non-finite quantity appeared
    NONPOSITIVE = 8  #: a mass, length or flow came out <= 0


MOTOR_REASON_TEXT = {
    MotorReason.OK: "motor OK",
    MotorReason.OUT_OF_BOUNDS: "a design variable is outside its Table 3 bounds or not finite",
    MotorReason.T1_NOT_BEFORE_TB: "first burn t_1 is not shorter than the total burn time t_b",
    MotorReason.NO_FLOW: "tank pressure falls below the head-end pressure: no oxidizer flow",
    MotorReason.OUTSIDE_TABLE: "chamber pressure or O/F leaves the CEA propellant table",
    MotorReason.J0_TOO_LARGE: "throat-to-port area ratio J_0 >= 0.5 at ignition",
    MotorReason.EXIT_WIDER_THAN_CASE: "nozzle exit diameter D_e exceeds the case diameter D_c",
    MotorReason.NONFINITE: "a non-finite number appeared in the motor model",
    MotorReason.NONPOSITIVE: "a mass, length or flow is not positive",
}


@dataclass
class MotorResult:
    """Everything the motor model computes for N designs (SI units)."""

    propellant: str
    x: np.ndarray  #: (N, 16) designs evaluated
    ballistics: bl.BallisticsResult
    structure: StructureResult
    m_0: np.ndarray  #: lift-off mass incl. payload [kg]
    m_f: np.ndarray  #: m_u + m_s [kg]
    table7: dict  #: F_max [N], OF_avg, p_c_avg [Pa], r_dot_avg [m/s], Isp_avg [s], I_tot [N s]
    reason: np.ndarray  #: (N,) MotorReason codes
    payload: float = 500.0
    settings: dict = field(default_factory=dict)

    @property
    def n(self) -> int:
        return self.x.shape[0]

    def report(self, i: int = 0) -> dict:
        """The motor keys of the CLI's JSON report (docs/cli.md) for design ``i``."""
        s = self.structure
        out = {k: float(getattr(s, k)[i]) for k in (
            "m_ox", "m_fu", "m_c", "m_tk", "m_noz", "m_feed", "m_cont", "m_bed", "m_sh", "m_anc",
            "m_s", "m_prop", "L_tot", "D_tot", "k_s")}
        out.update({k: float(v[i]) for k, v in self.table7.items()})
        out["m_0"] = float(self.m_0[i])
        out["m_f"] = float(self.m_f[i])
        out["motor_reason"] = MotorReason(int(self.reason[i])).name
        return out

    def geometry(self, i: int = 0) -> RocketGeometry:
        """Axial layout of design ``i`` for drawing (model.geometry)."""
        d = {k: float(v[i]) for k, v in self.structure.dims.items()}
        st = StructureSettings()
        return build_layout(
            self.propellant,
            D_t0=d["D_t0"], D_e=d["D_e"], L_conv=d["L_conv"], L_div=d["L_div"], D_c=d["D_c"],
            delta_c=d["delta_c"], L_c=d["L_c"], L_g=d["L_g"], D_p0=d["D_p0"], D_p_end=d["D_p_end"],
            t_injector=st.injector_thickness, D_bed=d["D_bed"], L_bed=d["L_bed"], delta_bed=d["delta_bed"],
            D_tk=d["D_tk"], delta_tk=d["delta_tk"], L_tk_cyl=d["L_tk_cyl"], h_dome=d["h_dome"],
            ancillary_length_fraction=st.ancillary_fraction,
        )


def _simpson_weights(K: int) -> np.ndarray:
    """Composite Simpson weights on K (even) uniform intervals of unit length
    (trapezoid weights for odd K)."""
    w = np.ones(K + 1)
    if K % 2:
        w[0] = w[-1] = 0.5
        return w
    w[1:-1:2] = 4.0
    w[2:-1:2] = 2.0
    return w / 3.0


def time_integral(burn: bl.BurnHistory, values: np.ndarray) -> np.ndarray:
    """Integral over one burn of a (N, K+1) history.

    The grid is uniform in u with t = T ((1+c)^u - 1)/c (model.ballistics.grid_times),
    so the integral is Simpson's rule in u of values * dt/du, dt/du = ln(1+c) (t + T/c)
    (= T for the uniform grid).
    """
    K = values.shape[1] - 1
    T = burn.duration[:, None]
    c = burn.stretch[:, None]
    with np.errstate(all="ignore"):
        jac = np.where(c > 1e-12, np.log1p(c) * (burn.t + T / np.where(c > 1e-12, c, 1.0)), T)
    return (values * jac) @ _simpson_weights(K) / K


def evaluate_motor(
    x,
    propellant: str,
    *,
    payload: float = 500.0,
    ballistics_settings: bl.BallisticsSettings = bl.BallisticsSettings(),
    structure_settings: StructureSettings = StructureSettings(),
) -> MotorResult:
    """Motor model for N designs; never raises on a bad row (see ``reason``).

    Parameters
    ----------
    x : (N, 16) array in :data:`model.design.DESIGN_SPACE` order (or (16,)).
    propellant : "lox-wax" or "h2o2-hdpe".
    """
    prop = get_propellant(propellant)
    table = load_table(prop.name)
    x = np.atleast_2d(np.array(x, dtype=float))
    if x.shape[1] != len(DESIGN_SPACE):
        raise ValueError(f"design array has {x.shape[1]} columns; expected {len(DESIGN_SPACE)}")
    N = x.shape[0]
    reason = np.zeros(N, dtype=np.int64)

    def mark(mask, code):
        nonlocal reason
        reason = np.where((reason == 0) & mask, int(code), reason)

    bad = DESIGN_SPACE.out_of_bounds(x, prop.name)
    mark(bad, MotorReason.OUT_OF_BOUNDS)
    # Out-of-bounds rows are replaced by the centre of the box so the arithmetic stays finite.
    lo, hi = DESIGN_SPACE.bounds(prop.name)
    xs = np.where(bad[:, None], 0.5 * (lo + hi), x)
    col = {n: np.ascontiguousarray(DESIGN_SPACE.column(xs, n)) for n in DESIGN_SPACE.names}
    mark(col["t_1"] >= col["t_b"], MotorReason.T1_NOT_BEFORE_TB)

    with np.errstate(all="ignore"):
        b = bl.simulate(prop, table, col, ballistics_settings)
        b1, b2 = b.burn1, b.burn2
        mark((b.flags & bl.NO_FLOW) != 0, MotorReason.NO_FLOW)
        mark((b.flags & bl.OUTSIDE_TABLE) != 0, MotorReason.OUTSIDE_TABLE)
        mark(b.J0 >= 0.5, MotorReason.J0_TOO_LARGE)
        st = size(
            prop,
            L_g=col["L_g"], D_p0=col["D_p0"], D_t0=col["D_t0"], eps_0=col["eps_0"],
            D_p_end=b2.D_p[:, -1],
            m_ox_burned=b1.m_ox[:, -1] + b2.m_ox[:, -1],
            p_h_max=np.maximum(b1.p_h.max(axis=1), b2.p_h.max(axis=1)),
            p_tk_max=np.maximum(b1.p_tk, b2.p_tk),
            mdot_ox_max=np.maximum(b1.mdot_ox.max(axis=1), b2.mdot_ox.max(axis=1)),
            settings=structure_settings,
        )
        mark(st.dims["D_e"] > st.dims["D_c"], MotorReason.EXIT_WIDER_THAN_CASE)
        # Table 7: averages over the total burning time (both burns)
        t_b = b1.duration + b2.duration

        def avg(name):
            return (time_integral(b1, getattr(b1, name)) + time_integral(b2, getattr(b2, name))) / t_b

        I_tot = time_integral(b1, b1.thrust) + time_integral(b2, b2.thrust)
        table7 = {
            "F_max": np.maximum(b1.thrust.max(axis=1), b2.thrust.max(axis=1)),
            "OF_avg": avg("of"),
            "p_c_avg": avg("p_c"),
            "r_dot_avg": avg("r_dot"),
            "Isp_avg": avg("isp"),
            "I_tot": I_tot,
        }
        m_0 = payload + st.m_s + st.m_prop
        m_f = payload + st.m_s
        finite = np.isfinite(m_0) & np.isfinite(I_tot) & np.isfinite(st.L_tot) & ((b.flags & bl.NONFINITE) == 0)
        mark(~finite, MotorReason.NONFINITE)
        positive = (st.m_prop > 0) & (st.m_s > 0) & (b1.mdot_ox.min(axis=1) > 0) & (b2.mdot_ox.min(axis=1) > 0)
        mark(~positive, MotorReason.NONPOSITIVE)
    return MotorResult(
        propellant=prop.name, x=x, ballistics=b, structure=st, m_0=m_0, m_f=m_f, table7=table7,
        reason=reason, payload=payload,
    )


def evaluate_motor_design(design: Design, **kwargs) -> MotorResult:
    """Validated single-design entry point: ValueError names a bad variable (Table 3)."""
    design.validate()
    return evaluate_motor(design.to_array()[None, :], design.propellant, **kwargs)
