"""Lanes of cases: a structure-of-arrays prototype of the DOP853 step loop, for the benchmark only.

L cases advance together: every stage is a loop over the lanes (innermost, so that LLVM can
vectorize it), each lane with its own step size, acceptance and end time (a lane that has reached
its end keeps stepping with h = 0 and is masked out). What it leaves out: events. The prototype
integrates the primary without a damper (rm = 0, runtime.dop853's NO_DAMPER mode), so it measures
the step loop alone against the same loop in runtime/dop853.py, and checks that each lane's final
state is bit for bit the scalar integrator's (the same operations in the same order).
"""
from __future__ import annotations

import numba
import numpy as np
import scipy.integrate._ivp.dop853_coefficients as _co

from impactdamper.generated import oscillator as osc

A = np.ascontiguousarray(_co.A[:12, :12])
B = np.ascontiguousarray(_co.B)
E3 = np.ascontiguousarray(_co.E3)
E5 = np.ascontiguousarray(_co.E5)


@numba.njit(error_model="numpy")
def _rhs_lanes(xs, vs, par, Kx, Kv, row, L):
    for l in range(L):
        r = osc.free_flight_rhs(xs[l], vs[l], 0.0, 0.0, par[l, 0], par[l, 1], par[l, 2])
        Kx[row, l] = r[0]
        Kv[row, l] = r[1]


@numba.njit(error_model="numpy")
def integrate_lanes(X0, V0, par, t_end, rtol, atol, max_step):
    """Lanes = rows of X0, V0, par. Returns final (x, v), steps per lane."""
    L = X0.shape[0]
    x = X0.copy()
    v = V0.copy()
    t = np.zeros(L)
    h = np.full(L, min(0.05, max_step))
    Kx = np.zeros((13, L))
    Kv = np.zeros((13, L))
    xs = np.empty(L)
    vs = np.empty(L)
    xn = np.empty(L)
    vn = np.empty(L)
    err = np.empty(L)
    hs = np.empty(L)
    steps = np.zeros(L, dtype=np.int64)
    _rhs_lanes(x, v, par, Kx, Kv, 0, L)
    active = L
    while active > 0:
        for l in range(L):  # step size of each lane; 0 once it has arrived
            hs[l] = min(h[l], t_end - t[l], max_step) if t[l] < t_end else 0.0
        for s in range(1, 12):
            for l in range(L):
                xs[l] = 0.0
                vs[l] = 0.0
            for i in range(s):
                a = A[s, i]
                if a != 0.0:
                    for l in range(L):
                        xs[l] += a * Kx[i, l]
                        vs[l] += a * Kv[i, l]
            for l in range(L):
                xs[l] = x[l] + hs[l] * xs[l]
                vs[l] = v[l] + hs[l] * vs[l]
            _rhs_lanes(xs, vs, par, Kx, Kv, s, L)
        for l in range(L):
            xn[l] = 0.0
            vn[l] = 0.0
        for i in range(12):
            b = B[i]
            if b != 0.0:
                for l in range(L):
                    xn[l] += b * Kx[i, l]
                    vn[l] += b * Kv[i, l]
        for l in range(L):
            xn[l] = x[l] + hs[l] * xn[l]
            vn[l] = v[l] + hs[l] * vn[l]
        _rhs_lanes(xn, vn, par, Kx, Kv, 12, L)
        for l in range(L):
            e5x = e5v = e3x = e3v = 0.0
            first5 = first3 = True
            for i in range(13):
                if E5[i] != 0.0:
                    if first5:
                        e5x, e5v, first5 = E5[i] * Kx[i, l], E5[i] * Kv[i, l], False
                    else:
                        e5x += E5[i] * Kx[i, l]
                        e5v += E5[i] * Kv[i, l]
                if E3[i] != 0.0:
                    if first3:
                        e3x, e3v, first3 = E3[i] * Kx[i, l], E3[i] * Kv[i, l], False
                    else:
                        e3x += E3[i] * Kx[i, l]
                        e3v += E3[i] * Kv[i, l]
            sx = atol + rtol * max(abs(x[l]), abs(xn[l]))
            sv = atol + rtol * max(abs(v[l]), abs(vn[l]))
            e5 = (e5x / sx) ** 2 + (e5v / sv) ** 2
            e3 = (e3x / sx) ** 2 + (e3v / sv) ** 2
            err[l] = 0.0 if e5 == 0.0 and e3 == 0.0 else hs[l] * e5 / np.sqrt((e5 + 0.01 * e3) * 2.0)
        active = 0
        for l in range(L):
            if t[l] >= t_end:
                continue
            steps[l] += 1
            if not err[l] <= 1.0:
                h[l] = hs[l] * (max(0.2, 0.9 * err[l] ** -0.125) if np.isfinite(err[l]) else 0.2)
            else:
                t[l] += hs[l]
                x[l], v[l] = xn[l], vn[l]
                Kx[0, l], Kv[0, l] = Kx[12, l], Kv[12, l]
                h[l] = hs[l] * min(10.0, 0.9 * max(err[l], 1e-10) ** -0.125)
            if t[l] < t_end:
                active += 1
    return x, v, steps
