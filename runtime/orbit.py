"""Exact periodic orbits of the impacting system: shooting on the impact return map.

Section: just after an impact on the right wall, state u = (x1, x1', x2') with x2 = x1 + d0.
The return map P follows the flow through the impacts of a pattern (e.g. "RL": the two-impact
orbit of the paper) back to the next right-wall impact. A periodic orbit is a fixed point of P;
its Floquet multipliers are the eigenvalues of DP, and it is stable when all lie inside the unit
circle.

DP is computed by central finite differences of P (the saltation-matrix linearization is not
implemented yet); Newton uses that same DP.
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field

import numpy as np

from . import integrator as ig
from .analytic import limit_cycle, solve
from .params import InputError, Params
from .simulate import first_harmonic


class ReturnMapError(RuntimeError):
    pass


def section_to_state(u, params: Params):
    """(x1, x1', x2') just after a right-wall impact -> the full state (x1, x1', x2, x2')."""
    return np.array([u[0], u[1], u[0] + params.d0, u[2]])


def return_map(u, params: Params, pattern: str, rtol=1e-12, atol=1e-14, t_max=200.0):
    """P(u) and the time of flight, or ReturnMapError if the pattern is not followed."""
    n = len(pattern)
    par = np.array(params.kernel_args, float)
    out = ig.integrate(section_to_state(u, params), ig.FREE, t_max, 0.0, 1.0, 1, par, rtol, atol, 0.1, n + 2,
                       10**7, 1e-6, n)
    ev_t, ev_w, y = out[1], out[2], out[5]
    walls = ig.impact_letters(ev_w)
    if walls != pattern:
        raise ReturnMapError(f"impacts {walls or 'none'} do not follow the pattern {pattern}")
    return np.array([y[0], y[1], y[3]]), float(ev_t[-1])


def return_map_jacobian(u, params, pattern, h=1e-6):
    J = np.empty((3, 3))
    for j in range(3):
        e = np.zeros(3)
        e[j] = h * max(1.0, abs(u[j]))
        J[:, j] = (return_map(u + e, params, pattern)[0] - return_map(u - e, params, pattern)[0]) / (2 * e[j])
    return J


@dataclass
class Orbit:
    converged: bool
    Omega: float
    tau1: float
    a1: float
    amplitude: float
    Ac_over_Au: float
    multipliers: list
    stable: bool | None
    pattern: str
    section_state: list
    residual: float
    message: str
    params: dict = field(default_factory=dict)

    def as_dict(self):
        return asdict(self)


def _analytic_guess(params):
    sol = solve(params=params)
    if not sol.ok:
        raise InputError("no analytic two-impact solution to start the shooting from; give --guess x1,y1,y2")
    # just after the right-wall impact at tau = 0: x1 = c1, x1' = -rho1 c1 + wd1 d1, x2' = v1
    w1 = math.sqrt(1 - sol.rho1**2)
    return np.array([sol.c1, -sol.rho1 * sol.c1 + w1 * sol.d1, sol.v1])


def find_orbit(params: Params, pattern="RL", guess=None, tol=1e-10, max_iter=30) -> Orbit:
    """Newton on P(u) - u from the analytic solution (or `guess`)."""
    if not pattern or set(pattern) - {"R", "L"} or pattern[0] != "R":
        raise InputError(f"--pattern must be the walls hit in one period, R and L, starting with R; got {pattern!r}")
    if params.rm <= 0:
        raise InputError("an impact orbit needs rm > 0")
    # the section is just after the R that starts the period: the map then visits the rest and R
    seq = pattern[1:] + "R"
    u = _analytic_guess(params) if guess is None else np.asarray(guess, float)
    msg = "did not converge"
    converged = False
    try:
        for _ in range(max_iter):
            Pu, T = return_map(u, params, seq)
            r = Pu - u
            if np.linalg.norm(r) < tol:
                converged, msg = True, "converged"
                break
            J = return_map_jacobian(u, params, seq)
            u = u - np.linalg.solve(J - np.eye(3), r)
    except (ReturnMapError, np.linalg.LinAlgError) as exc:
        msg = str(exc)
    nan = float("nan")
    if not converged:
        return Orbit(False, nan, nan, nan, nan, nan, [], None, pattern, list(map(float, u)), nan, msg, params.as_dict())
    # Pu, T: the return map at the converged u, from the last iteration
    mult = np.linalg.eigvals(return_map_jacobian(u, params, seq))
    # one period sampled densely for a1, amplitude and tau1
    nS = 2048
    out = ig.integrate(section_to_state(u, params), ig.FREE, T, 0.0, T / nS, nS, np.array(params.kernel_args, float), 1e-12, 1e-14,
                       0.1, len(seq) + 2, 10**7, 1e-6, len(seq))
    t = np.arange(nS) * T / nS
    x = out[0][:, 0]
    ok = ~np.isnan(x)
    Om = 2 * math.pi / T
    A1 = limit_cycle(params)["A1"]
    amp = 0.5 * float(np.nanmax(x) - np.nanmin(x))
    return Orbit(True, Om, float(out[1][0]), first_harmonic(t[ok], x[ok], Om), amp, amp / A1,
                 [[float(m.real), float(m.imag)] for m in mult], bool(np.max(np.abs(mult)) < 1), pattern,
                 list(map(float, u)), float(np.linalg.norm(Pu - u)), msg, params.as_dict())
