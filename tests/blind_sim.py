"""An independent simulator of the friction-driven oscillator with an impact damper, for the blind catalogue.

Written apart from runtime/ and derivation/: SI units throughout, its own force laws, its own event handling.

State y = [X, V, Z, W]: X the primary's displacement from the spring's unstretched position (m), V its
velocity (m/s), Z = x2 - x1 the secondary's position relative to the primary (m, walls at Z = +-d/2), W its
relative velocity (m/s). Eq. (1) of Zinjade & Mallik: M X'' + f_spring(X) = F(V0 - X') (+ the secondary's
reaction). The kinetic friction F(s) of slip s = V0 - X' is a cubic about V0 (the paper's eq. (4)) plus, where
an effect asks, a term beyond the cubic.

Integration: scipy's DOP853 stepped by hand at rtol 1e-10, max step T/60. Events (walls, zero slip, release
from sticking or from a wall, end of a compliant contact) are looked for at the step's end and at 8 interior
points of the dense output; for the walls, a turning point of the relative motion between two such points is
located and its gap checked, so a crossing and re-crossing inside one step (a grazing impact) is not missed;
each root is refined by brentq on the dense output and the solver restarts from the event.
Bit-reproducible on any machine: the integration runs under fp_reproducible.reproducible.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.integrate import DOP853
from scipy.optimize import brentq

from fp_reproducible import reproducible

G = 9.81
N_INTERIOR = 8  # interior dense-output points checked per step for sign changes


class Sticks(RuntimeError):
    """The primary reached belt speed in a recording whose physics forbids sticking (caller redraws)."""


class Diverged(RuntimeError):
    """The motion left the range where the laws hold (caller redraws)."""


@dataclass
class System:
    """All true parameters, SI. Effects are dicts {'form': ..., params...} or None."""

    M: float
    k: float
    F0: float  # kinetic friction at slip V0 = k * x0
    V0: float
    F1: float  # dF/ds at s = V0
    F2: float
    F3: float
    m: float = 0.0  # secondary mass; 0: no damper
    d: float = 0.0  # total free travel of the secondary
    e: float = 0.75  # restitution (rigid impacts) unless `restitution` gives a law
    spring: dict | None = None
    friction_extra: dict | None = None
    restitution: dict | None = None
    drag: dict | None = None
    contact: dict | None = None
    static: dict | None = None  # {'s': ..} static friction = (1 + s) F_k(0+); sticking allowed
    _extra_cache: dict = field(default_factory=dict, repr=False)

    @property
    def x0(self):
        return self.F0 / self.k

    @property
    def omega(self):
        return math.sqrt(self.k / self.M)

    # ---- force laws ----
    def spring_force(self, X):
        f = self.k * X
        sp = self.spring
        if sp is None:
            return f
        x = X - self.x0
        L = sp["L"]
        if sp["form"] == "tanh2":  # k x (1 + c tanh^2(x/L)) about equilibrium: hardening (c > 0) or softening
            return f + self.k * x * sp["c"] * math.tanh(x / L) ** 2
        if sp["form"] == "quad_quartic":  # asymmetric: k (q x^2 / L + r x^4 / L^3)
            return f + self.k * (sp["q"] * x * x / L + sp["r"] * x**4 / L**3)
        raise ValueError(sp["form"])

    def _extra_shape(self, s):
        """The shape h at a scalar slip s (math, not numpy's vectorized exp and tanh, whose last bit
        depends on the CPU's SIMD)."""
        return self._shape_and_derivs(float(s))[0]

    def _shape_and_derivs(self, s):
        fe = self.friction_extra
        w = fe["w"]
        u = (s - fe["centre"]) / w if "centre" in fe else s / w  # bump_* and step_tanh: centred at a slip
        form = fe["form"]
        if form == "stribeck_exp":
            e = math.exp(-u)
            d = (e, -e, e, -e)
        elif form in ("stribeck_gauss", "bump_gauss"):
            e = math.exp(-u * u)
            d = (e, -2 * u * e, (4 * u * u - 2) * e, (12 * u - 8 * u**3) * e)
        elif form in ("stribeck_rational", "bump_rational"):
            q = 1.0 + u * u
            d = (1 / q, -2 * u / q**2, (6 * u * u - 2) / q**3, 24 * u * (1 - u * u) / q**4)
        elif form in ("tanh_coulomb", "step_tanh"):
            th = math.tanh(u)
            d = (th, 1 - th * th, -2 * th * (1 - th * th), (1 - th * th) * (6 * th * th - 2))
        else:
            raise ValueError(form)
        return tuple(v / w**n for n, v in enumerate(d))  # d^n h / ds^n = (d^n h / du^n) / w^n

    def _extra_taylor(self):
        """Value and first three derivatives of the shape at s = V0 (closed forms), so the added term is
        purely beyond the cubic series: the sheet's alpha, beta, gamma stay the local coefficients."""
        if "t" not in self._extra_cache:
            self._extra_cache["t"] = self._shape_and_derivs(self.V0)
        return self._extra_cache["t"]

    def friction_extra_force(self, s):
        """eps F0 (h(s) - cubic) / norm: the cubic taken out is the Taylor cubic of h at V0, or, where the
        effect gives one ("cubic": [p0, p1, p2, p3], h ~ sum p_j (s - V0)^j), that cubic (the catalogue's
        least-squares cubic of h over the slips of the motion)."""
        fe = self.friction_extra
        if fe is None:
            return 0.0
        ds = s - self.V0
        if "cubic" in fe:
            p0, p1, p2, p3 = fe["cubic"]
            rem = float(self._extra_shape(s)) - (p0 + p1 * ds + p2 * ds * ds + p3 * ds**3)
        else:
            h0, h1, h2, h3 = self._extra_taylor()
            rem = float(self._extra_shape(s)) - (h0 + h1 * ds + h2 * ds * ds / 2 + h3 * ds**3 / 6)
        return fe["eps"] * self.F0 * rem / fe["norm"]

    def kinetic(self, s):
        """Kinetic friction magnitude at slip s >= 0 (or the polynomial continued, for the pure-slip model)."""
        ds = s - self.V0
        return self.F0 + self.F1 * ds + self.F2 * ds * ds / 2 + self.F3 * ds**3 / 6 + self.friction_extra_force(s)

    def friction(self, s, hint=1.0):
        """Force of the belt on the primary (+X) at slip s. With sticking allowed, Coulomb-like: the kinetic
        law in |s| with the sign of s (at s = 0 exactly, the sign of the slip about to start: `hint`);
        without, the paper's pure-slip polynomial."""
        if self.static is None:
            return self.kinetic(s)
        return math.copysign(self.kinetic(abs(s)), s if s != 0 else hint)

    def static_limit(self):
        return (1 + self.static["s"]) * self.kinetic(0.0)

    def _contact_damping(self):
        if "lam_v" not in self._extra_cache:
            self._extra_cache["lam_v"] = contact_damping_for(self.e)
        return self._extra_cache["lam_v"]

    def restitution_at(self, vr):
        r = self.restitution
        if r is None:
            return self.e
        if r["form"] == "power":  # e = e_ref (v / v_ref)^-p
            e = r["e_ref"] * (max(vr, 1e-9) / r["v_ref"]) ** (-r["p"])
        elif r["form"] == "exp":  # e = e_lo + (e_hi - e_lo) exp(-v / v_star)
            e = r["e_lo"] + (r["e_hi"] - r["e_lo"]) * math.exp(-vr / r["v_star"])
        else:
            raise ValueError(r["form"])
        return min(max(e, 0.02), 1.0)

    def secondary_force(self, Z, W, side, v_in):
        """Force on the secondary (drag relative to its guide on the primary, and a compliant wall)."""
        f = 0.0
        dr = self.drag
        if dr is not None:
            f -= dr["c"] * W
            if dr["mu"] > 0:
                f -= dr["mu"] * self.m * G * math.tanh(W / dr["w"])
        if side != 0:  # compliant contact: Hertz K delta^1.5 (1 + lam delta'), lam v_in set so an isolated
            c = self.contact  # collision rebounds with the restitution e (Hunt-Crossley type damping)
            delta = side * Z - self.d / 2
            if delta > 0:
                ddelta = side * W
                lam = self._contact_damping() / max(v_in, 1e-6)
                fc = c["K"] * delta**1.5 * (1 + lam * ddelta)
                if fc > 0:
                    f -= side * fc
        return f


@reproducible
def _hertz_rebound(c):
    """Rebound speed / approach speed of an isolated collision delta'' = -delta^1.5 (1 + c delta'), delta'(0) = 1
    (K / m_eff = 1 and v_in = 1 lose no generality: the ratio depends on lam v_in = c only)."""
    from scipy.integrate import solve_ivp

    def f(t, y):
        return [y[1], -max(y[0], 0.0) ** 1.5 * max(1 + c * y[1], 0.0)]

    def out(t, y):
        return y[0]
    out.terminal, out.direction = True, -1
    sol = solve_ivp(f, (0, 50), [0.0, 1.0], events=out, rtol=1e-10, atol=1e-12, first_step=1e-3)
    return -sol.y_events[0][0][1]


def contact_damping_for(e):
    """The c = lam v_in of Hunt-Crossley damping whose isolated collision has restitution e."""
    return brentq(lambda c: _hertz_rebound(c) - e, 1e-6, 50.0, xtol=1e-10)


@dataclass
class Mode:
    stuck: bool = False
    sec: str = "free"  # 'none' (no damper), 'free', 'carried', 'contact'
    side: int = 0  # wall of a carried or contact phase: +1 right (Z = +d/2), -1 left
    v_in: float = 0.0  # approach speed of the current compliant contact
    hint: float = 1.0  # sign of the slip starting at a release from sticking


@dataclass
class Result:
    t: np.ndarray  # query times
    y: np.ndarray  # states at the query times (4, n)
    impacts: list  # (t, wall side, approach speed, restitution, V before, V after, W before, W after)
    sticks: list  # (t_start, t_end)
    contacts: list  # (t_start, t_end, side, approach speed, separation speed)
    carried_time: float
    n_steps: int


def _rhs(sys_: System, mode: Mode):
    M, m, V0 = sys_.M, sys_.m, sys_.V0

    def f(t, y):
        X, V, Z, W = y
        if mode.sec in ("none", "carried"):
            if mode.stuck:
                return np.array([V0, 0.0, 0.0, 0.0])
            a = (sys_.friction(V0 - V, mode.hint) - sys_.spring_force(X)) / (M + (m if mode.sec == "carried" else 0.0))
            return np.array([V, a, 0.0, 0.0])
        fs = sys_.secondary_force(Z, W, mode.side if mode.sec == "contact" else 0, mode.v_in)
        a1 = 0.0 if mode.stuck else (sys_.friction(V0 - V, mode.hint) - sys_.spring_force(X) - fs) / M
        return np.array([V0 if mode.stuck else V, a1, W, fs / m - a1])

    return f


def _events(sys_: System, mode: Mode, allow_stick_slip_check: bool):
    """[(name, g(t, y), direction)]: direction -1 fires on + -> -, +1 on - -> +, 0 on either."""
    V0, d2, M, m = sys_.V0, sys_.d / 2, sys_.M, sys_.m
    ev = []
    if not mode.stuck and allow_stick_slip_check:
        ev.append(("slip_zero", lambda t, y: V0 - y[1], 0))  # (these linear ones take arrays of states)
    if mode.stuck:
        def required(t, y):
            fs = 0.0 if mode.sec in ("none", "carried") else sys_.secondary_force(y[2], y[3], 0, 0.0)
            return sys_.spring_force(y[0]) + fs
        lim = sys_.static_limit()
        ev.append(("release", lambda t, y: abs(required(t, y)) - lim, +1))
    if mode.sec == "free":
        ev.append(("wall_right", lambda t, y: d2 - y[2], -1))
        ev.append(("wall_left", lambda t, y: d2 + y[2], -1))
    elif mode.sec == "contact":
        ev.append(("contact_end", lambda t, y: mode.side * y[2] - d2, -1))
    elif mode.sec == "carried" and not mode.stuck:
        side = mode.side

        def accel(t, y):
            return side * (sys_.friction(V0 - y[1], mode.hint) - sys_.spring_force(y[0])) / (M + m)
        ev.append(("carried_release", accel, +1))
    return ev


VECTOR_EVENTS = ("slip_zero", "wall_right", "wall_left", "contact_end")


def _first_crossing(ev, ts, ys, dense):
    """Earliest (name, bracket, g) of a sign change among the checked points. For the walls, a turning point
    of Z between two checked points (W changes sign) is located and its gap checked too, so a grazing
    excursion past a wall, however shallow, is found."""
    best = None
    for name, g, direction in ev:
        if name in VECTOR_EVENTS:
            vals = np.asarray(g(ts, ys), float).copy()
        else:
            vals = np.array([g(t, ys[:, i]) for i, t in enumerate(ts)])
        # a zero at the step's start (we restarted exactly on this surface) takes the sign of what follows
        if vals[0] == 0.0:
            vals[0] = vals[1]
        wall = {"wall_right": 1, "wall_left": -1}.get(name, 0)
        for i in range(1, len(ts)):
            a, b = vals[i - 1], vals[i]
            hit = (a > 0 > b) if direction < 0 else (a < 0 < b) if direction > 0 else (a * b < 0)
            if hit:
                bracket = (ts[i - 1], ts[i])
            elif wall and a > 0 and b > 0 and wall * ys[3, i - 1] > 0 > wall * ys[3, i]:
                # Z turns round between the two points: is the gap negative at the turning point?
                tt = brentq(lambda t: dense(t)[3], ts[i - 1], ts[i], xtol=1e-14)
                if g(tt, dense(tt)) >= 0:
                    continue
                hit, bracket = True, (ts[i - 1], tt)
            if hit:
                if best is None or bracket[1] < best[1][1]:
                    best = (name, bracket, g)
                break
    return best


@reproducible
def simulate(sys_: System, y0, t_end, query_t, max_step=None, W_min=None,
             raise_on_stick=False):
    """Integrate from t = 0 to t_end; return the states at the sorted times `query_t`.

    raise_on_stick: for physics without static friction, reaching zero slip raises Sticks (the pure-slip
    polynomial law would otherwise continue through it).
    """
    query_t = np.asarray(query_t, float)
    out = np.empty((4, len(query_t)))
    qi = 0
    T = 2 * math.pi / sys_.omega
    max_step = max_step or T / 60
    W_min = W_min if W_min is not None else 1e-5 * sys_.x0 * sys_.omega
    y = np.array(y0, float)
    damper = sys_.m > 0
    mode = Mode(sec="free" if damper else "none")
    scale = np.array([sys_.x0, sys_.x0 * sys_.omega, sys_.x0, sys_.x0 * sys_.omega])
    impacts, sticks, contacts = [], [], []
    carried_time, carried_start, stick_start, contact_start = 0.0, None, None, None
    t = 0.0
    n_steps = 0
    check_zero_slip = sys_.static is not None or raise_on_stick
    recent = []  # recent impact times at one wall, for chatter
    while t < t_end:
        ms = max_step if mode.sec != "contact" else min(max_step, sys_.contact["Tc"] / 40)
        solver = DOP853(_rhs(sys_, mode), t, y, t_end, max_step=ms, rtol=1e-10, atol=1e-11 * scale)
        ev = _events(sys_, mode, check_zero_slip)
        event = None
        while solver.status == "running":
            solver.step()
            n_steps += 1
            if solver.status == "failed":
                raise Diverged(f"integration failed at t = {solver.t:.4g} s")
            dense = solver.dense_output()
            t_old, t_new = solver.t_old, solver.t
            ts = np.linspace(t_old, t_new, N_INTERIOR + 2)
            ys = dense(ts)
            hit = _first_crossing(ev, ts, ys, dense) if ev else None
            if hit is not None:
                name, (a, b), g = hit
                te = brentq(lambda tt: g(tt, dense(tt)), a, b, xtol=1e-13, rtol=1e-14)
                ye = dense(te)
                t_stop = te
            else:
                t_stop = t_new
            qj = int(np.searchsorted(query_t, t_stop, side="right"))
            if qj > qi:
                out[:, qi:qj] = dense(query_t[qi:qj])
                qi = qj
            if hit is not None:
                event = (name, te, ye)
                break
            if not np.all(np.isfinite(solver.y)) or abs(solver.y[0]) > 50 * sys_.x0 + 1.0:
                raise Diverged("the motion diverged")
        if event is None:
            t, y = solver.t, solver.y
            break
        name, t, y = event
        y = np.array(y, float)
        if name == "slip_zero":
            if raise_on_stick or sys_.static is None:
                raise Sticks(f"zero slip at t = {t:.4g} s")
            mode.stuck = True
            y[1] = sys_.V0
            stick_start = t
        elif name == "release":
            fs = 0.0 if mode.sec in ("none", "carried") else sys_.secondary_force(y[2], y[3], 0, 0.0)
            mode.hint = 1.0 if sys_.spring_force(y[0]) + fs > 0 else -1.0
            mode.stuck = False
            sticks.append((stick_start, t))
            stick_start = None
        elif name in ("wall_right", "wall_left"):
            side = 1 if name == "wall_right" else -1
            y[2] = side * sys_.d / 2
            W = y[3]
            if sys_.contact is not None:
                mode.sec, mode.side, mode.v_in = "contact", side, abs(W)
                contact_start = t
            else:
                vr = abs(W)
                e = sys_.restitution_at(vr)
                Vb = y[1]
                y[1] = Vb + sys_.m * (1 + e) * W / (sys_.M + sys_.m)
                y[3] = -e * W
                impacts.append((t, side, vr, e, Vb, y[1], W, y[3]))
                recent = [tt for tt in recent if t - tt < 2e-3] + [t]
                if abs(y[3]) < W_min or len(recent) > 40:  # chatter has ended: the secondary rides on the wall
                    y[1] = y[1] + sys_.m * y[3] / (sys_.M + sys_.m)  # common velocity, momentum kept
                    y[3] = 0.0
                    mode.sec, mode.side = "carried", side
                    carried_start = t
                    recent = []
                if mode.stuck and y[1] != sys_.V0:  # an impulse breaks the stick
                    mode.stuck = False
                    sticks.append((stick_start, t))
                    stick_start = None
        elif name == "contact_end":
            contacts.append((contact_start, t, mode.side, mode.v_in, abs(y[3])))
            y[2] = mode.side * sys_.d / 2
            mode.sec, mode.side = "free", 0
        elif name == "carried_release":
            carried_time += t - carried_start
            mode.sec, mode.side = "free", 0
        else:
            raise AssertionError(name)
    if stick_start is not None:
        sticks.append((stick_start, t_end))
    if carried_start is not None and mode.sec == "carried":
        carried_time += t_end - carried_start
    while qi < len(query_t):  # only if t_end < last query
        out[:, qi] = np.nan
        qi += 1
    return Result(query_t, out, impacts, sticks, contacts, carried_time, n_steps)


def system_from_nondim(M, k, x0, v_belt, alpha, beta, gamma, rm=0.0, d0=1.0, chi=0.75, **effects):
    """SI system from the paper's non-dimensional coefficients (its definitions below eq. (6)):
    alpha = F1 / sqrt(M k), beta = F2 F0 / (2 M k), gamma = F3 F0^2 / (6 (M k)^1.5); V0 = v_belt x0 omega."""
    F0 = k * x0
    omega = math.sqrt(k / M)
    return System(M=M, k=k, F0=F0, V0=v_belt * x0 * omega, F1=alpha * math.sqrt(M * k),
                  F2=2 * M * k * beta / F0, F3=6 * gamma * (M * k) ** 1.5 / F0**2,
                  m=rm * M, d=2 * d0 * x0, e=chi, **effects)
