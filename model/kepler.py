"""Exact two-body (Kepler) motion about a spherical Moon, vectorised over N states.

Used for the coast arc of the ascent (paper Sec. 3.2: "following a coasting phase of
duration t_co"); during the coast only Eq. 27 acts, so the motion is a conic and has
a closed-form solution.  The propagation uses the universal-variable formulation
(Bate, Mueller & White 1971, Sec. 4.4; Vallado 2013, Alg. 8) with Stumpff functions
C(z), S(z), so one code path handles ellipses, parabolas, hyperbolas and dt = 0.
The universal Kepler equation is solved with the Laguerre-Conway iteration
(Conway 1986, "An improved algorithm due to Laguerre for the solution of Kepler's
equation"), which converges from a crude start for every conic.

Shapes: ``r`` and ``v`` are (N, 3) [m], [m/s]; ``dt`` is scalar or (N,) [s];
``mu`` is [m^3/s^2].  Nothing here knows about rockets.
"""
from __future__ import annotations

import numpy as np

#: |z| below which C(z), S(z) are evaluated from their Taylor series (no cancellation).
_SERIES_Z = 1.0
#: Terms of the series: |z|^12 / 26! < 1e-26 for |z| < 1.
_SERIES_TERMS = 12
#: Cap on sqrt(-z) for hyperbolic arguments: cosh(700) is near the float limit.
_SQRT_Z_MAX = 700.0


def stumpff(z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Stumpff functions C(z) = sum (-z)^k/(2k+2)!, S(z) = sum (-z)^k/(2k+3)!.

    Closed forms for |z| >= 1 (trigonometric for z > 0, hyperbolic for z < 0, written
    with half-angle sines so that C has no cancellation), series below.
    """
    z = np.asarray(z, dtype=float)
    C = np.empty_like(z)
    S = np.empty_like(z)
    small = np.abs(z) < _SERIES_Z
    pos = (z >= _SERIES_Z)
    neg = (z <= -_SERIES_Z)
    if small.any():
        zs = z[small]
        c_term = np.full_like(zs, 0.5)  # 1/2!
        s_term = np.full_like(zs, 1.0 / 6.0)  # 1/3!
        c_sum = c_term.copy()
        s_sum = s_term.copy()
        for k in range(1, _SERIES_TERMS):
            c_term = c_term * (-zs) / ((2 * k + 1) * (2 * k + 2))
            s_term = s_term * (-zs) / ((2 * k + 2) * (2 * k + 3))
            c_sum += c_term
            s_sum += s_term
        C[small] = c_sum
        S[small] = s_sum
    if pos.any():
        sz = np.sqrt(z[pos])
        C[pos] = 2.0 * np.sin(0.5 * sz) ** 2 / z[pos]
        S[pos] = (sz - np.sin(sz)) / sz**3
    if neg.any():
        sz = np.minimum(np.sqrt(-z[neg]), _SQRT_Z_MAX)
        C[neg] = 2.0 * np.sinh(0.5 * sz) ** 2 / sz**2
        S[neg] = (np.sinh(sz) - sz) / sz**3
    return C, S


def _as_states(r, v) -> tuple[np.ndarray, np.ndarray]:
    r = np.asarray(r, dtype=float)
    v = np.asarray(v, dtype=float)
    if r.shape != v.shape or r.shape[-1] != 3:
        raise ValueError(f"r and v must both have shape (N, 3); got r {r.shape}, v {v.shape}")
    return r, v


def propagate(r, v, dt, mu: float, max_iter: int = 60, tol: float = 1e-14) -> tuple[np.ndarray, np.ndarray]:
    """State after ``dt`` seconds of two-body motion (exact up to round-off).

    Parameters
    ----------
    r, v : (N, 3) or (3,) arrays
        Initial position [m] and velocity [m/s] in an inertial frame centred on the body.
    dt : float or (N,) array
        Time of flight [s]; may be zero or negative (backward propagation).
    mu : float
        Gravitational parameter [m^3/s^2].

    Returns
    -------
    r1, v1 : arrays of the shape of ``r``

    Notes
    -----
    Universal variable chi with z = alpha chi^2, alpha = 2/r0 - v0^2/mu = 1/a:
    sqrt(mu) dt = sigma0 chi^2 C + (1 - alpha r0) chi^3 S + r0 chi, sigma0 = r0.v0/sqrt(mu).
    Solved by Laguerre-Conway (n = 5); then the Lagrange coefficients f, g, fdot, gdot.
    Rows whose input is not finite give non-finite output; no exception is raised.
    """
    r, v = _as_states(r, v)
    single = r.ndim == 1
    r2d = np.atleast_2d(r)
    v2d = np.atleast_2d(v)
    n = r2d.shape[0]
    dt = np.broadcast_to(np.asarray(dt, dtype=float), (n,)).copy()
    sqmu = np.sqrt(mu)
    with np.errstate(all="ignore"):
        r0 = np.sqrt(np.einsum("ij,ij->i", r2d, r2d))
        v02 = np.einsum("ij,ij->i", v2d, v2d)
        sigma0 = np.einsum("ij,ij->i", r2d, v2d) / sqmu
        alpha = 2.0 / r0 - v02 / mu
        beta = 1.0 - alpha * r0
        target = sqmu * dt
        # Start: mean-motion estimate for ellipses (multi-revolution safe), the
        # straight-line estimate otherwise (Vallado 2013, Alg. 8 uses the same idea).
        chi = np.where(alpha > 1e-3 / r0, target * alpha, target / r0)
        nl = 5.0
        # Rows stop moving once converged, so a row's result never depends on the other
        # rows of the batch (chunked and whole-batch evaluation agree bit for bit).
        active = np.ones(chi.shape, dtype=bool)
        for _ in range(max_iter):
            z = alpha * chi * chi
            C, S = stumpff(z)
            F = sigma0 * chi * chi * C + beta * chi**3 * S + r0 * chi - target
            dF = sigma0 * chi * (1.0 - z * S) + beta * chi * chi * C + r0
            ddF = sigma0 * (1.0 - z * C) + beta * chi * (1.0 - z * S)
            disc = np.sqrt(np.abs((nl - 1.0) ** 2 * dF * dF - nl * (nl - 1.0) * F * ddF))
            denom = dF + np.copysign(disc, dF)
            step = np.where(active & (denom != 0.0), nl * F / denom, 0.0)
            chi = chi - step
            done = (np.abs(step) <= tol * (np.abs(chi) + 1.0)) | ~np.isfinite(step)
            active &= ~done
            if not active.any():
                break
        z = alpha * chi * chi
        C, S = stumpff(z)
        f = 1.0 - chi * chi * C / r0
        g = dt - chi**3 * S / sqmu
        r1 = f[:, None] * r2d + g[:, None] * v2d
        rn = np.sqrt(np.einsum("ij,ij->i", r1, r1))
        fdot = sqmu * chi * (z * S - 1.0) / (rn * r0)
        gdot = 1.0 - chi * chi * C / rn
        v1 = fdot[:, None] * r2d + gdot[:, None] * v2d
    if single:
        return r1[0], v1[0]
    return r1, v1


def conic(r, v, mu: float) -> dict[str, np.ndarray]:
    """Osculating conic of each state (all (N,) arrays).

    Keys: ``energy`` [J/kg] v^2/2 - mu/r; ``h`` [m^2/s] |r x v|; ``p`` [m] semi-latus
    rectum h^2/mu; ``e`` eccentricity; ``r_periapsis`` p/(1+e) [m]; ``r_apoapsis``
    p/(1-e) [m] (``inf`` for e >= 1); ``inclination`` [rad] angle between r x v and
    +z (the body's rotation axis).
    """
    r, v = _as_states(r, v)
    r2d = np.atleast_2d(r)
    v2d = np.atleast_2d(v)
    with np.errstate(all="ignore"):
        rn = np.sqrt(np.einsum("ij,ij->i", r2d, r2d))
        v2 = np.einsum("ij,ij->i", v2d, v2d)
        hvec = np.cross(r2d, v2d)
        h = np.sqrt(np.einsum("ij,ij->i", hvec, hvec))
        energy = 0.5 * v2 - mu / rn
        p = h * h / mu
        e = np.sqrt(np.maximum(1.0 + 2.0 * energy * p / mu, 0.0))
        r_p = p / (1.0 + e)
        r_a = np.where(e < 1.0, p / (1.0 - e), np.inf)
        inc = np.arccos(np.clip(hvec[:, 2] / h, -1.0, 1.0))
    return {"energy": energy, "h": h, "p": p, "e": e, "r_periapsis": r_p, "r_apoapsis": r_a,
            "inclination": inc}


def min_radius_during(r, v, dt, mu: float) -> np.ndarray:
    """Smallest distance from the centre reached during [0, dt] (dt >= 0), (N,) [m].

    A conic has one periapsis per revolution, so the minimum over the arc is min(r(0),
    r(dt)) unless a periapsis passage falls inside the interval, in which case it is
    r_periapsis.  The time to the next periapsis comes from the mean anomaly
    (elliptic: M = E - e sin E; hyperbolic: M = e sinh H - H, a passage only if the
    body is approaching).  For a near-parabolic state the test is conservative: a
    passage is assumed whenever r . v < 0.
    """
    r, v = _as_states(r, v)
    r2d = np.atleast_2d(r)
    v2d = np.atleast_2d(v)
    n = r2d.shape[0]
    dt = np.broadcast_to(np.asarray(dt, dtype=float), (n,))
    el = conic(r2d, v2d, mu)
    r1, _ = propagate(r2d, v2d, dt, mu)
    with np.errstate(all="ignore"):
        rn = np.sqrt(np.einsum("ij,ij->i", r2d, r2d))
        rv = np.einsum("ij,ij->i", r2d, v2d)
        r1n = np.sqrt(np.einsum("ij,ij->i", r1, r1))
        e = el["e"]
        alpha = -2.0 * el["energy"] / mu  # 1/a
        ell = alpha * rn > 1e-9
        hyp = alpha * rn < -1e-9
        passage = rv < 0.0  # near-parabolic fallback
        # ellipse
        a = 1.0 / alpha
        sqmua = np.sqrt(np.abs(mu * a))
        E = np.arctan2(rv / sqmua, 1.0 - rn * alpha)
        M = E - (rv / sqmua)  # e sin E = r.v / sqrt(mu a)
        nmot = np.sqrt(mu * np.abs(alpha) ** 3)
        t_peri_ell = np.mod(-M, 2.0 * np.pi) / nmot
        # hyperbola: e sinh H = r.v / sqrt(-mu a)
        Hh = np.arcsinh(rv / (sqmua * np.maximum(e, 1e-300)))
        Mh = rv / sqmua - Hh
        t_peri_hyp = np.where(Mh < 0.0, -Mh / nmot, np.inf)
        passage = np.where(ell, t_peri_ell <= dt, passage)
        passage = np.where(hyp, t_peri_hyp <= dt, passage)
        out = np.minimum(rn, r1n)
        out = np.where(passage, np.minimum(out, el["r_periapsis"]), out)
    return out
