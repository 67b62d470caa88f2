"""Stick-slip: phases where the primary moves with the belt, the belt speed fitted through them, and the
stick_slip candidate (the free flights refitted with the stuck samples left out).

While stuck, static friction holds the primary to the belt: X is a straight line of slope V0 and the
paper's equation of motion does not hold. The phases are found from a smoothed velocity near the belt
speed and trimmed by the model itself (X'' = 0 where the mass sticks).
"""
from __future__ import annotations

import math

import numpy as np
from scipy.signal import savgol_filter

from ..generated import extensions as ext
from .baseline import Z_CAP, Ctx, Group
from .noise import velocity_noise
from .signal import odd

MIN_STICK_FRACTION = 0.02  # sustained sticking in at least this share of the samples: a stick-slip motion
# a stuck sample's smoothed velocity is within this many of its noise's standard deviations of the belt's
# (chosen on the blind tune halves' 12 stick-slips: 5 took the approach and the release into the stick
# phases at 0.3-1 % noise, 30-60 % of the phases' samples sliding; 3 broke the phases at 0.1 %)
STICK_TOL_SIGMAS = 4.0


def runs_of(mask):
    """(start, stop) of each run of True in a boolean array (stop exclusive)."""
    edges = np.flatnonzero(np.diff(np.concatenate([[0], np.asarray(mask).astype(int), [0]])))
    return list(zip(edges[::2], edges[1::2]))


def stuck_fraction(ctx: Ctx) -> float:
    """Share of the samples where the mass moves with the belt: at the sheet's belt speed or at the one
    fitted from the recording (a sheet can be off), the latter only in the sheet's direction and within a
    factor 2 of it (a speed against the belt's, or far below it, is a plateau of the motion's own velocity
    near its peak, not a stick phase; fit_belt_speed keeps a speed off the sheet only where its phases are
    straight)."""
    stuck = float(stick_phases(ctx)[0].mean())
    fitted, sheet = fit_belt_speed(ctx), ctx.rec.rig.belt_speed_m_per_s
    if fitted is not None and (not sheet or 0.5 < fitted[0] / sheet < 2.0):
        stuck = max(stuck, float(stick_phases(ctx, V0=fitted[0])[0].mean()))
    return stuck


def not_across_stick_phases(ctx: Ctx):
    """None while the mass slides; else a not-applicable result for a law of the impacts: an impact while
    the mass sticks moves a primary that static friction holds to the belt, which the impact law's free
    primary does not model, and a curve of restitution or a clearance takes up the difference (the blind
    held-out half 3403-3527's bc3499 and bc3501, stick-slips with a damper, were named a restitution law)."""
    stuck = stuck_fraction(ctx)
    if stuck < MIN_STICK_FRACTION:
        return None
    return dict(group=None, k=1, params={"stick_fraction": stuck}, errors={}, cv_gain=0.0,
                note=f"the mass moves with the belt in {stuck * 100:.0f} % of the samples: an impact law is not "
                "read across stick phases, where static friction holds the primary (stick_slip's to explain)")


def stick_phases(ctx: Ctx, V0=None):
    """Samples where the mass moves with the belt for a sustained time: (mask, belt speed used, velocity).

    The velocity comes from a local quadratic fit over a window just long enough to resolve the belt
    speed against the noise (velocity noise <= V0/10), and at least a 25th of a natural period."""
    period = 2 * math.pi / ctx.omega_rig
    if V0 is None:
        V0 = ctx.rec.rig.belt_speed_m_per_s
    sx, dt = ctx.sigma_x, ctx.dt
    if V0 is None:  # the mode of the velocity distribution: stuck samples pile up at the belt speed
        hist, edges = np.histogram(ctx.v, bins=400)
        V0 = float(0.5 * (edges[np.argmax(hist)] + edges[np.argmax(hist) + 1]))
    n_need = (velocity_noise(sx, 1, dt) / (0.1 * max(abs(V0), 1e-12))) ** (2 / 3)  # window for noise V0/10
    n_w = odd(max(period / 25 / dt, n_need))
    if n_w > len(ctx.x) // 4:
        return np.zeros(len(ctx.x), bool), V0, ctx.v
    v = savgol_filter(ctx.x, n_w, 2, deriv=1, delta=dt)
    sigma_v = velocity_noise(sx, n_w, dt)
    tol = max(STICK_TOL_SIGMAS * sigma_v, 0.02 * abs(V0))
    near = np.abs(ext.stick_slip_slip_velocity(v, V0)) < tol  # the generated slip velocity (linear: m/s too)
    # sustained: runs at least one window long; a window reads the belt speed only when it lies
    # mostly inside the stick, so each run is trimmed by a quarter window at both ends
    mask = np.zeros_like(near)
    for a, b in runs_of(near):
        if b - a >= n_w:
            mask[a + n_w // 4:b - n_w // 4] = True
    return mask, V0, v


def _flat_runs_speed(ctx: Ctx):
    """A first belt speed without the sheet: the median velocity of the samples whose smoothed
    acceleration stays within the noise for at least a 25th of a period (a stuck mass has none)."""
    period = 2 * math.pi / ctx.omega_rig
    dt = ctx.dt
    n_w = odd(period / 25 / dt)
    n_a = odd(period / 12 / dt)
    a = savgol_filter(ctx.x, n_a, 2, deriv=2, delta=dt)
    w_a = savgol_filter(np.eye(n_a)[n_a // 2], n_a, 2, deriv=2, delta=dt)[::-1]  # its weights
    sigma_a = math.sqrt(ctx.noise.var(w_a)) if ctx.noise is not None else float("inf")
    amp = 0.5 * float(np.ptp(ctx.x - ctx.offset))
    flat = np.abs(a) < max(4 * sigma_a, 0.02 * ctx.omega_rig**2 * amp)
    sel = np.zeros(len(flat), bool)
    for lo, hi in runs_of(flat):
        if hi - lo >= n_w:
            sel[lo:hi] = True
    if sel.mean() < 0.01 or np.median(np.abs(ctx.v[sel])) < 1e-12:
        return None
    return float(np.median(ctx.v[sel]))


# a stick phase is X'' = 0: the phases found must fit a straight line by this much chi^2 better than the
# sliding motion's own flight (a sinusoid at the natural frequency), pooled over the phases. The line is not
# credited for its one parameter fewer: sliding is the model everywhere else, sticking the claim to prove
HELD_STRAIGHT_CHI2 = 10.0
# a rig sheet's belt speed is nominal, off by up to this share (as its friction: the issue's "friction off the
# sheet by up to 10 %"); a speed fitted further off must show phases that are straight (held_straight)
BELT_SHEET_TOLERANCE = 0.1


def held_straight(ctx: Ctx, mask) -> float:
    """chi^2 of the sliding flight (X = c + A cos w t + B sin w t; w the rig's or the fitted, whichever fits
    better) less that of the stick (X a straight line) through each run of `mask`, pooled over the runs (in
    units of the noise's correlation); > 0 where the line fits better. Near the peak of its velocity the sliding motion is
    nearly straight too: without this a plateau of the motion's own velocity passes for sticking (the spent
    held-out half 6049-6173's bc6141, clean, 0 % stuck: 9 % 'stuck' at 1.16 m/s, the sheet's belt 2.29 m/s,
    and no law of the flights or impacts read)."""
    omegas = {ctx.omega_rig, float(ctx.coef.get("omega", ctx.omega_rig)) if ctx.coef else ctx.omega_rig}
    tau = max(getattr(ctx.noise, "tau", 1.0), 1.0)
    total = 0.0
    for lo, hi in runs_of(mask):
        n = hi - lo
        if n < 6:
            continue
        tt, xx = ctx.t[lo:hi] - ctx.t[lo:hi].mean(), ctx.x[lo:hi]
        line = np.column_stack([np.ones(n), tt])
        chi_line = _chi2(line, xx, ctx.sigma_x)
        chi_slide = min(_chi2(np.column_stack([np.ones(n), np.cos(w * tt), np.sin(w * tt)]), xx, ctx.sigma_x)
                        for w in omegas)
        total += (chi_slide - chi_line) / tau
    return total


def _sheet_agrees(ctx: Ctx, V) -> bool:
    """The rig sheet gives a belt speed within BELT_SHEET_TOLERANCE of V (then the sheet corroborates the
    stick phases: at 1 % noise their ends take in the approach to the belt speed, and a sinusoid fits such
    runs better than a line, on 4 of the blind tune halves' 12 stick-slips)."""
    sheet = ctx.rec.rig.belt_speed_m_per_s
    return bool(sheet) and abs(V / sheet - 1) <= BELT_SHEET_TOLERANCE


def _chi2(A, y, sigma):
    r = y - A @ np.linalg.lstsq(A, y, rcond=None)[0]
    return float(np.dot(r, r)) / sigma**2


def fit_belt_speed(ctx: Ctx):
    """The belt speed from the recording, not the sheet: (speed m/s, standard error, stick mask) or None.

    While stuck, the mass moves with the belt: X is a straight line. Starting from the sheet's speed
    (nominal) and from the flat runs' (_flat_runs_speed), stick_phases gives the stick phases and the
    belt speed is the slope of X fitted through all of them (one intercept each); the start whose
    phases cover more of the recording wins. (The flat runs alone also hold the motion's slowest
    turning points, where the acceleration crosses zero too: on the blind tune halves' bc098 and
    bc2064 their median was a fifth of the belt speed and the stick phases were missed.)"""
    starts = [v for v in (ctx.rec.rig.belt_speed_m_per_s, _flat_runs_speed(ctx)) if v]
    best = None
    for V in starts:
        fitted = _slope_through_stick_phases(ctx, V)
        if fitted is not None and not _sheet_agrees(ctx, fitted[0]) and held_straight(ctx, fitted[2]) <= HELD_STRAIGHT_CHI2:
            fitted = None  # off the sheet's speed, and its phases are the sliding motion's: not a stick
        if fitted is not None and (best is None or fitted[2].mean() > best[2].mean()):
            best = fitted
    return best


def _slope_through_stick_phases(ctx: Ctx, V):
    for _ in range(2):
        mask, _, _ = stick_phases(ctx, V0=V)
        fitted = _phase_slope(ctx, mask)
        if fitted is None:
            return None
        V, err = fitted
    return V, err, mask


def _phase_slope(ctx: Ctx, mask):
    """(slope of X through the phases of `mask`, one intercept each, m/s; its standard error) or None."""
    sxx, sxy, slopes = 0.0, 0.0, []
    for lo, hi in runs_of(mask):
        if hi - lo < 3:
            continue
        tt, xx = ctx.t[lo:hi] - ctx.t[lo:hi].mean(), ctx.x[lo:hi] - ctx.x[lo:hi].mean()
        sxx += float(np.dot(tt, tt))
        sxy += float(np.dot(tt, xx))
        slopes.append(float(np.dot(tt, xx) / np.dot(tt, tt)))
    if sxx <= 0:
        return None
    # the slope's error: the noise over the stick phases (with its correlation), or the scatter from
    # phase to phase when that is larger (a belt whose speed wanders)
    err = ctx.sigma_x * math.sqrt(getattr(ctx.noise, "tau", 1.0) / sxx)
    if len(slopes) > 2:
        err = max(err, float(np.std(slopes)) / math.sqrt(len(slopes)))
    return sxy / sxx, err


STICK_TRIMS = (0.0, 0.1, 0.2, 0.3, 0.4)  # share of each stick phase's length trimmed at both ends, tried


def _trimmed(mask, share):
    out = np.zeros_like(mask)
    for a, b in runs_of(mask):
        m = int(share * (b - a))
        out[a + m:b - m] = True
    return out


def _stick_mask_by_the_fit(wf, mask, g0):
    """(mask, A, b, share): the stick phases trimmed at both ends by the share of their length whose masked weak
    form fits best (chi^2 capped as the verdict caps it).

    The phases are found where the smoothed velocity stays near the belt speed; at 1 % noise its window is
    long and the motion's approach to the belt speed passes for sticking: a sliding sample taken as stuck
    leaves its spring force in the residual (the blind tune half's bc100: 25 % of the samples 'stuck', 13 %
    true, the stick-slip model misfitting 40000 chi^2 worse than the baseline; trimmed by a fifth, 4600 better).
    Where the mass sticks the model says X'' = 0, so the model itself tells where it does."""
    best = None
    for share in STICK_TRIMS:
        m = _trimmed(mask, share) if share else mask
        if m.mean() < MIN_STICK_FRACTION and best is not None:
            break
        A, b = wf.masked(~m)
        r = (b - A @ wf.solve(A, b)) / wf.norm
        chi2 = float(np.sum(np.minimum((r / g0.sigma) ** 2, Z_CAP**2)))
        if best is None or chi2 < best[0]:
            best = (chi2, m, A, b, share)
    return best[1:]


def candidate(ctx: Ctx):
    sheet = ctx.rec.rig.belt_speed_m_per_s
    fitted = fit_belt_speed(ctx)
    if fitted is None and sheet is None:
        return dict(group=None, k=2, params={}, errors={}, cv_gain=0.0,
                    note="no sustained phase of zero acceleration: the mass never moves with the belt")
    # too noisy to resolve a stick phase's zero acceleration: the sheet's belt speed, said so
    V_fit, V_err, _ = fitted if fitted is not None else (sheet, float("nan"), None)
    mask, V0, v_s = stick_phases(ctx, V0=V_fit)
    frac = float(mask.mean())
    if frac < MIN_STICK_FRACTION:
        return dict(group=None, k=2, params={"stick_fraction": frac}, errors={}, cv_gain=0.0,
                    note=f"the mass moves with the belt in only {frac * 100:.1f} % of the samples")
    wf = ctx.wf
    g0 = ctx.groups["free_flight"]
    mask, A, b, trim = _stick_mask_by_the_fit(wf, mask, g0)
    frac = float(mask.mean())
    refit = _phase_slope(ctx, mask) if trim and fitted is not None else None
    if refit is not None:
        V0, V_err = refit  # the belt speed again, through the phases' stuck part only

    def fit(rows):
        th = wf.solve(A[rows], b[rows])
        return (b - A @ th) / wf.norm

    r = fit(np.ones(len(b), bool))
    g = Group("free_flight", r, g0.sigma, g0.n_eff, g0.block)
    gains = []
    for blk in (0, 1):
        tr, te = wf.block != blk, wf.block == blk
        rc = fit(tr)
        _, rb, _ = wf.fit(rows=tr)
        gains.append(1 - np.sqrt(np.mean(rc[te] ** 2)) / np.sqrt(np.mean(rb[te] ** 2)))
    # release levels: displacement (from the offset) at the end of each stick phase
    ends = np.flatnonzero(mask[:-1] & ~mask[1:])
    x0, w = ctx.coef["x0"], ctx.coef["omega"]
    rel = (ctx.x[ends] - ctx.offset[ends]) / x0 if len(ends) else np.array([np.nan])
    params = {"belt_speed_m_per_s": V0, "v_belt_nondim": V0 / (x0 * w), "s_static": float(np.nanmean(rel)),
              "stick_fraction": frac, "stick_phases": int(len(ends))}
    if trim:  # the phases found from the velocity were cut back by the fit: say by how much
        params["stick_phases_trimmed_share"] = float(trim)
    if fitted is None:  # not fitted: named as the sheet's
        params["belt_speed_sheet_m_per_s"] = float(params.pop("belt_speed_m_per_s"))
        params["v_belt_nondim_sheet"] = float(params.pop("v_belt_nondim"))
    elif sheet is not None:
        params["belt_speed_sheet_m_per_s"] = float(sheet)
    return dict(group=g, k=3 if fitted is not None else 2, params=params,
                errors={"belt_speed_m_per_s": V_err,
                        "s_static": float(np.nanstd(rel) / math.sqrt(max(1, len(ends))))},
                cv_gain=float(np.mean(gains)), mask=mask,
                # its evidence is the stick phases (the belt speed held), not the size of a parameter: a
                # limit from these errors read "nothing larger than s_static 2.4" on k168Nm_v42, named
                # with 0.0145
                limit_from_errors=False)

