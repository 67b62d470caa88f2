"""What the steady motion is: Lyapunov exponents from the variational equations, and the impact section.

The exponents come from the flow's variational equations between impacts and the saltation
matrices at impacts (the same generated kernels `orbit.py` uses for the Floquet multipliers):
tangent vectors are carried along the trajectory and re-orthonormalized (Gram-Schmidt, Benettin
et al. 1980) every natural period; the log-growths give the exponents, per unit tau. The
uncertainty is a batch-means confidence interval (the run split into batches, Student t over
the batch estimates).

The trajectory and its tangents are stepped together by classical RK4 at a fixed step (tangent
growth is a statistic, not a trajectory to reproduce); impacts are located on the step by
bisection to EVENT_TOL in tau. A gap that dips below zero and returns within one step (grazing)
is missed at this step size; the transient before the tangent run uses the adaptive event-driven
integrator.

Classification (`classify`): periodic when the post-impact states on the right wall (x1, x1',
x2') repeat after n returns to within PERIODIC_TOL (its period in impacts and its pattern are
given); otherwise chaotic when the largest exponent's confidence interval lies above zero, and
quasi-periodic when it contains zero. Non-dimensional throughout.
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field

import numba
import numpy as np
from scipy import stats

from ..generated import oscillator as osc
from . import integrator as ig
from .params import InputError, Params
from .simulate import start_state

EVENT_TOL = 1e-13  # in tau
STEPS_PER_PERIOD = 400  # RK4 steps per natural period 2 pi
PERIODIC_TOL = 1e-6  # section states repeating to this (relative to their size): periodic
BATCHES = 10
CI_LEVEL = 0.95
OK, CHATTER, TOO_MANY_IMPACTS = 0, 1, 2
RUN_STATUS = {OK: "ok", CHATTER: "chatter: the secondary comes to rest on a wall (impacts accumulate)",
              TOO_MANY_IMPACTS: "stopped: too many impacts"}


@numba.njit(cache=True)
def _tangent_rhs(y, V, par, dy, dV):
    r = osc.free_flight_rhs(y[0], y[1], y[2], y[3], par[0], par[1], par[2])
    for i in range(4):
        dy[i] = r[i]
    J = np.empty((4, 4))
    osc.free_flight_jacobian(y[0], y[1], y[2], y[3], par[0], par[1], par[2], J)
    dV[:, :] = J @ V


@numba.njit(cache=True)
def _rk4(y, V, h, par, yo, Vo):
    """One RK4 step of the state and its tangent vectors (the columns of V)."""
    k1, k2, k3, k4 = np.empty(4), np.empty(4), np.empty(4), np.empty(4)
    K1, K2, K3, K4 = np.empty_like(V), np.empty_like(V), np.empty_like(V), np.empty_like(V)
    _tangent_rhs(y, V, par, k1, K1)
    _tangent_rhs(y + 0.5 * h * k1, V + 0.5 * h * K1, par, k2, K2)
    _tangent_rhs(y + 0.5 * h * k2, V + 0.5 * h * K2, par, k3, K3)
    _tangent_rhs(y + h * k3, V + h * K3, par, k4, K4)
    yo[:] = y + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    Vo[:, :] = V + h / 6 * (K1 + 2 * K2 + 2 * K3 + K4)


@numba.njit(cache=True)
def _first_gap(y, d0):
    """(smallest gap, its wall: 0 right, 1 left)."""
    g = osc.wall_gaps(y[0], y[2], d0)
    return (g[0], 0) if g[0] <= g[1] else (g[1], 1)


@numba.njit(cache=True)
def _gram_schmidt(V, logs_row):
    k = V.shape[1]
    for j in range(k):
        for i in range(j):
            c = 0.0
            for r in range(4):
                c += V[r, i] * V[r, j]
            for r in range(4):
                V[r, j] -= c * V[r, i]
        nrm = 0.0
        for r in range(4):
            nrm += V[r, j] * V[r, j]
        nrm = math.sqrt(nrm)
        logs_row[j] = math.log(nrm)
        V[:, j] /= nrm


@numba.njit(cache=True)
def tangent_run(y0, V0, par, h, renorm, n_renorm, impacts, chatter_speed, max_section):
    """Carry the state and tangent vectors V0 (4 x k) over n_renorm intervals of length `renorm`.

    Returns (log-growths n_renorm x k, right-wall post-impact states (x1, x1', x2') and the number
    of impacts before each, impact walls (+1/-1), count of section states, count of impacts,
    final state, status). impacts=False: no walls (rm = 0)."""
    y = y0.copy()
    V = V0.copy()
    k = V.shape[1]
    d0, rm, chi = par[3], par[4], par[5]
    logs = np.zeros((n_renorm, k))
    section = np.empty((max_section, 4))
    walls = np.empty(8 * max_section, dtype=np.int64)
    n_sec, n_imp = 0, 0
    yn, Vn = np.empty(4), np.empty_like(V)
    yb, Vb = np.empty(4), np.empty_like(V)
    S = np.empty((4, 4))
    status = OK
    last_impact_t = -1.0
    t = 0.0
    for i_r in range(n_renorm):
        t_next = (i_r + 1) * renorm
        while t < t_next - 1e-14:
            hs = min(h, t_next - t)
            _rk4(y, V, hs, par, yn, Vn)
            if impacts:
                g, wall = _first_gap(yn, d0)
            if impacts and g < 0.0:
                lo, hi = 0.0, 1.0
                while (hi - lo) * hs > EVENT_TOL:
                    mid = 0.5 * (lo + hi)
                    _rk4(y, V, mid * hs, par, yb, Vb)
                    gm, _ = _first_gap(yb, d0)
                    if gm < 0.0:
                        hi = mid
                    else:
                        lo = mid
                _rk4(y, V, hi * hs, par, yb, Vb)
                _, wall = _first_gap(yb, d0)
                t += hi * hs
                osc.impact_saltation(yb[0], yb[1], yb[2], yb[3], par[0], par[1], par[2], rm, chi, S)
                V[:, :] = S @ Vb
                y[:] = yb
                y[1], y[3] = osc.impact_map(yb[1], yb[3], rm, chi)
                if abs(y[3] - y[1]) < chatter_speed or t - last_impact_t < 1e-9:
                    status = CHATTER
                    return logs[:i_r], section[:n_sec], walls[:n_imp], n_sec, n_imp, y, status
                last_impact_t = t
                if n_imp >= walls.shape[0]:
                    status = TOO_MANY_IMPACTS
                    return logs[:i_r], section[:n_sec], walls[:n_imp], n_sec, n_imp, y, status
                walls[n_imp] = 1 if wall == 0 else -1
                n_imp += 1
                if wall == 0:
                    if n_sec >= max_section:
                        status = TOO_MANY_IMPACTS
                        return logs[:i_r], section[:n_sec], walls[:n_imp], n_sec, n_imp, y, status
                    section[n_sec, 0] = y[0]
                    section[n_sec, 1] = y[1]
                    section[n_sec, 2] = y[3]
                    section[n_sec, 3] = n_imp
                    n_sec += 1
            else:
                y[:] = yn
                V[:, :] = Vn
                t += hs
        _gram_schmidt(V, logs[i_r])
    return logs, section[:n_sec], walls[:n_imp], n_sec, n_imp, y, status


def batch_means(values, dt, batches=BATCHES, level=CI_LEVEL):
    """Mean rate of the log-growth increments `values` (per unit time dt each) and its
    confidence interval from batch means: (mean, (low, high), batch estimates)."""
    values = np.asarray(values, float)
    n = len(values) // batches
    if n < 1:
        raise ValueError("too few intervals for the batch means")
    est = values[: n * batches].reshape(batches, n).sum(axis=1) / (n * dt)
    mean = float(values.sum() / (len(values) * dt))
    half = float(stats.t.ppf(0.5 + level / 2, batches - 1) * est.std(ddof=1) / math.sqrt(batches))
    return mean, (mean - half, mean + half), est


def map_lyapunov(step, jacobian, x0, n, transient=100, batches=BATCHES):
    """Largest Lyapunov exponent (per iteration) of a map x -> step(x), with batch-means CI.

    The generic piece the flow's estimate shares: a tangent vector carried by the Jacobian and
    renormalized each iteration."""
    x = np.atleast_1d(np.asarray(x0, float))
    for _ in range(transient):
        x = np.atleast_1d(step(x))
    v = np.ones_like(x) / math.sqrt(len(x))
    logs = np.empty(n)
    for i in range(n):
        v = np.atleast_2d(jacobian(x)) @ v
        nrm = float(np.linalg.norm(v))
        logs[i] = math.log(nrm)
        v /= nrm
        x = np.atleast_1d(step(x))
    mean, ci, _ = batch_means(logs, 1.0, batches)
    return mean, ci


@dataclass
class Motion:
    """What the steady motion is, and the numbers that say so."""

    cls: str  # periodic / quasi-periodic / chaotic / chatter / not classified
    lyapunov: float  # largest exponent, per unit tau
    ci: list  # its confidence interval (CI_LEVEL)
    exponents: list  # all computed exponents, per unit tau
    period_impacts: int | None  # periodic: impacts in one period
    pattern: str  # periodic: walls hit in one period, from a right-wall impact
    section_spread: float  # how far apart the last section states are (0 for a fixed point)
    section_recurrence: float  # periodic: largest distance between states n returns apart
    periods: float
    status: str
    method: str = "variational"
    section_states: np.ndarray | None = field(default=None, repr=False)
    final_state: np.ndarray | None = field(default=None, repr=False)

    def as_dict(self):
        d = {k: v for k, v in asdict(self).items() if not isinstance(v, np.ndarray) and v is not None}
        d["class"] = d.pop("cls")
        return d

    def describe(self):
        lam = f"lambda_max = {self.lyapunov:+.4f} per tau (95 % CI {self.ci[0]:+.4f} .. {self.ci[1]:+.4f})"
        if self.cls == "periodic":
            if self.method != "variational":
                return f"periodic, {self.period_impacts} events per period ({self.pattern}); {lam} (two trajectories)"
            return f"periodic, {self.period_impacts} impacts per period ({short_pattern(self.pattern)}); {lam}"
        if self.cls in ("chaotic", "quasi-periodic"):
            how = ("section states do not repeat" if self.method == "variational"
                   else "impacts do not repeat; exponent from two nearby trajectories (the motion has chatter)")
            return f"{self.cls}: {lam}; {how}"
        return f"{self.cls}: {self.status}"


def short_pattern(pattern):
    """RLLRRRLLRR... as (RLLRR)x6 when the walls repeat within the period (the states do not)."""
    for n in range(1, len(pattern) // 2 + 1):
        k = len(pattern) // n
        if len(pattern) % n == 0 and pattern[:n] * k == pattern:
            return f"({pattern[:n]})x{k}"
    return pattern


def canonical_pattern(block):
    """The rotation of a repeating block of walls that `simulate` prints (starts with R)."""
    rots = [block[i:] + block[:i] for i in range(len(block))]
    return min(rots, key=lambda b: (b[0] != "R", b))


def section_period(section, walls, tol=PERIODIC_TOL, window=60):
    """(n returns, impacts per period, pattern, recurrence distance) when the last `window`
    right-wall section states repeat after n returns to within tol (relative); else None."""
    pts = section[:, :3]
    m = len(pts)
    scale = max(1.0, float(np.max(np.abs(pts)))) if m else 1.0
    for n in range(1, max(1, m // 3)):
        w = min(window, m - n)
        if w < 2 * n:
            break
        d = float(np.max(np.linalg.norm(pts[m - w:] - pts[m - w - n:m - n], axis=1)))
        if d < tol * scale:
            i1, i0 = int(section[-1, 3]), int(section[-1 - n, 3])  # impacts counted before each
            letters = ig.impact_letters(walls[i0:i1])  # the R of section -1-n .. the R of section -1
            pattern = canonical_pattern("R" + letters[:-1]) if letters else ""
            return n, i1 - i0, pattern, d
    return None


def classify(params: Params, y0, periods=1000, k=1, V0=None, steps_per_period=STEPS_PER_PERIOD,
             chatter_speed=1e-6) -> Motion:
    """Lyapunov exponents (the k largest) and section states over `periods` natural periods
    from state y0, and what the motion is."""
    par = np.array(params.kernel_args, float)
    n_renorm = int(round(periods))
    if n_renorm < 2 * BATCHES:
        raise InputError(f"need at least {2 * BATCHES} periods for the Lyapunov exponent, got {periods}")
    if V0 is None:
        if params.rm == 0:
            # without a damper mass the secondary drifts freely (x2'' = 0): its tangent grows linearly and
            # would give a spurious exponent ~ log(t) / t; the primary's plane is invariant, so stay in it
            k = min(k, 2)
            V0 = np.zeros((4, k))
            V0[:2, :] = np.linalg.qr(np.random.default_rng(1).standard_normal((2, k)))[0]
        else:
            V0 = np.linalg.qr(np.random.default_rng(1).standard_normal((4, k)))[0]
    h = 2 * math.pi / steps_per_period
    logs, section, walls, n_sec, n_imp, y_end, status = tangent_run(
        np.asarray(y0, float), np.ascontiguousarray(V0, float), par, h, 2 * math.pi, n_renorm, params.rm > 0,
        chatter_speed, 50 * n_renorm + 100)
    nan = float("nan")
    if status != OK or len(logs) < 2 * BATCHES:
        return Motion("chatter" if status == CHATTER else "not classified", nan, [nan, nan], [], None, "", nan, nan,
                      float(len(logs)), RUN_STATUS[status], section_states=section, final_state=y_end)
    exps = [batch_means(logs[:, j], 2 * math.pi)[0] for j in range(logs.shape[1])]
    lam, ci, _ = batch_means(logs[:, 0], 2 * math.pi)
    tail = section[-min(len(section), 60):, :3]
    spread = float(np.max(np.linalg.norm(tail - tail.mean(axis=0), axis=1))) if len(tail) else nan
    per = section_period(section, walls) if params.rm > 0 else None
    if params.rm == 0 or per is not None:
        n, n_imp_per, pattern, rec = per if per else (None, 0, "", 0.0)
        cls = "periodic"
    else:
        n_imp_per, pattern, rec = None, "", nan
        cls = "chaotic" if ci[0] > 0 else "quasi-periodic" if ci[0] <= 0 <= ci[1] else "not classified"
    return Motion(cls, lam, [ci[0], ci[1]], exps, n_imp_per, pattern, spread, rec, float(periods),
                  RUN_STATUS[status], section_states=section, final_state=y_end)


def _constrain(y, mode, d0):
    """A state put on the carried mode's constraint (secondary on the wall, common velocity)."""
    y = y.copy()
    if mode == ig.CARRIED_RIGHT:
        y[2], y[3] = y[0] + d0, y[1]
    elif mode == ig.CARRIED_LEFT:
        y[2], y[3] = y[0] - d0, y[1]
    return y


def two_trajectory_logs(params: Params, y0, mode0, periods, separation=1e-8, rtol=1e-11, atol=1e-13):
    """Log-growths per natural period of the distance between two nearby trajectories, each
    integrated by the adaptive event-driven integrator (chatter and carrying included) and the
    neighbour put back at `separation` every period (Benettin's two-trajectory method).

    Also returns the events (times, walls) of the reference trajectory."""
    par = np.array(params.kernel_args, float)
    rng = np.random.default_rng(2)
    y, mode = np.asarray(y0, float).copy(), mode0
    dz = rng.standard_normal(4)
    logs, ev_t, ev_w = np.empty(int(periods)), [], []
    T = 2 * math.pi
    z = _constrain(y + separation * dz / np.linalg.norm(dz), mode, params.d0)
    for i in range(int(periods)):
        a = ig.integrate(y, mode, T, 0.0, 1.0, 1, par, rtol, atol, 0.1, 10**5, 10**8, 1e-6)
        b = ig.integrate(z, mode, T, 0.0, 1.0, 1, par, rtol, atol, 0.1, 10**5, 10**8, 1e-6)
        if a[8] != ig.OK or b[8] != ig.OK:
            raise RuntimeError(f"two-trajectory run stopped: {ig.STATUS_TEXT[a[8] if a[8] != ig.OK else b[8]]}")
        ev_t.extend((a[1] + i * T).tolist())
        ev_w.extend(a[2].tolist())
        y, mode = a[5], a[6]
        d = b[5] - y
        nrm = float(np.linalg.norm(d))
        if nrm == 0.0:
            d, nrm = rng.standard_normal(4), 0.0
            logs[i] = math.log(1e-300)
        else:
            logs[i] = math.log(nrm / separation)
        z = _constrain(y + separation * d / np.linalg.norm(d), mode, params.d0)
    return logs, np.array(ev_t), np.array(ev_w, dtype=np.int64), y, mode


def event_period(ev_t, ev_w, tol=1e-7, window=120):
    """(events per period, pattern) when the last `window` intervals between events repeat
    after n events to within tol (in tau); else None."""
    dt = np.diff(ev_t)
    m = len(dt)
    for n in range(1, m // 3):
        w = min(window, m - n)
        if w < 2 * n:
            break
        if np.max(np.abs(dt[m - w:] - dt[m - w - n:m - n])) < tol and np.all(ev_w[-n:] != 0):
            return n, canonical_pattern(ig.impact_letters(ev_w[-n:]))
    return None


def classify_two_trajectory(params: Params, y0, mode0, periods=1000) -> Motion:
    """`classify` where the secondary is carried on a wall for a while (chatter): exponent by two
    nearby trajectories of the event-driven integrator, periodicity by the events' intervals."""
    logs, ev_t, ev_w, y_end, _ = two_trajectory_logs(params, y0, mode0, periods)
    lam, ci, _ = batch_means(logs, 2 * math.pi)
    per = event_period(ev_t, ev_w)
    carried = bool(np.any(np.abs(ev_w[len(ev_w) // 2:]) >= 2))
    if per is not None:
        cls, n, pattern = "periodic", per[0], per[1]
    else:
        cls = "chaotic" if ci[0] > 0 else "quasi-periodic" if ci[0] <= 0 <= ci[1] else "not classified"
        n, pattern = None, ""
    nan = float("nan")
    return Motion(cls, lam, [ci[0], ci[1]], [lam], n, pattern, nan, nan, float(periods),
                  "ok" + ("; with chatter and carrying (pattern letters ?)" if carried else ""),
                  "two trajectories (separation 1e-8, event-driven integrator): chatter", final_state=y_end)


def motion_from(params: Params, state, mode, periods=1000) -> Motion:
    """What the motion continuing from (state, mode) is, e.g. from the end of a simulation."""
    if params.rm == 0 or mode in (ig.CARRIED_RIGHT, ig.CARRIED_LEFT):
        return classify_two_trajectory(params, state, mode, periods) if params.rm > 0 else \
            classify(params, state, periods)
    m = classify(params, state, periods)
    return classify_two_trajectory(params, state, ig.FREE, periods) if m.cls == "chatter" else m


def steady_motion(params: Params, start="limit-cycle", transient=200, periods=1000, **kw) -> Motion:
    """The motion reached from `start` after `transient` natural periods (adaptive event-driven
    integration), classified over the next `periods`."""
    y, _ = start_state(start, params)
    if transient > 0:
        par = np.array(params.kernel_args, float)
        mode = ig.NO_DAMPER if params.rm == 0 else ig.FREE
        out = ig.integrate(y, mode, transient * 2 * math.pi, 0.0, 1.0, 1, par, 1e-10, 1e-12, 0.1,
                           int(60 * transient + 1000), 10**8, 1e-6)
        y, mode_end = out[5], out[6]
        if mode_end not in (ig.FREE, ig.NO_DAMPER):
            return classify_two_trajectory(params, y, mode_end, periods)
    m = classify(params, y, periods, **kw)
    if m.cls == "chatter":  # the tangent run cannot cross a carried phase: two trajectories instead
        return classify_two_trajectory(params, y, ig.FREE, periods)
    return m
