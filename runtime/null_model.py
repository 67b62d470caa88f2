"""What a clean recording like this one looks like to `diagnose`: the null model, by simulation.

The calibrated baseline (friction, omega, x0 and the slow offset fitted; rm, chi from the impact
law where fitted, else the sheet's; the sheet's clearance) is simulated from the recording's own
state by the event-driven simulator, sampled like the recording (same times, same sensor: an
accelerometer's replicate is the acceleration averaged over each sample interval, so an impact is
a pulse), and the recording's measured noise (its spectrum, runtime/noise.NoiseModel) is added.
Each replicate then goes through the same calibration (runtime/baseline.build_context).

What the replicates give is the recording's own floor: the misfit a group shows when nothing is
missing (faint impacts the detector cannot see, flights across them, the integration's leftovers,
all at this recording's noise, impact rate and length). `diagnose` asks for it before it calls a
recording `unexplained` (runtime/verdict.decide): a misfit the paper's model also shows on its own
simulations is no evidence of missing physics.
"""
from __future__ import annotations

import math
import numpy as np

from . import integrator as ig
from .recording import Recording
from .simulation_check import integrate_model

REPLICATES = 3  # simulations per recording; each costs about one pipeline run


def _dampers(ctx):
    """[(source, rm, chi, d0 or None)]: the rig sheet's and the impact law's fit where usable."""
    rig, c = ctx.rec.rig, ctx.coef
    if not (rig.has_damper and ctx.half_clearance):
        return [("none", 0.0, 1.0, None)]
    d0 = ctx.half_clearance / c["x0"]
    out = []
    if ctx.rm > 0 and rig.restitution and 0 < rig.restitution <= 1:
        out.append(("from the rig sheet", ctx.rm, float(rig.restitution), d0))
    if ctx.impact_law_rm_chi() is not None:
        out.append(("fitted", *ctx.impact_law_rm_chi(), d0))
    return out or [("none", 0.0, 1.0, None)]


def _run(ctx, friction, damper, n, h):
    c = ctx.coef
    x0, w = c["x0"], c["omega"]
    i0 = max(4, int(round(0.25 * 2 * math.pi / w / ctx.dt)))
    u0, up0 = (ctx.x[i0] - ctx.offset[i0]) / x0, ctx.v[i0] / (x0 * w)
    _, rm, chi, d0 = damper
    periods = n * h / (2 * math.pi)
    out = integrate_model([u0, up0, u0, up0], n, h, friction["alpha"], friction["beta"], friction["gamma"],
                          (d0, rm, chi) if d0 else None, int(60 * periods + 1000))
    hit = np.abs(out[2][: int(out[4])]) == 1
    n_imp = int(np.count_nonzero(hit)) if d0 else 0
    # the impacts: times (s from the recording's start) and the primary's velocity jumps (m/s), by
    # momentum and restitution rm (1 + chi) / (1 + rm) of the closing speed
    events = ((out[1][: int(out[4])][hit] / w + ctx.t[i0] - ctx.t[0],
               rm * (1 + chi) / (1 + rm) * np.abs(out[3][: int(out[4])][hit]) * x0 * w) if d0 else None)
    return out[0], i0, ig.STATUS_TEXT[int(out[8])], n_imp, events


def _simulate(ctx, n, h):
    """Full state (u, u', u2, u2') of the baseline at n samples h apart (tau), from the recording's
    state a quarter period in; the sample index it starts at; status; which friction law; its impacts
    (times in s, primary velocity jumps in m/s; None without a damper).

    The friction law and the damper's rm, chi are the fitted ones or the rig sheet's, whichever
    simulation comes closer to the recording's amplitude and impact count (with a damper, impacts too
    faint to detect pull the free-flight and impact-law fits off; a null model that does not move like
    the recording calibrates nothing). Run once per (n, h): the visibility and the replicates share it."""
    if (n, h) in ctx.simulations:
        return ctx.simulations[n, h]
    sheet = ctx.rec.rig.friction
    laws = [("fitted", ctx.coef)] + ([("from the rig sheet", sheet)] if sheet else [])
    options = [(f"friction {a}, damper {b[0]}", fr, b) for a, fr in laws for b in _dampers(ctx)]
    x0 = ctx.coef["x0"]
    amp_rec = 0.5 * float(np.ptp(ctx.x[len(ctx.x) // 2:] - ctx.offset[len(ctx.x) // 2:]))
    imp_rec = 0 if ctx.imp is None else len(ctx.imp.t)
    best = None
    for name, fr, damper in options:
        state, i0, status, n_imp, events = _run(ctx, fr, damper, n, h)
        u = state[len(state) // 2:, 0]
        amp = 0.5 * x0 * float(np.ptp(u)) if np.all(np.isfinite(u)) else np.inf
        err = abs(math.log(max(amp, 1e-30) / max(amp_rec, 1e-30))) + abs(math.log((n_imp + 5) / (imp_rec + 5)))
        if best is None or err < best[0]:
            best = (err, state, i0, status, name, events)
    ctx.simulations[n, h] = best[1:]
    return best[1:]


def replicates(ctx, k=REPLICATES, seed=2024):
    """k synthetic recordings of the calibrated baseline, sampled and noised like ctx.rec
    (a list of (Recording, simulation status, which friction law and damper))."""
    rec = ctx.rec
    c = ctx.coef
    x0, w = c["x0"], c["omega"]
    rng = np.random.default_rng(seed)
    accel = rec.displacement is None
    n = len(ctx.t)
    if accel:  # velocities half a sample either side of each sample: the average acceleration
        state, i0, status, law, _ = _simulate(ctx, 2 * (n - 4) + 1, w * ctx.dt / 2)
        up = state[1::2, 1]
        a = x0 * w**2 * np.diff(up) / (w * ctx.dt)
        t = ctx.t[i0 + 1:i0 + 1 + len(a)]  # a[j] is centred on sample i0 + j + 1
        anoise = ctx.noise.accel  # measured on the acceleration (noise.PropagatedNoise)
    else:
        state, i0, status, law, _ = _simulate(ctx, n - 4, w * ctx.dt)
        t = ctx.t[i0:i0 + len(state)]
    out = []
    for _ in range(k):
        if accel:
            y = a[: len(t)] + anoise.sample(len(t), rng)
            r = Recording(time=t - t[0], displacement=None, acceleration=y, rig=rec.rig, path="(null replicate)")
        else:
            m = len(t)
            x = ctx.offset[i0:i0 + m] + x0 * state[:m, 0] + ctx.noise.sample(m, rng)
            r = Recording(time=t - t[0], displacement=x, acceleration=None, rig=rec.rig, path="(null replicate)")
        out.append((r, status, law))
    return out


def calibrated_replicates(ctx, k=REPLICATES):
    """The k replicates each calibrated as a recording is (runtime/baseline.build_context, and the impact
    visibility the naming rules ask for), built once per recording and shared by the misfit floors
    (null_statistics) and the candidates' null gains (runtime/null_gains.py):
    [(context or None, simulation status, friction law and damper, note or None)]."""
    if ctx.null_contexts is not None and len(ctx.null_contexts) >= k:
        return ctx.null_contexts[:k]
    from .baseline import build_context

    out = []
    for j, (rec, status, law) in enumerate(replicates(ctx, k)):
        try:
            c = build_context(rec)
            c.visibility = impact_visibility(c)
            note = None
        except Exception as exc:  # a replicate the pipeline cannot read is no floor; say so
            c, note = None, f"replicate {j}: {type(exc).__name__}: {exc}"[:160]
        out.append((c, status, law, note))
    ctx.null_contexts = out
    return out


def null_statistics(ctx, k=REPLICATES, log=lambda m: None) -> dict:
    """Each group's misfit on k replicates calibrated the same way, and the share of their free-flight
    residual the sparse regression explains (`structure`). Replicates that fail are counted in `notes`,
    not hidden."""
    from .misfit_location import sparse_residual

    groups, impacts, notes, structure = {}, [], [], []
    laws = set()
    for j, (c, status, law, note) in enumerate(calibrated_replicates(ctx, k)):
        laws.add(law)
        if c is None:
            notes.append(note)
            continue
        if status != "ok":
            notes.append(f"replicate {j}: simulation {status}")
        impacts.append(0 if c.imp is None else int(len(c.imp.t)))
        for name, g in c.groups.items():
            groups.setdefault(name, []).append(g.misfit)
        if "free_flight" in c.groups:
            structure.append(sparse_residual(c)["explained_fraction"])
    log("null model: " + ", ".join(f"{n} misfit {np.median(v):.2f}" for n, v in groups.items())
        + f" ({len(impacts)} replicates)")
    return {"replicates": len(impacts), "friction_law": sorted(laws), "groups": groups, "impacts": impacts,
            "notes": notes, "structure": structure}


def structure_floor(null):
    """The largest share of the free-flight residual that the sparse regression on (u, u') explains on the
    replicates (misfit_location.sparse_residual): what noise alone, at this recording's windows and noise
    shape, lets the regression pick up. None without replicates."""
    v = (null or {}).get("structure")
    return float(max(v)) if v else None


def floor(null, group):
    """The misfit a clean recording like this one shows in `group` (median over replicates; None if
    no replicate had the group)."""
    v = (null or {}).get("groups", {}).get(group)
    return float(np.median(v)) if v else None


def impact_visibility(ctx) -> dict | None:
    """Which impacts a clean recording like this one would let any detector see: the baseline simulated
    as for the replicates (the friction law and damper that move like the recording), its impacts'
    jumps against this recording's noise (runtime/impacts.visibility). None without a damper."""
    if not (ctx.rec.rig.has_damper and ctx.half_clearance) or ctx.noise is None:
        return None
    from .impacts import visibility

    w = ctx.coef["omega"]
    _, _, status, law, events = _simulate(ctx, len(ctx.t) - 4, w * ctx.dt)
    if events is None:
        return None
    vis = visibility(events[0], events[1], 2 * math.pi / ctx.omega_rig, ctx.dt, ctx.noise, len(ctx.t))
    vis.update(detected=0 if ctx.imp is None else int(len(ctx.imp.t)), model=law, simulation=status)
    return vis
