"""The damper rig's model with a named effect, simulated: what `diagnose` fitted, run forward.

One event-driven kernel (`simulate_effects`) carries the paper's model with the effects of the impact
damper's recordings, each through its generated kernel (generated/extensions.py, from derivation/):
- a law of the free flight: `spring_nonlinearity_features` or `friction_higher_order_features`
  (u'' + u + h(u') + f = 0, f = sum_j a_j g_j, each g_j less the powers the baseline's own terms took
  up in the fit: candidate_forms.candidate_basis), with the baseline's coefficients as refitted beside it;
- the guide's drag (`secondary_friction_features`, `..._secondary_acceleration`): the secondary
  decelerated by c w + mu sign(w), the primary feeling the reaction;
- restitution as a curve of impact speed (`restitution_velocity_node_weight`, `..._impact_map`);
- the clearance (`clearance_asymmetry_wall_gaps` with the fitted clearance).
A compliant contact and stick phases are not simulated here (`model_for` says so).

Integration: classical RK4 at a fixed step (at least 400 per natural period), each wall crossing located
on its step by bisection to 1e-12 in tau, then the impact map. A secondary whose relative speed after an
impact is below CHATTER_SPEED has come to rest on a wall: the run stops there (status `chatter`), the
samples after it NaN. Non-dimensional throughout (tau = omega t, lengths / x0).
"""
from __future__ import annotations

import math

import numba
import numpy as np

from ..generated import extensions as ext
from ..generated import oscillator as osc
from .candidate_forms import curve_of, weights_at

NO_LAW, SPRING, FRICTION = 0, 1, 2
OK, CHATTER, TOO_MANY = 0, 1, 2
STATUS = {OK: "ok", CHATTER: "chatter: the secondary came to rest on a wall (run stopped)",
          TOO_MANY: "stopped: too many impacts"}
CHATTER_SPEED = 1e-6
EVENT_TOL = 1e-12
STEPS_PER_PERIOD = 400


@numba.njit(cache=True)
def _law(x, kind, a, proj, centre, half):
    """f of the fitted law at x (u for a spring, u' in the fit's scaling for friction)."""
    if kind == SPRING:
        g = ext.spring_nonlinearity_features(x, 0.0, 0.0, centre, half)
    else:
        g = ext.friction_higher_order_features(0.0, x, 0.0, centre, half)
    f = 0.0
    for j in range(len(a)):
        gj = g[j]
        p = 1.0
        for m in range(proj.shape[0]):
            gj -= proj[m, j] * p
            p *= x
        f += a[j] * gj
    return f


@numba.njit(cache=True)
def _rhs(y, fric, kind, a, proj, centre, half, vscale, rm, drag, out):
    r = osc.free_flight_rhs(y[0], y[1], y[2], y[3], fric[0], fric[1], fric[2])
    acc1, acc2 = r[1], r[3]
    if kind == SPRING:
        acc1 -= _law(y[0], kind, a, proj, centre, half)
    elif kind == FRICTION:
        acc1 -= _law(y[1] * vscale, kind, a, proj, centre, half)
    if drag[0] != 0.0 or drag[1] != 0.0:
        w = y[3] - y[1]
        acc2 += ext.secondary_friction_secondary_acceleration(w, rm, drag[0], drag[1])
        g = ext.secondary_friction_features(y[0], y[1], w)
        acc1 -= drag[0] * g[0] + drag[1] * g[1]  # f = -drag: the reaction on the guide
    out[0], out[1], out[2], out[3] = y[1], acc1, y[3], acc2


@numba.njit(cache=True)
def _step(y, h, fric, kind, a, proj, centre, half, vscale, rm, drag, yo):
    k1, k2, k3, k4, t = np.empty(4), np.empty(4), np.empty(4), np.empty(4), np.empty(4)
    _rhs(y, fric, kind, a, proj, centre, half, vscale, rm, drag, k1)
    t[:] = y + 0.5 * h * k1
    _rhs(t, fric, kind, a, proj, centre, half, vscale, rm, drag, k2)
    t[:] = y + 0.5 * h * k2
    _rhs(t, fric, kind, a, proj, centre, half, vscale, rm, drag, k3)
    t[:] = y + h * k3
    _rhs(t, fric, kind, a, proj, centre, half, vscale, rm, drag, k4)
    yo[:] = y + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


@numba.njit(cache=True)
def _chi_at(speed, chi, nodes, chis):
    """The restitution at this closing speed: the fitted curve (candidate_forms.weights_at), else chi."""
    if len(nodes) == 0:
        return chi
    return float(np.dot(weights_at(speed, nodes), chis))


@numba.njit(cache=True)
def _gap(y, d0):
    g = ext.clearance_asymmetry_wall_gaps(y[0], y[2], d0, 0.0)
    return min(g[0], g[1]), (0 if g[0] <= g[1] else 1)


@numba.njit(cache=True)
def simulate_effects(y0, n, dtau, fric, d0, rm, chi, nodes, chis, speed_scale, kind, a, proj, centre, half,
                     vscale, drag, max_events):
    """x1 at n samples dtau apart from y0 = (x1, x1', x2, x2') at tau = 0, and the impacts (tau, wall
    +1 right / -1 left), their count and the status. fric: (alpha, beta, gamma); d0: half clearance;
    nodes, chis: the restitution curve (closing speed in m/s = speed_scale x non-dimensional; empty: chi);
    kind, a, proj, centre, half, vscale: the free-flight law (kind NO_LAW: none); drag: (c, mu)."""
    out = np.full(n, np.nan)
    ev_t = np.empty(max_events)
    ev_w = np.empty(max_events, dtype=np.int64)
    y = y0.copy()
    yn, yb = np.empty(4), np.empty(4)
    sub = max(1, int(math.ceil(dtau / (2 * math.pi / STEPS_PER_PERIOD))))
    h = dtau / sub
    nev, t, last = 0, 0.0, -1.0
    for i in range(n):
        out[i] = y[0]
        for _ in range(sub):
            _step(y, h, fric, kind, a, proj, centre, half, vscale, rm, drag, yn)
            g, wall = _gap(yn, d0)
            if rm > 0 and g < 0.0:
                lo, hi = 0.0, 1.0
                while (hi - lo) * h > EVENT_TOL:
                    mid = 0.5 * (lo + hi)
                    _step(y, mid * h, fric, kind, a, proj, centre, half, vscale, rm, drag, yb)
                    gm, _ = _gap(yb, d0)
                    if gm < 0.0:
                        hi = mid
                    else:
                        lo = mid
                _step(y, hi * h, fric, kind, a, proj, centre, half, vscale, rm, drag, yb)
                _, wall = _gap(yb, d0)
                c = _chi_at(abs(yb[3] - yb[1]) * speed_scale, chi, nodes, chis)
                post = ext.restitution_velocity_impact_map(yb[1], yb[3], rm, c)
                # the rest of the step from the impact on
                yb[1], yb[3] = post[0], post[1]
                tb = t + hi * h
                if abs(yb[3] - yb[1]) < CHATTER_SPEED or tb - last < 1e-9:
                    return out, ev_t[:nev], ev_w[:nev], nev, CHATTER
                if nev >= max_events:
                    return out, ev_t[:nev], ev_w[:nev], nev, TOO_MANY
                ev_t[nev] = tb
                ev_w[nev] = 1 if wall == 0 else -1
                nev += 1
                last = tb
                _step(yb, (1.0 - hi) * h, fric, kind, a, proj, centre, half, vscale, rm, drag, yn)
                g2, _ = _gap(yn, d0)
                if g2 < 0.0:  # a second crossing within the step: take the rest of it rigidly at the wall
                    yn[:] = yb
            y[:] = yn
            t += h
    return out, ev_t[:nev], ev_w[:nev], nev, OK


def model_for(ctx, best, d0, rm, chi, rm_chi_from) -> dict | None:
    """The named candidate as the kernel's arguments, or {'note': why not} for effects it does not carry.

    best: diagnose's accepted candidate (verdict.score_candidate), with `_law` from the fitter where the
    free flight's law and the refitted baseline are needed; d0, rm, chi: the baseline simulation's
    (simulation_check.damper_check), kept where the effect does not refit them (`rm_chi_from` says which)."""
    c = ctx.coef
    x0, w = c["x0"], c["omega"]
    m = dict(omega=w, fric=np.array([c["alpha"], c["beta"], c["gamma"]]), d0=d0, rm=rm, chi=chi,
             rm_chi_from=f"the baseline's ({rm_chi_from})", nodes=np.empty(0), chis=np.empty(0), kind=NO_LAW,
             a=np.zeros(1), proj=np.zeros((1, 1)), centre=0.0, half=1.0, vscale=1.0, drag=np.zeros(2),
             effect=best["effect"])
    p = best["params"]
    e = best["effect"]
    if e == "clearance_asymmetry":
        m["d0"] = 0.5 * p["clearance_m"] / x0
        _refitted_impact_law(m, best.get("_law"), "at the fitted clearance")
    elif e == "restitution_velocity":
        m["nodes"], m["chis"] = curve_of(p)
        if "rm" in p:
            m.update(rm=p["rm"], rm_chi_from="rm refitted with the curve")
    elif e == "secondary_friction":
        m["drag"] = np.array([p.get("c_drag", 0.0), p.get("mu_drag", 0.0)])
        _refitted_impact_law(m, best.get("_law"), "on the dragged flights")
    elif e in ("spring_nonlinearity", "friction_higher_order") and best.get("_law") is not None:
        law = best["_law"]
        refit = law["refit"]  # the baseline's coefficients refitted beside the law (weak form)
        m.update(omega=refit["omega"], fric=np.array([refit["alpha"], refit["beta"], refit["gamma"]]),
                 kind=SPRING if e == "spring_nonlinearity" else FRICTION, a=np.asarray(law["a"], float),
                 proj=np.asarray(law["proj"], float), centre=law["centre"], half=law["half"],
                 # the law was fitted on u' = v / (x0 omega_baseline); the simulation's is v / (x0 omega_refit)
                 vscale=refit["omega"] / w)
    else:
        return {"note": f"{e} is not simulated with a damper (a compliant contact's duration and stick phases "
                "are not in the event-driven kernel)"}
    if not (m["rm"] > 0 and m["chi"] and 0 < m["chi"] <= 1):
        return {"note": "no usable rm, chi for the simulation"}
    return m


def _refitted_impact_law(m, law, where):
    """The simulation's rm and chi from the impact law the candidate refitted (`law`: rm, chi; a clearance's
    at its fitted length, a drag's on its dragged flights), where they are physical: the baseline's took up
    the effect's imprint on the secondary's jumps, and simulated beside the effect would count it twice."""
    if law and law["rm"] > 0 and 0 < law["chi"] <= 1:
        m.update(rm=law["rm"], chi=law["chi"], rm_chi_from=f"refitted {where}")
    elif law:
        m["rm_chi_from"] += f"; refitted {where} they are unphysical: rm {law['rm']:.3g}, chi {law['chi']:.3g}"


def run(m: dict, u0, up0, n, dt_s, x0):
    """(u samples, impact times in s, walls, status) of model m from the primary's (u0, up0), the secondary
    released centred and moving with the primary (as simulation_check.simulate_damper)."""
    w = m["omega"]
    periods = n * w * dt_s / (2 * math.pi)
    y0 = np.array([u0, up0, u0, up0], float)
    u, ev_t, ev_w, _, status = simulate_effects(
        y0, n, w * dt_s, m["fric"], float(m["d0"]), float(m["rm"]), float(m["chi"]), m["nodes"], m["chis"],
        x0 * w, int(m["kind"]), m["a"], m["proj"], float(m["centre"]), float(m["half"]), float(m["vscale"]),
        m["drag"], int(60 * periods + 1000))
    return u, ev_t / w, ev_w, STATUS[int(status)]
