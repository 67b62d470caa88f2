"""Bifurcation diagrams and basin stability over d0: the data behind the report's section.

* brute force: for each d0 and start, the motion after a transient (event-driven integrator),
  then its post-impact primary velocities x1' at right-wall impacts (the Poincare section) and
  its largest Lyapunov exponent (`lyapunov.classify`);
* continued branches: exact orbits (pseudo-arclength, with their special points and stability)
  and the analytic solution, in the same section coordinate x1' just after the right-wall impact;
* basin stability: the fraction of random starts (stated distribution) reaching each attractor,
  attractors told apart by their section states (not by pattern or amplitude).
Non-dimensional throughout.
"""
from __future__ import annotations

import math

import numpy as np

from . import analytic
from . import integrator as ig
from .continuation import CorrectorFailed, continue_analytic, continue_orbit_palc
from .lyapunov import classify, classify_two_trajectory
from .params import InputError, Params
from .simulate import start_state

SECTION_POINTS = 100  # last right-wall section points kept per run


def _settle(params: Params, y, transient):
    par = np.array(params.kernel_args, float)
    out = ig.integrate(y, ig.FREE, transient * 2 * math.pi, 0.0, 1.0, 1, par, 1e-10, 1e-12, 0.1,
                       int(60 * transient + 1000), 10**8, 1e-6)
    return out[5], out[6]


def motion_after(params: Params, y0, transient=200, periods=300):
    """(Motion, section x1' values) of the motion from state y0 after `transient` periods."""
    y, mode = _settle(params, y0, transient)
    if mode == ig.FREE:
        m = classify(params, y, periods)
        if m.cls != "chatter":
            xs = m.section_states[-SECTION_POINTS:, 1] if m.section_states is not None else np.empty(0)
            return m, xs
    return classify_two_trajectory(params, y, mode, periods), np.empty(0)


def brute_force(rm, chi, d0s, starts=("limit-cycle", "rest"), transient=200, periods=300, progress=None):
    """Rows (d0, start, class, lyapunov, ci_low, ci_high, pattern, [x1' section values])."""
    rows = []
    for i, d0 in enumerate(d0s):
        p = Params(d0=float(d0), rm=rm, chi=chi)
        for st in starts:
            m, xs = motion_after(p, start_state(st, p)[0], transient, periods)
            rows.append((float(d0), st, m.cls, m.lyapunov, m.ci[0], m.ci[1], m.pattern, xs.tolist()))
        if progress:
            progress(i + 1)
    return rows


def _post_impact_velocity(x, params):
    un = analytic.recover(x, params)
    return -un["rho1"] * un["c1"] + math.sqrt(1 - un["rho1"] ** 2) * un["d1"]


def analytic_branch(rm, chi, d0_start, d0_lo, d0_hi, max_steps=150):
    """The analytic branch through the chosen root at d0_start, both ways: [(d0, x1')], specials."""
    p = Params(d0=d0_start, rm=rm, chi=chi)
    pts, special = [], []
    for stop in (d0_lo, d0_hi):
        try:
            br = continue_analytic(p, "d0", stop, max_steps=max_steps, ds_max=0.05)
        except (InputError, CorrectorFailed):
            continue
        seg = [(pt.p, _post_impact_velocity(pt.x, p.with_(d0=pt.p))) for pt in br.points]
        pts.append(seg)
        special += [(s.kind, s.p, _post_impact_velocity(np.array(s.x), p.with_(d0=s.p))) for s in br.special]
    return pts, special


def orbit_branch(rm, chi, d0_start, d0_lo, d0_hi, pattern="RL", guess=None, max_steps=150):
    """Exact-orbit branch through (d0_start, guess) both ways: segments [(d0, x1', stable)], specials."""
    p = Params(d0=d0_start, rm=rm, chi=chi)
    segs, special = [], []
    for stop in (d0_lo, d0_hi):
        try:
            br = continue_orbit_palc(p, "d0", stop, pattern=pattern, guess=guess, max_steps=max_steps, ds_max=0.05)
        except (InputError, CorrectorFailed):
            continue
        segs.append([(pt.p, float(pt.x[1]), bool(pt.info["stable"])) for pt in br.points])
        special += [(s.kind, s.p, float(s.x[1])) for s in br.special]
    return segs, special


def _same_attractor(a, b, A1):
    """Periodic motions: the same when their section states coincide (to 1e-4 A1). Chaotic and
    quasi-periodic motions of one class are grouped together: their extent over a finite window
    fluctuates too much (intermittency) to tell attractors apart by it; the group reports the
    range of extents."""
    if a["cls"] != b["cls"]:
        return False
    if a["cls"] == "periodic" and len(a["section"]) and len(b["section"]):
        d = min(np.linalg.norm(np.asarray(a["section"]) - s, axis=1).min() for s in b["section"][-3:])
        # a slowly converging orbit is still that far from its limit: tolerance from its recurrence
        return d < max(1e-4 * A1, 10 * max(a["recurrence"], b["recurrence"]))
    return True


def basin_stability(rm, chi, d0s, n_starts=8, transient=200, periods=200, seed=0, progress=None):
    """For each d0: the attractors reached from `n_starts` random starts, x1, x1' uniform in
    [-A1, A1], x2 - x1 uniform in (-d0, d0), x2' = 0 (seeded), and the fraction reaching each.
    The limit-cycle start's attractor is marked."""
    rng = np.random.default_rng(seed)
    out = []
    for i, d0 in enumerate(d0s):
        p = Params(d0=float(d0), rm=rm, chi=chi)
        A1 = analytic.limit_cycle(p)["A1"]
        starts = [("limit-cycle", start_state("limit-cycle", p)[0])]
        for _ in range(n_starts):
            x1, y1 = rng.uniform(-A1, A1, 2)
            starts.append(("random", np.array([x1, y1, x1 + rng.uniform(-0.999, 0.999) * d0, 0.0])))
        groups = []
        for label, y0 in starts:
            y, mode = _settle(p, y0, transient)
            par = np.array(p.kernel_args, float)
            # the attractor's extent: half peak-to-peak over 100 periods (a chaotic motion's extent
            # over a few periods fluctuates)
            amp_run = ig.integrate(y, mode, 100 * 2 * math.pi, 0.0, 0.1, 6284, par, 1e-10, 1e-12, 0.1, 10**6, 10**8,
                                   1e-6)
            x = amp_run[0][:, 0]
            amp = 0.5 * float(np.nanmax(x) - np.nanmin(x))
            if mode == ig.FREE:
                m = classify(p, y, periods)
                if m.cls == "chatter":
                    m = classify_two_trajectory(p, y, ig.FREE, periods)
            else:
                m = classify_two_trajectory(p, y, mode, periods)
            sec = m.section_states[-12:, :3] if m.section_states is not None and len(m.section_states) else []
            rec = {"cls": m.cls, "amplitude": amp, "section": np.asarray(sec), "pattern": m.pattern,
                   "lyapunov": m.lyapunov, "recurrence": m.section_recurrence if m.cls == "periodic" else 0.0}
            for g in groups:
                if _same_attractor(g, rec, A1):
                    g["count"] += label == "random"
                    g["limit_cycle_start"] |= label == "limit-cycle"
                    g["extent"] = (min(g["extent"][0], amp), max(g["extent"][1], amp))
                    break
            else:
                groups.append(dict(rec, count=int(label == "random"), limit_cycle_start=label == "limit-cycle",
                                   extent=(amp, amp)))
        out.append((float(d0), [{"class": g["cls"], "pattern": g["pattern"], "Ac_over_Au": g["amplitude"] / A1,
                                 "Ac_over_Au_range": [g["extent"][0] / A1, g["extent"][1] / A1],
                                 "lyapunov": g["lyapunov"], "fraction": g["count"] / n_starts,
                                 "limit_cycle_start": g["limit_cycle_start"]} for g in groups]))
        if progress:
            progress(i + 1)
    return out
