"""Event-driven integration of eq. (13) with impacts: Dormand-Prince 5(4), numba-compiled.

The physics (right-hand sides, impact map, wall gaps, carried-mode contact force) comes from
generated/oscillator.py; this module only steps, locates events and switches modes.

Modes: FREE (secondary flies between the walls), CARRIED_RIGHT / CARRIED_LEFT (after chatter the
secondary rides on a wall; it leaves when the wall would have to pull), NO_DAMPER (rm = 0).
Events are located on the step's continuous extension (Shampine 1986, as SciPy's RK45) to
EVENT_TOL in tau. A dip of a gap below zero that starts and ends inside one step (a grazing
approach) is caught by bracketing the gap's minimum, found from its derivative, the relative
velocity, which the dense output gives directly.
"""
from __future__ import annotations

import numba
import numpy as np

from ..generated import oscillator as osc

FREE, CARRIED_RIGHT, CARRIED_LEFT, NO_DAMPER = 0, 1, 2, 3
# status codes of a run
OK, MAX_EVENTS, MAX_STEPS, STEP_UNDERFLOW = 0, 1, 2, 3
STATUS_TEXT = {OK: "ok", MAX_EVENTS: "stopped: too many impacts (safety limit)",
               MAX_STEPS: "stopped: too many steps (safety limit)", STEP_UNDERFLOW: "stopped: step size underflow"}
EVENT_TOL = 1e-12  # in tau; the issue asks for 1e-10
SAMPLES_PER_STEP = 8  # sign checks of each gap inside a step

# Butcher tableau (the stage times c are not needed: the equations are autonomous)
_A = np.array([
    [0, 0, 0, 0, 0],
    [1 / 5, 0, 0, 0, 0],
    [3 / 40, 9 / 40, 0, 0, 0],
    [44 / 45, -56 / 15, 32 / 9, 0, 0],
    [19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729, 0],
    [9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656],
])
_B = np.array([35 / 384, 0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84])
_E = np.array([-71 / 57600, 0, 71 / 16695, -71 / 1920, 17253 / 339200, -22 / 525, 1 / 40])
_P = np.array([
    [1, -8048581381 / 2820520608, 8663915743 / 2820520608, -12715105075 / 11282082432],
    [0, 0, 0, 0],
    [0, 131558114200 / 32700410799, -68118460800 / 10900136933, 87487479700 / 32700410799],
    [0, -1754552775 / 470086768, 14199869525 / 1410260304, -10690763975 / 1880347072],
    [0, 127303824393 / 49829197408, -318862633887 / 49829197408, 701980252875 / 199316789632],
    [0, -282668133 / 205662961, 2019193451 / 616988883, -1453857185 / 822651844],
    [0, 40617522 / 29380423, -110615467 / 29380423, 69997945 / 29380423],
])


def impact_letters(walls) -> str:
    """Event codes as letters: R/L for impacts on the right/left wall, ? for carry/release."""
    return "".join("R" if w == 1 else "L" if w == -1 else "?" for w in walls)


@numba.njit(cache=True)
def rhs(mode, y, par, K, row):
    """d/dtau of y into K[row]; par = (alpha, beta, gamma, d0, rm, chi).

    Writes into a row of the stage matrix by index (not through a row view): it keeps the step's
    inner loop free of array-view construction, about half the cost of a step."""
    if mode == FREE or mode == NO_DAMPER:
        r = osc.free_flight_rhs(y[0], y[1], y[2], y[3], par[0], par[1], par[2])
    else:
        r = osc.carried_rhs(y[0], y[1], y[2], y[3], par[0], par[1], par[2], par[4])
    K[row, 0] = r[0]
    K[row, 1] = r[1]
    K[row, 2] = r[2]
    K[row, 3] = r[3]


@numba.njit(cache=True)
def dense(y0, K, h, theta, out):
    """State at t + theta h from the step's stages K (7 x 4).

    The interpolation weights b_i(theta) are formed once (Horner) and shared by the four components."""
    b0 = theta * (_P[0, 0] + theta * (_P[0, 1] + theta * (_P[0, 2] + theta * _P[0, 3])))
    b2 = theta * (_P[2, 0] + theta * (_P[2, 1] + theta * (_P[2, 2] + theta * _P[2, 3])))
    b3 = theta * (_P[3, 0] + theta * (_P[3, 1] + theta * (_P[3, 2] + theta * _P[3, 3])))
    b4 = theta * (_P[4, 0] + theta * (_P[4, 1] + theta * (_P[4, 2] + theta * _P[4, 3])))
    b5 = theta * (_P[5, 0] + theta * (_P[5, 1] + theta * (_P[5, 2] + theta * _P[5, 3])))
    b6 = theta * (_P[6, 0] + theta * (_P[6, 1] + theta * (_P[6, 2] + theta * _P[6, 3])))
    for j in range(4):  # row 1 of _P is zero: stage 2 does not enter
        out[j] = y0[j] + h * (K[0, j] * b0 + K[2, j] * b2 + K[3, j] * b3 + K[4, j] * b4 + K[5, j] * b5 + K[6, j] * b6)


@numba.njit(cache=True)
def guard(mode, y, par, which):
    """The event functions: positive while the current mode lasts.

    FREE: which = 0 gap to the right wall, 1 gap to the left wall. CARRIED: the contact force's
    admissible sign (right wall pushes left, left wall pushes right)."""
    if mode == FREE:
        g = osc.wall_gaps(y[0], y[2], par[3])
        return g[0] if which == 0 else g[1]
    f = osc.carried_contact_force(y[0], y[1], y[2], y[3], par[0], par[1], par[2], par[4])
    return -f if mode == CARRIED_RIGHT else f


@numba.njit(cache=True)
def guard_rate(mode, y, which):
    """d(gap)/dtau in FREE mode: minus the closing relative velocity (0 for carried modes)."""
    if mode != FREE:
        return 0.0
    return -(y[3] - y[1]) if which == 0 else -(y[1] - y[3])


@numba.njit(cache=True)
def _g_at(mode, y0, K, h, theta, par, which, tmp):
    dense(y0, K, h, theta, tmp)
    return guard(mode, tmp, par, which)


@numba.njit(cache=True)
def _clear_of_wall(y0, y1, K, h, par, which):
    """True when the gap cannot reach 0 inside the step: a cheap test that skips the search.

    The gap's rate is minus the relative velocity; the secondary's velocity is constant in free
    flight and the primary's changes by at most about h |acceleration| within a step, so
    |rate| <= max(|rate at the ends|) + h max(|acceleration at the ends|). With a 1.5 margin, a gap
    larger than h times that bound at the start, and positive at the end, stays positive.
    """
    g0 = guard(FREE, y0, par, which)
    g1 = guard(FREE, y1, par, which)
    if g1 <= 0.0:
        return False
    r = max(abs(y0[3] - y0[1]), abs(y1[3] - y1[1])) + h * max(abs(K[0, 1]), abs(K[6, 1]))
    return g0 > 1.5 * h * r


@numba.njit(cache=True)
def _find_crossing(mode, y0, K, h, par, which, tmp):
    """Smallest theta in (0, 1] where guard `which` becomes negative, or -1."""
    ns = SAMPLES_PER_STEP
    dense(y0, K, h, 0.0, tmp)
    r_prev = guard_rate(mode, tmp, which)
    th_prev = 0.0
    for j in range(1, ns + 1):
        th = j / ns
        g = _g_at(mode, y0, K, h, th, par, which, tmp)
        r = guard_rate(mode, tmp, which)
        lo, hi = -1.0, -1.0
        if g < 0.0:
            lo, hi = th_prev, th
        elif mode == FREE and r_prev < 0.0 and r > 0.0:
            # a minimum of the gap inside (th_prev, th): locate it from the rate, test its value
            a, b = th_prev, th
            for _ in range(60):
                m = 0.5 * (a + b)
                dense(y0, K, h, m, tmp)
                if guard_rate(mode, tmp, which) < 0.0:
                    a = m
                else:
                    b = m
                if (b - a) * h < EVENT_TOL:
                    break
            if _g_at(mode, y0, K, h, b, par, which, tmp) < 0.0:
                lo, hi = th_prev, b
        if hi > 0.0:
            # bisection on the sign: g(lo) >= 0 > g(hi); returns the first time g <= 0 (to tolerance)
            for _ in range(200):
                if (hi - lo) * h < EVENT_TOL:
                    break
                m = 0.5 * (lo + hi)
                if _g_at(mode, y0, K, h, m, par, which, tmp) < 0.0:
                    hi = m
                else:
                    lo = m
            return hi
        r_prev, th_prev = r, th
    return -1.0


CROWDED_TOL = 1e-9  # two impacts on one wall this close in tau crowd towards a finite time: chatter


@numba.njit(cache=True)
def chatters(ev_t, ev_w, nev, wall, t, rel_speed, chatter_speed):
    """After impact nev - 1 (on `wall`, at t): do impacts accumulate? The relative speed after it is
    below the integrator's noise floor, or it repeats an impact on the same wall within CROWDED_TOL.
    (Both integrators decide chatter here.)"""
    crowded = nev >= 2 and ev_w[nev - 2] == wall and t - ev_t[nev - 2] < CROWDED_TOL
    return abs(rel_speed) < chatter_speed or crowded


@numba.njit(cache=True)
def integrate(y_init, mode_init, t_end, t_sample0, dt_sample, n_samples, par, rtol, atol, max_step,
              max_events, max_steps, chatter_speed, stop_after=0):
    """Integrate from tau = 0 to t_end.

    Returns (samples (n_samples x 4) of the state at t_sample0 + k dt_sample, impact times,
    impact walls (+1 right, -1 left, +2/-2 start of carrying, +3/-3 release), closing speeds,
    number of events, final state, final mode, final time, status, steps taken).
    stop_after > 0 ends the run right after that many impacts (return maps).
    """
    y = y_init.copy()
    mode = mode_init
    t = 0.0
    h = min(0.01, max_step)
    K = np.zeros((7, 4))
    ynew = np.empty(4)
    ytmp = np.empty(4)
    tmp = np.empty(4)
    samples = np.full((n_samples, 4), np.nan)
    ev_t = np.empty(max_events)
    ev_w = np.empty(max_events, dtype=np.int64)
    ev_v = np.empty(max_events)
    nev = 0
    k_next = 0
    steps = 0
    status = OK
    rhs(mode, y, par, K, 0)
    while t < t_end:
        if steps >= max_steps:
            status = MAX_STEPS
            break
        h = min(h, t_end - t, max_step)
        if h < 1e-14:
            if t_end - t < 1e-12:
                break
            status = STEP_UNDERFLOW
            break
        # --- one Dormand-Prince step
        for s in range(1, 6):
            for j in range(4):
                acc = 0.0
                for i in range(s):
                    acc += _A[s, i] * K[i, j]
                ytmp[j] = y[j] + h * acc
            rhs(mode, ytmp, par, K, s)
        for j in range(4):
            acc = 0.0
            for i in range(6):
                acc += _B[i] * K[i, j]
            ynew[j] = y[j] + h * acc
        rhs(mode, ynew, par, K, 6)
        err = 0.0
        for j in range(4):
            e = 0.0
            for i in range(7):
                e += _E[i] * K[i, j]
            sc = atol + rtol * max(abs(y[j]), abs(ynew[j]))
            err += (h * e / sc) ** 2
        err = np.sqrt(err / 4)
        steps += 1
        if err > 1.0:
            h *= max(0.2, 0.9 * err ** -0.2)
            continue
        # --- accepted: look for the first event inside the step
        theta_ev = -1.0
        which_ev = -1
        if mode != NO_DAMPER:
            nguard = 2 if mode == FREE else 1
            for which in range(nguard):
                if mode == FREE and _clear_of_wall(y, ynew, K, h, par, which):
                    continue
                th = _find_crossing(mode, y, K, h, par, which, tmp)
                if th > 0.0 and (theta_ev < 0.0 or th < theta_ev):
                    theta_ev, which_ev = th, which
        t_stop = t + h if theta_ev < 0.0 else t + theta_ev * h
        # samples inside (t, t_stop]
        while k_next < n_samples and t_sample0 + k_next * dt_sample <= t_stop:
            ts = t_sample0 + k_next * dt_sample
            if ts >= t:
                dense(y, K, h, (ts - t) / h, samples[k_next])
            k_next += 1
        if theta_ev < 0.0:
            t = t + h
            y[:] = ynew
            for j in range(4):  # first-same-as-last: the last stage starts the next step
                K[0, j] = K[6, j]
            h *= min(10.0, 0.9 * max(err, 1e-10) ** -0.2)
            continue
        # --- event
        dense(y, K, h, theta_ev, ytmp)
        t = t_stop
        y[:] = ytmp
        if nev >= max_events:
            status = MAX_EVENTS
            break
        if mode == FREE:
            wall = 1 if which_ev == 0 else -1
            # put the secondary exactly on the wall, then apply the impact law
            y[2] = y[0] + par[3] if wall == 1 else y[0] - par[3]
            closing = (y[3] - y[1]) if wall == 1 else (y[1] - y[3])
            post = osc.impact_map(y[1], y[3], par[4], par[5])
            y[1], y[3] = post[0], post[1]
            ev_t[nev], ev_w[nev], ev_v[nev] = t, wall, closing
            nev += 1
            if stop_after > 0 and nev >= stop_after:
                break
            if chatters(ev_t, ev_w, nev, wall, t, y[1] - y[3], chatter_speed):
                # impacts accumulate (chatter): the secondary rides on the wall if it is pressed
                y[3] = y[1]
                cm = CARRIED_RIGHT if wall == 1 else CARRIED_LEFT
                if guard(cm, y, par, 0) > 0.0 and nev < max_events:
                    mode = cm
                    ev_t[nev], ev_w[nev], ev_v[nev] = t, 2 * wall, 0.0
                    nev += 1
        else:
            wall = 1 if mode == CARRIED_RIGHT else -1
            mode = FREE  # the wall would have to pull: the secondary leaves with the common velocity
            ev_t[nev], ev_w[nev], ev_v[nev] = t, 3 * wall, 0.0
            nev += 1
        rhs(mode, y, par, K, 0)
        h = max(h * 0.5, 1e-6)
    return samples, ev_t[:nev], ev_w[:nev], ev_v[:nev], nev, y, mode, t, status, steps
