"""Exact periodic orbits of the impacting system: shooting on the impact return map.

Section: just after an impact on the right wall, state u = (x1, x1', x2') with x2 = x1 + d0.
The return map P follows the flow through the impacts of a pattern (e.g. "RL": the two-impact
orbit of the paper) back to the next right-wall impact. A periodic orbit is a fixed point of P;
its Floquet multipliers are the eigenvalues of DP, and it is stable when all lie inside the unit
circle.

DP is the product of the flow's variational matrices between impacts and the saltation matrices
at impacts (derivation/saltation.py), projected onto the section at the end; Newton and the
multipliers use it. `return_map_jacobian_fd` (central finite differences of P) is kept as the
independent check the tests compare it with.
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field

import numba
import numpy as np
from scipy.integrate import solve_ivp

from ..generated import oscillator as osc
from . import integrator as ig
from .analytic import limit_cycle, solve
from .params import InputError, Params
from .simulate import first_harmonic, start_state


class ReturnMapError(RuntimeError):
    pass


def _walls_words(walls):
    """The walls a shot met, in order, in words."""
    return f"the walls in the order {walls}" if walls else "no wall"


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
        raise ReturnMapError(f"from the section the flight meets {_walls_words(walls)}, where the pattern asks "
                             f"{pattern} (R: the right wall, L: the left)")
    return np.array([y[0], y[1], y[3]]), float(ev_t[-1])


@numba.njit(cache=True)
def _variational_rhs(t, z, par):
    """d/dtau of (state, Phi): state' = f(state), Phi' = Df(state) Phi, Phi 4x4 row-major."""
    y = z[:4]
    out = np.empty(20)
    out[:4] = np.array(osc.free_flight_rhs(y[0], y[1], y[2], y[3], par[0], par[1], par[2]))
    J = np.empty((4, 4))
    osc.free_flight_jacobian(y[0], y[1], y[2], y[3], par[0], par[1], par[2], J)
    out[4:] = (J @ z[4:].reshape(4, 4)).ravel()
    return out


def _flow_with_variations(y, duration, par, rtol=1e-12, atol=1e-14):
    z0 = np.concatenate([y, np.eye(4).ravel()])
    sol = solve_ivp(_variational_rhs, (0.0, duration), z0, method="DOP853", rtol=rtol, atol=atol, args=(par,))
    if not sol.success:
        raise ReturnMapError(f"variational integration failed: {sol.message}")
    z = sol.y[:, -1]
    return z[:4], z[4:].reshape(4, 4)


# section coordinates u = (x1, x1', x2') <-> full-state perturbations on the right wall
_EMBED = np.array([[1.0, 0, 0], [0, 1, 0], [1, 0, 0], [0, 0, 1]])
_SELECT = np.array([[1.0, 0, 0, 0], [0, 1, 0, 0], [0, 0, 0, 1]])


def return_map_jacobian(u, params: Params, pattern: str):
    """DP at u from variational equations and saltation matrices (Floquet multipliers = eig DP).

    The impact times come from the event-driven integrator; between impacts the state and its
    variational matrix are integrated together; each impact contributes its saltation matrix.
    """
    par = np.array(params.kernel_args, float)
    al, be, ga, _, rm, chi = par
    out = ig.integrate(section_to_state(u, params), ig.FREE, 200.0, 0.0, 1.0, 1, par, 1e-12, 1e-14, 0.1,
                       len(pattern) + 2, 10**7, 1e-6, len(pattern))
    times = out[1]
    if ig.impact_letters(out[2]) != pattern:
        raise ReturnMapError(f"from the section the flight meets {_walls_words(ig.impact_letters(out[2]))}, where "
                             f"the pattern asks {pattern} (R: the right wall, L: the left)")
    y = section_to_state(u, params)
    D = np.eye(4)
    S = np.empty((4, 4))
    t_prev = 0.0
    for t_imp in times:
        y, Phi = _flow_with_variations(y, t_imp - t_prev, par)
        osc.impact_saltation(y[0], y[1], y[2], y[3], al, be, ga, rm, chi, S)
        D = S @ Phi @ D
        y[1], y[3] = osc.impact_map(y[1], y[3], rm, chi)
        t_prev = t_imp
    Pi = np.empty((4, 4))
    osc.section_projection(y[0], y[1], y[2], y[3], al, be, ga, Pi)
    return _SELECT @ Pi @ D @ _EMBED


def return_map_jacobian_fd(u, params, pattern, h=1e-6):
    """DP by central finite differences of P: the independent check of return_map_jacobian."""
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


def guess_from_simulation(params: Params, start="limit-cycle", periods=300):
    """(pattern, section state) of the motion a simulation settles to, for shooting from it.

    Simulates `periods`, then follows the next impacts: the state just after a right-wall impact
    is the guess, and the shortest repeating block of the walls hit after it is the pattern.
    """
    par = np.array(params.kernel_args, float)
    y, _ = start_state(start, params)
    out = ig.integrate(y, ig.FREE, periods * 2 * math.pi, 0.0, 1.0, 1, par, 1e-10, 1e-12, 0.1, 10**6, 10**8, 1e-6)
    y, mode = out[5], out[6]
    if mode != ig.FREE:
        raise InputError("the simulated motion ends with the secondary carried on a wall (chatter): not an impact orbit")
    n_look = 41
    out = ig.integrate(y, ig.FREE, 500.0, 0.0, 1.0, 1, par, 1e-12, 1e-14, 0.1, n_look + 2, 10**7, 1e-6, n_look)
    letters = ig.impact_letters(out[2])
    if "?" in letters or "R" not in letters:
        raise InputError(f"the simulated motion is not a sequence of free impacts (walls: {letters or 'none'})")
    i0 = letters.index("R")
    after = letters[i0 + 1:]
    for n in range(1, len(after) // 2 + 1):
        if all(after[j] == after[j % n] for j in range(len(after))) and after[n - 1] == "R":
            break
    else:
        raise InputError(f"the simulated motion does not repeat within {n_look} impacts (walls: {letters})")
    y_r = ig.integrate(y, ig.FREE, 500.0, 0.0, 1.0, 1, par, 1e-12, 1e-14, 0.1, i0 + 3, 10**7, 1e-6, i0 + 1)[5]
    return "R" + after[: n - 1], np.array([y_r[0], y_r[1], y_r[3]])


def continue_orbit(params: Params, d0_values, pattern="RL", progress=None) -> list:
    """Orbits along d0, each Newton started from the previous orbit (natural continuation).

    Until the first orbit is found each d0 starts from the analytic solution. Once found, the
    branch is followed only from the previous orbit: where that fails (a fold, a grazing or a
    pattern change) the branch is lost and the remaining rows say so; no row is taken from
    another start, which could be an unrelated orbit. `runtime/continuation.py` follows the
    branch around folds (pseudo-arclength) and locates its bifurcations.
    """
    out, u, lost_at = [], None, None
    nan = float("nan")
    for i, d0 in enumerate(d0_values):
        p = params.with_(d0=float(d0))
        if lost_at is not None:
            o = Orbit(False, *[nan] * 5, [], None, pattern, [], nan,
                      f"branch lost after d0 = {lost_at:.6g} (fold, grazing or pattern change; "
                      "`impactdamper continue` follows it)", p.as_dict())
        elif u is not None:
            o = find_orbit(p, pattern, guess=u)
            if not o.converged:
                lost_at = float(d0_values[i - 1])
                o.message = (f"branch lost between d0 = {lost_at:.6g} and {float(d0):.6g} (fold, grazing or pattern "
                             f"change; `impactdamper continue` follows it): {o.message}")
        else:
            try:
                o = find_orbit(p, pattern)
            except InputError as exc:  # no analytic start at this d0
                o = Orbit(False, *[nan] * 5, [], None, pattern, [], nan, str(exc), p.as_dict())
        u = o.section_state if o.converged else u
        out.append(o)
        if progress:
            progress(i + 1)
    return out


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


ON_ORBIT_TOL = 1e-6  # section distance (relative to the states' size) below which a motion is the orbit


def orbit_section_states(orbit: Orbit, params: Params) -> np.ndarray:
    """The orbit's post-impact states (x1, x1', x2') at every right-wall impact of one period."""
    u = np.array(orbit.section_state, float)
    pieces, chunk = [], ""
    for c in orbit.pattern[1:] + "R":
        chunk += c
        if c == "R":
            pieces.append(chunk)
            chunk = ""
    states = [u]
    for piece in pieces[:-1]:
        u = return_map(u, params, piece)[0]
        states.append(u)
    return np.array(states)


def motion_section_states(params: Params, y, n_impacts=60):
    """Post-impact states (x1, x1', x2') at the right-wall impacts among the next `n_impacts`
    impacts of the motion continuing from the free-flight state y (event-driven integrator)."""
    par = np.array(params.kernel_args, float)
    y = np.asarray(y, float).copy()
    states = []
    for _ in range(n_impacts):
        out = ig.integrate(y, ig.FREE, 200.0, 0.0, 1.0, 1, par, 1e-12, 1e-14, 0.1, 3, 10**7, 1e-6, 1)
        if out[4] != 1 or abs(out[2][0]) != 1 or out[6] != ig.FREE:
            raise InputError("the simulated motion stops impacting freely (chatter or no impact within 200 tau)")
        y = out[5]
        if out[2][0] == 1:
            states.append([y[0], y[1], y[3]])
    return np.array(states)


def section_distance(params: Params, orbit: Orbit, y_motion, n_impacts=60) -> float:
    """Largest distance on the right-wall section between the motion's states (over its next
    `n_impacts` impacts) and the nearest of the orbit's own right-wall states: 0 when the motion
    is the orbit, whatever R of the period it is seen at."""
    ref = orbit_section_states(orbit, params)
    pts = motion_section_states(params, y_motion, n_impacts)
    if len(pts) == 0:
        return math.inf
    return float(max(np.min(np.linalg.norm(ref - p, axis=1)) for p in pts))


def is_on_orbit(distance, orbit: Orbit) -> bool:
    return distance < ON_ORBIT_TOL * max(1.0, float(np.max(np.abs(orbit.section_state))))


def simulated_motion_state(params: Params, start="limit-cycle", periods=300):
    """The state a simulation from `start` reaches after `periods` natural periods (and its mode)."""
    par = np.array(params.kernel_args, float)
    y, _ = start_state(start, params)
    out = ig.integrate(y, ig.FREE, periods * 2 * math.pi, 0.0, 1.0, 1, par, 1e-10, 1e-12, 0.1, 10**6, 10**8, 1e-6)
    return out[5], out[6]
