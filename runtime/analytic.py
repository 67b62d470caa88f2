"""The paper's analytical method at run time: eq. (11), and the two-impact periodic solution.

The 3-equation residual, its Jacobian and the recovery of the 8 eliminated unknowns are generated
kernels (generated/periodic.py); here they are solved, checked, and continued in d0: from a warm
guess by a compiled damped Newton iteration (falling back to scipy), from cold starts by
scipy.optimize.root (hybr). All quantities non-dimensional.
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field

import numba
import numpy as np

from ..derivation.names import RECOVERED
from ..generated import averaging as gen_avg
from ..generated import periodic as gen_per
from .params import Params

RESIDUAL_TOL = 1e-9


def limit_cycle(params: Params = Params()) -> dict:
    """Eq. (11): the averaged limit-cycle amplitude A1 and the first-order mean shift."""
    A1 = gen_avg.limit_cycle_amplitude(params.alpha, params.gamma)
    return {"A1": A1, "peak_to_peak": 2 * A1, "mean_shift": gen_avg.averaged_mean_shift(A1, params.beta)}


def residual(y, params: Params):
    out = np.empty(3)
    gen_per.periodic_residual(y[0], y[1], y[2], *params.kernel_args, out)
    return out


def jacobian(y, params: Params):
    out = np.empty((3, 3))
    gen_per.periodic_jacobian(y[0], y[1], y[2], *params.kernel_args, out)
    return out


def recover(y, params: Params) -> dict:
    out = np.empty(len(RECOVERED))
    gen_per.recover_unknowns(y[0], y[1], y[2], *params.kernel_args, out)
    return dict(zip(RECOVERED, out.tolist()))


@dataclass
class Solution:
    """A two-impact periodic solution and whether it is what it claims to be."""

    a: float
    Omega: float
    tau1: float
    Ac_over_Au: float
    rho1: float
    rho2: float
    v1: float
    v2: float
    c1: float
    d1: float
    c2: float
    d2: float
    converged: bool
    valid: bool
    residual_norm: float
    problems: list = field(default_factory=list)
    params: dict = field(default_factory=dict)
    branch: str = ""  # 'upper' (connected to the uncontrolled limit cycle), 'lower', or '' (not classified)

    @property
    def ok(self):
        return self.converged and self.valid

    def as_dict(self):
        return asdict(self)


def _piecewise_motion(y, un, n=400):
    """x1 and the secondary's x2 on both flights, from eq. (15) and constant secondary velocity."""
    a, Om, t1 = y
    T = 2 * math.pi / Om
    ta = np.linspace(0, t1, n)[1:-1]
    tb = np.linspace(t1, T, n)[1:-1]

    def x(c, d, rho, tt):
        w = math.sqrt(1 - rho * rho)
        return np.exp(-rho * tt) * (c * np.cos(w * tt) + d * np.sin(w * tt))

    xa = x(un["c1"], un["d1"], un["rho1"], ta)
    xb = x(un["c2"], un["d2"], un["rho2"], tb)
    return ta, xa, tb, xb


def check_solution(y, params: Params, un: dict) -> list:
    """Reasons the solution is not a two-impact-per-cycle motion (empty list: it is)."""
    a, Om, t1 = (float(v) for v in y)
    problems = []
    if not (a > 0 and Om > 0):
        problems.append(f"a = {a:.4g} and Omega = {Om:.4g} must be positive")
        return problems
    T = 2 * math.pi / Om
    if not 0 < t1 < T:
        problems.append(f"tau1 = {t1:.4g} outside (0, 2 pi/Omega = {T:.4g})")
    if not un["v1"] < 0 < un["v2"]:
        problems.append(f"need v1 < 0 < v2, got v1 = {un['v1']:.4g}, v2 = {un['v2']:.4g}")
    for r in ("rho1", "rho2"):
        if not abs(un[r]) < 1:
            problems.append(f"|{r}| = {abs(un[r]):.4g} >= 1 (no oscillatory piece)")
    if problems:
        return problems
    if not un["q_tau1"] - un["v1"] > 0:
        problems.append("the secondary does not approach the left wall at tau1 (relative velocity <= 0)")
    if not un["v2"] - un["q_T"] > 0:
        problems.append("the secondary does not approach the right wall at 2 pi/Omega")
    ta, xa, tb, xb = _piecewise_motion(y, un)
    # the single-harmonic picture (24) needs one primary oscillation per cycle; roots with
    # Omega ~ wd/2, wd/3, ... have several oscillations between impacts (sub-harmonic motions)
    wd = math.sqrt(1 - min(1.0, 0.5 * (un["rho1"] ** 2 + un["rho2"] ** 2)))
    if round(wd / Om) != 1:
        problems.append(f"Omega = {Om:.4g} holds {wd / Om:.2f} primary oscillations per cycle, not one")
    d0 = params.d0
    x2a = un["c1"] + d0 + un["v1"] * ta  # leaves the right wall at tau = 0
    x2b = un["x_tau1"] - d0 + un["v2"] * (tb - t1)  # leaves the left wall at tau1
    worst = max(np.max(np.abs(xa - x2a)), np.max(np.abs(xb - x2b)))
    if worst >= d0 * (1 + 1e-9):
        problems.append(f"the secondary leaves the clearance between impacts (|x1 - x2| reaches {worst:.4g} > d0 = {d0:.4g})")
    return problems


def _make_solution(y, params, converged, rnorm, extra_problems=()):
    un = recover(y, params)
    problems = list(extra_problems)
    if converged:
        problems += check_solution(y, params, un)
    A1 = limit_cycle(params)["A1"]
    return Solution(
        a=float(y[0]), Omega=float(y[1]), tau1=float(y[2]), Ac_over_Au=float(y[0]) / A1,
        rho1=un["rho1"], rho2=un["rho2"], v1=un["v1"], v2=un["v2"],
        c1=un["c1"], d1=un["d1"], c2=un["c2"], d2=un["d2"],
        converged=converged, valid=converged and not problems, residual_norm=rnorm,
        problems=problems, params=params.as_dict(),
    )


def _root(y0, params):
    from scipy.optimize import root  # here, not at the top: importing scipy.optimize costs ~0.3 s at start-up

    try:
        with np.errstate(all="ignore"):
            sol = root(lambda y: residual(y, params), np.asarray(y0, float), jac=lambda y: jacobian(y, params),
                       method="hybr", options={"xtol": 1e-12})
    except ZeroDivisionError:  # an iterate where the compiled residual divides by zero (e.g. Omega -> 0)
        return np.asarray(y0, float), False, math.inf, "the root finder stepped onto a singular point"
    y = sol.x
    try:
        rnorm = float(np.linalg.norm(residual(y, params))) if np.all(np.isfinite(y)) else math.inf
    except ZeroDivisionError:
        rnorm = math.inf
    converged = bool(np.isfinite(rnorm) and rnorm < RESIDUAL_TOL)
    return y, converged, rnorm, sol.message


@numba.njit(cache=True)
def _newton(y0, par, tol, max_iter):
    """Damped Newton on the generated residual and Jacobian: (y, converged, residual norm)."""
    y = y0.copy()
    r = np.empty(3)
    J = np.empty((3, 3))
    r_try = np.empty(3)
    gen_per.periodic_residual(y[0], y[1], y[2], par[0], par[1], par[2], par[3], par[4], par[5], r)
    norm = np.sqrt(np.sum(r * r))
    for _ in range(max_iter):
        if not np.isfinite(norm):
            break
        if norm < tol:
            return y, True, norm
        gen_per.periodic_jacobian(y[0], y[1], y[2], par[0], par[1], par[2], par[3], par[4], par[5], J)
        if not np.all(np.isfinite(J)):
            break
        step = np.linalg.solve(J, -r)
        lam = 1.0
        improved = False
        for _ in range(12):  # halve the step until the residual falls
            yt = y + lam * step
            gen_per.periodic_residual(yt[0], yt[1], yt[2], par[0], par[1], par[2], par[3], par[4], par[5], r_try)
            nt = np.sqrt(np.sum(r_try * r_try))
            if np.isfinite(nt) and nt < norm:
                y, r[:], norm, improved = yt, r_try, nt, True
                break
            lam *= 0.5
        if not improved:
            break
    return y, norm < tol, norm


def _warm_root(y0, params):
    """From a nearby solution: compiled Newton first (a few microseconds), scipy's hybr if it fails."""
    y0 = np.asarray(y0, float)
    if np.all(np.isfinite(y0)):
        try:
            y, ok, rnorm = _newton(y0, np.array(params.kernel_args, float), RESIDUAL_TOL * 0.1, 30)
        except Exception:  # a singular Jacobian: leave it to hybr
            ok = False
        if ok:
            return y, True, float(rnorm), "converged"
    return _root(y0, params)


def default_guesses(params: Params):
    """Starts from the uncontrolled limit cycle downwards: the branch the damped motion grows from
    (smaller roots exist too; see README, 'Analytical solution branches')."""
    A1 = limit_cycle(params)["A1"]
    for frac in (0.95, 0.9, 0.8, 0.7, 0.6, 0.5, 0.4, 0.3, 0.2, 0.1):
        for Om in (0.95, 0.92, 0.98):
            yield (frac * A1, Om, math.pi / Om)


def solve(d0: float | None = None, rm: float | None = None, chi: float | None = None, *,
          params: Params | None = None, guess=None, **friction) -> Solution:
    """Two-impacts-per-cycle periodic solution (section 5.2) for the given parameters.

    Tries `guess` (a, Omega, tau1) first, then a fixed set of starts. Always returns a Solution;
    `converged` and `valid` (with `problems`) say whether to trust it.
    """
    if params is None:
        params = Params(d0=d0, rm=rm, chi=chi, **friction)
    if params.rm == 0:
        y = (limit_cycle(params)["A1"], 1.0, math.pi)
        return _make_solution(y, params, False, math.inf, ["rm = 0: no impact damper, no impacts (see limit-cycle)"])
    best = None
    if guess is not None:
        y, converged, rnorm, msg = _warm_root(guess, params)
        best = _make_solution(y, params, converged, rnorm, [] if converged else [f"solver did not converge: {msg}"])
        if best.ok:
            return best
    # cold start: of all valid roots from the fixed starts, the largest amplitude (upper branch)
    valid = []
    for y0 in default_guesses(params):
        y, converged, rnorm, msg = _root(y0, params)
        if converged:
            sol = _make_solution(y, params, True, rnorm)
            if sol.valid:
                valid.append(sol)
            elif best is None or not best.converged:
                best = sol
        elif best is None or (not best.converged and rnorm < best.residual_norm):
            best = _make_solution(y if np.all(np.isfinite(y)) else np.asarray(y0), params, False, rnorm,
                                  [f"solver did not converge: {msg} (residual {rnorm:.3g})"])
    if valid:
        return max(valid, key=lambda sol: sol.a)
    return best


def continue_in_d0(d0_values, rm: float, chi: float, *, progress=None, **friction) -> list:
    """Solutions along d0 on the upper branch (the one connected to the uncontrolled limit cycle).

    Each d0 is solved from the fixed starts and the largest valid root kept (not warm-started from
    the previous d0, which would follow a lower branch across the upper one's appearance).
    """
    out = []
    for i, d0 in enumerate(d0_values):
        sol = solve(params=Params(d0=float(d0), rm=rm, chi=chi, **friction))  # cold: the largest valid root
        out.append(sol)
        if progress:
            progress(i + 1)
    return out


def _distinct_roots(params: Params, guess=None) -> list:
    """Every converged root of the 3 equations from the fixed starts (and `guess`), each once."""
    roots = []
    starts = ([guess] if guess is not None else []) + list(default_guesses(params))
    for y0 in starts:
        y, converged, rnorm, _ = _root(y0, params)
        if converged and not any(np.linalg.norm(y - r[0]) < 1e-6 * (1 + np.linalg.norm(y)) for r in roots):
            roots.append((y, rnorm))
    return roots


RM_TO_ZERO = 1e-3  # where the continuation in rm towards the uncontrolled oscillator stops


def connects_to_limit_cycle(y, params: Params, min_step=1e-5) -> bool:
    """Does the root y continue, as rm falls to ~0, into the uncontrolled limit cycle (a -> A1)?

    Natural continuation in rm downwards with step halving; a branch that folds back in rm (no
    root below some rm) or arrives at a != A1 is not connected. At rm -> 0 the secondary no
    longer acts on the primary, so the primary's motion there is the uncontrolled one: a = A1
    (to first order in rm: the tolerance is 5 %).
    """
    y = np.asarray(y, float)
    rm, step = params.rm, params.rm / 20
    while rm > RM_TO_ZERO:
        r_next = max(RM_TO_ZERO, rm - step)
        y_next, ok, _, _ = _warm_root(y, params.with_(rm=r_next))
        if ok and np.linalg.norm(y_next - y) < 0.2 * (1 + abs(y[0])):  # no jump to another root
            y, rm = y_next, r_next
            step = min(step * 1.5, params.rm / 10)
        else:
            step *= 0.5
            if step < min_step * params.rm:
                return False
    return abs(y[0] / limit_cycle(params)["A1"] - 1) < 0.05 and abs(y[1] - 1) < 0.05


def solve_all(d0: float | None = None, rm: float | None = None, chi: float | None = None, *,
              params: Params | None = None, guess=None, **friction) -> tuple:
    """(every root found, the chosen one). Each root is a Solution with `valid`, `problems` and
    `branch` ('upper': connected to the uncontrolled limit cycle by continuation in rm; 'lower').

    The chosen root is the one `solve` returns: the largest valid one (None when none is valid).
    Roots are listed by decreasing a.
    """
    if params is None:
        params = Params(d0=d0, rm=rm, chi=chi, **friction)
    if params.rm == 0:
        return [], None
    sols = []
    for y, rnorm in _distinct_roots(params, guess):
        sol = _make_solution(y, params, True, rnorm)
        sol.branch = "upper" if connects_to_limit_cycle(y, params) else "lower"
        sols.append(sol)
    sols.sort(key=lambda s: -s.a)
    valid = [s for s in sols if s.valid]
    return sols, (valid[0] if valid else None)
