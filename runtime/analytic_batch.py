"""Many two-impact periodic solutions in one compiled call: continuation along a list of parameter sets.

`solve_continuation(PAR, y0)` solves the 3-equation system of runtime/analytic.py (generated
residual and Jacobian, generated/periodic.py) for each row of PAR, each from the previous row's
solution, by Newton with step halving and an explicit 3 x 3 solve, and applies the validity checks
of analytic.check_solution in compiled form (same conditions, same 400-point clearance test, with
the damped oscillation stepped by a complex rotation instead of exp/cos/sin at every point).
For `solve`'s full report on one case (problems in words, cold starts) use analytic.solve.
All quantities non-dimensional.
"""
from __future__ import annotations

import math

import numba
import numpy as np

from ..generated import periodic as gen_per
from .analytic import RESIDUAL_TOL

# indices into recover_unknowns' output (derivation/periodic.RECOVERED; checked by a test)
C1, D1, C2, D2, RHO1, RHO2, V1, V2, X_TAU1, Q_TAU1, P_TAU1, P_0, Q_T, X_T = range(14)
N_RECOVERED = 14
CLEARANCE_POINTS = 400  # as analytic._piecewise_motion


@numba.njit(cache=True)
def _norm3(r):
    return math.sqrt(r[0] * r[0] + r[1] * r[1] + r[2] * r[2])


@numba.njit(cache=True)
def newton3(y, par, tol, max_iter, r, J):
    """Damped Newton in place on y (3,): True when |residual| < tol. r (3,), J (3, 3): work arrays."""
    a, b, c = y[0], y[1], y[2]
    gen_per.periodic_residual(a, b, c, par[0], par[1], par[2], par[3], par[4], par[5], r)
    norm = _norm3(r)
    for _ in range(max_iter):
        if not np.isfinite(norm):
            return False
        if norm < tol:
            y[0], y[1], y[2] = a, b, c
            return True
        gen_per.periodic_jacobian(a, b, c, par[0], par[1], par[2], par[3], par[4], par[5], J)
        # Cramer's rule for J s = -r
        m00, m01, m02 = J[0, 0], J[0, 1], J[0, 2]
        m10, m11, m12 = J[1, 0], J[1, 1], J[1, 2]
        m20, m21, m22 = J[2, 0], J[2, 1], J[2, 2]
        c00 = m11 * m22 - m12 * m21
        c01 = m12 * m20 - m10 * m22
        c02 = m10 * m21 - m11 * m20
        det = m00 * c00 + m01 * c01 + m02 * c02
        if not (np.isfinite(det) and det != 0.0):
            return False
        r0, r1, r2 = -r[0], -r[1], -r[2]
        s0 = (r0 * c00 + r1 * (m02 * m21 - m01 * m22) + r2 * (m01 * m12 - m02 * m11)) / det
        s1 = (r0 * c01 + r1 * (m00 * m22 - m02 * m20) + r2 * (m02 * m10 - m00 * m12)) / det
        s2 = (r0 * c02 + r1 * (m01 * m20 - m00 * m21) + r2 * (m00 * m11 - m01 * m10)) / det
        lam = 1.0
        improved = False
        for _ in range(12):  # halve the step until the residual falls
            at, bt, ct = a + lam * s0, b + lam * s1, c + lam * s2
            gen_per.periodic_residual(at, bt, ct, par[0], par[1], par[2], par[3], par[4], par[5], r)
            nt = _norm3(r)
            if np.isfinite(nt) and nt < norm:
                a, b, c, norm, improved = at, bt, ct, nt, True
                break
            lam *= 0.5
        if not improved:
            return False
    y[0], y[1], y[2] = a, b, c
    return norm < tol


@numba.njit(cache=True)
def _worst_gap(c, d, rho, t_start, t_span, x2_start, v, n):
    """max |x1 - x2| at the n - 2 interior points of [t_start, t_start + t_span], where
    x1 = exp(-rho t)(c cos wt + d sin wt) (absolute t) and x2 = x2_start + v (t - t_start)."""
    w = math.sqrt(1.0 - rho * rho)
    dt = t_span / (n - 1)
    step = complex(math.exp(-rho * dt) * math.cos(w * dt), math.exp(-rho * dt) * math.sin(w * dt))
    t1 = t_start + dt
    z = complex(math.exp(-rho * t1) * math.cos(w * t1), math.exp(-rho * t1) * math.sin(w * t1))
    cd = complex(c, -d)
    worst = 0.0
    for k in range(1, n - 1):
        x1 = (cd * z).real
        worst = max(worst, abs(x1 - (x2_start + v * k * dt)))
        z *= step
    return worst


@numba.njit(cache=True)
def is_valid(y, un, d0):
    """The conditions of analytic.check_solution (True: a two-impact-per-cycle motion)."""
    a, om, t1 = y[0], y[1], y[2]
    if not (a > 0 and om > 0):
        return False
    T = 2 * math.pi / om
    if not (0 < t1 < T):
        return False
    if not (un[V1] < 0 < un[V2]):
        return False
    if not (abs(un[RHO1]) < 1 and abs(un[RHO2]) < 1):
        return False
    if not (un[Q_TAU1] - un[V1] > 0 and un[V2] - un[Q_T] > 0):
        return False
    wd = math.sqrt(1 - min(1.0, 0.5 * (un[RHO1] ** 2 + un[RHO2] ** 2)))
    if round(wd / om) != 1:
        return False
    n = CLEARANCE_POINTS
    worst = max(_worst_gap(un[C1], un[D1], un[RHO1], 0.0, t1, un[C1] + d0, un[V1], n),
                _worst_gap(un[C2], un[D2], un[RHO2], t1, T - t1, un[X_TAU1] - d0, un[V2], n))
    return worst < d0 * (1 + 1e-9)


@numba.njit(cache=True)
def solve_continuation(PAR, y0, tol=RESIDUAL_TOL * 0.1, max_iter=30):
    """Rows of PAR (N x 6: alpha, beta, gamma, d0, rm, chi) solved in order, each from the last valid
    solution (the first from y0 = (a, Omega, tau1)). Returns (Y (N x 3), ok (N,): converged and valid)."""
    N = PAR.shape[0]
    Y = np.full((N, 3), np.nan)
    ok = np.zeros(N, dtype=np.bool_)
    y = np.empty(3)
    start = y0.copy()
    r = np.empty(3)
    J = np.empty((3, 3))
    un = np.empty(N_RECOVERED)
    for i in range(N):
        y[:] = start
        par = PAR[i]
        if newton3(y, par, tol, max_iter, r, J):
            Y[i] = y
            gen_per.recover_unknowns(y[0], y[1], y[2], par[0], par[1], par[2], par[3], par[4], par[5], un)
            if is_valid(y, un, par[3]):
                ok[i] = True
                start[:] = y
    return Y, ok
