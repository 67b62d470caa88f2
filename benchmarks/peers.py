"""The peers of `make bench`: what a competent user would run instead of impactdamper.

- numbalsoda (DOP853 or LSODA, compiled C/Fortran) driven from a numba loop that looks for wall
  crossings on the output grid and locates each by Newton iterations of short re-integrations;
- solve_ivp (DOP853) with terminal events, the loop a user writes in Python;
- the C build of the project's DP5(4) scheme (dp54_events.c; model.h from derivation/model.py).

Each takes a Case (runtime/simulate.prepare) and returns (x1 samples of the measured window, final
state, impacts, ok). The right-hand side and the impact law are the project's generated kernels
(one place per fact); only the event handling is the peer's.
"""
from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path

import numba
import numpy as np
import sympy as sp

from impactdamper.derivation import model
from impactdamper.generated import oscillator as osc

HERE = Path(__file__).resolve().parent
EVENT_TOL = 1e-12  # in tau, as the project's integrators

try:  # optional: `pip install impactdamper[bench]` (make bench installs it)
    import numbalsoda
    from numbalsoda import lsoda_sig
except ImportError:  # pragma: no cover - reported as missing in RESULTS.md
    numbalsoda = None

if numbalsoda is not None:
    @numba.cfunc(lsoda_sig)
    def _free_rhs(t, u, du, p):
        r = osc.free_flight_rhs(u[0], u[1], u[2], u[3], p[0], p[1], p[2])
        du[0] = r[0]
        du[1] = r[1]
        du[2] = r[2]
        du[3] = r[3]

    RHS_ADDRESS = _free_rhs.address
    _dop853 = numbalsoda.dop853
    _lsoda = numbalsoda.lsoda

    @numba.njit
    def _solve(solver, fptr, y, te, data, rtol, atol):
        if solver == 0:
            return _dop853(fptr, y, te, data, rtol, atol, 10**7)
        return _lsoda(fptr, y, te, data, rtol, atol, 10**7)

    @numba.njit
    def _gap(wall, y, d0):
        g = osc.wall_gaps(y[0], y[2], d0)
        return g[0] if wall == 1 else g[1]

    @numba.njit
    def numbalsoda_events(solver, fptr, y0, T, t0, dt, n, par, rtol, atol, chunk, max_events):
        """Integrate over `chunk` output-grid intervals per call; at the first grid point past a wall,
        Newton on the crossing time (gap / closing speed) with short re-integrations from the last
        point before it, then the impact law and a restart. Returns (x1 samples, state, impacts, ok)."""
        data = par[:3].copy()
        d0 = par[3]
        samples = np.full(n, np.nan)
        y = y0.copy()
        t = 0.0
        nev = 0
        te = np.empty(chunk + 1)
        two = np.empty(2)
        while t < T - 1e-12:
            k0 = int(np.floor(t / dt + 1e-9)) + 1
            m = 0
            te[0] = t
            while m < chunk:
                tk = k0 * dt + m * dt
                if tk >= T:
                    te[m + 1] = T
                    m += 1
                    break
                te[m + 1] = tk
                m += 1
            us, ok = _solve(solver, fptr, y, te[:m + 1], data, rtol, atol)
            if not ok:
                return samples, y, nev, False
            hit, wall = -1, 0
            for j in range(1, m + 1):
                if _gap(1, us[j], d0) < 0.0:
                    hit, wall = j, 1
                    break
                if _gap(-1, us[j], d0) < 0.0:
                    hit, wall = j, -1
                    break
                ks = int(round((te[j] - t0) / dt))
                if te[j] >= t0 - 1e-9 and 0 <= ks < n and abs(t0 + ks * dt - te[j]) < 1e-9:
                    samples[ks] = us[j, 0]
            if hit < 0:
                t = te[m]
                y = us[m].copy()
                continue
            # Newton on the crossing time from the last state before it (kept inside the bracket)
            ta = te[hit - 1]
            ya = us[hit - 1].copy()
            lo, hi = 0.0, te[hit] - ta
            d = 0.5 * hi
            yb = us[hit].copy()
            for _ in range(60):
                two[0], two[1] = ta, ta + d
                ub, ok = _solve(solver, fptr, ya, two, data, rtol, atol)
                if not ok:
                    return samples, y, nev, False
                yb = ub[1].copy()
                g = _gap(wall, yb, d0)
                rate = (yb[1] - yb[3]) if wall == 1 else (yb[3] - yb[1])
                if g < 0.0:
                    hi = d
                else:
                    lo = d
                dn = d - g / rate if rate != 0.0 else 0.5 * (lo + hi)
                if not (lo < dn < hi):
                    dn = 0.5 * (lo + hi)
                if abs(dn - d) < EVENT_TOL or hi - lo < EVENT_TOL:
                    break
                d = dn
            t = ta + d
            y = yb
            y[2] = y[0] + d0 if wall == 1 else y[0] - d0
            post = osc.impact_map(y[1], y[3], par[4], par[5])
            y[1], y[3] = post[0], post[1]
            nev += 1
            if nev >= max_events or abs(y[1] - y[3]) < 1e-6:
                return samples, y, nev, False  # chatter: this loop has no carried mode
        return samples, y, nev, True


def run_numbalsoda(case, solver, rtol, atol, chunk, T=None):
    """solver 0: DOP853, 1: LSODA. T: stop early (the accuracy check), samples then meaningless."""
    c = case
    return numbalsoda_events(solver, RHS_ADDRESS, c.y0, c.T if T is None else T, c.t0, c.dt, c.n,
                             np.array(c.params.kernel_args, float), rtol, atol, chunk, c.max_events)


# --- solve_ivp: terminal events at the walls, the impact law applied, restart --------------------
def run_solve_ivp(case, rtol, atol, T=None, method="DOP853"):
    from scipy.integrate import solve_ivp

    c = case
    al, be, ga, d0, rm, chi = c.params.kernel_args
    T = c.T if T is None else T

    def f(t, y):
        return osc.free_flight_rhs.py_func(y[0], y[1], y[2], y[3], al, be, ga)

    def right(t, y):
        return d0 + y[0] - y[2]

    def left(t, y):
        return d0 - y[0] + y[2]

    right.terminal = left.terminal = True
    right.direction = left.direction = -1
    ts = c.t0 + c.dt * np.arange(c.n)
    xs = np.full(c.n, np.nan)
    t, y = 0.0, c.y0.copy()
    n_imp = 0
    while t < T - 1e-12:
        sol = solve_ivp(f, (t, T), y, method=method, events=[right, left], rtol=rtol, atol=atol, dense_output=True)
        sel = (ts >= sol.t[0]) & (ts <= sol.t[-1])
        if sel.any():
            xs[sel] = sol.sol(ts[sel])[0]
        t, y = sol.t[-1], sol.y[:, -1].copy()
        if sol.status == 1:
            wall = 1 if len(sol.t_events[0]) else -1
            y[2] = y[0] + d0 if wall == 1 else y[0] - d0
            y[1], y[3] = osc.impact_map.py_func(y[1], y[3], rm, chi)
            n_imp += 1
            if abs(y[1] - y[3]) < 1e-6:
                return xs, y, n_imp, False
        elif sol.status < 0:
            return xs, y, n_imp, False
    return xs, y, n_imp, True


# --- the C reference ----------------------------------------------------------------------------
def _c(expr):
    """C code with small integer powers of a variable as products (as the numba printer writes them):
    pow() would make the reference slower than the compiled limit it stands for."""
    code = sp.ccode(sp.sympify(expr))
    return re.sub(r"pow\((\w+), ([2-5])\)", lambda m: "(" + "*".join([m.group(1)] * int(m.group(2))) + ")", code)


def emit_model_header(path):
    """model.h from derivation/model.py with SymPy's C printer: the same physics, in C."""
    unpack = ("    " + " ".join(f"const double {s} = y[{i}];" for i, s in enumerate(model.STATE)) + "\n    "
              + " ".join(f"const double {s} = par[{i}];" for i, s in enumerate(model.PARAMS))
              + "\n    (void)x1; (void)y1; (void)x2; (void)y2; (void)alpha; (void)beta; (void)gamma; (void)d0; "
                "(void)rm; (void)chi;")

    def body(exprs):
        return unpack + "\n" + "\n".join(f"    out[{i}] = {_c(e)};" for i, e in enumerate(exprs))

    pre_p, pre_s = sp.symbols("pre_p pre_s")
    imp = [e.subs({pre_p: sp.Symbol("pp"), pre_s: sp.Symbol("ps")}) for e in model.impact_map(pre_p, pre_s)]
    src = ["/* generated by benchmarks/peers.py from derivation/model.py; do not edit */", "#include <math.h>",
           "static void free_flight_rhs(const double *y, const double *par, double *out) {",
           body(model.free_flight_rhs()), "}",
           "static void carried_rhs(const double *y, const double *par, double *out) {",
           body(model.carried_rhs()), "}",
           "static void wall_gaps(const double *y, const double *par, double *out) {",
           body(model.wall_gaps()), "}",
           "static double carried_contact_force(const double *y, const double *par) {", unpack,
           f"    return {_c(model.carried_contact_force())};", "}",
           "static void impact_map(double pp, double ps, const double *par, double *out) {",
           "    const double rm = par[4], chi = par[5];",
           "\n".join(f"    out[{i}] = {_c(e)};" for i, e in enumerate(imp)), "}"]
    path.write_text("\n".join(src) + "\n")


def build_c(tmp):
    cc = shutil.which("cc") or shutil.which("gcc")
    if not cc:
        return None
    emit_model_header(tmp / "model.h")
    exe = tmp / "dp54_events"
    subprocess.run([cc, "-O3", "-o", str(exe), str(HERE / "dp54_events.c"), f"-I{tmp}", "-lm"], check=True)
    return exe


def run_c(exe, cases, rtol, atol, T=None):
    """One process for all cases; per case (x1 amplitude, final state, impacts, ok, seconds), the
    seconds measured inside the program around the integration alone."""
    lines = []
    for c in cases:
        al, be, ga, d0, rm, chi = c.params.kernel_args
        lines.append(" ".join(repr(float(v)) for v in c.y0) + f" {c.mode} " +
                     " ".join(repr(float(v)) for v in (al, be, ga, d0, rm, chi, c.T if T is None else T, c.t0, c.dt))
                     + f" {c.n} {rtol!r} {atol!r} {c.max_events}")
    out = subprocess.run([str(exe)], input="\n".join(lines) + "\n", capture_output=True, text=True, check=True)
    rows = []
    for r in out.stdout.strip().splitlines()[:-1]:
        v = r.split()
        rows.append((float(v[0]), np.array([float(x) for x in v[5:9]]), int(v[1]), int(v[3]) == 0, float(v[4])))
    return rows
