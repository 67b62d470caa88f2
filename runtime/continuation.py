"""Pseudo-arclength continuation of the analytic solution and of exact impact orbits, with bifurcations.

Small pieces in the spirit of COCO (a problem = residual + Jacobians + monitor functions) and
BifurcationKit.jl (PALC; special points from sign changes of test functions between two steps,
then located by bisection along the branch):

* a *problem* gives F(x, p) = 0 (x the unknowns, p the continued parameter: d0, rm or chi), its
  Jacobians F_x and F_p, and its test functions at a point;
* `tangent` is the null vector of [F_x F_p]; `correct` is Newton on F = 0 plus the arclength
  condition t . (z - z_pred) = 0; `pseudo_arclength` steps with an adaptive ds;
* between two accepted points a sign change of a test function is a special point, located by
  bisection in ds from the first point until the parameter is known to LOCATE_TOL;
* where the corrector cannot continue (the impact pattern is no longer followed, or the root no
  longer passes the validity checks) the boundary is located the same way and named from the
  last point's monitors; continuation stops there and says so. It never restarts elsewhere.

Test functions (orbits; mu = Floquet multipliers, eigenvalues of DP):
  fold (limit point): dp/ds, the parameter component of the tangent, changes sign;
  period doubling: prod(1 + mu_i) changes sign (a real multiplier through -1);
  Neimark-Sacker: prod_{i<j} (mu_i mu_j - 1) changes sign with a complex pair on the unit circle
  (a real pair with mu_i mu_j = 1, a neutral saddle, is not reported);
  branch point: det(DP - I) changes sign while dp/ds does not (a multiplier through +1 without a
  fold: another branch crosses; reported, not followed);
  grazing: the smallest closing speed at the pattern's impacts, or the smallest interior minimum
  of a wall gap between impacts (the secondary touching a wall), reaching 0: a boundary.
The analytic solution has the fold test and the validity checks (a boundary).
Non-dimensional throughout.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from . import analytic
from . import integrator as ig
from .orbit import ReturnMapError, return_map, return_map_jacobian, section_to_state
from .params import InputError, Params

LOCATE_TOL = 1e-6  # special points located to this in the parameter
NEWTON_TOL = 1e-10
CONTINUED = ("d0", "rm", "chi")
GRAZING_SMALL = 0.05  # a monitor this small at the last point names a boundary "grazing"


class CorrectorFailed(RuntimeError):
    pass


# ------------------------------------------------------------------ problems

class AnalyticProblem:
    """The 3 equations of section 5.2 in x = (a, Omega, tau1)."""

    kind = "analytic"

    def __init__(self, params: Params, name: str):
        self.params, self.name = params, name

    def at(self, p):
        return self.params.with_(**{self.name: float(p)})

    def residual(self, x, p):
        return analytic.residual(x, self.at(p))

    def jacobians(self, x, p):
        h = 1e-7 * max(1.0, abs(p))
        Fp = (analytic.residual(x, self.at(p + h)) - analytic.residual(x, self.at(p - h))) / (2 * h)
        return analytic.jacobian(x, self.at(p)), Fp

    def admissible(self, x, p):
        """Validity checks of `solve` (empty: a two-impact solution)."""
        return analytic.check_solution(x, self.at(p), analytic.recover(x, self.at(p)))

    def monitor(self, x, p, Fx):
        return {}, {"a": float(x[0]), "Omega": float(x[1]), "tau1": float(x[2])}


class OrbitProblem:
    """Fixed points of the impact return map for an impact pattern: x = (x1, x1', x2') just after
    the pattern's first (right-wall) impact."""

    kind = "orbit"

    def __init__(self, params: Params, name: str, pattern: str):
        if not pattern or set(pattern) - {"R", "L"} or pattern[0] != "R":
            raise InputError(f"pattern must be R and L starting with R; got {pattern!r}")
        self.params, self.name, self.pattern = params, name, pattern
        self.seq = pattern[1:] + "R"

    def at(self, p):
        return self.params.with_(**{self.name: float(p)})

    def residual(self, x, p):
        return return_map(x, self.at(p), self.seq)[0] - x

    def jacobians(self, x, p):
        h = 1e-7 * max(1.0, abs(p))
        Fp = (return_map(x, self.at(p + h), self.seq)[0] - return_map(x, self.at(p - h), self.seq)[0]) / (2 * h)
        return return_map_jacobian(x, self.at(p), self.seq) - np.eye(3), Fp

    def admissible(self, x, p):
        try:
            return_map(x, self.at(p), self.seq)
        except ReturnMapError as exc:
            return [str(exc)]
        return []

    def grazing_monitors(self, x, p):
        """(smallest closing speed at the impacts, smallest interior minimum of a wall gap)."""
        prm = self.at(p)
        par = np.array(prm.kernel_args, float)
        n = len(self.seq)
        _, T = return_map(x, prm, self.seq)
        nS = 4000
        out = ig.integrate(section_to_state(x, prm), ig.FREE, T, 0.0, T / nS, nS, par, 1e-12, 1e-14, 0.1, n + 2,
                           10**7, 1e-6, n)
        speeds = np.abs(out[3])
        t_imp, w_imp = out[1], out[2]
        ts = np.arange(nS) * T / nS
        ys = out[0]
        ok = ~np.isnan(ys[:, 0])
        gaps = np.stack([prm.d0 + ys[:, 0] - ys[:, 2], prm.d0 - ys[:, 0] + ys[:, 2]])
        g_min = math.inf
        dt = T / nS
        for wall, code in ((0, 1), (1, -1)):
            g = gaps[wall]
            near = np.zeros(nS, bool)
            for t0 in np.concatenate([[0.0] if code == 1 else [], t_imp[w_imp == code], [T] if code == 1 else []]):
                near |= np.abs(ts - t0) < 3 * dt
            for i in range(1, nS - 1):
                if ok[i - 1:i + 2].all() and not near[i] and g[i] <= g[i - 1] and g[i] <= g[i + 1]:
                    den = g[i - 1] - 2 * g[i] + g[i + 1]
                    g_min = min(g_min, g[i] - (g[i + 1] - g[i - 1]) ** 2 / (8 * den) if den > 0 else g[i])
        return float(np.min(speeds)) if len(speeds) else math.inf, g_min

    def monitor(self, x, p, Fx):
        mu = np.linalg.eigvals(Fx + np.eye(3))
        pd = float(np.prod(1 + mu).real)
        ns = float(np.prod([mu[i] * mu[j] - 1 for i in range(3) for j in range(i)]).real)
        speed, gap = self.grazing_monitors(x, p)
        _, T = return_map(x, self.at(p), self.seq)
        info = {"Omega": 2 * math.pi / T, "multipliers": [[float(m.real), float(m.imag)] for m in mu],
                "max_abs_multiplier": float(np.max(np.abs(mu))), "stable": bool(np.max(np.abs(mu)) < 1),
                "min_impact_speed": speed, "min_gap_between_impacts": gap}
        return {"period_doubling": pd, "neimark_sacker": ns, "multiplier_one": float(np.prod(mu - 1).real)}, info


# ------------------------------------------------------------------ the steps

def tangent(Fx, Fp, previous=None):
    """Unit null vector of [F_x F_p], oriented along `previous` (or with dp > 0)."""
    A = np.column_stack([Fx, Fp])
    t = np.linalg.svd(A)[2][-1]
    ref = previous if previous is not None else np.eye(len(t))[-1]
    return t if np.dot(t, ref) >= 0 else -t


def correct(problem, z_pred, t, tol=NEWTON_TOL, max_iter=10):
    """Newton on F(x, p) = 0 and t . (z - z_pred) = 0, from z_pred."""
    z = z_pred.copy()
    n = len(z) - 1
    for _ in range(max_iter):
        try:
            F = problem.residual(z[:n], z[n])
        except ReturnMapError as exc:
            raise CorrectorFailed(str(exc)) from None
        g = np.append(F, np.dot(t, z - z_pred))
        if not np.all(np.isfinite(g)):
            raise CorrectorFailed("residual not finite")
        if np.linalg.norm(F) < tol and abs(g[-1]) < 1e-9:
            return z
        try:
            Fx, Fp = problem.jacobians(z[:n], z[n])
            J = np.vstack([np.column_stack([Fx, Fp]), t])
            z = z - np.linalg.solve(J, g)
        except (ReturnMapError, np.linalg.LinAlgError) as exc:
            raise CorrectorFailed(str(exc)) from None
    raise CorrectorFailed("Newton did not converge")


@dataclass
class Point:
    p: float
    x: np.ndarray
    t: np.ndarray
    tests: dict
    info: dict


def evaluate(problem, z, t_prev):
    """A corrected point: its tangent, test functions and what to report."""
    n = len(z) - 1
    problems = problem.admissible(z[:n], z[n])
    if problems:
        raise CorrectorFailed("; ".join(problems))
    try:
        Fx, Fp = problem.jacobians(z[:n], z[n])
        t = tangent(Fx, Fp, t_prev)
        tests, info = problem.monitor(z[:n], z[n], Fx)
    except (ReturnMapError, np.linalg.LinAlgError) as exc:  # at the edge of the pattern (grazing)
        raise CorrectorFailed(str(exc)) from None
    tests = dict(tests, fold=float(t[-1]))
    return Point(float(z[n]), z[:n].copy(), t, tests, info)


def _trial(problem, a: Point, ds):
    z = correct(problem, np.append(a.x, a.p) + ds * a.t, a.t)
    if np.linalg.norm(z - np.append(a.x, a.p)) > 3 * abs(ds) + 1e-9:
        raise CorrectorFailed("the corrector left the branch")
    return evaluate(problem, z, a.t)


def locate(problem, a: Point, ds, change, tol=LOCATE_TOL, max_iter=60):
    """Bisection in ds from point a for the first ds where change(point) is True; returns
    (the last point before, the first point after) once their parameters differ by < tol."""
    lo, hi = 0.0, ds
    p_lo, p_hi = a, None
    locate.width = math.inf
    for _ in range(max_iter):
        mid = 0.5 * (lo + hi)
        try:
            q = _trial(problem, a, mid)
            after = change(q)
        except CorrectorFailed:
            q, after = None, True
        if after:
            hi, p_hi = mid, q
        else:
            lo, p_lo = mid, q
        if p_hi is not None and abs(p_hi.p - p_lo.p) < tol and abs(hi - lo) < 1e-3:
            break
        if p_hi is None and abs(hi - lo) * (abs(a.t[-1]) + 1e-3) < tol * 1e-2:
            break
    # how well the parameter is known: the bracket's width (ds times dp/ds when no point after)
    locate.width = abs(p_hi.p - p_lo.p) if p_hi is not None else abs(hi - lo) * (abs(p_lo.t[-1]) + 1e-3)
    return p_lo, p_hi


@dataclass
class SpecialPoint:
    kind: str  # fold, period doubling, Neimark-Sacker, grazing, boundary
    p: float
    x: list
    info: dict
    note: str = ""


@dataclass
class Branch:
    problem: str
    parameter: str
    pattern: str
    points: list = field(default_factory=list)
    special: list = field(default_factory=list)
    end: str = ""

    def rows(self):
        return [dict(p=pt.p, x=list(map(float, pt.x)), **pt.info) for pt in self.points]

    def as_dict(self):
        return {"problem": self.problem, "parameter": self.parameter, "pattern": self.pattern, "end": self.end,
                "points": self.rows(),
                "special_points": [dict(kind=s.kind, p=s.p, x=s.x, note=s.note, **s.info) for s in self.special]}


def _ns_is_complex(info):
    mu = [complex(*m) for m in info["multipliers"]]
    return any(abs(m.imag) > 1e-8 and abs(abs(m) - 1) < 1e-3 for m in mu)


def _name_special(kind, pt):
    if kind == "multiplier_one":  # det(DP - I): a fold when dp/ds changes sign too (reported as such)
        return "branch point", "a real multiplier through +1 without a fold"
    if kind == "neimark_sacker":
        return ("Neimark-Sacker", "") if _ns_is_complex(pt.info) else (None, "")
    return {"fold": ("fold", ""), "period_doubling": ("period doubling", "")}[kind]


def _boundary_name(problem, last: Point, reason):
    info = last.info
    if problem.kind == "orbit":
        if info.get("min_impact_speed", math.inf) < GRAZING_SMALL:
            return "grazing", "an impact's closing speed reaches 0 (the impact disappears beyond)"
        if info.get("min_gap_between_impacts", math.inf) < GRAZING_SMALL:
            return "grazing", "the secondary touches a wall between impacts (a new impact beyond)"
        return "boundary", f"the pattern is no longer followed: {reason}"
    return "boundary", f"the root stops being a valid two-impact solution: {reason}"


def pseudo_arclength(problem, x0, p0, p_stop, ds=0.02, ds_min=1e-5, ds_max=0.1, max_steps=400, progress=None):
    """Continue the solution near (x0, p0) towards p_stop (and around folds) until p leaves the
    interval between p0 and p_stop, a boundary is met, or max_steps."""
    n = len(x0)
    # first point: Newton at fixed p
    x = np.asarray(x0, float).copy()
    for _ in range(30):
        F = problem.residual(x, p0)
        if np.linalg.norm(F) < NEWTON_TOL:
            break
        Fx, _ = problem.jacobians(x, p0)
        x = x - np.linalg.solve(Fx, F)
    else:
        raise InputError(f"no {problem.kind} solution near the start at {problem.name} = {p0}")
    direction = np.sign(p_stop - p0) or 1.0
    Fx, Fp = problem.jacobians(x, p0)
    t0 = tangent(Fx, Fp, np.append(np.zeros(n), direction))
    pt = evaluate(problem, np.append(x, p0), t0)
    pattern = getattr(problem, "pattern", "RL")
    br = Branch(problem.kind, problem.name, pattern, [pt])
    lo_p, hi_p = sorted((p0, p_stop))
    for step in range(max_steps):
        try:
            new = _trial(problem, pt, ds)
        except CorrectorFailed as exc:
            if ds / 2 >= ds_min:
                ds /= 2
                continue
            # a boundary: locate where the branch stops existing
            before, _ = locate(problem, pt, ds * 4, lambda q: False)
            kind, note = _boundary_name(problem, before, str(exc))
            note += f" (located to {locate.width:.1g} in {problem.name})"
            br.special.append(SpecialPoint(kind, before.p, list(map(float, before.x)), before.info, note))
            if before is not pt:
                br.points.append(before)
            br.end = f"stopped at a {kind} at {problem.name} = {before.p:.7f}: {note}"
            return br
        # special points between pt and new
        fold_here = np.sign(pt.tests["fold"]) != np.sign(new.tests["fold"])
        for key, v0 in pt.tests.items():
            v1 = new.tests[key]
            if key == "multiplier_one" and fold_here:
                continue
            if np.sign(v0) != np.sign(v1) and v0 != 0:
                s0 = np.sign(v0)
                before, after = locate(problem, pt, ds, lambda q, k=key, s=s0: np.sign(q.tests[k]) != s)
                ref = after if after is not None else before
                name, note = _name_special(key, ref)
                if name is None:
                    continue
                p_loc = 0.5 * (before.p + ref.p)
                br.special.append(SpecialPoint(name, p_loc, list(map(float, ref.x)), ref.info,
                                               f"located to {abs(ref.p - before.p):.1g} in {problem.name}"))
        br.points.append(new)
        pt = new
        if progress:
            progress(step + 1)
        if not lo_p - 1e-12 <= pt.p <= hi_p + 1e-12:
            br.end = f"left the interval [{lo_p}, {hi_p}] of {problem.name}"
            return br
        ds = min(ds * 1.3, ds_max)
    br.end = f"stopped after {max_steps} steps"
    return br


def continue_analytic(params: Params, name: str, p_stop, guess=None, **kw) -> Branch:
    """Continue the chosen root of `solve` (or the root nearest `guess`) in d0, rm or chi."""
    if name not in CONTINUED:
        raise InputError(f"the continued parameter must be one of {', '.join(CONTINUED)}; got {name!r}")
    sol = analytic.solve(params=params, guess=guess)
    if not sol.ok:
        raise InputError("no valid analytic solution to start the continuation from")
    return pseudo_arclength(AnalyticProblem(params, name), [sol.a, sol.Omega, sol.tau1], getattr(params, name),
                            p_stop, **kw)


def continue_orbit_palc(params: Params, name: str, p_stop, pattern="RL", guess=None, **kw) -> Branch:
    """Continue the exact orbit with `pattern` from `guess` (x1, x1', x2') or from the analytic
    solution (RL) in d0, rm or chi."""
    from .orbit import _analytic_guess

    if name not in CONTINUED:
        raise InputError(f"the continued parameter must be one of {', '.join(CONTINUED)}; got {name!r}")
    u = _analytic_guess(params) if guess is None else np.asarray(guess, float)
    return pseudo_arclength(OrbitProblem(params, name, pattern), u, getattr(params, name), p_stop, **kw)
